"""The five tasks as strategy objects: start distribution, mission parameters, reward, success.

A task never simulates: it reads the ground truth the simulator reports (``Truth``) and judges it.
Every quantity is batched over B clusters, so one task object serves the single env (B = 1), the
native vector env and the PettingZoo env alike.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .._validation import (
    MAX_LENGTH,
    at_least,
    at_most,
    choice,
    non_negative,
    positive,
    real_numbers,
    sign,
)
from .._vec import distance, dot_of, mean
from ..fields import D1Plume, LinePlume, SumField, value_bounds
from ..missions import PHASE_NAMES, MappingParams, MappingTracker, plume_prominence

DEG5, DEG10, DEG15 = math.radians(5.0), math.radians(10.0), math.radians(15.0)
OUT_OF_BOUNDS_PENALTY = -10.0
SUCCESS_BONUS = 10.0
#: How far outward along the plume axis ``PlumeFollowing`` needs a cluster to follow (m).
MIN_FOLLOW = 50.0
#: What :meth:`Task.evaluate` returns: ``(reward, reward_info, success, phase)``, batched.
Evaluation = tuple[np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray]
#: One cluster's evaluation: reward, reward info, success and phase as numbers.
RowEvaluation = tuple[float, dict[str, np.generic], bool, np.integer]
#: Largest ``speed`` (m/s) and ``rot_speed`` (rad/s) a task accepts.
MAX_SPEED, MAX_ROT_SPEED = 1000.0, 100.0
#: PlumeFollowing's rules for a step's outward progress (its ``progress`` argument).
PROGRESS_RULES = ("tangent", "potential")
#: Slowest ``speed`` accepted (m/s). The rewards measure progress in units of ``speed * dt``:
#: at 5e-324 m/s that unit underflowed to 0 (a ``ZeroDivisionError``), and below about 1e-307
#: a step's progress in it overflows. At this speed an 800 s episode covers 0.8 mm.
MIN_SPEED = 1e-6
#: Smallest ``|s_des|`` the isosurface tasks accept. Their rewards measure the surface error in
#: units of ``|s_des|`` (so a field in any units rewards alike); a change of error of 30 in units
#: of 5e-324 overflowed to an infinite reward.
MIN_S_DES = 1e-100


def surface_error_unit(s_des: float) -> float:
    """``|s_des|``, the unit the isosurface tasks' rewards measure the surface error in.

    Its magnitude: the error falls as the cluster nears the surface whatever the sign of its
    value, and an error divided by a negative ``s_des`` had rewarded the cluster for leaving.
    """
    unit = abs(s_des)
    if unit < MIN_S_DES:
        raise ValueError(f"s_des must be at least {MIN_S_DES:g} in magnitude, got {s_des!r}")
    return unit


@dataclass
class Truth:
    """Ground truth for one step, (B, ...): for rewards, termination and ``info`` only."""

    t: np.ndarray  # (B,) s
    cluster: np.ndarray  # (B, 4 n) true cluster pose
    point: np.ndarray  # (B, 3) the cluster point (B or robot 1)
    readings: np.ndarray  # (B, n) noise-free field values at the drones
    gradient: np.ndarray  # (B, 3) true field gradient at the cluster point (zeros if unused)
    inside: np.ndarray  # (B,) cluster point inside the workspace


def _single_plume(field, other: str = "pass source=(x, y, z) to name the source") -> D1Plume:
    """The one D1 plume ``field`` is; ``other`` says what else the task could take."""
    if isinstance(field, D1Plume):
        return field
    if isinstance(field, SumField) and len(field.terms) == 1:
        return _single_plume(field.terms[0], other)
    raise ValueError(
        "this task needs a single D1Plume field (its source or axis defines success); got "
        f"{type(field).__name__}: use a D1 plume, or {other}"
    )


class Task:
    """Base of the tasks: defaults shared by all, overridden per task."""

    name = "task"
    cluster = "tetrahedron"
    default_field = "seek_static"
    #: Cluster variables velocity-controlled in ``action_mode="cluster"`` (eq 8's Q').
    velocity_variables = (0, 1, 2)
    #: Reading normalisation for observations (field units).
    reading_scale = 250.0
    #: Task state names reported in ``info["phase"]``.
    phases = ("seeking", "done")
    #: Whether ``evaluate`` reads ``Truth.gradient`` (it is computed only then, off the hot path).
    uses_true_gradient = False

    def __init__(self, speed: float, rot_speed: float, workspace) -> None:
        self.speed = positive("speed", speed)
        self.rot_speed = positive("rot_speed", rot_speed)
        # Far beyond what the vehicle saturates to (eq 2), but finite through eq 8's J^-1: an
        # absurd scale overflowed there into a non-finite state instead of failing here.
        at_most("speed", self.speed, MAX_SPEED)
        at_most("rot_speed", self.rot_speed, MAX_ROT_SPEED)
        at_least("speed", self.speed, MIN_SPEED, " m/s")
        try:
            ws = real_numbers(workspace)
        except (TypeError, ValueError):
            ws = np.zeros(0)
        if ws.shape != (3, 2) or not np.all(np.isfinite(ws)) or not np.all(ws[:, 1] > ws[:, 0]):
            raise ValueError(
                f"workspace must be ((xmin, xmax), (ymin, ymax), (zmin, zmax)), got {workspace!r}"
            )
        if np.abs(ws).max() > MAX_LENGTH:  # where float64 still resolves a drone's offsets
            raise ValueError(f"workspace's bounds must lie within +-{MAX_LENGTH:g} m, got "
                             f"{workspace!r}")  # fmt: skip
        self.workspace = ws
        #: Workspace centre and half-size (m): observations normalise positions by them.
        self.centre, self.half_size = ws.mean(axis=1), (ws[:, 1] - ws[:, 0]) / 2.0

    # mission parameters exposed in observations: (s_des, n_hat)
    s_des = 0.0
    n_hat = (0.0, 0.0, 0.0)

    def bind(self, field, batch: int) -> None:
        """Attach the field and allocate per-cluster task state."""
        self.field = field
        self.batch = batch

    def start_box(self) -> np.ndarray:
        """Box ``(3, 2)`` from which the cluster point's start is drawn uniformly."""
        raise NotImplementedError

    def _check_surface_reachable(self, s_threshold: float) -> None:
        """Refuse an ``s_des`` no reading of the field comes within ``s_threshold`` of.

        Checked where the field's values have known bounds (:func:`~an_envs.fields.value_bounds`).
        """
        bounds = value_bounds(self.field)
        if bounds is None:
            return
        lo, hi = bounds
        if not (self.s_des - s_threshold < hi and self.s_des + s_threshold > lo):
            raise ValueError(
                f"{self.name}'s s_des {self.s_des:g} is more than its s_threshold "
                f"{s_threshold:g} from every value the field takes, which lie in [{lo:g}, "
                f"{hi:g}] (its D1 plumes' amplitudes p1): no episode could succeed; choose an "
                "s_des inside that range"
            )

    def start_region(self) -> np.ndarray:
        """The box ``(3, 2)`` random starts are drawn from: :meth:`start_box` cut to the workspace.

        A start outside the workspace would end its episode out of bounds on its first step. Every
        task's default workspace holds its start box, which is then the region itself (the same
        draws, bit for bit); a smaller workspace narrows it. ``ValueError`` if the two do not meet.
        """
        box, ws = self.start_box(), self.workspace
        lo, hi = np.maximum(box[:, 0], ws[:, 0]), np.minimum(box[:, 1], ws[:, 1])
        if np.any(lo > hi):
            raise ValueError(
                f"workspace {ws.tolist()} m does not meet {self.name}'s start box "
                f"{box.tolist()} m, so no random start lies inside it: give a start (x, y, z) "
                "inside the workspace, or a workspace that meets the box"
            )
        return np.column_stack([lo, hi])

    def inside(self, point: np.ndarray) -> np.ndarray:
        """``(B,)`` whether each cluster point ``(B, 3)`` lies in the workspace, bounds included."""
        ws = self.workspace
        if point.shape == (1, 3):
            # One cluster (a single env, every step): six float comparisons, the same answer
            # as the five ufunc calls below (NaN compares false in both) at a fifth of the cost.
            (x0, x1), (y0, y1), (z0, z1) = ws.tolist()
            x, y, z = point[0].tolist()
            return np.array([x0 <= x <= x1 and y0 <= y <= y1 and z0 <= z <= z1])
        # The three columns' tests joined one by one: a reduce over an axis of three (or
        # ndarray.all) cost half as much again at B = 1024, for the same booleans.
        m = (point >= ws[:, 0]) & (point <= ws[:, 1])
        return m[..., 0] & m[..., 1] & m[..., 2]

    def sample_start(self, rng: np.random.Generator, count: int) -> tuple[np.ndarray, np.ndarray]:
        """Start positions (count, 3) uniform in :meth:`start_region`; yaws uniform in [-pi, pi)."""
        box = self.start_region()
        pos = rng.uniform(box[:, 0], box[:, 1], size=(count, 3))
        yaw = rng.uniform(-np.pi, np.pi, size=count)
        return pos, yaw

    def reset(self, mask: np.ndarray, truth: Truth) -> None:
        """Start the task's bookkeeping for the clusters in ``mask``."""

    def evaluate(self, truth: Truth, prev: Truth, dt: float) -> Evaluation:
        """``(reward, reward_info, success, phase)`` for one step, each (B,) or dict of (B,)."""
        raise NotImplementedError

    def evaluate_one(self, truth: Truth, prev: Truth, dt: float) -> RowEvaluation:
        """:meth:`evaluate` of a task bound to one cluster, as that row's numbers.

        ``(reward, reward_info, success, phase)``: a float, a dict of NumPy scalars, a bool
        and a NumPy integer, the values and types of the first row of :meth:`evaluate`'s
        arrays (a single env's step takes them so). A task may judge one cluster on floats
        here, with the same bits, and spare the ufunc calls on ``(1,)`` arrays.
        """
        reward, info, success, phase = self.evaluate(truth, prev, dt)
        return float(reward[0]), {k: v[0] for k, v in info.items()}, bool(success[0]), phase[0]


