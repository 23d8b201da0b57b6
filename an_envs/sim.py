"""``ClusterSim``: the one physics loop, batched over B clusters.

One control step composes the layers of Fig. 2 in one direction only::

    setpoint -> controller (eq 8, from *measured* state) -> vehicle input u
             -> wind (eq 3, Von Karman, held over the period) -> substeps of dynamics (eq 2, exact)
             -> true state -> sensors (GPS, compass, scalar, onboard velocity) -> measurement

Every random draw comes from one ``numpy.random.Generator`` (``sim.rng``), a whole batch per call;
a large NumPy batch takes a step's normals in one call on a worker thread while its physics runs
(:mod:`an_envs.draw_ahead`), the same normals in the same order. A batch steps and resets with
BLAS on one thread (:mod:`an_envs._blas`), so that its bits do not depend on the machine's cores.
A call that is rejected (``ValueError``) changes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import draw_ahead
from ._blas import OneBlasThread
from ._validation import (
    MAX_LENGTH,
    MAX_POSITION,
    all_finite,
    as_array,
    bool_mask,
    check_bounded,
    check_finite,
    choice,
    count,
    generator,
    optional,
    positive,
    wrap_angle,
)
from .cluster import ClusterKinematics, Prism, Tetrahedron
from .cluster._trace import BACKENDS
from .cluster.base import HeldPose
from .controller import ClusterController, ControllerConfig
from .dynamics import DroneState, VehicleModel, VehicleParams, refusal, runaway
from .fields import as_field, default_sensor_sigma, raw_value
from .sensors import Measurement, SensorConfig, Sensors, rate_estimates
from .wind import WindConfig, WindField

#: Longest control period accepted (s): far beyond it the gust filters' discretisation
#: (``wind.van_loan``) overflows.
MAX_DT = 10.0
#: Most physics substeps per control period: a step costs that many substeps, so a mistyped
#: huge count would hang the first step rather than fail.
MAX_SUBSTEPS = 1000
#: Largest magnitude of a caller's setpoint entry (m, m/s, rad or rad/s). Eq 8 multiplies the
#: setpoint's errors by J^-1, whose sums overflow for entries near 1e308 (a setpoint of 1e308
#: everywhere gave a non-finite command, and the step a FloatingPointError naming no value).
#: The bound is the shape's ``MAX_LENGTH``: far from both that and any workspace or speed.
MAX_SETPOINT = MAX_LENGTH


@dataclass(frozen=True)
class ClusterSetpoint:
    """What the adaptive-navigation layer asks of the cluster controller (eq 8).

    Args:
        position: ``C_des``, ``(4 n,)`` or ``(B, 4 n)``, each entry within ``MAX_SETPOINT``
            (1e12) of zero.
        velocity: ``C_dot_des``, same shapes and bound; None means zero.
        velocity_mask: the diagonal of ``Q'`` as booleans, ``(4 n,)`` or ``(B, 4 n)``; None means
            every variable is position-controlled (``Q = I``).
    """

    position: np.ndarray
    velocity: np.ndarray | None = None
    velocity_mask: np.ndarray | None = None


def sensor_config_for(field: object, sensors: SensorConfig) -> SensorConfig:
    """``sensors`` with its scalar sigma resolved for ``field`` (a name, an object, a callable).

    A sigma of None takes a paper field's documented default (``default_sensor_sigma``) and 0
    for any other field, which has none.
    """
    if sensors.scalar_sigma is not None:
        return sensors
    sigma = default_sensor_sigma(field) if isinstance(field, str) else 0.0
    return sensors.with_scalar_sigma(sigma)


def make_cluster(spec: str | ClusterKinematics, backend: str | None = None) -> ClusterKinematics:
    """A cluster definition from ``"tetrahedron"``, ``"prism"`` or an instance.

    ``backend`` (``"numpy"`` or ``"numba"``) picks how its hot path runs; None keeps an instance's
    own and means ``"numpy"`` for a name.
    """
    if backend is not None:
        choice("backend", backend, BACKENDS)
    if isinstance(spec, ClusterKinematics):
        if backend is None or backend == spec.backend:
            return spec
        return type(spec)(backend=backend)
    if spec == "tetrahedron":
        return Tetrahedron(backend=backend or "numpy")
    if spec == "prism":
        return Prism(backend=backend or "numpy")
    raise ValueError(f"cluster must be 'tetrahedron', 'prism' or a ClusterKinematics, got {spec!r}")


class ClusterSim:
    """B clusters of n AR.Drones in a scalar field, under wind and sensor noise.

    Args:
        cluster: ``"tetrahedron"`` (4 robots), ``"prism"`` (9 robots) or a ClusterKinematics.
        field: a paper field name, a field object or a callable ``f(pos, t)``.
        batch_size: number of clusters B.
        dt: control period in s.
        substeps: physics substeps per control period.
        vehicle: eq 2-3 parameters.
        wind: wind and turbulence settings.
        sensors: sensor noise and timing.
        controller: eq 8 settings.
        rng: the generator every draw uses; an int seeds a new one.
        backend: ``"numpy"`` (default) or ``"numba"``, which compiles the kinematics, the control
            period (:mod:`an_envs.flight`) and D1 field values (:mod:`an_envs.field_kernel`); None
            keeps a given ClusterKinematics' own.
    """

    def __init__(
        self,
        cluster: str | ClusterKinematics = "tetrahedron",
        field: object = "seek_static",
        *,
        batch_size: int = 1,
        dt: float = 0.1,
        substeps: int = 2,
        vehicle: VehicleParams | None = None,
        wind: WindConfig | None = None,
        sensors: SensorConfig | None = None,
        controller: ControllerConfig | None = None,
        rng: np.random.Generator | int | None = None,
        backend: str | None = None,
    ) -> None:
        self.kin = make_cluster(cluster, backend)
        self.n = self.kin.n_robots
        self.batch_size = count("batch_size", batch_size)
        self.dt = positive("dt", dt)
        if self.dt > MAX_DT:
            raise ValueError(f"dt must be at most {MAX_DT} s, got {dt!r}")
        self.substeps = count("substeps", substeps, at_most=MAX_SUBSTEPS)
        self.field = as_field(field)
        self.vehicle_params = optional("vehicle", vehicle, VehicleParams, VehicleParams())
        self.wind_config = optional("wind", wind, WindConfig, WindConfig())
        self.sensor_config = optional("sensors", sensors, SensorConfig, SensorConfig())
        self.controller_config = optional("controller", controller, ControllerConfig,
                                          ControllerConfig())  # fmt: skip
        self.sample_steps = self.sensor_config.period_steps(self.dt)
        # The step's clock arithmetic takes its constants as 0-d arrays: with a Python number as
        # an operand, NumPy 2's ufuncs spend about as long again on the number's type as on a
        # small array's arithmetic (NEP 50). The same values, so the same bits.
        self._clock = (np.array(self.dt), np.array(1), np.array(self.sample_steps))
        h = self.dt / self.substeps
        self.vehicle = VehicleModel(self.vehicle_params, h, backend=self.kin.backend)
        # The gusts are sampled once per control period and held: their shortest time constant
        # (L_w / V, seconds) is far above dt, and a draw per substep doubled the step's cost.
        self.wind = WindField(self.wind_config, self.n, self.dt)
        scalar_sigma = sensor_config_for(field, self.sensor_config).scalar_sigma
        self.sensors = Sensors(self.sensor_config, scalar_sigma)
        self.controller = ClusterController(self.kin, self.controller_config, self.vehicle_params)
        # The numba backend runs the control period (eq 8 to the rate sensors) as one compiled
        # call (an_envs.flight); the velocity-tracking compensator is not part of it and keeps
        # the stage-by-stage path.
        self._period = None
        if self.kin.backend == "numba" and self.controller_config.mode == "paper":
            from .flight import CompiledPeriod

            self._period = CompiledPeriod(
                self.kin, self.controller, self.vehicle, self.wind, self.substeps, self.sensors
            )
        self.rng = generator("rng", rng)
        # A large batch's normals drawn on the other core (numba's batches use both already).
        self._draws_ahead = (
            draw_ahead.enabled() and self.kin.backend == "numpy"
            and self.batch_size >= draw_ahead.MIN_BATCH and self._step_normals(0) > 0
        )  # fmt: skip
        # A batch's products on one BLAS thread, so that its bits do not depend on the cores.
        self._one_blas_thread = self.batch_size > 1
        self.state: DroneState | None = None
        self._true_cluster: np.ndarray | None = None  # KIN(state), once computed for this state
        self._sampled_values: tuple | None = None  # (state, t, true field values) of a sample
        self._compiled_field: tuple | None = None  # (field, its numba evaluation or None)
        # Eq 8's kinematics at the measured pose are held from one sample to the next (NumPy),
        # which pays only if a sample is held over several steps.
        self._holds_pose = self.kin.backend == "numpy" and self.sample_steps > 1
        self._held: HeldPose | None = None  # of the measured pose (its own arrays)
        self._held_input: tuple | None = None  # (held pose, its F(psi)^T J^-1), one cluster
        #: (B,) clusters whose measured pose changed since ``_held`` was computed.
        self._pose_stale = np.ones(self.batch_size, bool)
        self.measurement: Measurement | None = None
        self.t = np.zeros(self.batch_size)
        self._since_sample = np.zeros(self.batch_size, int)
        #: (B,) which clusters took a fresh GPS/compass/scalar sample in the last step or reset.
        self.sampled = np.zeros(self.batch_size, bool)

    # --- public -----------------------------------------------------------------------------

    def reset(
        self, R0: np.ndarray, mask: np.ndarray | None = None, *, checked: bool = False
    ) -> Measurement:
        """Place clusters at rest at robot poses ``R0`` ((4 n,) or (B, 4 n)) and take a sample.

        ``mask`` (B,) selects which clusters to reset (all if None; the first reset must reset
        all); only their rows of ``R0`` are read, or ``R0`` is ``(k, 4 n)``, one row for each of
        the ``k`` clusters reset, in row order. Wind filters start from their stationary
        distribution. The random draws are the reset clusters' alone, in row order.

        ``checked``: the caller guarantees that the reset rows of ``R0`` are a formation the
        kinematics accept, as :class:`~an_envs.envs.engine.TaskEngine` does (it checks each start,
        and the shape of its random starts, both ways when it takes them); they are then not
        mapped forward again.
        """
        if self._one_blas_thread:
            with OneBlasThread():
                return self._atomic(self._reset, R0, mask, checked)
        return self._atomic(self._reset, R0, mask, checked)

    def step(
        self,
        setpoint: ClusterSetpoint | None = None,
        robot_velocity: np.ndarray | None = None,
        *,
        checked: bool = False,
    ) -> Measurement:
        """Advance one control period.

        Args:
            setpoint: cluster-space command for eq 8, or None to bypass the cluster controller.
            robot_velocity: per-drone world-frame velocity commands ``(B, n, 4)`` (x, y, z, yaw
                rate) added to the controller's ``R_dot_com`` (or used alone).
            checked: the caller guarantees that the setpoint's arrays are finite float64 ``(B, 4
                n)`` (the mask boolean ``(4 n,)`` or ``(B, 4 n)``) and ``robot_velocity`` finite
                float64 ``(B, n, 4)``, as :class:`~an_envs.envs.engine.TaskEngine` does; they are
                then used without a second check.

        Returns:
            The new measurement.

        Raises:
            ValueError: for a bad setpoint (one with an entry beyond :data:`MAX_SETPOINT` too)
                or command, or a field value at a sample that is not finite.
            FloatingPointError: if the new state is not finite, or a drone is carried past
                :data:`~an_envs._validation.MAX_POSITION` (eq 2 overflowed, or all but).

            A rejected step changes nothing, the generator's stream included.
        """
        self._require_reset("step()")
        if setpoint is not None and not isinstance(setpoint, ClusterSetpoint):
            raise ValueError(f"setpoint must be a ClusterSetpoint or None, got {setpoint!r}")
        # Not _atomic: every check that can reject a step comes before its first draw, or the
        # draw ahead puts the generator back.
        if self._one_blas_thread:
            with OneBlasThread():
                return self._step(setpoint, robot_velocity, checked)
        return self._step(setpoint, robot_velocity, checked)

    def _atomic(self, fn, *args):
        # A rejected call must leave everything as it was, the generator's stream included.
        rng_state = self.rng.bit_generator.state
        try:
            return fn(*args)
        except BaseException:
            self.rng.bit_generator.state = rng_state
            raise

    def _reset(self, R0, mask, checked) -> Measurement:
        B, n = self.batch_size, self.n
        R0 = as_array("R0", R0, (4 * n,))
        mask = np.ones(B, bool) if mask is None else bool_mask("mask", mask, ((B,),))
        k = np.count_nonzero(mask)
        if R0.shape not in ((4 * n,), (B, 4 * n), (k, 4 * n)):
            raise ValueError(f"R0 must have shape ({4 * n},) or ({B}, {4 * n}), or ({k}, {4 * n}) "
                             f"for the {k} clusters reset, got {R0.shape}")  # fmt: skip
        if self.state is None and k < B:
            raise ValueError("the first reset must reset every cluster (mask all True)")
        every = k == B
        # The reset clusters' poses, in row order: R0's rows of them, or R0 itself.
        if R0.ndim == 1:
            R0 = np.broadcast_to(R0, (k, 4 * n))
        elif not every and len(R0) == B:
            R0 = R0[mask]
        if not checked:
            check_bounded("R0", R0, MAX_POSITION)  # a heading past 1e15 rad is no angle either
            self.kin.forward(R0)  # rejects degenerate formations
        # Contiguous, as every state array is: the compiled period takes one memory layout.
        reset = np.ascontiguousarray(R0).reshape(k, n, 4)
        fresh = DroneState.at_rest(reset[..., :3], wrap_angle(reset[..., 3]))
        if every:
            state, wind_state = fresh, self.wind.initial_state(self.rng, B)
            t = np.zeros(B)
        else:
            state = self.state.copy()
            for name in ("pos", "yaw", "vel", "yaw_rate"):
                getattr(state, name)[mask] = getattr(fresh, name)
            # The reset clusters' draws alone (in row order), as for their sample noise below.
            wind_state = self.wind_state.copy()
            wind_state[mask] = self.wind.initial_state(self.rng, k)
            t = np.where(mask, 0.0, self.t)
        meas = self._measure(state, t, self.measurement, sample=mask, rates=mask)
        self.state, self.wind_state, self.t, self.measurement = state, wind_state, t, meas
        self._since_sample = np.where(mask, 0, self._since_sample)
        self.sampled = mask
        self._pose_stale |= mask
        if every:
            self.last_input = np.zeros((B, n, 4))
            self.last_wind = self.wind.velocity(wind_state)
        else:  # the clusters not reset keep what their last step applied
            self.last_input = self.last_input.copy()
            self.last_input[mask] = 0.0
            self.last_wind = self.last_wind.copy()
            self.last_wind[mask] = self.wind.velocity(wind_state[mask])
        self._true_cluster = None
        return meas

    def _step(self, setpoint, robot_velocity, checked) -> Measurement:
        B, n = self.batch_size, self.n
        command = None
        if robot_velocity is not None:
            command = (
                robot_velocity if checked
                else _per_cluster("robot_velocity", robot_velocity, (B, n, 4))
            )  # fmt: skip
        meas = self.measurement
        arrays = None
        if setpoint is not None:
            arrays = (
                (setpoint.position, setpoint.velocity, setpoint.velocity_mask) if checked
                else self._checked_setpoint(setpoint)
            )  # fmt: skip
        dt, one, period = self._clock
        t = self.t + dt
        since = self._since_sample + one
        due = since >= period
        n_due = np.count_nonzero(due)
        # The draws, in this order: the gust filters', the rate sensors', then a sample's. A
        # large batch draws them all at once on the other core while the physics runs here
        # (an_envs.draw_ahead; a rejected step then puts the generator's state back).
        # Otherwise everything that can reject the step (a state or a field value that is not
        # finite) comes before the first draw, so that a rejected step leaves the generator's
        # stream as it was without a snapshot of it.
        if self._draws_ahead:
            with draw_ahead.DrawAhead(self.rng, self._step_normals(n_due)) as ahead:
                done = self._advance(meas, arrays, command, t, due, n_due, ahead)
        else:
            done = self._advance(meas, arrays, command, t, due, n_due, None)
        state, wind_state, new_meas, u, wind, true_cluster = done
        self.state, self.wind_state, self.t, self.measurement = state, wind_state, t, new_meas
        # Most steps sample no cluster (1 Hz against 10 Hz by default): nothing to restart.
        self._since_sample = np.where(due, 0, since) if n_due else since
        self.sampled = due
        if n_due:
            self._pose_stale |= due
        self.last_input, self.last_wind = u, wind
        self._true_cluster = true_cluster
        return new_meas

    def _advance(self, meas, arrays, command, t, due, n_due, ahead):
        """:meth:`_step`'s physics and draws: ``(state, wind_state, measurement, u, wind, KIN)``.

        ``ahead`` is the step's :class:`~an_envs.draw_ahead.DrawAhead`, or None to draw here.
        """
        if self._period is not None:
            state, u, wind, true_cluster = self._period(
                meas, arrays, command, self.state, self.wind_state
            )
        else:
            u = self._vehicle_input(meas, arrays, command)
            wind = self.wind.velocity(self.wind_state)
            state = self.vehicle.advance(self.state, u, wind, self.substeps, wrap_yaw=True)
            true_cluster = None
            bad = runaway(state)
            if bad:
                raise FloatingPointError(refusal(bad, state))
        true_values = self._field_values(state.pos, t) if n_due else None
        draws = self.rng if ahead is None else ahead.normals()
        if self._period is not None:
            wind_state, rates = self._period.draws(draws, self.wind_state, state)
        else:
            wind_state, rates = self.wind.step(self.wind_state, draws), None
        new_meas = self._measure(state, t, meas, sample=due, n_sample=n_due, measured_rates=rates,
                                 true_values=true_values, draws=draws)  # fmt: skip
        if ahead is not None:
            draws.finish()
        return state, wind_state, new_meas, u, wind, true_cluster

    def _require_reset(self, what: str) -> None:
        if self.state is None:
            raise RuntimeError(f"ClusterSim.{what} called before reset()")

    @property
    def robot_space(self) -> np.ndarray:
        """True ``R`` (B, 4 n)."""
        self._require_reset("robot_space")
        return self.state.robot_space

    def true_cluster(self, rows: np.ndarray | None = None) -> np.ndarray:
        """True cluster pose ``C = KIN(R_true)`` (B, 4 n), for info and metrics only.

        ``rows`` (indices) gives those clusters' alone, ``(len(rows), 4 n)``.
        """
        self._require_reset("true_cluster()")
        if rows is not None:
            return self.kin.forward_of_drones(self.state.pos[rows], self.state.yaw[rows])
        if self._true_cluster is None:  # the compiled period computes it with the state
            self._true_cluster = self.kin.forward_of_drones(self.state.pos, self.state.yaw)
        return self._true_cluster

    def measured_cluster(self, rows: np.ndarray | slice) -> np.ndarray:
        """``KIN(R)`` of the measured pose of clusters ``rows`` (indices or a slice), a new array.

        Once a step has held eq 8's kinematics at the measured pose (:meth:`_held_pose`), the
        held pose carries ``KIN(R)``: it is then held here, for the clusters that sampled, a step
        before the controller would have held it, and its cluster is returned, where computing
        ``KIN(R)`` again would cost the forward map a second time for each sample. The same
        generated statements on the same rows, so the same bits.
        """
        self._require_reset("measured_cluster()")
        meas = self.measurement
        if self._held is not None:
            held = self._held_pose(meas).cluster[rows]
            return held.copy() if isinstance(rows, slice) else held  # not a view of the held
        return self.kin.forward_of_drones(meas.pos[rows], meas.yaw[rows])

    def true_readings(self, rows: np.ndarray | None = None) -> np.ndarray:
        """Noise-free field values at the drones (B, n), for info and metrics only.

        ``rows`` (indices) gives those clusters' alone, ``(len(rows), n)``.
        """
        self._require_reset("true_readings()")
        if rows is not None:
            return self._field_values(self.state.pos[rows], self.t[rows])
        cached = self._sampled_values
        if cached is not None and cached[0] is self.state and cached[1] is self.t:
            return cached[2]  # every cluster just sampled the field at this state and time
        return self._field_values(self.state.pos, self.t)

    # --- internals --------------------------------------------------------------------------

    def _vehicle_input(self, meas: Measurement, setpoint, command) -> np.ndarray:
        """The autopilot command ``u`` (B, n, 4): eq 8 on the measured state, plus ``command``.

        ``setpoint`` is the checked ``(C_des, C_dot_des, mask)`` or None; ``command`` the
        per-drone world-frame commands or None.
        """
        B, n = self.batch_size, self.n
        if setpoint is not None:
            c_des, c_dot_des, mask = setpoint
            if self._holds_pose:
                pose = self._held_pose(meas)
                c_act = pose.cluster
                c_dot_act = self.kin.held_jacobian_product(pose, meas.vel, meas.yaw_rate)
                c_dot_com = self.controller.cluster_rates(c_act, c_dot_act, c_des, c_dot_des,
                                                          mask)  # fmt: skip
                if pose.is_matrix and command is None and self.controller.config.mode == "paper":
                    u = self._held_input_matrix(pose, meas) @ c_dot_com[0]
                    return self.vehicle.saturate(u.reshape(B, n, 4))
                rates = self.kin.held_inverse_jacobian_product(pose, c_dot_com)
            else:  # a sample every step, or numba's compiled loops in velocity-tracking mode
                c_act, c_dot_act = self.kin.forward_jvp_of_drones(meas.pos, meas.yaw, meas.vel,
                                                                  meas.yaw_rate)  # fmt: skip
                c_dot_com = self.controller.cluster_rates(c_act, c_dot_act, c_des, c_dot_des,
                                                          mask)  # fmt: skip
                rates = self.controller.robot_rates(c_act, c_dot_com)
            rates = rates.reshape(B, n, 4)
            command = rates if command is None else command + rates
        if command is None:
            command = np.zeros((B, n, 4))
        rates_meas = (
            None if self.controller.config.mode == "paper"  # the paper's chain ignores them
            else np.concatenate([meas.vel, meas.yaw_rate[..., None]], axis=-1)
        )  # fmt: skip
        return self.vehicle.saturate(self.controller.vehicle_input(command, meas.yaw, rates_meas))

    def _held_pose(self, meas: Measurement) -> HeldPose:
        """The measured pose's share of eq 8's kinematics (``ClusterKinematics.hold_pose``).

        GPS and compass samples arrive at the sensor rate (1 Hz by default) and are held in
        between, so ``KIN(R)`` and the parts of ``J`` and ``J^-1`` that depend on the pose
        alone (every sine, cosine, arctangent and square root of eq 8's kinematics) are
        computed once per sample, for the clusters that sampled; each step computes only what
        depends on the rates.
        """
        stale = self._pose_stale
        n_stale = np.count_nonzero(stale)
        if self._held is not None and not n_stale:  # most steps: no sample since
            return self._held
        if self._held is None or n_stale == stale.size:
            self._held = self.kin.hold_pose(meas.pos, meas.yaw)
        else:  # clusters out of phase (reset at other times): only those that sampled
            rows = np.flatnonzero(stale)
            part = self.kin.hold_pose(meas.pos[rows], meas.yaw[rows], as_batch=True)
            self._held.update_rows(rows, part)
        stale[:] = False
        return self._held

    def _held_input_matrix(self, pose: HeldPose, meas: Measurement) -> np.ndarray:
        """One cluster's ``F(psi)^T J^-1`` at the held pose (``held_input_matrix``), per sample.

        The compass headings are sampled with the GPS positions, so they are held with the pose.
        """
        if self._held_input is None or self._held_input[0] is not pose:
            self._held_input = (pose, self.controller.held_input_matrix(pose.inverse, meas.yaw[0]))
        return self._held_input[1]

    def _checked_setpoint(self, setpoint: ClusterSetpoint):
        """``(C_des, C_dot_des, mask)`` of a caller's setpoint: checked, ``(B, 4 n)`` each."""
        B, dim = self.batch_size, self.kin.dim
        c_des = self._batched("setpoint.position", setpoint.position, dim)
        c_dot_des = (
            np.zeros((B, dim)) if setpoint.velocity is None
            else self._batched("setpoint.velocity", setpoint.velocity, dim)
        )  # fmt: skip
        for name, value in (("setpoint.position", c_des), ("setpoint.velocity", c_dot_des)):
            check_bounded(name, value, MAX_SETPOINT)
        mask = setpoint.velocity_mask
        if mask is None:
            return c_des, c_dot_des, np.zeros((B, dim), bool)
        m = bool_mask("setpoint.velocity_mask", mask, ((dim,), (B, dim)))
        return c_des, c_dot_des, m if m.shape == (dim,) else np.broadcast_to(m, (B, dim))

    def _batched(self, name: str, value: np.ndarray, dim: int) -> np.ndarray:
        want = (self.batch_size, dim)
        # Exactly an ndarray: a subclass (a masked array, whose tolist() holds None) converts.
        if type(value) is np.ndarray and value.shape == want and value.dtype == np.float64:
            check_finite(name, value)  # already (B, dim) float64: no conversion needed
            return value
        return _per_cluster(name, value, want)

    def _field_values(self, pos: np.ndarray, t: np.ndarray) -> np.ndarray:
        f = self.field
        if self.kin.backend == "numba":
            compiled = self._compiled_field
            if compiled is None or compiled[0] is not f:  # a new field (the engine's sampler)
                from .field_kernel import CompiledField

                compiled = self._compiled_field = (f, CompiledField.of(f))
            if compiled[1] is not None:
                values = compiled[1](pos, t)
                if not all_finite(values):
                    raise ValueError("field returned non-finite values at drone positions")
                return values
        values = raw_value(f, pos, t[:, None])
        if values.shape != pos.shape[:-1] or not all_finite(values):
            raise ValueError(
                f"field returned shape {values.shape} or non-finite values at drone positions"
            )
        return values

    def _step_normals(self, n_due: int) -> int:
        """How many normals a step takes, with ``n_due`` clusters sampling: see :meth:`_step`."""
        shape = (self.batch_size, self.n)
        return (self.wind.normals_per_step(shape[0]) + self.sensors.rate_normals(shape)
                + self.sensors.sample_normals((n_due, self.n)))  # fmt: skip

    def _measure(self, state, t, prev, *, sample, n_sample=None, rates=None,
                 measured_rates=None, true_values=None, draws=None) -> Measurement:  # fmt: skip
        """The measurement after ``state``: fresh rates, and a fresh sample where ``sample``.

        ``n_sample`` is ``sample``'s count of True if the caller has it (None: counted here).
        ``rates`` (B,) marks the clusters whose rate estimates are new (None: all).
        ``measured_rates`` are this period's ``(vel, yaw_rate)`` estimates if already taken
        (the compiled period's draws take them); else their noise is drawn here.
        ``true_values`` are the field's values at ``state`` if the caller has them (None: read
        here, if a cluster samples). ``draws`` is where the noise comes from: the generator
        (None) or the step's :class:`~an_envs.draw_ahead.Normals`.
        """
        B, n = self.batch_size, self.n
        draws = self.rng if draws is None else draws
        if prev is None:
            prev = Measurement(
                np.zeros((B, n, 3)), np.zeros((B, n)), np.zeros((B, n)),
                np.zeros((B, n, 3)), np.zeros((B, n)), np.zeros(B),
            )  # fmt: skip
        if measured_rates is not None:
            vel, yaw_rate = measured_rates
        elif rates is None or rates.all():  # every cluster's rates are fresh
            vel, yaw_rate = rate_estimates(
                state.vel, state.yaw_rate, self.sensors.rate_noise(draws, (B, n))
            )
        else:  # a reset of some clusters: theirs alone are drawn, the others keep their own
            fresh = np.flatnonzero(rates)
            vel, yaw_rate = prev.vel.copy(), prev.yaw_rate.copy()
            vel[fresh], yaw_rate[fresh] = rate_estimates(
                state.vel[fresh], state.yaw_rate[fresh],
                self.sensors.rate_noise(draws, (len(fresh), n)),
            )  # fmt: skip
        pos, yaw, reading, sample_time = prev.pos, prev.yaw, prev.reading, prev.sample_time
        if n_sample is None:
            n_sample = np.count_nonzero(sample)
        if n_sample:
            every = n_sample == B
            rows = slice(None) if every else np.flatnonzero(sample)
            if true_values is not None or every:
                if true_values is None:
                    true_values = self._field_values(state.pos, t)
                # Every cluster's values, sampled or not: the truth reads them again this step.
                self._sampled_values = (state, t, true_values)
                sampled_values = true_values[rows]
            else:  # a reset of some clusters: the field at theirs alone
                sampled_values = self._field_values(state.pos[rows], t[rows])
            # The normals of the clusters that sample, in row order: out of phase (autoreset's
            # batches) a tenth of them sample on each step, and a draw for every cluster threw
            # nine tenths away (docs/paper-notes.md, "Sample noise").
            noise = self.sensors.sample_noise(draws, (n_sample, n))
            fresh = (
                state.pos[rows] + noise[..., :3],
                wrap_angle(state.yaw[rows] + noise[..., 3]),
                sampled_values + noise[..., 4],
            )  # fmt: skip
            if every:
                pos, yaw, reading = fresh
            else:  # the others keep their last sample; the previous measurement keeps its own
                pos, yaw, reading = pos.copy(), yaw.copy(), reading.copy()
                pos[rows], yaw[rows], reading[rows] = fresh
            sample_time = np.where(sample, t, sample_time)
        return Measurement(pos=pos, yaw=yaw, reading=reading, vel=vel, yaw_rate=yaw_rate,
                           sample_time=sample_time)  # fmt: skip


def _per_cluster(name: str, value, want: tuple[int, ...]) -> np.ndarray:
    """``value`` checked and broadcast to ``want`` ``(B, ...)``: one for every cluster, or one each.

    A batch of another size is a ``ValueError`` naming it, not NumPy's broadcast error.
    """
    arr = as_array(name, value, want[1:])
    if arr.ndim > len(want) or (arr.ndim == len(want) and arr.shape[0] not in (1, want[0])):
        raise ValueError(f"{name} must have shape {want[1:]} for every cluster or {want} (one "
                         f"per cluster), got shape {arr.shape}")  # fmt: skip
    return np.broadcast_to(arr, want)
