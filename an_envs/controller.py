"""The resolved-rate cluster-space controller (eq 8) and the vehicle-input stage.

Eq 8::

    R_dot_com = J^-1 Kp [ Q (C_des - C_act) + Q' (C_dot_des - C_dot_act) ]

``Q'`` (``velocity_mask``) marks velocity-controlled cluster variables and ``Q = I - Q'`` the
position-controlled ones. Angle errors are wrapped to ``[-pi, pi)``. ``C_act`` and ``C_dot_act``
come from the measured robot state (footnote 3). ``Kp`` is diagonal; because a variable's right
gain depends on whether its position or its velocity is controlled, we keep two diagonals and use
``position_gains`` where ``Q`` selects and ``velocity_gains`` where ``Q'`` does.

``mode="paper"`` chains the controller's output straight into eq 2 as the vehicle command
``u = F(psi)^T R_dot_com`` (as the paper does). ``mode="velocity_tracking"`` instead treats
``R_dot_com`` as a velocity setpoint, adds the velocity setpoint ``Q' C_dot_des`` as feed-forward,
and tracks it with an onboard compensator, ``u = Ku^-1 (Kv v_ref + K_c (v_ref - v_est))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._validation import choice, non_negative, sequence
from .cluster import ClusterKinematics
from .dynamics import VehicleParams, body_frame, half_angle, held_command_response, yaw_to_body

#: Default position gains by cluster-variable kind (a variable's name overrides its kind), tuned
#: under the paper's noise and wind so that the formation length RMS errors of a 300 s hover fall
#: inside 0.5-2 sigma of the GPS noise (docs/paper-notes.md). The tetrahedron's LB4, vertical in
#: every task (they hold its roll and pitch at zero), gets a higher gain because eq 2's vertical
#: channel is heavily damped (Kv_z = 7.56) and saturates at 0.88 m/s. The prism pitches while
#: following a plume, so none of its lengths keeps one direction and all take the length gain:
#: gains of 1.5 on L_C6 and L_C8, vertical only while it is level, amplified the sensor noise
#: once it pitched (tests/test_controller.py). Every default converges with noise and wind off.
POSITION_GAINS = {
    "tetrahedron": {
        "position": 0.15, "attitude": 0.15, "length": 0.1, "angle": 0.15, "yaw": 0.5,
        "LB4": 0.5,
    },
    "prism": {
        "position": 0.15, "attitude": 0.15, "length": 0.1, "angle": 0.15, "yaw": 0.5,
    },
}  # fmt: skip
#: Default velocity gains (the Q' channels).
VELOCITY_GAINS = {"position": 0.6, "attitude": 0.6, "length": 0.6, "angle": 0.6, "yaw": 0.6}


#: Eq 2's channels, in the order of ``VehicleParams.ku`` and ``kv``.
CHANNELS = ("x", "y", "z", "psi")


def sampled_velocity_pole(gain: float, k: float, dt: float) -> float:
    """The pole of one eq 2 channel whose velocity loop is closed once per control period ``dt``.

    Eq 2's channel ``v' = Ku u - k v`` (``k`` its damping, ``VehicleParams.damping``; below
    saturation) under the command ``u = (g / Ku) (v_ref - v)``, computed from the onboard
    velocity and held over the period, steps its velocity error by ``e^(-k dt) - g (1 -
    e^(-k dt)) / k`` a period (:func:`~an_envs.dynamics.held_command_response`). In
    ``mode="paper"`` ``g = Ku Kp``, eq 8's velocity gain through eq 2's input gain; the
    velocity-tracking compensator has ``g = K_c``. The loop is stable while the pole is above -1
    (it is below 1 for any ``g > 0``); at -1 or below it oscillates and grows to the saturation
    limits.
    """
    decay, forced, _ = held_command_response(k, dt)
    return float(decay - gain * forced)


def longest_stable_period(gain: float, k: float) -> float:
    """The ``dt`` at which :func:`sampled_velocity_pole` reaches -1 (inf if it never does)."""
    r = gain / k
    # log((r + 1) / (r - 1)), which rounds to log(1) = 0 once r passes 1e16 (light damping)
    return math.log1p(2.0 / (r - 1.0)) / k if r > 1.0 else math.inf


def variable_kinds(kin: ClusterKinematics) -> list[str]:
    """The kind of each cluster variable: position, attitude, length, angle or yaw."""
    kinds = []
    for i, name in enumerate(kin.names):
        if i < 3:
            kinds.append("position")
        elif i < 6:
            kinds.append("attitude")
        elif name in kin.length_names:
            kinds.append("length")
        elif name.startswith("psi_"):
            kinds.append("yaw")
        else:
            kinds.append("angle")
    return kinds


def position_gain_table(kin: ClusterKinematics) -> dict[str, float]:
    """The cluster's default :data:`POSITION_GAINS` table (by kind; by name where one differs)."""
    return POSITION_GAINS["prism" if kin.n_robots == 9 else "tetrahedron"]


