"""The AR.Drone 4-DOF vehicle model (eqs 1-3, App. A), integrated exactly.

Eq 2 with the identified gains of App. A. As in the model the paper cites ([51]-[53]), ``Ku`` and
``Kv`` act in the vehicle's yaw-rotated body frame on normalised autopilot commands
``u`` in ``[-1, 1]^4``::

    accel_world = F(psi) (Ku u - Kv v_body) + D / M,      v_body = F(psi)^T v_world

with ``F(psi)`` the rotation by ``psi`` about ``z`` (identity on the yaw channel). Saturating ``u``
to the autopilot's range caps the steady speeds at ``Ku / Kv``: 8.8 m/s forward, 9.1 m/s sideways,
**0.88 m/s climb or descent**, 3.5 rad/s yaw.

Drag (eq 3, Table II) is ram drag on the ``P`` propellers, ``D = P k rho A sqrt(tau / (2 rho A))
V``, about 0.451 kg/s times the wind velocity ``V`` (``drag="wind"``, the paper's default). The
physically fuller ``drag="airspeed"`` uses the air-relative velocity ``V - v`` instead.

Within one physics substep ``h`` the heading used by ``F`` is held at its value at the start of the
substep, and ``u`` and the wind are held too. Each body-frame channel is then the linear ODE
``w' = f - k w``, which we integrate in closed form: any ``h`` is stable and the result is exact for
a constant heading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._validation import choice, positive

#: Table II.
PROPELLERS = 4
CORRECTION_K = 0.8
AIR_DENSITY = 1.2260  # kg/m^3
DISC_AREA = 0.0314  # m^2
HOVER_THRUST = 1.03  # N


def ram_drag_coefficient(
    propellers: int = PROPELLERS,
    k: float = CORRECTION_K,
    rho: float = AIR_DENSITY,
    area: float = DISC_AREA,
    thrust: float = HOVER_THRUST,
) -> float:
    """Eq 3's ``P k m_f`` per unit wind speed: ``P k rho A sqrt(tau / (2 rho A))`` in kg/s."""
    return propellers * k * rho * area * math.sqrt(thrust / (2.0 * rho * area))


@dataclass(frozen=True)
class VehicleParams:
    """Parameters of eq 2 and eq 3.

    Args:
        mass: ``M`` in kg (0.42, Sec. II).
        ku: diagonal of ``Ku`` (A1) for (x, y, z, psi).
        kv: diagonal of ``Kv`` (A2) for (x, y, z, psi).
        saturate: clip the autopilot command ``u`` to ``[-1, 1]``.
        drag: ``"wind"`` (eq 3 as written: ``D`` proportional to the wind velocity) or
            ``"airspeed"`` (``D`` proportional to wind minus vehicle velocity).
        drag_coefficient: kg/s; eq 3 with Table II gives 0.4506.
    """

    mass: float = 0.42
    ku: tuple[float, float, float, float] = (12.63, 7.61, 6.63, 1.89)
    kv: tuple[float, float, float, float] = (1.43, 0.84, 7.56, 0.54)
    saturate: bool = True
    drag: str = "wind"
    drag_coefficient: float = ram_drag_coefficient()

    def __post_init__(self) -> None:
        positive("VehicleParams.mass", self.mass)
        for name in ("ku", "kv"):
            vals = getattr(self, name)
            if len(vals) != 4:
                raise ValueError(f"VehicleParams.{name} needs 4 entries, got {vals!r}")
            for v in vals:
                positive(f"VehicleParams.{name} entry", v)
        choice("VehicleParams.drag", self.drag, ("wind", "airspeed"))
        if not (math.isfinite(self.drag_coefficient) and self.drag_coefficient >= 0.0):
            raise ValueError(
                f"VehicleParams.drag_coefficient must be >= 0, got {self.drag_coefficient!r}"
            )

    @property
    def max_speeds(self) -> np.ndarray:
        """Steady speeds at full command, ``Ku / Kv`` (m/s, m/s, m/s, rad/s)."""
        return np.asarray(self.ku) / np.asarray(self.kv)


@dataclass
class DroneState:
    """True state of B clusters of n drones (eq 1)."""

    pos: np.ndarray  # (B, n, 3) m, global frame
    yaw: np.ndarray  # (B, n) rad
    vel: np.ndarray  # (B, n, 3) m/s, global frame
    yaw_rate: np.ndarray  # (B, n) rad/s

    @classmethod
    def at_rest(cls, pos: np.ndarray, yaw: np.ndarray) -> DroneState:
        """Drones hovering at ``pos`` with headings ``yaw``."""
        return cls(pos.copy(), yaw.copy(), np.zeros_like(pos), np.zeros_like(yaw))

    def copy(self) -> DroneState:
        """A deep copy."""
        return DroneState(self.pos.copy(), self.yaw.copy(), self.vel.copy(), self.yaw_rate.copy())

    @property
    def robot_space(self) -> np.ndarray:
        """``R`` of eq 5, ``(B, 4 n)``: (x, y, z, psi) per robot."""
        return np.concatenate([self.pos, self.yaw[..., None]], axis=-1).reshape(
            self.pos.shape[0], -1
        )

    @property
    def robot_rates(self) -> np.ndarray:
        """``R_dot``, ``(B, 4 n)``: (vx, vy, vz, psi_dot) per robot."""
        return np.concatenate([self.vel, self.yaw_rate[..., None]], axis=-1).reshape(
            self.vel.shape[0], -1
        )


