"""``TaskEngine``: one task over B clusters, the batched heart of every front.

It turns actions into cluster setpoints, steps the core simulator, builds observations from the
*measurements* only, and asks the task to judge the *ground truth*. It imports no Gymnasium: the
single env (B = 1), the native vector env and the PettingZoo env are thin adapters over it.
"""

from __future__ import annotations

import inspect
from dataclasses import fields as dataclass_fields

import numpy as np

from .._validation import as_numbers, at_least, bool_mask, check_finite, choice, count, positive
from ..controller import ControllerConfig
from ..dynamics import VehicleParams, clip_unit
from ..fields import PAPER_FIELD_NAMES, as_field, raw_gradient
from ..gradient import coplanar, gradient_unchecked
from ..sensors import SensorConfig
from ..sim import ClusterSetpoint, ClusterSim, make_cluster, sensor_config_for
from ..wind import WindConfig
from .tasks import OUT_OF_BOUNDS_PENALTY, TASKS, Evaluation, RowEvaluation, Task, Truth

ACTION_MODES = ("cluster", "cluster_full", "robot")
OBS_MODES = ("flat", "dict")
#: Observations are clipped to this range (they are O(1) by construction).
OBS_BOUND = 100.0
#: What an engine observes for its clusters: one (B, k) vector each, or named (B, k_i) parts.
Observation = np.ndarray | dict[str, np.ndarray]
#: ``(obs, reward, terminated, truncated, info)``, each batched over the clusters.
StepResult = tuple[Observation, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]
#: Shape-variable velocity scale in ``cluster_full`` mode (m/s for lengths).
LENGTH_RATE = 2.0

#: Peak reading of each paper field, used to normalise readings in observations: its plumes'
#: amplitudes p1 at t = 0, summed (iso_overlapping's two 15s, though their sum peaks near 15).
READING_SCALES = {
    "seek_static": 250.0, "seek_moving": 250.0, "iso_symmetric": 30.0, "iso_asymmetric": 300.0,
    "iso_overlapping": 30.0, "plume_1": 300.0, "plume_2": 1000.0,
}  # fmt: skip
#: Smallest ``reading_scale`` accepted. The observation divides readings and the gradient by it:
#: at 5e-324 the division overflowed to inf, clipped in the observation but a NumPy
#: ``RuntimeWarning`` every step, and under ``-W error`` an exception from deep inside the step.
MIN_READING_SCALE = 1e-100


def _config(name: str, kind, value, off, names: dict):
    """A config dataclass from an instance, a dict of its fields, a keyword, or True/False.

    ``name`` is the argument the value came in as; every rejection names it.
    """
    if isinstance(value, kind):
        return value
    if value is None or value is True:
        return kind()
    if value is False:
        return off()
    if isinstance(value, str):
        if value not in names:
            raise ValueError(
                f"{name}: unknown {kind.__name__} keyword {value!r}; known: {list(names)}"
            )
        return names[value]()
    if isinstance(value, dict):
        known = {f.name for f in dataclass_fields(kind)}
        unknown = set(value) - known
        if unknown:
            raise ValueError(
                f"{name}: unknown {kind.__name__} field(s) {sorted(unknown)}; "
                f"known: {sorted(known)}"
            )
        try:
            return kind(**value)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name}: {exc}") from exc
    keywords = "".join(f"{k!r}, " for k in names)
    raise ValueError(
        f"{name} must be a {kind.__name__}, a dict of its fields, {keywords}True or False, "
        f"got {value!r}"
    )


def wind_config(value) -> WindConfig:
    """``WindConfig`` from an instance, dict, ``"von_karman"``, ``"dryden"``, ``"off"``, a bool."""
    return _config("wind", WindConfig, value, WindConfig.off, {
        "von_karman": WindConfig, "dryden": lambda: WindConfig(model="dryden"),
        "off": WindConfig.off,
    })  # fmt: skip


def sensor_config(value) -> SensorConfig:
    """``SensorConfig`` from an instance, dict, ``"paper"``, ``"off"`` or a bool."""
    return _config("noise", SensorConfig, value, SensorConfig.noiseless,
                   {"paper": SensorConfig, "off": SensorConfig.noiseless})  # fmt: skip


