"""The numba backend's control period in two compiled calls: eq 8, the wind, eq 2, the rate sensors.

One control period composes, per cluster: the measured pose and rates through the forward
kinematics and their Jacobian (eqs 6-7), eq 8's rates (:func:`~an_envs.controller.eq8_rates`),
``J^-1`` (the inverse kinematics' tangent), the body-frame command (the rotation of
:func:`~an_envs.dynamics.to_body`, :func:`~an_envs.dynamics.yaw_to_body`), the autopilot's
saturation, the gusts at every drone (:func:`~an_envs.wind.gust_velocity`), the substeps of eq 2
(:func:`~an_envs.dynamics.substep_drones`), the wrap of the headings and the true cluster pose
(the first call); then, from the period's normals, the gust filters' update
(:func:`~an_envs.wind.filter_step`) and the onboard rate estimates
(:func:`~an_envs.sensors.rate_estimates`) (the second). With NumPy,
:class:`~an_envs.sim.ClusterSim` calls these one by one, each a handful of array operations; at a
batch of one, the per-call overhead of those operations is most of a step.

Here numba compiles the *same* functions from their own source text, and only the code that
chains them is written here: the physics keeps one definition. The element-wise ones run drone
by drone on numbers, so two one-line compositions are written out in the loop: ``to_body``'s
(rotate the first two components, keep the others) and ``rate_estimates``' (the true rate plus
its noise). The generated kinematics are the backend's already-compiled loops, imported by their
module names. The random normals are drawn between the two calls, from the simulator's
generator, in the order the NumPy path draws them: after the new state is known to be finite, so
that a rejected step has drawn nothing. A batch of ``PARALLEL_MIN`` clusters or more runs each
call in chunks of ``CHUNK`` clusters on numba's threads (:mod:`an_envs.cluster._numba`), each
chunk the serial call on slices of the batch: the same bits on one thread or two. Compiled
modules are cached on disk like the kinematics.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import numpy as np

from . import _validation, controller, dynamics, sensors, wind
from .cluster import ClusterKinematics, _numba
from .cluster import base as cluster_base

#: The element-wise definitions the compiled period calls, compiled from their own source.
SHARED = (
    _validation.wrap_angle, cluster_base.angle_difference, controller.eq8_rates,
    dynamics.half_angle, dynamics.sincos, dynamics.yaw_to_body, dynamics.clip_unit,
    dynamics.substep_channels, dynamics.substep_drones, wind.filter_step, wind.gust_velocity,
)  # fmt: skip

_PERIOD_LOOP = """
@njit(cache=True)
def control_period(measured, has_setpoint, setpoint, extra, has_extra, gains, saturate, drones,
                   substeps, k, gusts, out):
    # Element-wise stages run drone by drone on numbers, through the same definitions: numba's
    # code for an array expression over these small, strided arrays is thousands of
    # instructions of broadcasting and allocation each, and a batch of one spent more in it,
    # and in fetching it after the step's Python, than in the arithmetic (docs/performance.md).
    # eq 8's gain selection (eq8_rates, a where) and the matrix products stay whole-batch.
    pos_m, yaw_m, vel_m, rate_m = measured
    c_des, c_dot_des, mask = setpoint
    angle_weight, kp, kv = gains
    pos, yaw, vel, rate = drones
    gusty, wind_state, to_gusts, wind_mean = gusts
    u_out, new_pos, new_yaw, new_vel, new_rate, true_cluster, wind = out
    B, n = pos.shape[0], pos.shape[1]
    dim = 4 * n
    X = np.empty((B, 2 * dim))
    if has_setpoint:
        for b in range(B):
            for i in range(n):
                for j in range(3):
                    X[b, 4 * i + j] = pos_m[b, i, j]
                    X[b, dim + 4 * i + j] = vel_m[b, i, j]
                X[b, 4 * i + 3] = yaw_m[b, i]
                X[b, dim + 4 * i + 3] = rate_m[b, i]
        CJ = np.empty((B, 2 * dim))
        forward_jvp(X, CJ)  # C_act, C_dot_act
        pos_err, vel_err = np.empty((B, dim)), np.empty((B, dim))
        for b in range(B):
            for j in range(dim):
                pos_err[b, j] = angle_difference(c_des[b, j], CJ[b, j], angle_weight[j])
                vel_err[b, j] = c_dot_des[b, j] - CJ[b, dim + j]
        if mask.shape[0] != B:  # one mask for every cluster
            mask = np.repeat(mask, B).reshape((dim, B)).T.copy()
        com = eq8_rates(pos_err, vel_err, mask, kp, kv)
        X[:, :dim] = CJ[:, :dim]
        X[:, dim:] = com
        T = np.empty((B, dim))
        inverse_tangent(X, T)  # R_dot_com = J^-1 C_dot_com
        command = T.reshape((B, n, 4))
        if has_extra:
            for b in range(B):
                for i in range(n):
                    for j in range(4):
                        command[b, i, j] = extra[b, i, j] + command[b, i, j]
    else:
        command = extra
    for b in range(B):  # to_body, drone by drone, then the autopilot's saturation
        for i in range(n):
            c, s = sincos(yaw_m[b, i])
            ux, uy = yaw_to_body(c, s, command[b, i, 0], command[b, i, 1])
            uz, ur = command[b, i, 2], command[b, i, 3]
            if saturate:
                ux, uy, uz, ur = clip_unit(ux), clip_unit(uy), clip_unit(uz), clip_unit(ur)
            u_out[b, i, 0], u_out[b, i, 1], u_out[b, i, 2], u_out[b, i, 3] = ux, uy, uz, ur
    if gusty:
        wind[:] = gust_velocity(wind_state, to_gusts, wind_mean)
    else:
        for b in range(B):
            for i in range(n):
                wind[b, i] = wind_mean
    substep_drones(pos, yaw, vel, rate, u_out, wind, k, substeps, new_pos, new_yaw, new_vel,
                   new_rate)
    for b in range(B):  # the true pose after the period, for the truth the task judges
        for i in range(n):
            new_yaw[b, i] = wrap_angle(new_yaw[b, i])
            for j in range(3):
                X[b, 4 * i + j] = new_pos[b, i, j]
            X[b, 4 * i + 3] = new_yaw[b, i]
    forward_value(X, true_cluster)
    # 0 if the state may stand, else which part ran away: dynamics.runaway's tests and codes,
    # in its order (a sum is non-finite if any entry is).
    if not np.isfinite(new_pos.sum()) or max(new_pos.max(), -new_pos.min()) > MAX_POSITION:
        return 1
    if not np.isfinite(new_vel.sum()):
        return 2
    if max(new_rate.max(), -new_rate.min()) > MAX_YAW_RATE:
        return 3
    return 0