def sincos(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(cos a, sin a)`` from one ``tan(a / 2)``.

    On batches of headings NumPy's tan is about 4x faster than its sin or cos, and every rotation
    by ``F(psi)`` needs both.
    """
    t = np.tan(0.5 * a)
    t2 = t * t
    inv = 1.0 / (1.0 + t2)
    return (1.0 - t2) * inv, (t + t) * inv


def to_body(vec_world: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """``F(psi)^T v``: a ``(..., 3 or 4)`` world-frame vector in the yaw-rotated body frame."""
    c, s = sincos(yaw)
    out = vec_world.copy()
    out[..., 0] = c * vec_world[..., 0] + s * vec_world[..., 1]
    out[..., 1] = -s * vec_world[..., 0] + c * vec_world[..., 1]
    return out


def to_world(vec_body: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """``F(psi) v``: a ``(..., 3 or 4)`` body-frame vector in the world frame."""
    return to_body(vec_body, -yaw)


class VehicleModel:
    """Exact substep integration of eq 2 for a fixed substep ``h``."""

    def __init__(self, params: VehicleParams, h: float) -> None:
        self.params = params
        self.h = positive("physics substep", h)
        k = np.asarray(params.kv, float).copy()
        self._drag_per_mass = params.drag_coefficient / params.mass
        if params.drag == "airspeed":
            k[:3] += self._drag_per_mass
        decay = np.exp(-k * h)
        self._decay = decay  # e^{-k h}
        self._gain = (1.0 - decay) / k  # integral of e^{-k s} over the substep
        self._pos_gain = (h - self._gain) / k  # its double integral
        self._ku = np.asarray(params.ku, float)
        self._full: dict[tuple[int, ...], tuple[np.ndarray, ...]] = {}

    def _coefficients(self, shape: tuple[int, ...]) -> tuple[np.ndarray, ...]:
        # Ku, e^{-kh} and the two gains tiled to the batch's full (B, n, 4) shape, made once:
        # NumPy broadcasts a length-4 last axis about 4x slower than it multiplies equal shapes.
        if shape not in self._full:
            self._full[shape] = tuple(
                np.ascontiguousarray(np.broadcast_to(k, shape))
                for k in (self._ku, self._decay, self._gain, self._pos_gain)
            )
        return self._full[shape]

    def saturate(self, u: np.ndarray) -> np.ndarray:
        """The autopilot command clipped to ``[-1, 1]`` if the vehicle saturates."""
        return np.clip(u, -1.0, 1.0) if self.params.saturate else u

    def step(self, state: DroneState, u_body: np.ndarray, wind: np.ndarray) -> DroneState:
        """Advance one substep under a held command ``u_body`` (B, n, 4) and wind (B, n, 3)."""
        c, s = sincos(state.yaw)
        vx, vy = state.vel[..., 0], state.vel[..., 1]
        w0 = np.empty(u_body.shape)  # body-frame rates F(psi)^T (v, psi_dot)
        w0[..., 0] = c * vx + s * vy
        w0[..., 1] = c * vy - s * vx
        w0[..., 2] = state.vel[..., 2]
        w0[..., 3] = state.yaw_rate
        ku, decay, gain, pos_gain = self._coefficients(u_body.shape)
        forcing = ku * u_body
        if self._drag_per_mass:
            k = self._drag_per_mass
            wx, wy = wind[..., 0], wind[..., 1]
            forcing[..., 0] += k * (c * wx + s * wy)
            forcing[..., 1] += k * (c * wy - s * wx)
            forcing[..., 2] += k * wind[..., 2]
        w1 = w0 * decay
        w1 += forcing * gain
        disp = w0 * gain
        disp += forcing * pos_gain
        pos = state.pos.copy()
        pos[..., 0] += c * disp[..., 0] - s * disp[..., 1]
        pos[..., 1] += s * disp[..., 0] + c * disp[..., 1]
        pos[..., 2] += disp[..., 2]
        vel = np.empty_like(state.vel)
        vel[..., 0] = c * w1[..., 0] - s * w1[..., 1]
        vel[..., 1] = s * w1[..., 0] + c * w1[..., 1]
        vel[..., 2] = w1[..., 2]
        return DroneState(pos=pos, yaw=state.yaw + disp[..., 3], vel=vel, yaw_rate=w1[..., 3])