class SourceSeeking(Task):
    """Reach the source maximum: the cluster point within ``arrival_radius`` of it (Sec. IV.D.1)."""

    name = "SourceSeeking"
    default_field = "seek_static"

    def __init__(self, speed=3.0, rot_speed=DEG5,
                 workspace=((-400, 400), (-400, 400), (-100, 700)),
                 arrival_radius=25.0, source=None):  # fmt: skip
        super().__init__(speed, rot_speed, workspace)
        self.arrival_radius = positive("arrival_radius", arrival_radius)
        self.fixed_source = None
        if source is not None:
            try:
                src = real_numbers(source)
            except (TypeError, ValueError):
                src = np.zeros(0)
            if src.shape != (3,) or not np.all(np.isfinite(src)):
                raise ValueError(f"source must be a finite (x, y, z) point, got {source!r}")
            self.fixed_source = src

    def start_box(self) -> np.ndarray:
        return np.array([[-300.0, 300.0], [-300.0, 300.0], [150.0, 450.0]])

    def source(self, t: np.ndarray) -> np.ndarray:
        """Location of the field maximum (B, 3): ``source`` if given, else the D1 axis at z = 0."""
        if self.fixed_source is not None:
            return np.broadcast_to(self.fixed_source, np.shape(t) + (3,))
        xy = _single_plume(self.field).axis(np.zeros_like(t), t)
        return np.concatenate([xy, np.zeros_like(t)[..., None]], axis=-1)

    def _moving_source_one(self, t: float) -> np.ndarray:
        # One cluster's moving source (a single env, every step): the D1 axis at z = 0 on
        # numbers, the arithmetic source() does on (1,) arrays, without its checks and stacking.
        plume = _single_plume(self.field)
        ax, ay = plume._axis_xy(plume._clip_z(0.0), t)
        return np.array([ax, ay, 0.0])

    _last_distance: tuple[Truth, np.ndarray] | None = None

    def distance(self, truth: Truth) -> np.ndarray:
        # Each step's distance is needed again as the next step's previous one: keep the last.
        if self._last_distance is not None and self._last_distance[0] is truth:
            return self._last_distance[1]
        if self._static_source is not None:
            source = self._static_source
        elif truth.t.shape == (1,):
            source = self._moving_source_one(truth.t.item())
        else:
            source = self.source(truth.t)
        d = distance(truth.point, source)
        self._last_distance = (truth, d)
        return d

    def bind(self, field, batch: int) -> None:
        super().bind(field, batch)
        self.hold = np.zeros(batch)
        self._last_distance = None
        self.source(np.zeros(1))  # validates that the field has a source
        # A source that cannot move is located once, not every step.
        static = self.fixed_source is not None or _single_plume(field).source_is_static
        self._static_source = self.source(np.zeros(1))[0].copy() if static else None
        if static:
            # The workspace's nearest point to the source: no episode succeeds if it is too far.
            ws, src = self.workspace, self._static_source
            reach = float(np.linalg.norm(np.clip(src, ws[:, 0], ws[:, 1]) - src))
            if reach >= self.arrival_radius:
                raise ValueError(
                    f"{self.name}'s source {src.tolist()} m lies {reach:.6g} m outside the "
                    f"workspace {ws.tolist()} m, beyond arrival_radius {self.arrival_radius:g} "
                    "m: no episode could succeed; widen the workspace or move the source"
                )

    def reset(self, mask: np.ndarray, truth: Truth) -> None:
        self.hold[mask] = 0.0

    def evaluate(self, truth: Truth, prev: Truth, dt: float) -> Evaluation:
        d_prev, d = self.distance(prev), self.distance(truth)
        progress, success, reward = self._judge(d_prev, d, dt)
        info = {"reward_progress": progress, "distance_to_source": d}
        return reward, info, success, success.astype(int)  # phase 1 on success, else 0

    def evaluate_one(self, truth: Truth, prev: Truth, dt: float) -> RowEvaluation:
        # A single env, every step: the judge on floats, the same bits, without six ufunc calls
        # on (1,) arrays and their rows taken again.
        d_prev, d = self.distance(prev), self.distance(truth)
        progress, success, reward = self._judge(d_prev.item(), d.item(), dt)
        info = {"reward_progress": np.float64(progress), "distance_to_source": d[0]}
        return float(reward), info, bool(success), np.int64(success)  # phase 1 on success

    def _judge(self, d_prev, d, dt):
        # The progress toward the source, success and reward, on numbers or arrays alike.
        progress = (d_prev - d) / (self.speed * dt)
        success = self._success(d < self.arrival_radius, dt)
        return progress, success, progress + SUCCESS_BONUS * success

    def _success(self, arrived, dt):
        return arrived