def _fields_config(name: str, kind, value):
    """A ``kind`` from an instance, a dict of its fields (lists become tuples) or None."""
    if isinstance(value, kind) or value is None:
        return value or kind()
    if not isinstance(value, dict):
        raise ValueError(
            f"{name} must be a {kind.__name__}, a dict of its fields or None, got {value!r}"
        )
    value = {k: tuple(v) if isinstance(v, list | tuple) else v for k, v in value.items()}
    return _config(name, kind, value, kind, {})


def vehicle_config(value) -> VehicleParams:
    """``VehicleParams`` from an instance, a dict of its fields or None (the paper's App. A)."""
    return _fields_config("vehicle", VehicleParams, value)


def controller_config(value) -> ControllerConfig:
    """``ControllerConfig`` from an instance, a dict of its fields or None (the paper's eq 8)."""
    return _fields_config("controller", ControllerConfig, value)


def split_task_kwargs(task_name: str, kwargs: dict) -> tuple[Task, dict]:
    """Build the task from the kwargs its constructor accepts; return it and the rest."""
    if task_name not in TASKS:
        raise ValueError(f"unknown task {task_name!r}; known: {list(TASKS)}")
    cls = TASKS[task_name]
    params = set(inspect.signature(cls.__init__).parameters) - {"self"}
    task_kwargs = {k: kwargs.pop(k) for k in list(kwargs) if k in params}
    return cls(**task_kwargs), kwargs


ENGINE_KWARGS = ("field", "start", "wind", "noise", "dt", "substeps", "shape", "action_mode",
                 "obs_mode", "max_time", "controller", "vehicle", "reading_scale",
                 "backend", "field_sampler")  # fmt: skip


