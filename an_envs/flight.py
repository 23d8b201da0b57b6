"""The numba backend's control period as one compiled call: eq 8, then eq 2 over the substeps.

One control period composes, per cluster: the measured pose and rates through the forward
kinematics and their Jacobian (eqs 6-7), eq 8's rates (:func:`~an_envs.controller.eq8_rates`),
``J^-1`` (the inverse kinematics' tangent), the body-frame command
(:func:`~an_envs.dynamics.to_body`), the autopilot's saturation, the substeps of eq 2
(:func:`~an_envs.dynamics.substep_channels`) and the wrap of the headings. With NumPy,
:class:`~an_envs.sim.ClusterSim` calls these one by one, each a handful of array operations; at a
batch of one, the per-call overhead of those operations is most of a step.

Here numba compiles the *same* functions from their own source text, and only the loop that
chains them is written here: the physics keeps one definition. The generated kinematics are the
backend's already-compiled loops, imported by their module names. Compiled modules are cached on
disk like the kinematics (:mod:`an_envs.cluster._numba`).
"""

from __future__ import annotations

import inspect

import numpy as np

from . import _validation, controller, dynamics
from .cluster import ClusterKinematics, _numba
from .cluster import base as cluster_base

#: The element-wise definitions the compiled period calls, compiled from their own source.
SHARED = (
    _validation.wrap_angle, cluster_base.angle_difference, controller.eq8_rates,
    dynamics.half_angle, dynamics.sincos, dynamics.to_body, dynamics.clip_unit,
    dynamics.substep_channels,
)  # fmt: skip

_PERIOD_LOOP = """
@njit(cache=True)
def control_period(pos_m, yaw_m, vel_m, rate_m, has_setpoint, c_des, c_dot_des, mask, extra,
                   has_extra, angle_weight, kp, kv, saturate, pos, yaw, vel, rate, wind,
                   substeps, k, u_out, new_pos, new_yaw, new_vel, new_rate, true_cluster):
    B, n = pos.shape[0], pos.shape[1]
    dim = 4 * n
    X = np.empty((1, 2 * dim))
    CJ = np.empty((1, 2 * dim))
    T = np.empty((1, dim))
    for b in range(B):
        if has_setpoint:
            for i in range(n):
                for j in range(3):
                    X[0, 4 * i + j] = pos_m[b, i, j]
                    X[0, dim + 4 * i + j] = vel_m[b, i, j]
                X[0, 4 * i + 3] = yaw_m[b, i]
                X[0, dim + 4 * i + 3] = rate_m[b, i]
            forward_jvp(X, CJ)  # C_act, C_dot_act
            pos_err = angle_difference(c_des[b], CJ[0, :dim], angle_weight)
            row_mask = mask[b] if mask.shape[0] > 1 else mask[0]
            com = eq8_rates(pos_err, c_dot_des[b] - CJ[0, dim:], row_mask, kp, kv)
            X[0, :dim] = CJ[0, :dim]
            X[0, dim:] = com
            inverse_tangent(X, T)  # R_dot_com = J^-1 C_dot_com
            command = T[0].reshape((n, 4))
            if has_extra:
                command = extra[b] + command
        else:
            command = extra[b].copy()
        u = to_body(command, yaw_m[b])
        if saturate:
            u = clip_unit(u)
        u_out[b] = u
        for i in range(n):
            px, py, pz, y = pos[b, i, 0], pos[b, i, 1], pos[b, i, 2], yaw[b, i]
            vx, vy, vz, r = vel[b, i, 0], vel[b, i, 1], vel[b, i, 2], rate[b, i]
            for _ in range(substeps):
                c, s = half_angle(np.tan(0.5 * y))
                px, py, pz, y, vx, vy, vz, r = substep_channels(
                    c, s, px, py, pz, y, vx, vy, vz, r, u[i, 0], u[i, 1], u[i, 2], u[i, 3],
                    wind[b, i, 0], wind[b, i, 1], wind[b, i, 2], k,
                )
            new_pos[b, i, 0], new_pos[b, i, 1], new_pos[b, i, 2] = px, py, pz
            new_vel[b, i, 0], new_vel[b, i, 1], new_vel[b, i, 2] = vx, vy, vz
            new_yaw[b, i] = y
            new_rate[b, i] = r
        new_yaw[b] = wrap_angle(new_yaw[b])
        for i in range(n):  # the true pose after the period, for the truth the task judges
            for j in range(3):
                X[0, 4 * i + j] = new_pos[b, i, j]
            X[0, 4 * i + 3] = new_yaw[b, i]
        forward_value(X[:, :dim], true_cluster[b:b + 1])
"""


