"""Single-cluster Gymnasium environments: the task engine with a batch of one."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from .._validation import all_finite, as_numbers, reset_options
from ..dynamics import clip_unit
from .engine import Observation, TaskEngine
from .spaces import action_space, observation_space
from .viewer import Renderer

_COMMON_ARGS = """
    Arguments (all optional keyword arguments; an unknown one raises ``TypeError`` naming it):

    | argument | default | meaning |
    |---|---|---|
    | ``field`` | {field!r} | a paper field name (``an_envs.fields.PAPER_FIELD_NAMES``), a field object or a callable ``f(pos, t)`` |
    | ``start`` | None | cluster start: ``(x, y, z)``, ``(x, y, z, yaw)`` or a full cluster pose, its cluster point inside the workspace; None samples from the generator below. ``reset(options={{"start": ...}})`` overrides it for one episode. The native vector env also takes one row per cluster, ``(N, 3)``, ``(N, 4)`` or ``(N, 4 n)`` |
    | ``wind`` | ``"von_karman"`` | a ``WindConfig``, a dict of its fields, ``"von_karman"``, ``"dryden"``, ``"off"`` |
    | ``noise`` | ``"paper"`` | a ``SensorConfig``, a dict of its fields, ``"paper"`` (1.8 m GPS, field's scalar sigma) or ``"off"`` |
    | ``dt`` | 0.1 | control period (s), at most 10 and a whole fraction of the sensor period; one at which the drones' velocity loop would be unstable is refused (above 0.267 s with the paper's controller and gains, 1.03 s with ``mode="velocity_tracking"``). ``gym.make``'s time limit counts steps (``an_envs.envs.MAX_EPISODE_STEPS``, set for 0.1 s): with another ``dt`` give ``max_episode_steps`` or ``max_time`` for the same duration |
    | ``substeps`` | 2 | physics substeps per control period, 1 to 1000 |
    | ``max_time`` | None | if set, the env truncates at this sim time itself (``gym.make`` adds ``TimeLimit``) |
    | ``shape`` | Table {table} | formation shape overrides, by variable name |
    | ``speed`` | {speed} | max translational speed ``S`` (m/s) an action of 1 commands, from 1e-6 to 1000 |
    | ``rot_speed`` | 5 deg/s | max rotational speed ``R`` (rad/s) |
    | ``workspace`` | see Starting State | ``((xmin, xmax), (ymin, ymax), (zmin, zmax))`` in m, within +-1e12; random starts are drawn from the part of the start box inside it (a workspace that misses the box needs a ``start``) |
    | ``action_mode`` | ``"cluster"`` | ``"cluster"``, ``"cluster_full"`` or ``"robot"`` (Action Space) |
    | ``obs_mode`` | ``"flat"`` | ``"flat"`` (Box) or ``"dict"`` (Dict of the parts below) |
    | ``controller``, ``vehicle`` | paper | ``ControllerConfig``, ``VehicleParams`` (or a dict of its fields) of the core |
    | ``reading_scale`` | field peak | readings are divided by this (at least 1e-100) in observations; for a paper field its plumes' amplitudes p1 at t = 0, summed (the task's own for any other field) |
    | ``field_sampler`` | None | a callable ``rng -> field`` drawn at every reset, from the env's generator (domain randomisation; single env only) |
    | ``backend`` | ``"numpy"`` | ``"numba"`` runs the control period and the field values compiled (the ``fast`` extra); same definitions, tested equal |
    | ``render_mode`` | None | ``"rgb_array"`` or ``"human"`` |
{task_args}
    Action Space:
        ``Box(-1, 1, (A,), float32)``; values outside [-1, 1] are clipped, NaN or inf raise
        ``ValueError`` naming the index. Scaled by ``speed`` (translation), ``rot_speed``
        (rotation) and 2 m/s (shape lengths):

        * ``"cluster"`` (default): {cluster_action}; eq 8 holds every other cluster variable at
          its start value.
        * ``"cluster_full"``: every cluster-space velocity (``4 n`` entries, in the order of
          ``env.unwrapped.engine.kin.names``), all velocity-controlled.
        * ``"robot"``: each drone's (vx, vy, vz, yaw rate), bypassing the cluster controller.

        In the paper's command chain (eq 8 into eq 2) a velocity-controlled variable settles at
        ``Ku Kp / (Ku Kp + Kv)`` of its command, 84 % horizontally; climb is capped at 0.88 m/s.

    Observation Space:
        ``Box(-100, 100, (O,), float32)`` built from measurements only (noisy GPS, readings,
        onboard velocity), never ground truth. For the default {cluster} ({n} drones, action size
        {a}):