class MovingSourceSeeking(SourceSeeking):
    """Close on the moving source and stay within ``arrival_radius`` for ``hold_time`` (IV.D.2)."""

    name = "MovingSourceSeeking"
    default_field = "seek_moving"
    phases = ("seeking", "holding", "done")

    def __init__(self, speed=3.0, rot_speed=DEG5,
                 workspace=((-400, 400), (-400, 400), (-100, 700)), arrival_radius=40.0,
                 hold_time=10.0, source=None):  # fmt: skip
        super().__init__(speed, rot_speed, workspace, arrival_radius, source)
        self.hold_time = non_negative("hold_time", hold_time)

    def start_box(self) -> np.ndarray:
        return np.array([[100.0, 300.0], [-200.0, 200.0], [100.0, 300.0]])

    def _success(self, arrived, dt):
        # On a batch's arrays, or on one cluster's bool (evaluate_one): the same sum and test.
        if isinstance(arrived, bool):
            self.hold[0] = hold = self.hold.item() + dt if arrived else 0.0
        else:
            self.hold = hold = np.where(arrived, self.hold + dt, 0.0)
        # Arrived, too: with hold_time 0 the hold of a cluster far off (0) had been enough.
        return arrived & (hold >= self.hold_time - 1e-9)

    def evaluate(self, truth: Truth, prev: Truth, dt: float) -> Evaluation:
        reward, info, success, _ = super().evaluate(truth, prev, dt)
        phase = np.where(success, 2, np.where(self.hold > 0, 1, 0))
        info["time_near_source"] = self.hold.copy()
        return reward, info, success, phase

    def evaluate_one(self, truth: Truth, prev: Truth, dt: float) -> RowEvaluation:
        # A single env, every step: SourceSeeking's judge and the hold on floats.
        reward, info, success, _ = super().evaluate_one(truth, prev, dt)
        hold = self.hold.item()
        info["time_near_source"] = np.float64(hold)
        return reward, info, success, np.int64(2 if success else 1 if hold > 0 else 0)


