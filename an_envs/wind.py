"""Wind gusts: Von Karman (or Dryden) turbulence per MIL-F-8785C, discretised exactly (Sec. II).

The paper drives its drag model (eq 3) with "a Von Karman turbulence model with a mean wind speed
of 5 m/s" (Fig. 1). We follow MIL-F-8785C at low altitude, with ``h`` in feet floored at 10 ft
(and capped at 1000 ft, where the low-altitude model ends and becomes isotropic)::

    sigma_w = 0.1 W20,   sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4
    L_w = h,             L_u = L_v = h / (0.177 + 0.000823 h)^1.2

Each axis is white noise through the standard rational shaping filter (Von Karman: second order
for ``u``, third order for ``v`` and ``w``; Dryden: first and second order), with time scale
``L / V`` for the frozen-turbulence speed ``V`` (default: W20). Each filter's output is scaled so
its stationary standard deviation is exactly ``sigma``, and the filters are discretised with Van
Loan's method, so the discrete process has the continuous one's statistics for any step.

Across the drones of a cluster the gusts are partially coherent: every drone's gust on an axis is
``sqrt(c) g_cluster + sqrt(1 - c) g_drone``, two independent realisations of the same filter, with
``c = exp(-spacing / L_axis)``. A 30 m formation sits well inside ``L_u`` (about 260 m at 100 m
altitude), so gusts are mostly common-mode and the formation is disturbed by their smaller
independent part; each drone's marginal statistics are the spec's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from ._validation import choice, non_negative, positive, real

FT = 0.3048  # m per ft


#: Fastest ``w20``, ``airspeed`` or ``mean`` accepted (m/s), hurricane force three times over:
#: beyond it the gust filters' time constants shrink until their discretisation overflows, and
#: a mean wind near 1e300 m/s overflowed eq 3's drag.
MAX_WIND_SPEED = 100.0


@dataclass(frozen=True)
class WindConfig:
    """Wind and turbulence settings.

    Args:
        model: ``"von_karman"`` (default), ``"dryden"`` or ``"off"``.
        w20: wind speed at 20 ft in m/s; the paper's "mean wind speed of 5 m/s".
        altitude: reference altitude (m) for the turbulence intensities and scales.
        airspeed: frozen-turbulence speed ``V`` in m/s; None means ``w20``.
        mean: steady mean-wind vector (m/s, global frame), added to the gusts. Default 0; its
            magnitude at most ``MAX_WIND_SPEED`` (100 m/s), as ``w20``'s.
        heading: direction of the longitudinal gust axis ``u`` (rad from +x).
        spacing: drone spacing (m) that sets the inter-drone gust coherence.
    """

    model: str = "von_karman"
    w20: float = 5.0
    altitude: float = 100.0
    airspeed: float | None = None
    mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    heading: float = 0.0
    spacing: float = 30.0

    def __post_init__(self) -> None:
        choice("WindConfig.model", self.model, ("von_karman", "dryden", "off"))
        non_negative("WindConfig.w20", self.w20)
        non_negative("WindConfig.altitude", self.altitude)
        if self.airspeed is not None:  # so V > 0 wherever there are gusts (w20 > 0)
            positive("WindConfig.airspeed", self.airspeed)
        for name in ("w20", "airspeed"):
            value = getattr(self, name)
            if value is not None and value > MAX_WIND_SPEED:
                raise ValueError(
                    f"WindConfig.{name} must be at most {MAX_WIND_SPEED} m/s, got {value!r}"
                )
        if isinstance(self.mean, str) or np.ndim(self.mean) != 1 or len(self.mean) != 3:
            raise ValueError(f"WindConfig.mean must be 3 finite numbers, got {self.mean!r}")
        for i, m in enumerate(self.mean):
            real(f"WindConfig.mean[{i}]", m)
        if math.hypot(*map(float, self.mean)) > MAX_WIND_SPEED:
            raise ValueError(
                f"WindConfig.mean must be at most {MAX_WIND_SPEED} m/s in magnitude, got "
                f"{self.mean!r}"
            )
        real("WindConfig.heading", self.heading)
        non_negative("WindConfig.spacing", self.spacing)

    @classmethod
    def off(cls) -> WindConfig:
        """No wind at all."""
        return cls(model="off")

    @property
    def speed(self) -> float:
        """The frozen-turbulence speed ``V`` (m/s)."""
        return self.w20 if self.airspeed is None else self.airspeed

    @property
    def has_turbulence(self) -> bool:
        """True if gusts are simulated."""
        return self.model != "off" and self.w20 > 0.0


def turbulence_parameters(w20: float, altitude_m: float) -> tuple[np.ndarray, np.ndarray]:
    """MIL-F-8785C low-altitude intensities ``(sigma_u, sigma_v, sigma_w)`` (m/s) and scales (m)."""
    h = min(max(altitude_m / FT, 10.0), 1000.0)
    base = 0.177 + 0.000823 * h
    sigma_w = 0.1 * w20
    sigma_uv = sigma_w / base**0.4
    l_uv = h / base**1.2 * FT
    return np.array([sigma_uv, sigma_uv, sigma_w]), np.array([l_uv, l_uv, h * FT])


def shaping_filter(model: str, axis: int, scale_time: float) -> tuple[list[float], list[float]]:
    """Numerator and denominator (descending powers of s) of one axis' shaping filter.

    ``scale_time`` is ``L / V`` in seconds; ``axis`` 0 is longitudinal, 1 lateral, 2 vertical.
    The gain is left at 1: :class:`WindField` normalises each filter to its stationary sigma.
    """
    T = scale_time
    if model == "von_karman":
        if axis == 0:
            return [0.25 * T, 1.0], [0.1987 * T**2, 1.357 * T, 1.0]
        return [0.3398 * T**2, 2.7478 * T, 1.0], [0.1539 * T**3, 1.9754 * T**2, 2.9958 * T, 1.0]
    if axis == 0:
        return [1.0], [T, 1.0]
    return [math.sqrt(3.0) * T, 1.0], [T**2, 2.0 * T, 1.0]


def controller_canonical(num, den) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C)`` of ``num(s) / den(s)`` (descending powers, strictly proper) in controller form.

    What ``scipy.signal.tf2ss`` returns for these filters, in the same arithmetic (so the same
    bits): importing ``scipy.signal`` for it took two thirds of ``import an_envs``.
    """
    den = np.asarray(den, float)
    num = np.asarray(num, float) / den[0]
    den = den / den[0]
    k = len(den) - 1  # the order
    if not 0 < len(num) <= k:
        raise ValueError(f"a shaping filter must be strictly proper, got num {num} and den {den}")
    num = np.concatenate([np.zeros(k + 1 - len(num)), num])
    A = np.vstack([-den[1:][None], np.eye(k - 1, k)])
    B = np.eye(k, 1)
    C = (num[1:] - num[0] * den[1:])[None]
    return A, B, C