{table_md}

    Rewards:
{rewards}
        Leaving the workspace costs -10 and terminates. Every term is in ``info``.

    Starting State:
{start_doc}

    Episode End:
        ``terminated`` on success (``info["is_success"]``) or when the cluster point leaves the
        workspace; ``truncated`` only by time (``TimeLimit`` from ``gym.make``, or ``max_time``).

    info:
        ``is_success``, ``out_of_bounds``, ``sim_time``, ``phase`` (task state index),
        ``true_cluster`` (true cluster pose), ``true_readings`` (noise-free field at the drones),
        and the task's reward terms and state.

    Version History:
        * v0: initial release.
"""


def _doc(summary: str, engine: TaskEngine, **parts) -> str:
    from .spaces import observation_table

    table = "\n".join("        " + line for line in observation_table(engine).splitlines())
    return (
        summary
        + "\n"
        + _COMMON_ARGS.format(
            field=engine.task.default_field,
            table="X" if engine.kin.n_robots == 9 else "V",
            speed=engine.task.speed,
            cluster=engine.task.cluster,
            n=engine.kin.n_robots,
            a=engine.action_dim,
            table_md=table,
            **parts,
        )
    )


class ClusterEnv(gym.Env):
    """A single cluster flying one of the paper's tasks (see the task classes for each)."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}
    task_name = "SourceSeeking"

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.engine = TaskEngine(kwargs.pop("task", self.task_name), 1, **kwargs)
        self.observation_space = observation_space(self.engine)
        self.action_space = action_space(self.engine)
        self._ready = False
        self._renderer = Renderer(self.engine, render_mode)

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        # Parsed before the reseed: a rejected reset keeps the generator.
        start = self.engine.parse_start(reset_options(options, ("start",))["start"])
        super().reset(seed=seed)
        obs = self.engine.reset(self.np_random, start=start, start_checked=True)
        self._ready = True
        self._renderer.on_reset(self.engine)
        return _first(obs), _first(self.engine.reset_info())

    def step(self, action: np.ndarray) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        if not self._ready:
            raise gym.error.ResetNeeded("call reset() before step()")
        step = self.engine.step_one(_unit_action(action, self.action_space.shape))
        self._renderer.on_step(self.engine)
        return step

    def render(self) -> np.ndarray | None:
        return self._renderer.render()

    def close(self) -> None:
        self._renderer.close()


def _unit_action(action, shape: tuple[int, ...]) -> np.ndarray:
    """``action`` as float64 clipped to ``[-1, 1]``; ``ValueError`` naming a bad one.

    A float array of the right shape with a finite sum (the action every policy sends) is
    checked and clipped on Python floats: the same values as the general path's float64 array
    and two ufuncs, without their per-call cost, which on a single env's few numbers is most of
    the check's.
    """
    if type(action) is np.ndarray and action.dtype.char in "fd" and action.shape == shape:
        values = action.tolist()
        if math.isfinite(sum(values)):
            return np.array([min(max(v, -1.0), 1.0) for v in values])
    a = as_numbers("action", action)
    if a.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {a.shape}")
    bad = () if all_finite(a) else np.flatnonzero(~np.isfinite(a))
    if len(bad):
        raise ValueError(f"action has a non-finite entry {a[bad[0]].item()!r} at index {bad[0]}")
    return clip_unit(a)