class IsosurfaceNavigation(Task):
    """Reach the ``s_des`` isosurface and hold it for ``hold_time`` (Secs. V.A-V.B)."""

    name = "IsosurfaceNavigation"
    default_field = "iso_symmetric"
    reading_scale = 30.0
    phases = ("approaching", "on_surface", "done")

    def __init__(self, speed=3.0, rot_speed=DEG5,
                 workspace=((-500, 500), (-500, 500), (-200, 800)), s_des=7.0,
                 n_hat=(0.0, 0.0, 1.0), d_orbit=1.0, K_surf=30.0, s_threshold=0.5,
                 hold_time=60.0):  # fmt: skip
        super().__init__(speed, rot_speed, workspace)
        self.s_des = MappingParams(s_des=s_des).s_des
        self._error_unit = surface_error_unit(self.s_des)
        self.n_hat = tuple(MappingParams(n_hat=n_hat).unit_n)
        self.d_orbit = sign("d_orbit", d_orbit)
        self.K_surf = non_negative("K_surf", K_surf)
        self.s_threshold = positive("s_threshold", s_threshold)
        self.hold_time = non_negative("hold_time", hold_time)

    def start_box(self) -> np.ndarray:
        return np.array([[-450.0, -350.0], [-100.0, 100.0], [100.0, 300.0]])

    def surface_error(self, truth: Truth) -> np.ndarray:
        return np.abs(self.s_des - mean(truth.readings))

    def bind(self, field, batch: int) -> None:
        super().bind(field, batch)
        self._check_surface_reachable(self.s_threshold)
        self.hold = np.zeros(batch)

    def reset(self, mask: np.ndarray, truth: Truth) -> None:
        self.hold[mask] = 0.0

    def evaluate(self, truth: Truth, prev: Truth, dt: float) -> Evaluation:
        e, e_prev = self.surface_error(truth), self.surface_error(prev)
        on = e < self.s_threshold
        self.hold = np.where(on, self.hold + dt, 0.0)
        success = on & (self.hold >= self.hold_time - 1e-9)  # on, too, for hold_time 0
        progress = (e_prev - e) / self._error_unit
        reward = progress + 0.05 * on + SUCCESS_BONUS * success
        info = {"reward_progress": progress, "on_surface": on.astype(float), "surface_error": e}
        return reward, info, success, np.where(success, 2, np.where(on, 1, 0))