def van_loan(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of ``dx = A x dt + B dW`` over ``h``: ``(Ad, Qd)``."""
    m = A.shape[0]
    M = np.zeros((2 * m, 2 * m))
    M[:m, :m] = -A
    M[:m, m:] = B @ B.T
    M[m:, m:] = A.T
    E = linalg.expm(M * h)
    Ad = E[m:, m:].T
    Qd = Ad @ E[:m, m:]
    return Ad, 0.5 * (Qd + Qd.T)


def _psd_sqrt(Q: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eigh(Q)
    return v * np.sqrt(np.clip(w, 0.0, None))


class WindField:
    """Gust generator for B clusters of n drones, stepped with a fixed period ``h`` (the ``dt``).

    State is ``(B, n + 1, m)``: slot 0 is the cluster-common realisation, slots 1..n the drones'
    own; ``m`` is the total filter order over the three axes.
    """

    def __init__(self, config: WindConfig, n_drones: int, h: float) -> None:
        self.config = config
        self.n = n_drones
        self.h = positive("wind period", h)
        self.mean = np.asarray(config.mean, float)
        c, s = math.cos(config.heading), math.sin(config.heading)
        self._to_world = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        if not config.has_turbulence:
            self.order = 0
            self.sigma = np.zeros(3)
            return
        self.sigma, self.scale_length = turbulence_parameters(config.w20, config.altitude)
        blocks_A, blocks_B, blocks_C = [], [], []
        for axis in range(3):
            num, den = shaping_filter(config.model, axis, self.scale_length[axis] / config.speed)
            A, B, C = controller_canonical(num, den)
            P = linalg.solve_continuous_lyapunov(A, -B @ B.T)
            var = float((C @ P @ C.T).item())
            blocks_A.append(A)
            blocks_B.append(B)
            blocks_C.append(C * (self.sigma[axis] / math.sqrt(var)))
        self.A = linalg.block_diag(*blocks_A)
        self.B = linalg.block_diag(*blocks_B)
        self.C = linalg.block_diag(*blocks_C)  # (3, m)
        self.order = self.A.shape[0]
        self.Ad, Qd = van_loan(self.A, self.B, h)
        self._noise = _psd_sqrt(Qd)
        self.P = linalg.solve_continuous_lyapunov(self.A, -self.B @ self.B.T)
        self._stationary = _psd_sqrt(self.P)
        coherence = np.exp(-config.spacing / self.scale_length)
        self._w_common = np.sqrt(coherence)
        self._w_own = np.sqrt(1.0 - coherence)
        # State (n + 1 slots of m) to every drone's world-frame gust, as one (m (n+1), 3 n) matrix:
        # the output map C, the coherence weights and the heading rotation, so that velocity() is
        # a single matrix product.
        common = (self.C.T * self._w_common) @ self._to_world.T  # (m, 3)
        own = (self.C.T * self._w_own) @ self._to_world.T
        m, n = self.order, self.n
        self._to_gusts = np.zeros((n + 1, m, n, 3))
        self._to_gusts[0] = common[:, None, :]
        for j in range(n):
            self._to_gusts[j + 1, :, j] = own
        self._to_gusts = self._to_gusts.reshape((n + 1) * m, n * 3)

    @property
    def stationary_sigma(self) -> np.ndarray:
        """Stationary standard deviation of each gust axis (u, v, w) in m/s."""
        if not self.order:
            return np.zeros(3)
        return np.sqrt(np.diag(self.C @ self.P @ self.C.T))

    def initial_state(self, rng: np.random.Generator, batch: int) -> np.ndarray:
        """A draw from the stationary distribution, so statistics hold from t = 0."""
        if not self.order:
            return np.zeros((batch, self.n + 1, 0))
        z = rng.standard_normal((batch, self.n + 1, self.order))
        return z @ self._stationary.T

    def normals_per_step(self, batch: int) -> int:
        """How many normals :meth:`draws` takes for ``batch`` clusters."""
        return batch * (self.n + 1) * self.order

    def draws(self, rng: np.random.Generator, batch: int) -> np.ndarray | None:
        """The normals one :meth:`step` of ``batch`` clusters takes from ``rng`` (None if none)."""
        if not self.order:
            return None
        return rng.standard_normal((batch * (self.n + 1), self.order))

    def step(self, state: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The filter state one period ``h`` later."""
        return self.advance(state, self.draws(rng, state.shape[0]))

    def advance(self, state: np.ndarray, z: np.ndarray | None) -> np.ndarray:
        """The filter state one period later, driven by the normals ``z`` of :meth:`draws`."""
        if not self.order:
            return state
        return filter_step(state.reshape(-1, self.order), z, self.Ad.T, self._noise.T).reshape(
            state.shape
        )

    def axis_gusts(self, state: np.ndarray) -> np.ndarray:
        """Gust (u, v, w) per drone in the gust axes, ``(B, n, 3)``, before the mean wind."""
        if not self.order:
            return np.zeros(state.shape[:1] + (self.n, 3))
        y = (state.reshape(-1, self.order) @ self.C.T).reshape(state.shape[:2] + (3,))
        return self._w_common * y[:, :1] + self._w_own * y[:, 1:]

    def velocity(self, state: np.ndarray) -> np.ndarray:
        """Wind velocity at every drone in the global frame, ``(B, n, 3)``: gusts plus mean."""
        if not self.order:
            return np.broadcast_to(self.mean, state.shape[:1] + (self.n, 3)).copy()
        return gust_velocity(state, self._to_gusts, self.mean)


def filter_step(flat, z, Ad_T, noise_T):
    """The shaping filters one period on: ``x' = Ad x + Qd^(1/2) z`` for rows ``flat`` (k, m).

    ``Ad_T`` and ``noise_T`` are the transposed discrete matrices of Van Loan's method. One (k, m)
    matrix product each: a batched matmul of tiny matrices is 3x slower. On NumPy arrays and,
    compiled, in the numba backend's control period (:mod:`an_envs.flight`).
    """
    out = flat @ Ad_T
    out += z @ noise_T
    return out


def gust_velocity(state, to_gusts, mean):
    """Wind at every drone ``(B, n, 3)``: filter states ``(B, n + 1, m)`` mapped, plus the mean.

    ``to_gusts`` is the output map, coherence weights and heading rotation in one matrix. On
    NumPy arrays and, compiled, in the numba backend's control period.
    """
    B = state.shape[0]
    gusts = state.reshape((B, state.shape[1] * state.shape[2])) @ to_gusts
    return gusts.reshape((B, to_gusts.shape[1] // 3, 3)) + mean
