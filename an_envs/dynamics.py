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

from ._validation import (
    MAX_POSITION,
    MAX_YAW_RATE,
    all_finite,
    all_within,
    choice,
    flag,
    non_negative,
    positive,
    sequence,
    wrap_angle,
    wrap_angle_float,
)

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


def runaway(state: DroneState) -> int:
    """Which part of a step's new ``state`` ran away: 0 if none, else its code for :func:`refusal`.

    1: a position not finite or past ``MAX_POSITION``; 2: a velocity not finite; 3: a yaw rate
    past ``MAX_YAW_RATE``, where the heading is no angle. Tested in this order. The NumPy step
    asks this; numba's control period (:mod:`an_envs.flight`) makes the same tests in the same
    order and returns the same codes.
    """
    if not all_within(state.pos, MAX_POSITION):
        return 1
    if not all_finite(state.vel):
        return 2
    if not all_within(state.yaw_rate, MAX_YAW_RATE):
        return 3
    return 0


def refusal(code: int, state: DroneState) -> str:
    """The ``FloatingPointError`` message of a step refused by :func:`runaway`'s ``code``.

    Both backends raise it before the step takes effect.
    """
    if code == 1:
        far = np.abs(state.pos).max()  # NaN if any is
        what = (
            "produced a non-finite drone pos" if not np.isfinite(far)
            else f"carried a drone {far:.3g} m from the origin in one step, past {MAX_POSITION:g} m"
        )  # fmt: skip
        return (
            f"simulation {what}: eq 2's accelerations ran away (VehicleParams.ku times the "
            "command, unbounded with saturate=False, and eq 3's drag_coefficient / mass times "
            "the wind)"
        )
    if code == 2:
        return "simulation produced a non-finite drone vel"
    return (
        f"simulation spun a drone at {np.abs(state.yaw_rate).max():.3g} rad/s in one step, past "
        f"{MAX_YAW_RATE:g} rad/s, where its heading is no angle: eq 2's yaw ran away "
        "(VehicleParams.ku times the yaw command, unbounded with saturate=False)"
    )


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
            for v in sequence(f"VehicleParams.{name}", getattr(self, name), 4):
                positive(f"VehicleParams.{name} entry", v)
        flag("VehicleParams.saturate", self.saturate)
        choice("VehicleParams.drag", self.drag, ("wind", "airspeed"))
        non_negative("VehicleParams.drag_coefficient", self.drag_coefficient)

    @property
    def damping(self) -> np.ndarray:
        """Each channel's velocity damping in eq 2 (x, y, z, psi), 1/s.

        ``Kv``, plus eq 3's drag per unit mass on x, y and z when the drag acts on the airspeed.
        """
        k = np.asarray(self.kv, float).copy()
        if self.drag == "airspeed":
            k[:3] += self.drag_coefficient / self.mass
        return k

    @property
    def max_speeds(self) -> np.ndarray:
        """Steady speeds at full command, ``Ku / Kv`` (m/s, m/s, m/s, rad/s)."""
        return np.asarray(self.ku) / np.asarray(self.kv)


class RobotVectors:
    """Eq 5's ``R`` and ``R_dot`` of per-drone ``pos``, ``yaw``, ``vel`` and ``yaw_rate``.

    Shared by the true state (:class:`DroneState`) and the measured one
    (:class:`~an_envs.sensors.Measurement`).
    """

    pos: np.ndarray
    yaw: np.ndarray
    vel: np.ndarray
    yaw_rate: np.ndarray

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


@dataclass
class DroneState(RobotVectors):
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