def gains_by_kind(kin: ClusterKinematics, table: dict[str, float]) -> np.ndarray:
    """A ``(4 n,)`` gain diagonal from per-kind gains; a variable's own name overrides its kind."""
    return np.array([table.get(name, table[k]) for name, k in zip(kin.names, variable_kinds(kin))])


def eq8_rates(pos_err, vel_err, velocity_mask, position_gains, velocity_gains):
    """Eq 8's ``Kp [Q (C_des - C_act) + Q' (C_dot_des - C_dot_act)]``, before ``J^-1``.

    ``velocity_mask`` is ``Q'``'s diagonal; each variable takes the gain of the term that controls
    it. On NumPy arrays and, compiled, in the numba backend's control period
    (:mod:`an_envs.flight`).
    """
    return np.where(velocity_mask, velocity_gains * vel_err, position_gains * pos_err)


@dataclass(frozen=True)
class ControllerConfig:
    """Cluster-space controller settings.

    Args:
        position_gains: ``Kp`` diagonal (4 n,) for position-controlled variables; None for the
            cluster's tuned defaults.
        velocity_gains: ``Kp`` diagonal (4 n,) for velocity-controlled variables; None for the
            defaults.
        mode: ``"paper"`` or ``"velocity_tracking"`` (see the module docstring).
        compensator_gain: ``K_c`` of the velocity-tracking compensator, per (x, y, z, psi).
    """

    position_gains: tuple[float, ...] | None = None
    velocity_gains: tuple[float, ...] | None = None
    mode: str = "paper"
    compensator_gain: tuple[float, float, float, float] = (2.0, 2.0, 2.0, 2.0)

    def __post_init__(self) -> None:
        choice("ControllerConfig.mode", self.mode, ("paper", "velocity_tracking"))
        for name, length in (("position_gains", None), ("velocity_gains", None),
                             ("compensator_gain", 4)):  # fmt: skip
            vals = getattr(self, name)
            if vals is None and length is None:  # None: the paper's gains
                continue
            for i, v in enumerate(sequence(f"ControllerConfig.{name}", vals, length)):
                non_negative(f"ControllerConfig.{name}[{i}]", v)