class IsosurfaceMapping(Task):
    """Map the isosurface slice by slice until Transition C (Figs. 14-15, eqs 14-22)."""

    name = "IsosurfaceMapping"
    default_field = "iso_symmetric"
    reading_scale = 30.0
    phases = PHASE_NAMES
    uses_true_gradient = True

    def __init__(self, speed=4.0, rot_speed=DEG5,
                 workspace=((-500, 500), (-500, 500), (-200, 800)), s_des=8.0,
                 n_hat=(0.0, 0.0, 1.0), delta_n=-110.0, d_orbit=1.0, K_surf=30.0, K_n=0.05,
                 s_threshold=0.25, n_threshold=10.0, delta_threshold=50.0,
                 rho_threshold=DEG10, gamma_threshold=DEG10):  # fmt: skip
        super().__init__(speed, rot_speed, workspace)
        self.params = MappingParams(
            s_des=s_des, n_hat=n_hat, delta_n=delta_n, s_threshold=s_threshold,
            n_threshold=n_threshold, delta_threshold=delta_threshold,
            rho_threshold=rho_threshold, gamma_threshold=gamma_threshold,
        )  # fmt: skip
        self.s_des = self.params.s_des
        self._error_unit = surface_error_unit(self.s_des)
        self.n_hat = tuple(self.params.unit_n)
        self.d_orbit = sign("d_orbit", d_orbit)
        self.K_surf = non_negative("K_surf", K_surf)
        self.K_n = non_negative("K_n", K_n)

    #: The env judges slices on ground truth with this many times the mission's rho and delta
    #: tolerances: a policy that completes a slice on its own (noisy) measurements and moves on
    #: is a few degrees ahead or behind the truth, and must still be credited.
    JUDGE_TOLERANCE = 2.0

    def bind(self, field, batch: int) -> None:
        super().bind(field, batch)
        p = self.params
        self._check_surface_reachable(p.s_threshold)
        judge = dataclasses.replace(
            p, rho_threshold=self.JUDGE_TOLERANCE * p.rho_threshold,
            delta_threshold=self.JUDGE_TOLERANCE * p.delta_threshold,
        )  # fmt: skip
        self.tracker = MappingTracker(judge, batch)

    def start_box(self) -> np.ndarray:
        # Beside the s = 8 dome near its top (z = 661 m), as Scenario A arrives at 650 m.
        return np.array([[-250.0, -150.0], [-50.0, 50.0], [630.0, 650.0]])

    def reset(self, mask: np.ndarray, truth: Truth) -> None:
        self.tracker.reset(mask)

    def evaluate(self, truth: Truth, prev: Truth, dt: float) -> Evaluation:
        s_cluster = mean(truth.readings)
        events = self.tracker.update(truth.point, s_cluster, truth.gradient)
        err = np.abs(self.s_des - s_cluster)
        success = events["mapping_complete"]
        reward = (
            1.0 * events["slice_completed"] + 0.2 * events["surface_reached"]
            - 0.01 * np.minimum(err / self._error_unit, 10.0) + SUCCESS_BONUS * success
        )  # fmt: skip
        info = {
            "slices_completed": self.tracker.slices.astype(float),
            "n_des": self.tracker.n_des.copy(),
            "surface_error": err,
        }
        return reward, info, success, self.tracker.phase.copy()