def sincos(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(cos a, sin a)`` from one ``tan(a / 2)``.

    Every rotation by ``F(psi)`` needs both, and one NumPy ``tan`` of a batch of headings costs
    about what its ``sin`` or its ``cos`` does: with the half-angle formulas, 61 us for 4096
    headings against 81 us for ``cos`` and ``sin`` (NumPy 2.4.6 without AVX-512, ``timeit``).
    """
    return half_angle(np.tan(0.5 * a))


def half_angle(t):
    """``(cos a, sin a)`` from ``t = tan(a / 2)``, on numbers or arrays (the same bits)."""
    t2 = t * t
    inv = 1.0 / (1.0 + t2)
    return (1.0 - t2) * inv, (t + t) * inv


def yaw_to_body(c, s, x, y):
    """``F(psi)^T`` on the horizontal components ``(x, y)``, for ``(c, s) = (cos, sin) psi``.

    On numbers or arrays (the same bits).
    """
    return c * x + s * y, -s * x + c * y


def to_body(vec_world: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """``F(psi)^T v``: a ``(..., 3 or 4)`` world-frame vector in the yaw-rotated body frame."""
    c, s = sincos(yaw)
    out = vec_world.copy()
    out[..., 0], out[..., 1] = yaw_to_body(c, s, vec_world[..., 0], vec_world[..., 1])
    return out


def body_frame(vec_world: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """:func:`to_body` for ``(B, n, k)`` vectors; for one cluster, on Python floats.

    At B = 1 NumPy's per-call cost exceeds the arithmetic. The half-angle tangent still comes
    from NumPy's ``tan``, so both paths give the same bits.
    """
    if vec_world.shape[0] != 1:
        return to_body(vec_world, yaw)
    rows = []
    for t, (x, y, *rest) in zip(np.tan(0.5 * yaw[0]).tolist(), vec_world[0].tolist()):
        c, s = half_angle(t)
        rows.append((*yaw_to_body(c, s, x, y), *rest))
    return np.array(rows)[None]


def clip_unit(u):
    """``u`` clipped to ``[-1, 1]``: the AR.Drone autopilot's command saturation (App. A).

    The envs clip their normalised actions with it too.
    """
    return np.minimum(np.maximum(u, -1.0), 1.0)


#: Below this ``k h`` :func:`held_command_response` sums its series: in the closed form
#: ``1 - e^{-k h}`` and ``h - gain`` cancel, and lose more digits the smaller ``k h`` is.
SERIES_BELOW = 0.01


def held_command_response(k, h):
    """Eq 2's channel ``v' = f - k v`` over a time ``h`` with its forcing ``f`` held.

    Returns ``(e^{-k h}, (1 - e^{-k h}) / k, (h - (1 - e^{-k h}) / k) / k)``: what the velocity
    keeps of itself, and the velocity and the position a unit forcing adds. On numbers or
    arrays; ``k > 0``. The substeps integrate eq 2 with them exactly, and the controller's
    loop analysis (:func:`an_envs.controller.sampled_velocity_pole`) samples it with them.

    For ``x = k h`` below :data:`SERIES_BELOW` the last two are ``h`` and ``h^2`` times the
    Taylor series of ``(1 - e^{-x}) / x`` and ``(x - 1 + e^{-x}) / x^2``. As written they
    cancel there: the position term was 3e-5 off at ``x = 1e-6``, 22 % at ``1e-8`` and of the
    wrong sign at ``1e-10``: under full command a drone with ``Kv`` of 1e-9 moved 52 m backwards
    in a 0.05 s substep (1.6 cm forwards is right), one with 1e-12 half a million kilometres.
    The default channels' ``x`` (0.027 to 0.38) take the closed form, bit for bit.
    """
    x = np.multiply(k, h)
    decay = np.exp(-x)  # e^{-k h}
    small = x < SERIES_BELOW
    if not np.any(small):
        gain = (1.0 - decay) / k  # integral of e^{-k s} over h
        return decay, gain, (h - gain) / k  # and its double integral
    k_closed = np.where(small, 1.0, k)  # the series' rows divide by nothing small
    phi1, phi2 = _held_series(np.where(small, x, 0.0))
    gain = np.where(small, h * phi1, (1.0 - decay) / k_closed)
    pos = np.where(small, h * h * phi2, (h - gain) / k_closed)
    return decay, gain[()], pos[()]


def _held_series(x):
    """``(1 - e^{-x}) / x`` and ``(x - 1 + e^{-x}) / x^2`` by their Taylor series, for small x.

    The n-th terms are ``(-x)^n / (n + 1)!`` and ``(-x)^n / (n + 2)!``; seven of each (n = 0
    to 6) leave a remainder below ``x^7 / 40320``, far below rounding for ``x < 0.01``.
    """
    phi1 = phi2 = 0.0
    for n in range(6, -1, -1):  # Horner, from the smallest term
        phi1 = 1.0 / math.factorial(n + 1) - x * phi1
        phi2 = 1.0 / math.factorial(n + 2) - x * phi2
    return phi1, phi2


def _tan_list(halves: list[float]) -> list[float]:
    """NumPy's ``tan`` of each float (its bits, which ``math.tan`` may not share), as floats.

    A runaway heading (an overflowed yaw command, refused with the state after the substeps)
    gives NaN without NumPy's warning, as the batch's substeps do under ``np.errstate``.
    """
    if math.isfinite(sum(halves)):
        return np.tan(np.array(halves)).tolist()
    with np.errstate(invalid="ignore"):
        return np.tan(np.array(halves)).tolist()


def substep_channels(c, s, px, py, pz, yaw, vx, vy, vz, r, ux, uy, uz, ur, wx, wy, wz, k):
    """Eq 2 over one substep, channel by channel, on numbers or on equal-shaped arrays.

    ``c, s`` are the held heading's cosine and sine, ``(px, py, pz, yaw, vx, vy, vz, r)`` the
    state, ``(ux, uy, uz, ur)`` the body-frame command and ``(wx, wy, wz)`` the world-frame wind.
    ``k`` is :attr:`VehicleModel.constants`: ``Ku``, ``e^{-k h}``, its integral and double
    integral per channel (x, y, z, psi), then eq 3's drag per unit mass. Returns the state after
    the substep. The one definition serves a batch (arrays) and a single cluster (floats, where a
    NumPy call's overhead would exceed its arithmetic).
    """
    ku0, ku1, ku2, ku3, d0, d1, d2, d3, g0, g1, g2, g3, h0, h1, h2, h3, kd = k
    w0x = c * vx + s * vy  # F(psi)^T v: body-frame rates
    w0y = c * vy - s * vx
    fx = ku0 * ux + kd * (c * wx + s * wy)  # Ku u + D / M, in the body frame
    fy = ku1 * uy + kd * (c * wy - s * wx)
    fz = ku2 * uz + kd * wz
    fr = ku3 * ur
    w1x = d0 * w0x + g0 * fx
    w1y = d1 * w0y + g1 * fy
    ex = g0 * w0x + h0 * fx  # body-frame displacement over the substep
    ey = g1 * w0y + h1 * fy
    return (
        px + (c * ex - s * ey), py + (s * ex + c * ey), pz + (g2 * vz + h2 * fz),
        yaw + (g3 * r + h3 * fr),
        c * w1x - s * w1y, s * w1x + c * w1y, d2 * vz + g2 * fz, d3 * r + g3 * fr,
    )  # fmt: skip


def substep_drones(pos, yaw, vel, rate, u, wind, k, substeps, new_pos, new_yaw, new_vel, new_rate):
    """``substeps`` substeps of eq 2 for every drone of a batch, written into ``new_*``.

    The loop over drones that numba compiles around :func:`substep_channels`, for
    :class:`VehicleModel` and for the numba backend's control period (:mod:`an_envs.flight`);
    ``yaw`` is not wrapped between substeps, as on the NumPy path.
    """
    for b in range(pos.shape[0]):
        for i in range(pos.shape[1]):
            px, py, pz, y = pos[b, i, 0], pos[b, i, 1], pos[b, i, 2], yaw[b, i]
            vx, vy, vz, r = vel[b, i, 0], vel[b, i, 1], vel[b, i, 2], rate[b, i]
            for _ in range(substeps):
                c, s = half_angle(np.tan(0.5 * y))
                px, py, pz, y, vx, vy, vz, r = substep_channels(
                    c,
                    s,
                    px,
                    py,
                    pz,
                    y,
                    vx,
                    vy,
                    vz,
                    r,
                    u[b, i, 0],
                    u[b, i, 1],
                    u[b, i, 2],
                    u[b, i, 3],
                    wind[b, i, 0],
                    wind[b, i, 1],
                    wind[b, i, 2],
                    k,
                )
            new_pos[b, i, 0], new_pos[b, i, 1], new_pos[b, i, 2] = px, py, pz
            new_vel[b, i, 0], new_vel[b, i, 1], new_vel[b, i, 2] = vx, vy, vz
            new_yaw[b, i] = y
            new_rate[b, i] = r


def _compiled_substep():
    # numba compiles half_angle, substep_channels and substep_drones from their own source
    # text: eq 2 keeps one definition.
    import inspect

    from .cluster import _numba

    _numba.require()
    text = "import numpy as np\nfrom numba import njit\n" + "".join(
        "\n\n@njit(cache=True)\n" + inspect.getsource(fn)
        for fn in (half_angle, substep_channels, substep_drones)
    )
    return _numba.load_module(text, "dynamics").substep_drones


class VehicleModel:
    """Exact substep integration of eq 2 for a fixed substep ``h``.

    ``backend="numba"`` runs :func:`substep_channels` compiled by numba (the ``fast`` extra),
    for a batch and for one cluster alike; ``"numpy"`` (default) runs it on arrays for a batch
    and on floats for one cluster.
    """

    def __init__(self, params: VehicleParams, h: float, backend: str = "numpy") -> None:
        self.params = params
        self.h = positive("physics substep", h)
        self.backend = choice("backend", backend, ("numpy", "numba"))
        self._compiled = _compiled_substep() if backend == "numba" else None
        drag_per_mass = params.drag_coefficient / params.mass
        decay, gain, pos_gain = held_command_response(params.damping, h)
        #: The constants of :func:`substep_channels`, as Python floats.
        self.constants = tuple(
            float(v) for v in (*params.ku, *decay, *gain, *pos_gain, drag_per_mass)
        )

    def saturate(self, u: np.ndarray) -> np.ndarray:
        """The autopilot command clipped to ``[-1, 1]`` if the vehicle saturates."""
        if not self.params.saturate:
            return u
        return clip_unit(u)

    def step(self, state: DroneState, u_body: np.ndarray, wind: np.ndarray) -> DroneState:
        """Advance one substep under a held command ``u_body`` (B, n, 4) and wind (B, n, 3)."""
        return self.advance(state, u_body, wind, 1)

    def advance(
        self, state: DroneState, u_body: np.ndarray, wind: np.ndarray, substeps: int,
        wrap_yaw: bool = False,
    ) -> DroneState:  # fmt: skip
        """Advance ``substeps`` substeps under a held command and wind: :meth:`step` repeated.

        ``wrap_yaw`` wraps the new headings to ``[-pi, pi)`` (:func:`wrap_angle`), as the
        simulator keeps them.
        """
        if state.pos.shape[0] == 1 and self._compiled is None:
            return self._step_one(state, u_body, wind, substeps, wrap_yaw)
        # A command past what eq 2 can carry (1e308 with the saturation off) overflows to inf
        # and then NaN: the caller refuses the state by name (ClusterSim's FloatingPointError),
        # which NumPy's RuntimeWarnings would only precede, or under -W error replace.
        with np.errstate(over="ignore", invalid="ignore"):
            if self._compiled is not None:
                new = self._step_compiled(state, u_body, wind, substeps)
            else:
                new = self._step_batch(state, u_body, wind, substeps)
            if wrap_yaw:
                new.yaw = wrap_angle(new.yaw)
        return new

    def _step_batch(self, state: DroneState, u_body: np.ndarray, wind: np.ndarray,
                    substeps: int) -> DroneState:  # fmt: skip
        # Each channel once as its own contiguous array, for every substep: the interleaved
        # (B, n, 3) views would make each operation reading them a strided one.
        def split(a):
            return tuple(np.ascontiguousarray(np.moveaxis(a, -1, 0)))

        held = (*split(u_body), *split(wind), self.constants)
        px, py, pz = split(state.pos)
        vx, vy, vz = split(state.vel)
        x = (px, py, pz, state.yaw, vx, vy, vz, state.yaw_rate)
        for _ in range(substeps):
            x = substep_channels(*sincos(x[3]), *x, *held)
        # Stored channel by channel, seen as (B, n, 3): the next period's split is then free.
        return DroneState(pos=np.stack(x[0:3]).transpose(1, 2, 0), yaw=x[3],
                          vel=np.stack(x[4:7]).transpose(1, 2, 0), yaw_rate=x[7])  # fmt: skip

    def _step_compiled(self, state: DroneState, u_body: np.ndarray, wind: np.ndarray,
                       substeps: int) -> DroneState:  # fmt: skip
        new = DroneState(np.empty_like(state.pos), np.empty_like(state.yaw),
                         np.empty_like(state.vel), np.empty_like(state.yaw_rate))  # fmt: skip
        c = np.ascontiguousarray
        self._compiled(c(state.pos, float), c(state.yaw, float), c(state.vel, float),
                       c(state.yaw_rate, float), c(u_body, float), c(wind, float),
                       self.constants, substeps, new.pos, new.yaw, new.vel,
                       new.yaw_rate)  # fmt: skip
        return new

    def _step_one(
        self, state: DroneState, u_body: np.ndarray, wind: np.ndarray, substeps: int,
        wrap_yaw: bool,
    ) -> DroneState:  # fmt: skip
        # One cluster: Python floats drone by drone, through the same substep_channels, all the
        # substeps before going back to arrays.
        k = self.constants
        rows = [
            (*p, yaw, *v, r) for p, yaw, v, r in zip(
                state.pos[0].tolist(), state.yaw[0].tolist(), state.vel[0].tolist(),
                state.yaw_rate[0].tolist(),
            )
        ]  # fmt: skip
        commands = [(*u, *w) for u, w in zip(u_body[0].tolist(), wind[0].tolist())]
        for _ in range(substeps):
            # NumPy's tan, not math.tan (they can differ in the last bit), so that a cluster
            # steps bit for bit as it would in a batch; the rest, the halving included, is IEEE
            # arithmetic either way.
            half_tan = _tan_list([0.5 * row[3] for row in rows])
            rows = [
                substep_channels(*half_angle(t), *row, *command, k)
                for t, row, command in zip(half_tan, rows, commands)
            ]
        a = np.array(rows)[None]
        yaw = (
            # On the floats, with wrap_angle's bits, in place of its five ufunc calls.
            np.array([[wrap_angle_float(row[3]) for row in rows]]) if wrap_yaw
            else a[..., 3].copy()
        )  # fmt: skip
        return DroneState(pos=a[..., 0:3].copy(), yaw=yaw, vel=a[..., 4:7].copy(),
                          yaw_rate=a[..., 7].copy())  # fmt: skip