@njit(cache=True)
def period_draws(normals, gust_start, rate_start, gusty, wind_state, Ad_T, noise_T, rate_sigma,
                 noisy, vel, rate, out):
    # The period's normals, drawn in the NumPy path's order: the gust filters' (from
    # gust_start), then the rates' (from rate_start).
    new_wind, vel_out, rate_out = out
    B, n1, m = wind_state.shape
    if gusty:
        z = normals[gust_start:gust_start + B * n1 * m]
        new_wind[:] = filter_step(wind_state.reshape((B * n1, m)), z.reshape((B * n1, m)),
                                  Ad_T, noise_T).reshape((B, n1, m))
    # Sensors.rate_noise (the normals times each channel's sigma, or none) and
    # sensors.rate_estimates (the true rates plus it), channel by channel.
    for b in range(B):
        for i in range(n1 - 1):
            at = rate_start + 4 * (b * (n1 - 1) + i)
            for j in range(3):
                noise = normals[at + j] * rate_sigma[j] if noisy else 0.0
                vel_out[b, i, j] = vel[b, i, j] + noise
            noise = normals[at + 3] * rate_sigma[3] if noisy else 0.0
            rate_out[b, i] = rate[b, i] + noise


# The same two calls for a large batch: chunks of `chunk` clusters on numba's threads. Each
# chunk is a few slices of the batch's arrays (views, no copies), and each cluster's arithmetic
# is the serial call's. Small chunks keep every matrix product below OpenBLAS's threading
# threshold, so that OpenBLAS never starts threads of its own inside numba's.

@njit(cache=True, parallel=True)
def control_period_chunks(chunk, measured, has_setpoint, setpoint, extra, has_extra, gains,
                          saturate, drones, substeps, k, gusts, out):
    pos_m, yaw_m, vel_m, rate_m = measured
    c_des, c_dot_des, mask = setpoint
    pos, yaw, vel, rate = drones
    gusty, wind_state, to_gusts, wind_mean = gusts
    u_out, new_pos, new_yaw, new_vel, new_rate, true_cluster, wind = out
    B = pos.shape[0]
    one_mask = mask.shape[0] != B
    chunks = (B + chunk - 1) // chunk
    flags = np.zeros(chunks, np.int64)
    for c in prange(chunks):
        lo, hi = c * chunk, min((c + 1) * chunk, B)
        if has_setpoint:
            sp = (c_des[lo:hi], c_dot_des[lo:hi], mask if one_mask else mask[lo:hi])
        else:
            sp = setpoint
        flags[c] = control_period(
            (pos_m[lo:hi], yaw_m[lo:hi], vel_m[lo:hi], rate_m[lo:hi]), has_setpoint, sp,
            extra[lo:hi], has_extra, gains, saturate,
            (pos[lo:hi], yaw[lo:hi], vel[lo:hi], rate[lo:hi]), substeps, k,
            (gusty, wind_state[lo:hi], to_gusts, wind_mean),
            (u_out[lo:hi], new_pos[lo:hi], new_yaw[lo:hi], new_vel[lo:hi], new_rate[lo:hi],
             true_cluster[lo:hi], wind[lo:hi]),
        )
    for bad in (1, 2, 3):  # as the serial call reports: a position, a velocity, a spin
        for c in range(chunks):
            if flags[c] == bad:
                return bad
    return 0