def _loop_module(kin: ClusterKinematics, which: str, name: str) -> str:
    """The module name of the backend's compiled loop ``name`` of map ``which``."""
    return kin._compiled(which)._loops[name].py_func.__module__


def compiled_period(kin: ClusterKinematics):
    """The compiled :data:`control_period <_PERIOD_LOOP>` for a numba-backed cluster."""
    _numba.require()
    if kin.backend != "numba":
        raise ValueError(f"the compiled control period needs backend='numba', got {kin.backend!r}")
    text = (
        "import numpy as np\nfrom numba import njit\n"
        f"from {_loop_module(kin, 'forward', 'jvp')} import jvp as forward_jvp, "
        "value as forward_value\n"
        f"from {_loop_module(kin, 'inverse', 'tangent')} import tangent as inverse_tangent\n"
        f"_TWO_PI = {_validation._TWO_PI!r}\n"
        + "".join("\n\n@njit(cache=True)\n" + inspect.getsource(fn) for fn in SHARED)
        + _PERIOD_LOOP
    )
    return _numba.load_module(text, "flight").control_period


class CompiledPeriod:
    """One control period of eq 8 (``mode="paper"``) and eq 2 for a batch, in one numba call.

    It computes what :meth:`an_envs.sim.ClusterSim.step` computes from the controller to the
    wrapped headings, and the true cluster pose ``KIN(R)`` after it, to rounding
    (``tests/test_backends.py``).
    """

    def __init__(self, kin: ClusterKinematics, ctrl: controller.ClusterController,
                 vehicle: dynamics.VehicleModel, substeps: int) -> None:  # fmt: skip
        self.kin = kin
        self._fn = compiled_period(kin)
        self._gains = (ctrl.position_gains, ctrl.velocity_gains)
        self._angle_weight = kin._angle_weight
        self._saturate = bool(vehicle.params.saturate)
        self._constants = vehicle.constants
        self._substeps = int(substeps)

    def __call__(self, meas, setpoint, extra, state: dynamics.DroneState, wind: np.ndarray):
        """``(new state, u, true cluster pose)`` after one period.

        ``setpoint`` is the checked ``(C_des, C_dot_des, mask)``, ``(B, 4 n)`` each (the mask
        may be ``(4 n,)``), or None; ``extra`` the per-drone commands ``(B, n, 4)`` added to eq
        8's (or used alone), or None.
        """
        B, n = state.yaw.shape
        dim = 4 * n
        u, cluster = np.empty((B, n, 4)), np.empty((B, dim))
        new = dynamics.DroneState(np.empty((B, n, 3)), np.empty((B, n)), np.empty((B, n, 3)),
                                  np.empty((B, n)))  # fmt: skip
        if setpoint is None:
            c_des = c_dot_des = np.zeros((1, dim))
            mask = np.zeros((1, dim), bool)
        else:
            c_des, c_dot_des, mask = setpoint
            mask = mask.reshape(-1, dim)  # one row for all, or one per cluster
        has_extra = extra is not None
        self._fn(
            meas.pos, meas.yaw, meas.vel, meas.yaw_rate, setpoint is not None, c_des, c_dot_des,
            mask, extra if has_extra else u, has_extra, self._angle_weight, *self._gains,
            self._saturate, state.pos, state.yaw, state.vel, state.yaw_rate, wind,
            self._substeps, self._constants, u, new.pos, new.yaw, new.vel, new.yaw_rate,
            cluster,
        )  # fmt: skip
        return new, u, cluster