def _first(x):
    if isinstance(x, dict):
        return {k: v[0] if isinstance(v, np.ndarray) else _first(v) for k, v in x.items()}
    return np.asarray(x)[0]


def _task_class(name: str, summary: str, **doc_parts) -> type[ClusterEnv]:
    cls = type(f"{name}Env", (ClusterEnv,), {"task_name": name, "__module__": __name__})
    cls.__doc__ = _doc(summary, TaskEngine(name, 1), **doc_parts)
    return cls


SourceSeekingEnv = _task_class(
    "SourceSeeking",
    """Description:
        A 4-drone tetrahedron (Table V) seeks the maximum of a static plume (``seek_static``,
        Sec. IV.D.1) in an 800 m workspace at 3 m/s.""",
    task_args="    | ``arrival_radius`` | 25.0 | success radius (m) around the source maximum |\n"
    "    | ``source`` | None | the maximum's (x, y, z) for fields that are not one D1 plume; a "
    "static source must lie within ``arrival_radius`` of the workspace |\n",
    cluster_action="the cluster point's velocity (X_B, Y_B, Z_B), 3 entries",
    rewards="        Progress: the decrease of the true distance from B to the source per step, over "
    "``speed * dt`` (1 per step at ``speed`` straight at it; a full command flies at 84% of it "
    "in the paper's command chain, docs/paper-notes.md); +10 on success.",
    start_doc="        B uniform in x, y in [-300, 300], z in [150, 450] m; cluster yaw uniform; "
    "Table V shape, level. Workspace x, y in [-400, 400], z in [-100, 700]. The source maximum is "
    "the plume axis at z = 0.",
)

MovingSourceSeekingEnv = _task_class(
    "MovingSourceSeeking",
    """Description:
        The tetrahedron chases a source moving at about 74 % of its 3 m/s speed in a field that
        grows with time (``seek_moving``, Sec. IV.D.2).""",
    task_args="    | ``arrival_radius`` | 40.0 | radius (m) around the moving source |\n"
    "    | ``hold_time`` | 10.0 | time (s) to stay within it for success (0: on arrival) |\n"
    "    | ``source`` | None | a fixed (x, y, z) to seek instead, for fields that are not one D1 "
    "plume |\n",
    cluster_action="the cluster point's velocity (X_B, Y_B, Z_B), 3 entries",
    rewards="        Progress toward the moving source, as in SourceSeeking; +10 on success.",
    start_doc="        B uniform in x in [100, 300], y in [-200, 200], z in [100, 300] m (the source "
    "starts at (-375, 0, 0) and leaves the workspace through x = 400 m at about 620 s); yaw "
    "uniform. Workspace as SourceSeeking.",
)

IsosurfaceNavigationEnv = _task_class(
    "IsosurfaceNavigation",
    """Description:
        The tetrahedron reaches the s_des = 7 isosurface of ``iso_symmetric`` and holds it
        while orbiting n_hat (Secs. V.A-V.B).""",
    task_args="    | ``s_des``, ``n_hat`` | 7.0, (0, 0, 1) | isosurface value (within ``s_threshold`` of "
    "the field's range, where its D1 amplitudes bound it; ``|s_des|`` at least 1e-100), "
    "reference vector |\n"
    "    | ``d_orbit``, ``K_surf`` | 1, 30.0 | eq 12 parameters (for scripted policies) |\n"
    "    | ``s_threshold`` | 0.5 | on-surface tolerance on the mean true reading |\n"
    "    | ``hold_time`` | 60.0 | time (s) on the surface without a break, for success (0: on "
    "arrival) |\n",
    cluster_action="the cluster point's velocity (X_B, Y_B, Z_B), 3 entries",
    rewards="        Decrease of the true surface error |s_des - mean reading| over |s_des|, +0.05 per "
    "step on the surface, +10 on success.",
    start_doc="        B uniform in x in [-450, -350], y in [-100, 100], z in [100, 300] m, outside "
    "the surface; yaw uniform. Workspace x, y in [-500, 500], z in [-200, 800].",
)