class PlumeFollowing(Task):
    """Locate a plume and follow it outward until its prominence falls below ``s_term`` (Sec. VI).

    The env judges on ground truth. The plume is *acquired* when robot 1 straddles it (within
    ``centre_tolerance`` of the true plume axis, measured perpendicular to it) with prominence
    (eq 27) above ``s_prom``. Success comes later, still straddling, once the cluster has moved
    at least ``min_follow`` *outward* along the axis since then (its progress along the axis by
    the ``progress`` rule below, summed over the steps it straddled), with the prominence
    positive but below ``s_term`` (Transition B, eq 36 as read in docs/paper-notes.md). Sweeping
    across the plume, or following it back toward its source, never counts.

    ``progress="potential"`` (default) takes each step's change of a potential, the arc length
    of the axis to the point's altitude plus its offset along the tangent, which credits a
    closed loop nothing and a flight along the axis its length. ``progress="tangent"`` takes
    each step's displacement along the axis tangent at the point's altitude, as this env did
    before 2026-12-25; a bending axis then credits a closed loop inside the straddling tube
    (7.45 m for a 96 m loop round ``plume_1``'s bend, docs/paper-notes.md).
    """

    name = "PlumeFollowing"
    cluster = "prism"
    default_field = "plume_1"
    velocity_variables = (0, 1, 2, 4, 5)  # Q' of Sec. VI.B: X, Y, Z, pitch, yaw
    reading_scale = 300.0
    phases = ("locating", "following", "done")

    def __init__(self, speed=5.0, rot_speed=DEG5,
                 workspace=((-2000, 2000), (-2000, 4000), (-100, 1500)), s_prom=20.0,
                 s_term=2.0, delta_threshold=10.0, psi_threshold=DEG15, K_rot_hold=0.5,
                 centre_tolerance=17.5, min_follow=MIN_FOLLOW, progress="potential"):  # fmt: skip
        super().__init__(speed, rot_speed, workspace)
        self.progress_rule = choice("progress", progress, PROGRESS_RULES)
        self.s_prom = positive("s_prom", s_prom)
        self.s_term = positive("s_term", s_term)
        self.delta_threshold = positive("delta_threshold", delta_threshold)
        self.psi_threshold = positive("psi_threshold", psi_threshold)
        self.K_rot_hold = non_negative("K_rot_hold", K_rot_hold)
        self.centre_tolerance = positive("centre_tolerance", centre_tolerance)
        self.min_follow = non_negative("min_follow", min_follow)

    def bind(self, field, batch: int) -> None:
        super().bind(field, batch)
        line = "an_envs.fields.LinePlume (a straight plume with an end)"
        self.plume = field if isinstance(field, LinePlume) else _single_plume(field, line)
        self.acquired = np.zeros(batch, bool)
        self.progress = np.zeros(batch)  # outward along the axis since acquisition, m
        self._last_offset = None

    def start_box(self) -> np.ndarray:
        return np.array([[-150.0, 150.0], [-150.0, 150.0], [30.0, 90.0]])

    def axis_offset(self, point: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """Distance from the plume axis, its tangent, and the point's offset along the axis.

        The distance is perpendicular to the axis to first order; the offset is from the axis
        point at the point's altitude, along the tangent (the potential progress's). Shapes
        ``(B,)``, ``(B, 3)`` and ``(B,)``. ``point`` is the truth's own finite ``(B, 3)`` array:
        the field's checks are skipped.
        """
        return self.plume._axis_offset(point, t)

    _last_offset: tuple[Truth, bool, tuple] | None = None

    def _truth_offset(self, truth: Truth, one: bool = False) -> tuple:
        # This step's offset is the next step's previous one: keep the last. For evaluate_one
        # it is one cluster's floats (r, tx, ty, tz, along), else arrays (r, tangent, along).
        last = self._last_offset
        if last is None or last[0] is not truth or last[1] is not one:
            if one:
                point, t = truth.point[0].tolist(), truth.t.item()
                offset = tuple(map(float, self.plume._axis_offset_one(point, t)))
            else:
                offset = self.axis_offset(truth.point, truth.t)
            self._last_offset = last = (truth, one, offset)
        return last[2]

    def outward_moves(self, before, after, offset_before, offset_after) -> np.ndarray:
        """Each move's outward progress along the axis ``(K,)``, by the task's ``progress`` rule.

        ``before`` and ``after`` are ``(K, 3)`` points, ``offset_before`` and ``offset_after``
        their :meth:`axis_offset`. The tangent rule takes the move along the tangent at
        ``after``; the potential rule the axis's arc length between the two altitudes plus the
        change of the offset along it.
        """
        if self.progress_rule == "tangent":
            return np.add.reduce((after - before) * offset_after[1], axis=-1)
        arc = self.plume._axis_arc(before[:, 2], after[:, 2])
        return arc + offset_after[2] - offset_before[2]

    def path_moves(self, point: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Each step's outward progress ``(K - 1,)`` along a path, as :meth:`outward_moves`.

        ``point`` is the path's ``(K, 3)`` points, ``t`` their times ``(K,)``.
        """
        offset = self.axis_offset(point, t)
        return self.outward_moves(point[:-1], point[1:], tuple(part[:-1] for part in offset),
                                  tuple(part[1:] for part in offset))  # fmt: skip

    def reset(self, mask: np.ndarray, truth: Truth) -> None:
        self.acquired[mask] = False
        self.progress[mask] = 0.0

    def evaluate(self, truth: Truth, prev: Truth, dt: float) -> Evaluation:
        offset_prev, offset = self._truth_offset(prev), self._truth_offset(truth)
        r = offset[0]
        moved = self.outward_moves(prev.point, truth.point, offset_prev, offset)
        prom = plume_prominence(truth.readings)
        reward, acquired, progress, success = self._judge(
            prom, offset_prev[0], r, moved, self.acquired, self.progress, self.speed * dt
        )
        self.acquired[:], self.progress[:] = acquired, progress
        info = {
            "prominence": prom,
            "distance_to_axis": r,
            "acquired": acquired * 1.0,
            "outward_progress": self.progress.copy(),
        }
        return reward, info, success, acquired * 1 + success  # 0, 1 or 2

    def evaluate_one(self, truth: Truth, prev: Truth, dt: float) -> RowEvaluation:
        # A single env, every step: the judge on floats, the same bits, without some thirty
        # ufunc calls on (1,) arrays.
        offset_prev, offset = self._truth_offset(prev, True), self._truth_offset(truth, True)
        r, tx, ty, tz, along = offset
        (x, y, z), (x0, y0, z0) = truth.point[0].tolist(), prev.point[0].tolist()
        if self.progress_rule == "tangent":
            moved = dot_of((x - x0, y - y0, z - z0), (tx, ty, tz))
        else:
            moved = float(self.plume._axis_arc(z0, z)) + along - offset_prev[4]
        prom = plume_prominence(truth.readings[0].tolist())
        reward, acquired, progress, success = self._judge(
            prom, offset_prev[0], r, moved, bool(self.acquired[0]), self.progress.item(),
            self.speed * dt,
        )  # fmt: skip
        self.acquired[:], self.progress[:] = acquired, progress
        info = {
            "prominence": np.float64(prom),
            "distance_to_axis": np.float64(r),
            "acquired": np.float64(acquired * 1.0),
            "outward_progress": self.progress[0],
        }
        return float(reward), info, bool(success), np.int64(acquired * 1 + success)  # 0, 1 or 2

    def _judge(self, prom, r_prev, r, moved, was_acquired, progress, step):
        # Eqs 27 and 36 (as read) for each cluster, on numbers or arrays alike: acquisition
        # (straddling with prominence above s_prom), the outward progress it counts, success and
        # the reward.
        centred = r < self.centre_tolerance
        acquired = was_acquired | ((prom > self.s_prom) & centred)
        newly = acquired != was_acquired
        straddling = centred & (prom > 0)
        counted = acquired & straddling  # progress is 0 until acquired: only acquired rows count
        progress = _where(counted, progress + moved, progress)
        success = counted & (prom < self.s_term) & (progress >= self.min_follow)
        follow = _where(straddling, moved / step, -0.1)
        reward = (_where(acquired, follow, (r_prev - r) / step) + 2.0 * newly
                  + SUCCESS_BONUS * success)  # fmt: skip
        return reward, acquired, progress, success


def _where(cond, a, b):
    """``np.where``; for one cluster's bool, the branch it picks."""
    if isinstance(cond, bool | np.bool_):
        return a if cond else b
    return np.where(cond, a, b)


TASKS = {
    cls.name: cls
    for cls in (
        SourceSeeking,
        MovingSourceSeeking,
        IsosurfaceNavigation,
        IsosurfaceMapping,
        PlumeFollowing,
    )  # fmt: skip
}