class TaskEngine:
    """A task run on B clusters. See :class:`an_envs.envs.ClusterEnv` for every argument."""

    def __init__(
        self,
        task: str | Task,
        num_envs: int = 1,
        *,
        field=None,
        start=None,
        wind=None,
        noise=None,
        dt: float = 0.1,
        substeps: int = 2,
        shape: dict | None = None,
        action_mode: str = "cluster",
        obs_mode: str = "flat",
        max_time: float | None = None,
        controller: ControllerConfig | None = None,
        vehicle: VehicleParams | dict | None = None,
        reading_scale: float | None = None,
        backend: str = "numpy",
        field_sampler=None,
        **task_kwargs,
    ) -> None:
        if isinstance(task, Task):
            if task_kwargs:
                raise TypeError(f"unknown argument(s) {sorted(task_kwargs)} for a Task instance")
            self.task = task
        else:
            self.task, rest = split_task_kwargs(task, dict(task_kwargs))
            if rest:
                known = sorted(
                    set(ENGINE_KWARGS)
                    | set(inspect.signature(type(self.task).__init__).parameters) - {"self"}
                )
                raise TypeError(f"{task}: unknown argument(s) {sorted(rest)}; known: {known}")
        self.action_mode = choice("action_mode", action_mode, ACTION_MODES)
        self.obs_mode = choice("obs_mode", obs_mode, OBS_MODES)
        field_spec = self.task.default_field if field is None else field
        sensors = sensor_config_for(field_spec, sensor_config(noise))
        num_envs = count("num_envs", num_envs)
        if field_sampler is not None and not callable(field_sampler):
            raise ValueError(
                f"field_sampler must be a callable rng -> field, got {field_sampler!r}"
            )
        if field_sampler is not None and num_envs != 1:
            raise ValueError(
                f"field_sampler needs a single cluster (num_envs=1; got {num_envs}): the batch "
                "shares one field"
            )
        self.field_sampler = field_sampler
        self.kin = make_cluster(self.task.cluster, backend)
        # Eq 9 at a sample: a numba batch's compiled fit, with NumPy's bits; one cluster on floats.
        self._fit_gradient = gradient_unchecked
        if backend == "numba" and num_envs > 1:
            from ..gradient_kernel import gradient_rows

            self._fit_gradient = gradient_rows
        self.field = as_field(field_spec)
        self.sim = ClusterSim(
            self.kin, self.field, batch_size=num_envs, dt=dt, substeps=substeps,
            vehicle=vehicle_config(vehicle), wind=wind_config(wind), sensors=sensors,
            controller=controller_config(controller),
        )  # fmt: skip
        self.num_envs = num_envs
        self.dt = self.sim.dt
        self.task.bind(self.field, num_envs)
        if reading_scale is None:
            reading_scale = (
                READING_SCALES[field_spec] if field_spec in PAPER_FIELD_NAMES
                else self.task.reading_scale
            )  # fmt: skip
        self.reading_scale = at_least(
            "reading_scale", positive("reading_scale", reading_scale), MIN_READING_SCALE
        )
        self.nominal = self.kin.nominal(shape=shape)
        try:  # the random starts take this formation: checked once, here
            self._formation(self.nominal)
        except ValueError as exc:
            raise ValueError(f"shape {shape!r}: {exc}") from exc
        self.length_scale = float(max(self.nominal[self.kin.length_index]))
        self.max_steps = None
        if max_time is not None:
            steps = positive("max_time", max_time) / self.dt
            if steps > 2.0**53:  # beyond exact integers (and round() of inf raises)
                raise ValueError(f"max_time must be at most {2.0**53 * self.dt:.3g} s; None "
                                 f"sets no limit; got {max_time!r}")  # fmt: skip
            self.max_steps = max(1, round(steps))
        if start is None:
            self.task.start_region()  # a workspace no random start lies in is named now
            self._start = None
        else:
            self._start = self._parse_start(start)
        n, dim = self.kin.n_robots, self.kin.dim
        self._shape_slice = slice(6, dim - n)
        self._shape_scale = np.where(
            self.kin.angle_mask[self._shape_slice], np.pi, self.nominal[self._shape_slice]
        )
        self.targets = np.broadcast_to(self.nominal, (num_envs, dim)).copy()
        self._setup_actions()
        self.check_control_period(residual=False)
        self.steps = np.zeros(num_envs, int)
        # The step's bookkeeping constants as 0-d arrays (see ClusterSim's clock): the same
        # values, without NumPy's handling of a Python number on every call.
        self._penalty, self._one = np.array(OUT_OF_BOUNDS_PENALTY), np.array(1)
        self.prev_action = np.zeros((num_envs, self.action_dim))
        self.truth: Truth | None = None
        self._no_gradient = np.zeros((num_envs, 3))  # Truth.gradient of tasks that never read it
        self._no_gradient.flags.writeable = False
        self._mission_key: tuple | None = None  # the mission the cached observation part is for
        self._sample_epoch = 0  # counts the changes of what the observation derives from
        #: (B,) clusters whose observation row a sample or a reset changed since it was built.
        self._observed_stale = np.ones(num_envs, bool)
        self._observed_key: tuple | None = None  # the observed_key the joined rows are of

    # --- actions -------------------------------------------------------------------------------

    def _setup_actions(self) -> None:
        kin, task = self.kin, self.task
        kinds = {i: "position" if i < 3 else "attitude" for i in range(6)}
        if self.action_mode == "cluster":
            self.action_vars = np.array(task.velocity_variables)
        elif self.action_mode == "cluster_full":
            self.action_vars = np.arange(kin.dim)
        else:
            self.action_vars = None
        if self.action_vars is not None:
            scale = []
            for i in self.action_vars:
                if kinds.get(i) == "position":
                    scale.append(task.speed)
                elif kin.names[i] in kin.length_names:
                    scale.append(LENGTH_RATE)
                else:
                    scale.append(task.rot_speed)
            self.action_scale = np.array(scale)
            self.velocity_mask = np.zeros(kin.dim, bool)
            self.velocity_mask[self.action_vars] = True
            self.action_dim = len(self.action_vars)
            # The variables the actions command, as a slice where they are consecutive: a
            # slice assignment costs a third of an index-array one at a batch of one.
            first, last = int(self.action_vars[0]), int(self.action_vars[-1])
            consecutive = np.array_equal(self.action_vars, np.arange(first, last + 1))
            self._action_columns = slice(first, last + 1) if consecutive else self.action_vars
            # Zero but where the actions write: velocity-controlled variables only.
            self._velocity = np.zeros((self.num_envs, kin.dim))
            self._setpoint = ClusterSetpoint(self.targets, self._velocity, self.velocity_mask)
        else:
            self.action_scale = np.tile([task.speed] * 3 + [task.rot_speed], kin.n_robots)
            self.action_dim = 4 * kin.n_robots
            # Residual control's setpoint, built once: the targets (which a reset writes in
            # place) held at zero velocity in the task's velocity-controlled variables.
            mask = np.zeros(kin.dim, bool)
            mask[list(task.velocity_variables)] = True
            self._hold_setpoint = ClusterSetpoint(self.targets, np.zeros_like(self.targets), mask)

    def check_control_period(self, residual: bool) -> None:
        """Refuse a ``dt`` at which the commands' velocity loop is unstable (``check_period``).

        The cluster action modes velocity-control their variables; ``action_mode="robot"``
        closes no eq 8 loop of its own, but its ``residual`` control (the PettingZoo envs') holds
        the task's velocity-controlled variables at zero velocity, and so closes one.
        """
        if self.action_vars is not None:
            mask = self.velocity_mask
        else:
            mask = self._hold_setpoint.velocity_mask if residual else None
        self.sim.controller.check_period(self.dt, mask)

    def check_action(self, action, name: str = "action") -> np.ndarray:
        """``(B, A)`` actions, finite, clipped to [-1, 1]; ``ValueError`` otherwise."""
        a = as_numbers(name, action)
        want = (self.num_envs, self.action_dim)
        if a.shape != want:
            raise ValueError(f"{name} must have shape {want}, got {a.shape}")
        check_finite(name, a)
        return clip_unit(a)

    def setpoint(self, action: np.ndarray) -> tuple[ClusterSetpoint | None, np.ndarray | None]:
        """``(ClusterSetpoint or None, robot_velocity or None)`` for clipped actions (B, A).

        The setpoint is the engine's own, rewritten every step: the simulator reads it within
        the step and keeps none of it.
        """
        scaled = action * self.action_scale
        if self.action_vars is None:
            return None, scaled.reshape(self.num_envs, self.kin.n_robots, 4)
        self._velocity[:, self._action_columns] = scaled
        return self._setpoint, None

    def step_clipped(self, action: np.ndarray) -> StepResult:
        """:meth:`step` for actions already checked finite, shaped ``(B, A)`` and clipped."""
        if self.truth is None:
            raise RuntimeError("step() called before reset()")
        setpoint, robot_velocity = self.setpoint(action)
        return self._advance(setpoint, robot_velocity, action)

    # --- episode -------------------------------------------------------------------------------

    def _parse_start(self, start) -> np.ndarray:
        """The cluster pose(s) ``start`` names, ``(4 n,)`` or one per cluster ``(B, 4 n)``.

        ``start`` is ``(x, y, z)``, ``(x, y, z, yaw)`` or a full cluster pose for every cluster,
        or one of those per cluster, ``(B, 3)``, ``(B, 4)`` or ``(B, 4 n)``.
        """
        dim, B = self.kin.dim, self.num_envs
        a = as_numbers("start", start)
        row = a.shape[1:] if a.ndim == 2 and a.shape[0] == B else a.shape
        if row not in ((3,), (4,), (dim,)):
            raise ValueError(
                f"start must be (x, y, z), (x, y, z, yaw) or a full cluster pose of {dim} "
                f"values, or one such row per cluster ({B}, k), got shape {a.shape}"
            )
        check_finite("start", a)
        points = a.reshape(-1, a.shape[-1])[:, :3]
        outside = ~self.task.inside(points)
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            raise ValueError(
                f"{'start' if a.ndim == 1 else f'start[{i}]'}: the cluster point "
                f"{points[i].tolist()} m lies outside the workspace "
                f"{self.task.workspace.tolist()} m, so its episode would end out of bounds on "
                "its first step"
            )
        if row == (dim,):
            C = a.copy()
        else:
            C = np.broadcast_to(self.nominal, a.shape[:-1] + (dim,)).copy()
            C[..., :3] = a[..., :3]
            C[..., 5] = a[..., 3] if row == (4,) else 0.0
        try:
            self._formation(C)  # a full pose may name a degenerate formation
        except ValueError as exc:
            for i in range(len(C)) if C.ndim == 2 else ():  # name the cluster whose pose it is
                try:
                    self._formation(C[i])
                except ValueError as row_exc:
                    raise ValueError(f"start[{i}]: {row_exc}") from exc
            raise ValueError(f"start: {exc}") from exc
        return C

    def _formation(self, C: np.ndarray) -> None:
        """Reject a cluster pose whose formation the kinematics refuse either way.

        The inverse map checks the cluster variables; some it accepts still place the robots in
        a formation the forward map refuses (a flat tetrahedron, a prism link of length zero).
        Checked both ways here, a start needs no check when a reset uses it
        (``ClusterSim.reset(..., checked=True)``).
        """
        self.kin.forward(self.kin.inverse(C))

    def parse_start(self, start) -> np.ndarray | None:
        """``start`` checked as :meth:`reset` checks it (None stays None), for ``start_checked``.

        A front checks a reset's start with it before it reseeds its generator, so that a
        rejected reset leaves the generator as it was.
        """
        return None if start is None else self._parse_start(start)

    def reset(
        self, rng: np.random.Generator, mask: np.ndarray | None = None, start=None, *,
        start_checked: bool = False,
    ) -> Observation:  # fmt: skip
        """Reset the clusters in ``mask`` (all if None); returns observations (B, ...).

        ``start_checked``: ``start`` is :meth:`parse_start`'s, and is not checked again.
        """
        B = self.num_envs
        mask = np.ones(B, bool) if mask is None else bool_mask("mask", mask, ((B,),))
        # Checked first: a rejected start must not have drawn a field or swapped the generator.
        if start is None:
            chosen = self._start
        else:
            chosen = start if start_checked else self._parse_start(start)
        self.sim.rng = rng
        if self.field_sampler is not None:  # domain randomisation: a new field every episode
            self.field = as_field(self.field_sampler(rng))
            self.sim.field = self.field
            self.task.bind(self.field, B)
        # Only the clusters reset draw their starts and are mapped: a batch's autoreset restarts
        # a few at a time, and doing every cluster's to keep those rows cost more than a step.
        # Resetting them all draws and computes what it always did.
        every = self.truth is None or bool(mask.all())
        rows = slice(None) if every else np.flatnonzero(mask)
        k = B if every else len(rows)
        dim = self.kin.dim
        if chosen is not None:
            C0 = np.broadcast_to(chosen, (B, dim))[rows].copy()
        else:
            pos, yaw = self.task.sample_start(rng, k)
            C0 = np.broadcast_to(self.nominal, (k, dim)).copy()
            C0[:, :3], C0[:, 5] = pos, yaw
        R0 = self.kin.inverse(C0)  # validates
        self.targets[rows] = C0
        self._sample_epoch += 1
        # R0 has a row for each cluster reset, in row order, as the sim takes them.
        self.sim.reset(R0, mask=None if self.truth is None else mask, checked=True)
        self._refresh_measured()
        self.steps[mask] = 0
        self.prev_action[mask] = 0.0
        if every:
            self.truth = self._truth()
        elif k:
            self.truth = _merge_rows(self.truth, self._truth(rows), rows)
        self.task.reset(mask, self.truth)
        return self.observe()

    def step(self, action: np.ndarray) -> StepResult:
        """One step for all clusters: ``(obs, reward, terminated, truncated, info)``, batched."""
        return self.step_clipped(self.check_action(action))

    def step_robots_one(self, action: np.ndarray, residual: bool) -> tuple[float, bool, bool, dict]:
        """One cluster's per-drone actions ``(n, 4)`` in [-1, 1], scaled as ``action_mode="robot"``.

        With ``residual`` they are added to the cluster controller's command for each drone while
        it holds the formation (zero translational velocity); otherwise they are used alone.
        Returns ``(reward, terminated, truncated, info)``, unbatched as :meth:`step_one`'s: the
        PettingZoo env builds its agents' observations itself (``ClusterParallelEnv``), so the
        cluster's is not built.
        """
        if self.truth is None:
            raise RuntimeError("step() called before reset()")
        if self.action_vars is not None or self.num_envs != 1:
            raise RuntimeError(
                "step_robots_one() needs an engine of one cluster built with action_mode='robot'"
            )
        a = self.check_action(np.reshape(action, (1, -1)))
        velocity = a.reshape(self.num_envs, self.kin.n_robots, 4) * self.action_scale.reshape(
            self.kin.n_robots, 4
        )
        setpoint = self._hold_setpoint if residual else None
        return self._advance_one(setpoint, velocity, a, observe=False)[1:]

    def step_one(self, action: np.ndarray) -> tuple[Observation, float, bool, bool, dict]:
        """:meth:`step_clipped` of the one cluster of a single env: its row of each, unbatched.

        ``action`` is ``(A,)``, checked finite and clipped.
        """
        if self.truth is None:
            raise RuntimeError("step() called before reset()")
        row = action[None]
        return self._advance_one(*self.setpoint(row), row)

    def _advance_one(self, setpoint, robot_velocity, action, observe: bool = True):
        """:meth:`_advance` of a batch of one: the first row of each of its results, unbatched.

        The physics and the observation are the batch's, the judge the task's row of numbers
        (:meth:`Task.evaluate_one`); the episode's end, the reward's penalty and the info are
        taken on numbers, with the same values (and types) as the batch's first row, where the
        batch's calls on ``(1,)`` arrays, and picking the row out of each after, cost more than
        their arithmetic (``docs/performance.md``, "A single env's glue on numbers" and "A
        single env's action and judge on numbers"; ``tests/test_envs.py`` holds it to a native
        batch of one, step by step). Without ``observe`` the observation is None.
        """
        truth, (reward, reward_info, success, phase) = self._judged(
            setpoint, robot_velocity, one=True
        )
        out = not truth.inside[0]
        # The batch's penalty times a bool, so that a reward of -0.0 keeps its sign as there.
        reward = reward + OUT_OF_BOUNDS_PENALTY * out
        self.steps = self.steps + self._one
        # max_time truncates as TimeLimit does, terminated or not, as in _advance.
        truncated = self.max_steps is not None and bool(self.steps[0] >= self.max_steps)
        self.truth = truth
        self.prev_action = action
        info = self.info_row(success, phase, reward_info, out)
        obs = None
        if observe:
            obs = self.observe()
            obs = {k: v[0] for k, v in obs.items()} if self.obs_mode == "dict" else obs[0]
        return obs, reward, bool(success) or out, truncated, info

    def _judged(
        self, setpoint, robot_velocity, one: bool = False
    ) -> tuple[Truth, Evaluation | RowEvaluation]:
        """The step's physics and the task's judgement of it against the last step's truth.

        Returns ``(truth, task.evaluate(truth, previous truth, dt))``, or with ``one`` (a batch
        of one) ``task.evaluate_one``'s row of numbers; the caller stores the truth.
        """
        self.sim.step(setpoint, robot_velocity, checked=True)
        self._refresh_measured()
        truth = self._truth()
        judge = self.task.evaluate_one if one else self.task.evaluate
        return truth, judge(truth, self.truth, self.dt)

    def _advance(self, setpoint, robot_velocity, action):
        truth, (reward, reward_info, success, phase) = self._judged(setpoint, robot_velocity)
        out = ~truth.inside
        reward = reward + self._penalty * out
        terminated = success | out
        self.steps = self.steps + self._one  # a new array: in place costs twice as much here
        # max_time truncates as TimeLimit does, terminated or not.
        truncated = (
            np.zeros(self.num_envs, bool)
            if self.max_steps is None
            else self.steps >= self.max_steps
        )
        self.truth = truth
        self.prev_action = action
        info = self.info(success, phase, reward_info, out)
        return self.observe(), reward, terminated, truncated, info

    def _truth(self, rows: np.ndarray | None = None) -> Truth:
        """The ground truth now, of every cluster, or of clusters ``rows`` (indices) alone."""
        sim = self.sim
        C = sim.true_cluster(rows)
        point = C[:, :3]
        t = sim.t.copy() if rows is None else sim.t[rows]
        return Truth(
            t=t, cluster=C, point=point,
            readings=sim.true_readings(rows),
            gradient=(raw_gradient(self.field, point, t) if self.task.uses_true_gradient
                      else self._no_gradient if rows is None else self._no_gradient[rows]),
            inside=self.task.inside(point),
        )  # fmt: skip

    # --- observation and info ------------------------------------------------------------------

    def _refresh_measured(self) -> None:
        """Recompute the measured cluster pose and eq 9 gradient for the freshly sampled rows.

        Everything the observation derives from GPS, compass and scalar readings changes only when
        a sample arrives (1 Hz by default), so it is cached between samples.
        """
        # A count, not ndarray.any() and .all(): one cheap call where their wrappers cost more
        # than the test on one cluster.
        sampled = np.count_nonzero(self.sim.sampled)
        if not sampled:
            return
        self._sample_epoch += 1
        meas = self.sim.measurement
        every = sampled == self.num_envs  # a single env, or a batch sampling in step
        rows = slice(None) if every else np.flatnonzero(self.sim.sampled)
        self._observed_stale[rows] = True
        pos, reading = meas.pos[rows], meas.reading[rows]
        C = self.sim.measured_cluster(rows)
        try:
            grad = self._fit_gradient(pos, reading) * (self.length_scale / self.reading_scale)
        except ValueError:  # a momentarily coplanar measured formation in the batch
            grad = self._fit_apart(pos, reading)
        if every:
            self._measured_cluster, self._measured_gradient = C, grad
        else:
            self._measured_cluster[rows], self._measured_gradient[rows] = C, grad

    def _fit_apart(self, pos: np.ndarray, reading: np.ndarray) -> np.ndarray:
        """Eq 9's scaled gradient of each cluster, zero for those whose robots are coplanar.

        A cluster whose measured robots are (nearly) coplanar has no estimate this sample. One
        such cluster makes the batch's fit raise; every other keeps its own estimate, with the
        bits of its row, as if it flew alone.
        """
        grad = np.zeros((pos.shape[0], 3))
        fits = ~coplanar(pos)
        if fits.any():
            grad[fits] = self._fit_gradient(pos[fits], reading[fits]) * (
                self.length_scale / self.reading_scale
            )
        return grad

    @property
    def measured_gradient(self) -> np.ndarray:
        """The eq 9 gradient from the latest sample (B, 3), times length over reading scale."""
        return self._measured_gradient

    def observation_parts(self, rows: np.ndarray | slice = slice(None)) -> dict[str, np.ndarray]:
        """The observation's named parts, each (B, k), from measurements only.

        ``rows`` (indices) gives those clusters' parts alone, ``(len(rows), k)``: element-wise
        the same arithmetic, so the same bits as their rows of the whole batch's.
        """
        meas = self.sim.measurement
        C, grad = self._measured_cluster[rows], self._measured_gradient[rows]
        point = C[:, :3]
        centre, half = self.task.centre, self.task.half_size
        L, S = self.length_scale, self.reading_scale
        shape_err = self.kin.difference(C, self.targets[rows])[:, self._shape_slice]
        task = self.task
        key = (task.s_des, *task.n_hat, S)
        if self._mission_key != key:  # built again only if the mission changes
            self._mission_key = key
            self._mission = np.tile([task.s_des / S, *task.n_hat], (self.num_envs, 1))
        return {
            "position": (point - centre) / half,
            "attitude": C[:, 3:6] / np.pi,
            "relative_positions": ((meas.pos[rows] - point[:, None]) / L).reshape(
                len(C), 3 * self.kin.n_robots
            ),
            "readings": meas.reading[rows] / S,
            "gradient": grad,
            "shape_error": shape_err / self._shape_scale,
            "mission": self._mission[rows],
            "previous_action": self.prev_action[rows],
        }

    def observed_key(self) -> tuple:
        """What every observed part but the previous action derives from.

        The sensor samples (counted by the sample epoch, which a sample or a reset advances)
        and the mission (``s_des``, ``n_hat``).

        A front that builds its own observations from the measurements (the PettingZoo env)
        rebuilds them when this changes, as :meth:`observe` does.
        """
        task = self.task
        return (self._sample_epoch, task.s_des, *task.n_hat)

    def observe(self) -> Observation:
        """The clusters' observations now, from measurements only (``obs_mode``'s layout)."""
        if self.obs_mode == "dict":
            return {k: _bounded(v) for k, v in self.observation_parts().items()}
        # Every part but the previous action derives from the sensor samples (1 Hz by default)
        # and the targets, so the joined vector is rebuilt only when a sample, a reset or the
        # mission changed it, and then only the rows of the clusters that sampled or reset
        # unless the mission changed: out of phase (autoreset's batches) a tenth of the rows
        # sample on every step. A step writes the previous action into a copy.
        key = self.observed_key()
        if self._observed_key != key:
            stale = self._observed_stale
            n_stale = np.count_nonzero(stale)
            old = self._observed_key  # (sample epoch, *mission), as observed_key builds it
            mission_changed = old is None or old[1:] != key[1:]
            if mission_changed or n_stale == stale.size:  # every row
                # One clip and one cast of the joined vector: done per part, their per-call
                # overhead cost more than the arithmetic at small batches.
                parts = self.observation_parts()
                self._observed = _bounded(np.concatenate(list(parts.values()), axis=-1), True)
                self._observed_key = key
                stale[:] = False
                return self._observed.copy()
            if n_stale:  # a reset of no cluster advances the epoch and changes no row
                rows = np.flatnonzero(stale)
                parts = self.observation_parts(rows)
                self._observed[rows] = _bounded(np.concatenate(list(parts.values()), axis=-1), True)
                stale[:] = False
            self._observed_key = key
        obs = self._observed.copy()
        obs[:, obs.shape[1] - self.action_dim :] = self.prev_action  # in [-1, 1]: no clip
        return obs

    def info(self, success, phase, reward_info, out) -> dict[str, np.ndarray]:
        truth = self.truth
        info = {
            "is_success": success.astype(bool),
            "out_of_bounds": out.astype(bool),
            "sim_time": truth.t,
            "phase": phase,
            "true_cluster": truth.cluster,
            "true_readings": truth.readings,
        }
        info.update(reward_info)
        return info

    def info_row(self, success, phase, reward_info, out: bool) -> dict:
        """:meth:`info`'s first row, for :meth:`step_one`.

        ``success``, ``phase`` and ``reward_info`` are that row's, as :meth:`Task.evaluate_one`
        gives them.
        """
        truth = self.truth
        info = {
            "is_success": np.bool_(success), "out_of_bounds": np.bool_(out), "sim_time": truth.t[0],
            "phase": phase, "true_cluster": truth.cluster[0], "true_readings": truth.readings[0],
        }  # fmt: skip
        info.update(reward_info)
        return info

    def reset_info(self) -> dict[str, np.ndarray]:
        zeros = np.zeros(self.num_envs, bool)
        return {
            "is_success": zeros, "out_of_bounds": zeros, "sim_time": self.truth.t,
            "phase": np.zeros(self.num_envs, int), "true_cluster": self.truth.cluster,
            "true_readings": self.truth.readings,
        }  # fmt: skip


def _bounded(obs: np.ndarray, fresh: bool = False) -> np.ndarray:
    """``obs`` (float64) clipped to the observation box, then cast to float32.

    Clipped before the cast: a value past float32's range (a field whose amplitude grows without
    bound) overflowed in the cast, a ``RuntimeWarning`` and under ``-W error`` an exception,
    before the clip could bound it. The float32 values are a cast-then-clip's, since rounding to
    float32 keeps order and the bound is a float32. ``fresh`` arrays are clipped in place. Two
    ufuncs, since ``np.clip``'s wrapper is slow.
    """
    out = obs if fresh else None
    return np.minimum(np.maximum(obs, -OBS_BOUND, out=out), OBS_BOUND, out=out).astype(np.float32)


def _merge_rows(old: Truth, new: Truth, rows: np.ndarray) -> Truth:
    """``old`` with clusters ``rows`` replaced by ``new``'s (its rows, in that order)."""
    merged = {}
    for f in dataclass_fields(Truth):
        a = getattr(old, f.name).copy()  # a new array: the old truth is the previous step's
        a[rows] = getattr(new, f.name)
        merged[f.name] = a
    return Truth(**merged)