IsosurfaceMappingEnv = _task_class(
    "IsosurfaceMapping",
    """Description:
        The tetrahedron maps the isosurface slice by slice with the Fig. 15 mission (eqs 14-22),
        Table VI parameters by default; success is Transition C (eq 22).""",
    task_args="    | ``s_des``, ``n_hat``, ``delta_n`` | 8.0, (0, 0, 1), -110 | Table VI (``s_des`` "
    "within ``s_threshold`` of the field's range and at least 1e-100 in magnitude, as "
    "IsosurfaceNavigation's) |\n"
    "    | ``s_threshold``, ``n_threshold`` | 0.25, 10 | eqs 17, 18 |\n"
    "    | ``delta_threshold``, ``rho_threshold`` | 50 m, 10 deg | eqs 19, 20 |\n"
    "    | ``gamma_threshold`` | 10 deg | eq 22 |\n"
    "    | ``d_orbit``, ``K_surf``, ``K_n`` | 1, 30.0, 0.05 | eq 14 (for scripted policies) |\n",
    cluster_action="the cluster point's velocity (X_B, Y_B, Z_B), 3 entries",
    rewards="        +1 per completed slice (Transition B, judged on ground truth by "
    "``an_envs.missions.MappingTracker`` with twice the mission's ``delta_threshold`` and "
    "``rho_threshold``, so that a slice a policy completes on its noisy measurements, a few "
    "degrees off the truth, is credited), +0.2 on reaching the surface, -0.01 x surface error "
    "over |s_des| per step (that ratio capped at 10), +10 on Transition C. ``info`` carries "
    "``slices_completed`` and ``n_des``.",
    start_doc="        B uniform in x in [-250, -150], y in [-50, 50], z in [630, 650] m, beside the "
    "s = 8 dome near its top (Scenario A arrives at 650 m); speed 4 m/s. Workspace x, y in "
    "[-500, 500], z in [-200, 800].",
)

PlumeFollowingEnv = _task_class(
    "PlumeFollowing",
    """Description:
        A 9-drone prism (Table X) locates the plume ``plume_1`` and follows it outward, away from
        its source, at 5 m/s and 5 deg/s (Sec. VI, Table XI).""",
    task_args="    | ``s_prom``, ``s_term`` | 20, 2 | prominence thresholds, start and end (eqs 27, 36) |\n"
    "    | ``delta_threshold``, ``psi_threshold`` | 10, 15 deg | eqs 29, 30 |\n"
    "    | ``K_rot_hold`` | 0.5 | eq 28 gain (for scripted policies) |\n"
    "    | ``centre_tolerance``, ``min_follow`` | 17.5, 50 m | success: robot 1 this near the "
    "true axis, after moving this far outward along it since acquisition |\n"
    '    | ``progress`` | ``"potential"`` | how a step\'s outward move is measured: the change of '
    'the arc length along the axis, which credits a closed loop nothing, or ``"tangent"``, '
    "along the axis's tangent at the point's altitude, which credits a loop round a bend a "
    "little |\n",
    cluster_action="the cluster's velocity (X_C, Y_C, Z_C) and its pitch and yaw rates, 5 entries "
    "(Q' of Sec. VI.B)",
    rewards="        Before the plume is acquired (robot 1 within ``centre_tolerance`` of the "
    "true axis with prominence > s_prom, eq 27): decrease of robot 1's distance to the axis "
    "(``info['distance_to_axis']``, perpendicular to it) over ``speed * dt``. After: the "
    "cluster point's outward progress along the axis (by ``progress``) over ``speed * dt`` while "
    "robot 1 straddles the plume (within ``centre_tolerance``, prominence positive), -0.1 per "
    "step while it does not; +2 on acquisition, +10 on success.",
    start_doc="        Robot 1 uniform in x, y in [-150, 150], z in [30, 90] m; yaw uniform; Table X "
    "shape. Workspace x in [-2000, 2000], y in [-2000, 4000], z in [-100, 1500].",
)