class ClusterController:
    """Eq 8 for one cluster definition, batched."""

    def __init__(self, kin: ClusterKinematics, config: ControllerConfig, vehicle: VehicleParams):
        self.kin = kin
        self.config = config
        self.position_gains = self._gains(config.position_gains, position_gain_table(kin),
                                          "position")  # fmt: skip
        self.velocity_gains = self._gains(config.velocity_gains, VELOCITY_GAINS, "velocity")
        self._ku = np.asarray(vehicle.ku, float)
        self._kv = np.asarray(vehicle.kv, float)
        self._kc = np.asarray(config.compensator_gain, float)
        self._damping = vehicle.damping  # eq 2's, drag included: what check_period samples

    def _gains(self, given, table, what) -> np.ndarray:
        if given is None:
            return gains_by_kind(self.kin, table)
        g = np.asarray(given, float)
        if g.shape != (self.kin.dim,):
            raise ValueError(
                f"ControllerConfig.{what}_gains must have {self.kin.dim} entries, got {g.shape}"
            )
        return g

    def check_period(self, dt: float, velocity_mask: np.ndarray | None) -> None:
        """``ValueError`` if a drone's velocity loop, closed every period ``dt``, is unstable.

        ``velocity_mask`` (``Q'``, ``(4 n,)``) marks the variables eq 8 velocity-controls; None
        for none, as with direct per-drone commands. In ``mode="paper"`` those close the loop on
        the onboard velocity, each drone channel at ``g = Ku Kp`` with ``Kp`` the largest of
        their velocity gains (exact when they are equal, as by default); the velocity-tracking
        compensator closes it on every command, at ``g = K_c`` (:func:`sampled_velocity_pole`).
        At the defaults ``mode="paper"`` needs ``dt`` below 0.267 s (the x channel) and
        ``mode="velocity_tracking"`` below 1.03 s (psi).
        """
        if self.config.mode == "paper":
            if velocity_mask is None or not np.any(velocity_mask):
                return
            kp = float(np.max(self.velocity_gains[np.asarray(velocity_mask, bool)]))
            gains = self._ku * kp
            what = f"eq 8's velocity gain {kp:g} (ControllerConfig.velocity_gains)"
        else:
            gains = self._kc
            what = "its compensator gain {g:g} (ControllerConfig.compensator_gain)"
        for channel, g, ku, k in zip(CHANNELS, gains.tolist(), self._ku.tolist(),
                                     self._damping.tolist()):  # fmt: skip
            pole = sampled_velocity_pole(g, k, dt)
            if pole <= -1.0:
                raise ValueError(
                    f"dt={dt:g} s is too long for mode={self.config.mode!r}: with "
                    f"{what.format(g=g)}, Ku {ku:g} and damping {k:g}, a drone's {channel} "
                    f"velocity loop sampled every dt has the pole {pole:.3g}, which must be above "
                    f"-1, so it would oscillate between the saturation limits; use dt below "
                    f"{longest_stable_period(g, k):.3g} s, a smaller gain"
                    + (", or mode='velocity_tracking'" if self.config.mode == "paper" else "")
                )

    def cluster_rates(self, C_act, C_dot_act, C_des, C_dot_des, velocity_mask) -> np.ndarray:
        """``C_dot_com`` of eq 8 (before ``J^-1``)."""
        pos_err = self.kin.difference(C_des, C_act)
        if self.config.mode == "paper":
            return eq8_rates(
                pos_err, C_dot_des - C_dot_act, velocity_mask, self.position_gains,
                self.velocity_gains,
            )  # fmt: skip
        return np.where(velocity_mask, C_dot_des, self.position_gains * pos_err)

    def robot_rates(self, C_act: np.ndarray, C_dot_com: np.ndarray) -> np.ndarray:
        """``R_dot_com = J^-1 C_dot_com`` as a Jacobian-vector product of the inverse kinematics."""
        return self.kin.inverse_jacobian_product(C_act, C_dot_com)

    def held_input_matrix(self, J_inv: np.ndarray, yaw_meas: np.ndarray) -> np.ndarray:
        """``F(psi)^T J^-1``, ``(4 n, 4 n)``: eq 8's ``J^-1`` chained into eq 2's command.

        For one cluster in ``mode="paper"``, at a measured pose held between GPS and compass
        samples: ``J_inv`` is ``J^-1`` there and ``yaw_meas`` ``(n,)`` the held headings. The
        vehicle command is then ``u = M C_dot_com`` (before saturation), one matrix-vector
        product per step, and equals :meth:`vehicle_input` of ``J^-1 C_dot_com`` to rounding.
        """
        n = yaw_meas.shape[0]
        c, s = half_angle(np.tan(0.5 * yaw_meas))  # the rotation of body_frame, per drone
        rows = J_inv.reshape(n, 4, -1)
        out = rows.copy()
        out[:, 0], out[:, 1] = yaw_to_body(c[:, None], s[:, None], rows[:, 0], rows[:, 1])
        return out.reshape(J_inv.shape)

    def vehicle_input(
        self, R_dot_com: np.ndarray, yaw_meas: np.ndarray, rates_meas: np.ndarray
    ) -> np.ndarray:
        """Body-frame autopilot command ``u`` (B, n, 4) for world-frame commands ``(B, n, 4)``.

        ``yaw_meas`` (B, n) rotates into the body frame; ``rates_meas`` (B, n, 4) are the onboard
        velocity and yaw-rate estimates used by the velocity-tracking compensator (unused, and
        may be None, in ``mode="paper"``).
        """
        v_ref = body_frame(R_dot_com, yaw_meas)
        if self.config.mode == "paper":
            return v_ref
        v_est = body_frame(rates_meas, yaw_meas)
        return (self._kv * v_ref + self._kc * (v_ref - v_est)) / self._ku