@njit(cache=True, parallel=True)
def period_draws_chunks(chunk, normals, gust_start, rate_start, gusty, wind_state, Ad_T,
                        noise_T, rate_sigma, noisy, vel, rate, out):
    new_wind, vel_out, rate_out = out
    B, n1, m = wind_state.shape
    for c in prange((B + chunk - 1) // chunk):
        lo, hi = c * chunk, min((c + 1) * chunk, B)
        period_draws(normals, gust_start + lo * n1 * m, rate_start + lo * (n1 - 1) * 4, gusty,
                     wind_state[lo:hi], Ad_T, noise_T, rate_sigma, noisy, vel[lo:hi],
                     rate[lo:hi], (new_wind[lo:hi], vel_out[lo:hi], rate_out[lo:hi]))
"""


def _loop_module(kin: ClusterKinematics, which: str, name: str) -> str:
    """The module name of the backend's compiled loop ``name`` of map ``which``."""
    return kin._compiled(which)._loops[name].py_func.__module__


def compiled_period(kin: ClusterKinematics) -> tuple[Callable[..., Any], ...]:
    """The compiled functions of :data:`_PERIOD_LOOP` for a cluster.

    ``(control_period, period_draws, control_period_chunks, period_draws_chunks)``: the
    period's two calls, then the same two in chunks on numba's threads. numba compiles each at
    its first call, so a process that steps no large batch never compiles the chunked pair.
    """
    _numba.require()
    if kin.backend != "numba":
        raise ValueError(f"the compiled control period needs backend='numba', got {kin.backend!r}")
    text = (
        "import numpy as np\nfrom numba import njit, prange\n"
        f"from {_loop_module(kin, 'forward', 'jvp')} import jvp as forward_jvp, "
        "value as forward_value\n"
        f"from {_loop_module(kin, 'inverse', 'tangent')} import tangent as inverse_tangent\n"
        f"_TWO_PI = {_validation._TWO_PI!r}\nMAX_POSITION = {_validation.MAX_POSITION!r}\n"
        f"MAX_YAW_RATE = {_validation.MAX_YAW_RATE!r}\n"
        + "".join("\n\n@njit(cache=True)\n" + inspect.getsource(fn) for fn in SHARED)
        + _PERIOD_LOOP
    )
    module = _numba.load_module(text, "flight")
    return (
        module.control_period,
        module.period_draws,
        module.control_period_chunks,
        module.period_draws_chunks,
    )


def _plain(a, dtype=np.float64) -> np.ndarray:
    """``a`` as a writable C-contiguous array of ``dtype``, copied only if it is not one already.

    numba compiles a function anew for every new combination of its arguments' dtypes, layouts
    and read-only flags, and a control period takes 10-25 s to compile: a broadcast command
    (read-only, not contiguous) or a slice of a setpoint would each cost another compile, in
    every process with a cold cache. Passing plain arrays keeps one compiled signature.
    """
    if a.dtype == dtype and a.flags.c_contiguous and a.flags.writeable:
        return a
    return np.array(a, dtype=dtype, order="C")


class CompiledPeriod:
    """One control period of a :class:`~an_envs.sim.ClusterSim` in two numba calls.

    :meth:`__call__` computes what the simulator's NumPy path computes from the controller (eq
    8, ``mode="paper"``) to the substeps of eq 2, and the true cluster pose ``KIN(R)`` after
    them; :meth:`draws` then takes the period's normals and moves the gust filters and the rate
    sensors on, to rounding (``tests/test_backends.py``). Two calls, so that a state that is
    not finite is rejected before the generator has been drawn from: no snapshot of its stream
    is needed to undo the draws. A batch of ``PARALLEL_MIN`` clusters or more makes each call
    in chunks on numba's threads.
    """

    def __init__(
        self,
        kin: ClusterKinematics,
        ctrl: controller.ClusterController,
        vehicle: dynamics.VehicleModel,
        gusts: wind.WindField,
        substeps: int,
        rate_sensors: sensors.Sensors,
    ) -> None:
        self.kin = kin
        self._fn, self._draws_fn, self._chunks_fn, self._draws_chunks_fn = compiled_period(kin)
        self._gains = tuple(
            _plain(np.asarray(g, float))
            for g in (kin._angle_weight, ctrl.position_gains, ctrl.velocity_gains)
        )
        self._saturate = bool(vehicle.params.saturate)
        self._constants = vehicle.constants
        self._substeps = int(substeps)
        self._gusty = gusts.order > 0
        n = kin.n_robots
        if gusts.order:  # numba's matrix product takes contiguous operands, as _plain makes
            self._filter = (_plain(gusts.Ad.T), _plain(gusts._noise.T))
            self._gust_map = (_plain(gusts._to_gusts), _plain(gusts.mean))
        else:
            none = np.zeros((1, 1))
            self._filter = (none, none)
            self._gust_map = (np.zeros((1, 3 * n)), _plain(gusts.mean))
        self._rate_sigma = _plain(rate_sensors._rate_sigma)
        self._rate_noisy = rate_sensors._rate_noisy
        # The normals a period takes per cluster: the gust filters' (wind.WindField.draws),
        # then the rate sensors' (sensors.Sensors.rate_noise), in one draw of both.
        self._gust_normals = gusts.normals_per_step(1)
        self._normals_per_cluster = self._gust_normals + rate_sensors.rate_normals((1, n))

    def __call__(self, meas, setpoint, extra, state: dynamics.DroneState, wind_state):
        """One period up to the new state: ``(state, u, wind, true cluster)``; no draws.

        ``setpoint`` is the checked ``(C_des, C_dot_des, mask)``, ``(B, 4 n)`` each (the mask
        may be ``(4 n,)``), or None; ``extra`` the per-drone commands ``(B, n, 4)`` added to eq
        8's (or used alone), or None. The gusts are the filters' output at ``wind_state``.

        Raises:
            FloatingPointError: if the new state is not finite.
        """
        B, n = state.yaw.shape
        dim = 4 * n
        e = np.empty
        u, cluster, wind_now = e((B, n, 4)), e((B, dim)), e((B, n, 3))
        new = dynamics.DroneState(e((B, n, 3)), e((B, n)), e((B, n, 3)), e((B, n)))
        has_setpoint = setpoint is not None
        if not has_setpoint:
            setpoint = (np.zeros((1, dim)), np.zeros((1, dim)), np.zeros((1, dim), bool))
        else:
            c_des, c_dot_des, mask = setpoint
            setpoint = (
                _plain(c_des),
                _plain(c_dot_des),
                _plain(mask, bool).reshape(-1, dim),
            )  # one mask row, or one each
        # Only the caller's arrays need _plain: the simulator's own state, samples and draws
        # are writable C-contiguous float64 already.
        has_extra = extra is not None
        if has_extra:  # broadcast only if it must be: a broadcast view is read-only, a copy
            extra = _plain(extra if extra.shape == (B, n, 4) else np.broadcast_to(extra, (B, n, 4)))
        else:
            extra = u
        gusty = self._gusty
        args = (
            (meas.pos, meas.yaw, meas.vel, meas.yaw_rate), has_setpoint, setpoint, extra,
            has_extra, self._gains, self._saturate,
            (state.pos, state.yaw, state.vel, state.yaw_rate), self._substeps, self._constants,
            (gusty, wind_state if gusty else np.zeros((B, n + 1, 1)), *self._gust_map),
            (u, new.pos, new.yaw, new.vel, new.yaw_rate, cluster, wind_now),
        )  # fmt: skip
        bad = _numba.for_batch(self._fn, self._chunks_fn, B)(*args)
        if bad:
            raise FloatingPointError(dynamics.refusal(bad, new))
        return new, u, wind_now, cluster

    def draws(self, rng: np.random.Generator, wind_state, state: dynamics.DroneState):
        """The period's draws from ``rng``: ``(new wind_state, (vel, yaw_rate) measured)``.

        One draw of the normals the NumPy path takes in two (the gust filters', then the rate
        sensors'): the same normals, in the same order, so the same stream.
        """
        B, n = state.yaw.shape
        normals = rng.standard_normal(B * self._normals_per_cluster)
        gusty = self._gusty
        new_wind = np.empty(wind_state.shape) if gusty else wind_state
        vel, yaw_rate = np.empty((B, n, 3)), np.empty((B, n))
        args = (
            normals, 0, B * self._gust_normals, gusty,
            wind_state if gusty else np.zeros((B, n + 1, 1)),
            *self._filter, self._rate_sigma, self._rate_noisy, state.vel, state.yaw_rate,
            (new_wind if gusty else np.zeros((B, n + 1, 1)), vel, yaw_rate),
        )  # fmt: skip
        _numba.for_batch(self._draws_fn, self._draws_chunks_fn, B)(*args)
        return new_wind, (vel, yaw_rate)
