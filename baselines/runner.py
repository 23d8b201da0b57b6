"""Fly a scenario with a policy, record its trajectory, compute its metrics, draw its figures."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import TYPE_CHECKING

import gymnasium as gym
import numpy as np

import an_envs  # noqa: F401  (registers the ids)
from an_envs._validation import non_negative, options, seed_number
from an_envs.envs.field_context import draw_field_context, set_box, view_box
from an_envs.envs.tasks import SourceSeeking
from an_envs.missions import LOCATE
from an_envs.scenarios import Scenario, as_scenario

from . import MappingState, PlumeState, for_env
from .policies import ScriptedPolicy

if TYPE_CHECKING:  # matplotlib is the plot extra, imported where a figure is drawn
    from matplotlib.figure import Figure


def make_env(scenario: Scenario | str, render_mode=None, **overrides) -> gym.Env:
    """The scenario's env, with its duration as the time limit; ``overrides`` replace env kwargs.

    ``scenario`` is a :class:`Scenario`, or what :func:`~an_envs.scenarios.load_scenario` takes
    (a shipped name or a TOML file's path), as it is for every function here that flies one.
    """
    scenario = as_scenario(scenario)
    return gym.make(scenario.env_id, max_episode_steps=scenario.max_episode_steps,
                    render_mode=render_mode, **{**scenario.env_kwargs, **overrides})  # fmt: skip


def scripted_policy(
    scenario: Scenario | str, env, policy_kwargs: dict | None = None
) -> ScriptedPolicy:
    """The scripted policy for ``env`` with the scenario's ``[policy]`` options, then the caller's.

    Everything that flies a scenario's scripted mission builds it here, so that a file's
    options (``descent = "trend"`` in ``plume-1-3-trend``) are never silently dropped.
    """
    return for_env(env, policy_kwargs=policy_options(scenario, policy_kwargs))


def policy_options(scenario: Scenario | str, policy_kwargs: dict | None = None) -> dict:
    """The scripted policy's options for ``scenario``: its ``[policy]`` table, then the caller's."""
    given = options("policy_kwargs", policy_kwargs, "policy options")
    return {**as_scenario(scenario).policy, **given}


def fly(scenario: Scenario | str, policy: str = "scripted", seed: int | None = None,
        hold_after_end: float | None = None, policy_kwargs: dict | None = None,
        **overrides) -> tuple[dict, dict[str, np.ndarray]]:  # fmt: skip
    """Run one episode; returns ``(metrics, trajectory)``. ``overrides`` replace env kwargs.

    ``policy`` is ``"scripted"`` (the paper's state machine, :func:`baselines.for_env`),
    ``"random"`` (the env's seeded action space) or the run folder of a cluster-level
    ``an-envs train`` run on the scenario's task (the ``rl`` extra; its training env kwargs
    apply under the scenario's). ``policy_kwargs`` are the scripted policy's own options
    (:func:`baselines.for_env`, e.g. ``{"descent": "trend"}``), over the scenario's
    ``[policy]`` table; ``metrics["policy_kwargs"]`` records what the scripted policy flew with.

    The episode runs until the env ends it or the scenario's duration is up. With
    ``hold_after_end`` (seconds) it also ends once the scripted mission has been in its end
    state (:data:`MISSION_END`: Transition B of Fig. 23, C of Fig. 15) for that long: after
    the end the policy only holds its position.
    """
    scenario = as_scenario(scenario)
    seed = scenario.seed if seed is None else seed_number("seed", seed)
    if hold_after_end is not None:  # None: fly the scenario's whole duration
        hold_after_end = non_negative("hold_after_end", hold_after_end)
    if policy_kwargs is not None and policy != "scripted":
        raise ValueError(f"policy_kwargs are the scripted policy's options; {policy!r} takes none")
    learned = None if policy in ("scripted", "random") else _learned_policy(policy, scenario)
    if learned is not None:  # the scenario's kwargs over the training ones, the caller's over both
        trained = learned.config.get("env_kwargs", {})
        overrides = {**{k: v for k, v in trained.items() if k not in scenario.env_kwargs},
                     **overrides}  # fmt: skip
    env = make_env(scenario, **overrides)
    engine = env.unwrapped.engine
    obs, info = env.reset(seed=seed)
    flown_options = policy_options(scenario, policy_kwargs) if policy == "scripted" else {}
    if policy == "scripted":
        agent = scripted_policy(scenario, env, policy_kwargs)
    elif policy == "random":
        agent = None
        env.action_space.seed(seed)
    else:
        agent = learned
    rec = {k: [] for k in ("t", "true_pos", "meas_pos", "readings", "true_readings", "action",
                           "lengths", "state", "gradient", "velocity", "point", "n_des",
                           "slices", "phase")}  # fmt: skip
    # Mapping slices as the mission's own state machine saw them: the scripted policy's tracker
    # (on measured data) when it has one, else the env's judge (on ground truth). A policy
    # allocates its tracker on its first predict, so it is looked up after that.
    tracker = None
    yaw, vel, yaw_rate = [], [], []  # with true_pos: the true R and R_dot of every step
    end_state = MISSION_END.get(scenario.task)
    # As an int: NumPy compares its integers with an IntEnum member 50 times slower.
    end_state = None if end_state is None else int(end_state)
    ended_at = None  # the sim time the mission reached its end state
    tic = time.perf_counter()
    terminated = truncated = False
    while not (terminated or truncated):
        if agent is None:
            action = env.action_space.sample()
        else:
            action, _ = agent.predict(obs)
            if tracker is None:
                tracker = getattr(agent, "tracker", None)
        obs, _, terminated, truncated, info = env.step(action)
        state, meas = engine.sim.state, engine.sim.measurement
        rec["t"].append(float(info["sim_time"]))
        rec["true_pos"].append(state.pos[0].copy())
        rec["meas_pos"].append(meas.pos[0].copy())
        rec["readings"].append(meas.reading[0].copy())
        rec["true_readings"].append(np.asarray(info["true_readings"]).copy())
        rec["action"].append(np.asarray(action, float).copy())
        rec["lengths"].append(np.asarray(info["true_cluster"])[engine.kin.length_index])
        machine = getattr(agent, "machine", None)
        state_now = int(machine.state[0]) if machine is not None else 0
        rec["state"].append(state_now)
        if hold_after_end is not None and machine is not None and end_state is not None:
            now = rec["t"][-1]
            if ended_at is None and state_now == end_state:
                ended_at = now
            truncated |= ended_at is not None and now - ended_at >= hold_after_end - 1e-9
        # The eq 9 estimate the observation carries, in field units per metre (a cached array:
        # building every observation part for it cost as much as a tenth of the step).
        grad = engine.measured_gradient[0]
        rec["gradient"].append(grad * engine.reading_scale / engine.length_scale)
        # The true R and R_dot, per drone; the cluster point's velocity is computed from them in
        # one batched call after the flight, with the same bits as a call per step.
        yaw.append(state.yaw[0].copy())
        vel.append(state.vel[0].copy())
        yaw_rate.append(state.yaw_rate[0].copy())
        rec["point"].append(engine.truth.point[0].copy())
        if tracker is not None:
            rec["n_des"].append(float(tracker.n_des[0]))
            rec["slices"].append(float(tracker.slices[0]))
            rec["phase"].append(int(tracker.phase[0]))
        else:
            rec["n_des"].append(float(info.get("n_des", np.nan)))
            rec["slices"].append(float(info.get("slices_completed", 0.0)))
            rec["phase"].append(int(info["phase"]))
    steps = len(rec["t"])
    R = np.concatenate([np.array(rec["true_pos"]), np.array(yaw)[..., None]], axis=-1)
    R_dot = np.concatenate([np.array(vel), np.array(yaw_rate)[..., None]], axis=-1)
    rec["velocity"] = engine.kin.point_velocity(R.reshape(steps, -1), R_dot.reshape(steps, -1))
    wall = time.perf_counter() - tic
    traj = {k: np.asarray(v) for k, v in rec.items()}
    metrics = _metrics(scenario, engine, seed, info, traj, wall, terminated, agent)
    metrics["policy"] = str(policy)  # "scripted", "random" or the learned run's folder
    metrics["policy_kwargs"] = flown_options
    return metrics, traj


def _learned_policy(path, scenario: Scenario):
    """The cluster-level learned policy in run folder ``path``, trained on the scenario's task."""
    import importlib.util

    if importlib.util.find_spec("stable_baselines3") is None:
        raise ValueError(
            f"policy must be 'scripted', 'random' or a run folder of an-envs train (the rl "
            f"extra: pip install 'an-envs[rl]'), got {path!r}"
        )
    from policies.evaluate import LearnedPolicy

    learned = LearnedPolicy(path)
    if learned.per_drone:
        raise ValueError(f"{path} is a per-drone policy, which flies the PettingZoo env: "
                         f"evaluate it with an-envs evaluate")  # fmt: skip
    if learned.task != scenario.task:
        raise ValueError(f"{path} was trained on {learned.task}, but scenario "
                         f"{scenario.name!r} is a {scenario.task} mission")  # fmt: skip
    return learned


def _angle(a, b):
    na, nb = np.linalg.norm(a, axis=-1), np.linalg.norm(b, axis=-1)
    ok = (na > 1e-9) & (nb > 1e-9)
    cos = np.sum(a * b, axis=-1) / np.where(ok, na * nb, 1.0)
    return np.where(ok, np.arccos(np.clip(cos, -1.0, 1.0)), np.nan)


def _metrics(scenario, engine, seed, info, traj, wall, terminated, agent) -> dict:
    task = engine.task
    setpoints = engine.targets[0, engine.kin.length_index]
    rms = formation_rms(scenario.task, traj["lengths"], setpoints, traj["state"])
    out = {
        "scenario": scenario.name,
        "task": scenario.task,
        "seed": seed,
        "success": bool(info["is_success"]),
        "sim_time_s": float(info["sim_time"]),
        "wall_time_s": wall,
        "formation_rms_m": {n: float(v) for n, v in zip(engine.kin.length_names, rms)},
    }
    t = traj["t"]
    success_t = float(t[-1]) if info["is_success"] else None
    if scenario.task in ("SourceSeeking", "MovingSourceSeeking"):
        arrived = len(t) if success_t is None else len(t) - 1
        err = _angle(traj["velocity"][:arrived], traj["gradient"][:arrived])
        out["time_to_source_s"] = success_t
        out["final_distance_m"] = float(info["distance_to_source"])
        out["heading_error_rms_rad"] = float(np.sqrt(np.nanmean(err**2))) if arrived else None
    elif scenario.task == "IsosurfaceNavigation":
        error = np.abs(traj["true_readings"].mean(axis=1) - task.s_des)
        on = np.flatnonzero(error < task.s_threshold)
        out["time_to_surface_s"] = float(t[on[0]]) if on.size else None
        out["surface_error_rms"] = float(np.sqrt(np.mean(error[on[0] :] ** 2))) if on.size else None
    elif scenario.task == "IsosurfaceMapping":
        error = np.abs(traj["true_readings"].mean(axis=1) - task.s_des)
        m = in_mission(scenario.task, traj["state"])  # up to Transition C, where the last ends
        slices = slice_segments(t[m], traj["phase"][m], traj["n_des"][m], traj["slices"][m],
                                error[m])  # fmt: skip
        out["slices"] = slices
        log = getattr(getattr(agent, "machine", None), "log", [])
        by_c = [r.t for r in log if r.cause.startswith("C:")]
        out["terminated_by"] = ("C" if by_c or info["is_success"] else
                                "out_of_bounds" if info["out_of_bounds"] else "time")  # fmt: skip
        out["time_mapping_complete_s"] = by_c[0] if by_c else success_t
    elif scenario.task == "PlumeFollowing":
        log = getattr(getattr(agent, "machine", None), "log", [])  # none but the scripted's
        out["transitions"] = [{"t": r.t, "from": r.source, "to": r.target} for r in log]
        acquired = [r.t for r in log if r.target == "FOLLOW_OUTWARD" and r.source == "LOCATE_PLUME"]
        ended = [r.t for r in log if r.target == "DONE"]
        out["time_plume_acquired_s"] = acquired[0] if acquired else None
        out["time_plume_end_s"] = ended[0] if ended else None
        out["reacquisitions"] = sum(1 for r in log if r.target == "REACQUIRE")
        # The env's own judge, on ground truth: eq 36 as read, after min_follow outward.
        out["time_success_s"] = success_t
        out["outward_progress_m"] = float(info["outward_progress"])
        # Fig. 23's State 2 is the scripted machine's: a policy without one has no such state.
        scripted = getattr(agent, "machine", None) is not None
        out["outward_following_m"] = following_progress(task, traj) if scripted else None
        err, state = traj["lengths"] - setpoints, traj["state"]
        out["formation_rms_by_state_m"] = {  # the mean over the lengths, per Fig. 23 state
            PlumeState(k).name: float(_rms(err[state == k]).mean())
            for k in np.unique(state) if k in {int(v) for v in PlumeState}
        }  # fmt: skip
    return out


def _rms(errors: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(errors**2, axis=0))


#: The state each mission ends in: what follows it is a hold, not navigation.
MISSION_END = {"PlumeFollowing": PlumeState.DONE, "IsosurfaceMapping": MappingState.DONE}


def in_mission(task: str, state: np.ndarray) -> np.ndarray:
    """The steps (a boolean mask) before the mission's end state: all, if it never ends.

    A plume mission ends at Transition B (Fig. 23) and a mapping one at Transition C (Fig. 15);
    the policy then holds its position, which is not part of the navigation the paper reports.
    """
    state = np.asarray(state)
    steps = state != MISSION_END[task] if task in MISSION_END else np.ones(len(state), bool)
    return steps if steps.any() else np.ones(len(state), bool)


def formation_rms(task: str, lengths: np.ndarray, setpoints: np.ndarray,
                  state: np.ndarray) -> np.ndarray:  # fmt: skip
    """RMS of each formation length's error over the mission (:func:`in_mission`), ``(n,)``."""
    return _rms(lengths[in_mission(task, state)] - setpoints)


def outward_by_state(task, traj: dict[str, np.ndarray]) -> dict[PlumeState, float]:
    """How far the cluster point moved outward along the true plume axis, per state.

    ``task`` is the env's bound ``PlumeFollowing``: each step counts as its judge counts it
    (``PlumeFollowing.path_moves``, by its ``progress`` rule).
    The step to ``point[k]`` was flown in ``state[k]``, chosen before it; negative is toward
    the source. Every Fig. 23 state has an entry, 0 if never flown.
    """
    point, state = traj["point"], traj["state"]
    out = dict.fromkeys(PlumeState, 0.0)
    if len(point) < 2:
        return out
    moved = task.path_moves(point, traj["t"])
    for k in out:
        out[k] = float(np.sum(moved[state[1:] == k]))
    return out


def following_progress(task, traj: dict[str, np.ndarray]) -> float:
    """:func:`outward_by_state` in Fig. 23's State 2, "Follow Plume Outward"."""
    return outward_by_state(task, traj)[PlumeState.FOLLOW_OUTWARD]


def slice_segments(t, phase, n_des, completed, error) -> list[dict]:
    """Mapping slices from the per-step record, from Transition A onward.

    A slice runs while the completed-slice count is constant; each gives its plane
    ``n_des``, whether it was completed, its surface-error RMS and its duration.
    """
    slices = []
    mapping = np.flatnonzero(np.asarray(phase) >= 1)
    if not mapping.size:
        return slices
    start = mapping[0]
    for k in range(start + 1, len(t) + 1):
        if k == len(t) or completed[k] != completed[start]:
            seg = slice(start, k)
            slices.append({
                "n_des": float(n_des[start]),
                "completed": bool(k < len(t)),
                "surface_error_rms": float(np.sqrt(np.mean(error[seg] ** 2))),
                "duration_s": float(t[k - 1] - t[start]),
            })  # fmt: skip
            start = k
    return slices


def write_outputs(out_dir: str | Path, metrics: dict, traj: dict, scenario: Scenario) -> list[Path]:
    """``metrics.json``, ``trajectory.npz`` and the PNG figures; returns the paths written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / "metrics.json", out_dir / "trajectory.npz"]
    paths[0].write_text(json.dumps(metrics, indent=2))
    np.savez_compressed(paths[1], **traj)
    paths += draw_figures(out_dir, traj, scenario)
    return paths


def draw_figures(out_dir: str | Path, traj: dict, scenario: Scenario) -> list[Path]:
    """The 3D path and the time histories the paper shows for this task."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out_dir = Path(out_dir)

    def save(fig, name):
        FigureCanvasAgg(fig)
        path = out_dir / name
        fig.savefig(path, dpi=90)
        return path

    t, paths = traj["t"], []
    paths.append(save(path_figure(traj, scenario), "path3d.png"))

    def history(name, title, ylabel, series):
        fig = Figure(figsize=(7, 3.5))
        ax = fig.add_subplot()
        for label, values in series:
            ax.plot(t, values, lw=0.8, label=label)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        if len(series) > 1 or series[0][0]:
            ax.legend(ncol=min(len(series), 5))
        fig.tight_layout()
        paths.append(save(fig, name))

    history("readings.png", "average sensed scalar value (Figs. 6, 9, 12)", "scalar value",
            [("mean measured reading", traj["readings"].mean(axis=1))])  # fmt: skip
    if scenario.task in ("SourceSeeking", "MovingSourceSeeking", "IsosurfaceNavigation"):
        history("heading_error.png", "cluster velocity vs estimated gradient (Figs. 7, 10, 13)",
                "angle (rad)", [("", _angle(traj["velocity"], traj["gradient"]))])  # fmt: skip
    if scenario.task == "IsosurfaceMapping":
        paths.append(save(mapping_figure(traj, scenario), "mapping.png"))
    if scenario.task == "PlumeFollowing":
        history("back_plane.png", "back-plane readings (Figs. 26, 28)", "reading",
                [(f"s{i + 1}", traj["readings"][:, i]) for i in (0, 1, 3, 5, 7)])  # fmt: skip
    return paths


def mapping_figure(traj: dict, scenario: Scenario) -> Figure:
    """The slice coordinate ``P_B . n_hat`` against ``n_des``, and the mean reading (Figs. 17, 19).

    ``n_des`` is drawn from Transition A on: before it (State 1) the mission has no slice plane,
    and the tracker's placeholder would read as a plane at 0 m.
    """
    from matplotlib.figure import Figure

    t = traj["t"]
    n_hat = np.asarray(scenario.env_kwargs.get("n_hat", (0.0, 0.0, 1.0)), float)
    n_hat /= np.linalg.norm(n_hat)
    fig = Figure(figsize=(7, 5))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(t, traj["point"] @ n_hat, label="P_B . n_hat")
    ax1.plot(t, np.where(traj["phase"] == LOCATE, np.nan, traj["n_des"]), "--", label="n_des")
    ax1.set_ylabel("m")
    ax1.legend()
    ax2.plot(t, traj["readings"].mean(axis=1))
    ax2.set_ylabel("mean reading")
    ax2.set_xlabel("t (s)")
    ax1.set_title("slice coordinate and mean reading (Figs. 17, 19)")
    fig.tight_layout()
    return fig


def path_figure(traj: dict, scenario: Scenario) -> Figure:
    """The 3D flight path: every drone, the cluster point, and the field it steered by.

    The field context (:mod:`an_envs.envs.field_context`) is cut to a cube around the flight
    and, for source seeking, the source.
    """
    from matplotlib.figure import Figure

    t = traj["t"]
    fig = Figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    engine = make_env(scenario).unwrapped.engine  # the scenario's task and field, for context
    c = traj["point"]
    shown = [traj["true_pos"].reshape(-1, 3)]
    if isinstance(engine.task, SourceSeeking):  # the source, where it starts and ends
        shown.append(engine.task.source(np.array([0.0, t[-1]])))
    lo, hi = view_box(np.vstack(shown), 2.0 * engine.length_scale)
    draw_field_context(ax, engine.task, engine.field, lo, hi, 0.0, plane_z=float(c[0, 2]),
                       t_end=float(t[-1]))  # fmt: skip
    for i in range(traj["true_pos"].shape[1]):
        p = traj["true_pos"][:, i]
        ax.plot(p[:, 0], p[:, 1], p[:, 2], lw=0.6, alpha=0.5)
    ax.plot(c[:, 0], c[:, 1], c[:, 2], color="black", lw=1.5, label="cluster point")
    ax.scatter(*c[0], marker="o", s=30, color="black", label="start")
    ax.scatter(*c[-1], marker="s", s=30, color="black", label="end")
    set_box(ax, lo, hi)
    ax.set_title(f"{scenario.name}: flight path")
    ax.legend(fontsize="small")
    return fig
