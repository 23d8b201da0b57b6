"""``an-envs bench``: throughput and memory, measured side by side in one run.

Every figure is the median of ``repeats`` timed blocks after a warmup, and figures that are compared
(SyncVectorEnv against the native vector env, ours against VMAS) are measured interleaved, block by
block, so that a change in machine load shifts both sides alike. Ratios are only ever formed from
figures of the same run.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ._machine import describe, machine

#: Task ids measured as "4 drones" and "9 drones".
TASK_BY_CLUSTER = {"tetrahedron": "SourceSeeking", "prism": "PlumeFollowing"}
N_DRONES = {"tetrahedron": 4, "prism": 9}
TASK_FIELD = {"tetrahedron": "seek_static", "prism": "plume_1"}

#: The issue's targets on a 2-core CPU machine: (key, description, threshold).
TARGETS = (
    ("native_4_b1024", "native vector, 4 drones, B=1024 (cluster-steps/s)", 300_000),
    ("native_9_b1024", "native vector, 9 drones, B=1024 (cluster-steps/s)", 100_000),
    ("vmas_ratio_4", "native 4 drones / VMAS navigation 4 agents, B=1024", 3.0),
    ("vmas_ratio_9", "native 9 drones / VMAS navigation 9 agents, B=1024", 4.0),
    ("gym_make_4", "one env through gym.make, 4 drones (steps/s)", 10_000),
    ("gym_make_9", "one env through gym.make, 9 drones (steps/s)", 6_000),
    ("sync_ratio_1024", "native vector / SyncVectorEnv, N=1024", 20.0),
    ("mission_wall_s", "600 s seek-static mission, scripted (wall s, at most)", 2.0),
    ("rss_growth_mb", "resident memory growth over 1e6 cluster-steps (MB, at most)", 5.0),
)
_AT_MOST = {"mission_wall_s", "rss_growth_mb"}

#: The peers' figures in the issue's table, measured on a machine of this kind (env-steps/s).
ISSUE_PEERS = {
    "vmas_4_b1024": ("VMAS navigation, 4 agents, B=1024", 96_800),
    "vmas_9_b1024": ("VMAS navigation, 9 agents, B=1024", 22_400),
    "mpe2_parallel": ("MPE2 simple_spread, 4 agents, B=1, parallel API", 2_700),
    "mpe2_aec": ("MPE2 simple_spread, 4 agents, B=1, AEC API", 2_700),
}

#: Which absolute target each peer reads: (target key, peer key). A target's value over the
#: peer's in the same run, times the peer's figure in the issue, is the target's value on a
#: machine as fast as the issue's.
READINGS = (
    ("native_4_b1024", "vmas_4_b1024"),
    ("native_9_b1024", "vmas_9_b1024"),
    ("gym_make_4", "mpe2_parallel"),
    ("gym_make_9", "mpe2_parallel"),
    ("gym_make_4", "mpe2_aec"),
    ("gym_make_9", "mpe2_aec"),
)

#: The peers ``--compare`` can run beside ours; each is the module it imports, from the bench extra.
COMPARISONS = ("vmas", "mpe2")


@dataclass
class Settings:
    """What one bench run measures; :func:`settings` gives the full and the quick set."""

    batches: tuple[int, ...]
    vector_sizes: tuple[int, ...]
    block_seconds: float
    repeats: int
    mission_seconds: float
    memory_steps: int
    memory_batch: int
    backend: str = "numpy"
    compare: tuple[str, ...] = ()


def settings(quick: bool, backend: str = "numpy", compare: tuple[str, ...] = ()) -> Settings:
    """The full run (the issue's sizes) or a quick one (small sizes, for tests).

    ``compare`` names the peers to run beside ours (:data:`COMPARISONS`).
    """
    unknown = [c for c in compare if c not in COMPARISONS]
    if unknown:
        raise ValueError(f"compare takes {', '.join(COMPARISONS)}, got {unknown[0]!r}")
    compare = tuple(dict.fromkeys(compare))
    if quick:
        return Settings((1, 64), (8,), 0.05, 3, 20.0, 20_000, 100, backend, compare)
    return Settings((1, 64, 1024, 4096), (64, 1024), 0.5, 5, 600.0, 1_000_000, 1000, backend,
                    compare)  # fmt: skip


# --- timing ------------------------------------------------------------------------------------


def _calls_per_block(step: Callable[[], object], seconds: float) -> int:
    """How many calls of ``step`` fill about ``seconds`` (at least 2), measured after a warmup."""
    for _ in range(3):
        step()
    tic = time.perf_counter()
    n = 0
    while time.perf_counter() - tic < seconds / 4 or n < 2:
        step()
        n += 1
    per_call = (time.perf_counter() - tic) / n
    return max(2, int(seconds / per_call))


def interleaved_rates(cases: dict[str, tuple], seconds: float, repeats: int) -> dict[str, dict]:
    """Median units per second of each case, timed in interleaved blocks.

    ``cases`` maps a name to ``(step, units_per_call)`` or ``(step, units_per_call, prepare)``:
    ``prepare()``, untimed, puts the case back in the state it is measured in before its
    calibration and before each of its blocks (:func:`_native_in_phase`). Returns ``{name:
    {"per_s", "runs"}}``.
    """
    cases = {name: (*case, None) if len(case) == 2 else case for name, case in cases.items()}
    calls = {}
    for name, (step, _, prepare) in cases.items():
        if prepare is not None:
            prepare()
        calls[name] = _calls_per_block(step, seconds)
    runs: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, (step, units, prepare) in cases.items():
            if prepare is not None:
                prepare()
            tic = time.perf_counter()
            for _ in range(calls[name]):
                step()
            runs[name].append(units * calls[name] / (time.perf_counter() - tic))
    return {name: {"per_s": statistics.median(r), "runs": r} for name, r in runs.items()}


def resident_mb() -> float:
    """This process's resident set size in MB (Linux ``/proc``; else the peak from getrusage)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024.0 * 1024.0) if sys.platform == "darwin" else peak / 1024.0


# --- what is measured ----------------------------------------------------------------------------


def _core_step(cluster: str, batch: int, backend: str) -> Callable[[], object]:
    from .sim import ClusterSetpoint, ClusterSim

    sim = ClusterSim(cluster, TASK_FIELD[cluster], batch_size=batch, rng=0, backend=backend)
    C0 = sim.kin.nominal(position=(0.0, 0.0, 60.0))
    sim.reset(sim.kin.inverse(C0))
    velocity = np.zeros(sim.kin.dim)
    velocity[:3] = (2.0, 0.5, 0.0)
    mask = np.zeros(sim.kin.dim, bool)
    mask[:3] = True
    setpoint = ClusterSetpoint(C0, velocity, mask)
    return lambda: sim.step(setpoint)


def _env_action(space) -> np.ndarray:
    # A steady forward command: the cluster flies, as under a policy, without leaving the workspace
    # within a timed block.
    a = np.zeros(space.shape, space.dtype)
    a[..., 0] = 0.3
    return a


def _gym_make_step(cluster: str, backend: str) -> Callable[[], object]:
    import gymnasium as gym

    env = gym.make(f"an_envs/{TASK_BY_CLUSTER[cluster]}-v0", backend=backend)
    env.reset(seed=0)
    action = _env_action(env.action_space)

    def step():
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    return step


def _vector_env(cluster: str, n: int, backend: str, mode: str):
    """``(env, action)``: ``n`` envs through ``make_vec``, reset, and the action to step them with.

    ``mode`` is "vector_entry_point" (the native vector env) or "sync" (a SyncVectorEnv).
    """
    import gymnasium as gym

    env = gym.make_vec(f"an_envs/{TASK_BY_CLUSTER[cluster]}-v0", num_envs=n,
                       vectorization_mode=mode, backend=backend)  # fmt: skip
    env.reset(seed=0)
    return env, _env_action(env.action_space)


def _vector_step(cluster: str, n: int, backend: str, mode: str) -> Callable[[], object]:
    """A step of ``n`` envs through ``make_vec`` (``mode``: "vector_entry_point" or "sync")."""
    env, action = _vector_env(cluster, n, backend, mode)
    return lambda: env.step(action)


def _native_step(cluster: str, n: int, backend: str) -> Callable[[], object]:
    return _vector_step(cluster, n, backend, "vector_entry_point")


#: An :func:`interleaved_rates` case with its preparation: ``(step, units per call, prepare)``.
PreparedCase = tuple[Callable[[], object], int, Callable[[], object]]


def _native_in_phase(cluster: str, n: int, backend: str) -> PreparedCase:
    """An :func:`interleaved_rates` case: ``n`` native clusters stepped with their samples in phase.

    Started together, the clusters take their 1 Hz samples on the same steps only until the first
    of them ends its episode early (out of bounds or at the source, each at a step of its own):
    autoreset then restarts that cluster's sensor clock, and soon some cluster samples on every
    step, which is the out-of-phase case. 1024 tetrahedra flown as the bench flies them end the
    first episode so at step 1178, 64 at step 1358 (``python examples/phase_drift.py``), fewer
    steps than a few blocks take on a fast machine. So the case resets them all (seed 0), untimed,
    before each block.
    """
    env, action = _vector_env(cluster, n, backend, "vector_entry_point")
    return (lambda: env.step(action)), n, (lambda: env.reset(seed=0))


#: Out of phase, the clusters' 1 Hz sensor clocks are spread over this many control steps.
SPREAD_STEPS = 10


def spread_samples(env, action) -> None:
    """Restart a tenth of a native vector env's clusters on each of ten steps of ``action``.

    Then a tenth of them take their 1 Hz sample on every step, as autoreset leaves a batch in
    training; started together, as :func:`_native_in_phase` starts them, they all sample on the
    same steps. Needs at least :data:`SPREAD_STEPS` clusters.
    """
    engine = env.unwrapped.engine
    if engine.num_envs < SPREAD_STEPS:
        raise ValueError(f"spreading the samples needs at least {SPREAD_STEPS} clusters, "
                         f"got {engine.num_envs}")  # fmt: skip
    for k in range(SPREAD_STEPS):
        rows = np.zeros(engine.num_envs, bool)
        rows[k::SPREAD_STEPS] = True
        engine.reset(engine.sim.rng, rows)
        env.step(action)


def _out_of_phase(cluster: str, n: int, backend: str) -> PreparedCase:
    """An :func:`interleaved_rates` case: ``n`` native clusters, a tenth sampling on every step.

    Before each block the clusters are reset (seed 0) and spread again (:func:`spread_samples`),
    untimed, so that every block measures the same mix, as :func:`_native_in_phase` does.
    """
    env, action = _vector_env(cluster, n, backend, "vector_entry_point")

    def prepare():
        env.reset(seed=0)
        spread_samples(env, action)

    return (lambda: env.step(action)), n, prepare


def _pettingzoo_step(cluster: str, backend: str) -> Callable[[], object]:
    from .multiagent import plume_following_v0, source_seeking_v0

    module = source_seeking_v0 if cluster == "tetrahedron" else plume_following_v0
    env = module.parallel_env(backend=backend)
    env.reset(seed=0)
    actions = {a: np.zeros(4, np.float32) for a in env.possible_agents}

    def step():
        env.step(actions)
        if not env.agents:
            env.reset()

    return step


def _vmas_step(n_agents: int, batch: int) -> Callable[[], object]:
    import torch
    import vmas

    env = vmas.make_env(scenario="navigation", num_envs=batch, device="cpu",
                        continuous_actions=True, n_agents=n_agents, seed=0)  # fmt: skip
    env.reset()
    actions = [torch.zeros(batch, 2) for _ in range(n_agents)]
    return lambda: env.step(actions)


def _mpe2_step(api: str) -> Callable[[], int]:
    """One step of MPE2's ``simple_spread`` with 4 agents (the issue's B = 1 peer).

    ``api="parallel"`` steps it as a PettingZoo parallel env, all agents at once, as our
    single env and our parallel env step; ``"aec"`` steps its native AEC env one agent after
    another, four agent steps for one env step, which runs faster. Its defaults otherwise
    (``max_cycles=25``); an ended episode resets, as ours do. The step returns how many agents
    acted: a parallel env past its episode's end would step no one, and raise nothing.
    """
    from mpe2 import simple_spread_v4

    n_agents = 4
    if api == "parallel":
        env = simple_spread_v4.parallel_env(N=n_agents)
        env.reset(seed=0)
        actions = {a: 0 for a in env.possible_agents}  # 0: no action

        def step():
            acted = len(env.agents)
            env.step(actions)
            if not env.agents:
                env.reset()
            return acted

        return step
    env = simple_spread_v4.env(N=n_agents)
    env.reset(seed=0)

    def step():
        for _ in range(n_agents):
            agent = env.agent_selection
            if env.terminations[agent] or env.truncations[agent]:
                env.reset()
            env.step(0)
        return n_agents

    return step


def mission_wall_time(sim_seconds: float, backend: str) -> dict:
    """Wall time to fly ``sim_seconds`` of ``seek-static-1`` with the scripted baseline.

    The env is the scenario's, through ``gym.make``; if an episode ends first (the source is
    reached), the next seed starts and the clock runs on until ``sim_seconds`` are flown.
    """
    from baselines import for_env
    from baselines.runner import make_env

    from .scenarios import load_scenario

    scenario = load_scenario("seek-static-1")
    env = make_env(scenario, backend=backend)
    steps = round(sim_seconds / scenario.dt)
    obs, _ = env.reset(seed=scenario.seed)
    agent = for_env(env)
    episodes = 1
    tic = time.perf_counter()
    for _ in range(steps):
        action, _ = agent.predict(obs)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset(seed=scenario.seed + episodes)
            agent.reset()
            episodes += 1
    wall = time.perf_counter() - tic
    return {"sim_seconds": sim_seconds, "steps": steps, "episodes": episodes, "wall_s": wall,
            "steps_per_s": steps / wall}  # fmt: skip


def memory_growth(cluster_steps: int, batch: int, backend: str) -> dict:
    """Resident memory before and after ``cluster_steps`` in the native vector env (4 drones)."""
    step = _native_step("tetrahedron", batch, backend)
    for _ in range(100):
        step()
    before = resident_mb()
    calls = max(1, cluster_steps // batch)
    for _ in range(calls):
        step()
    after = resident_mb()
    return {"cluster_steps": calls * batch, "batch": batch, "rss_before_mb": before,
            "rss_after_mb": after, "growth_mb": after - before}  # fmt: skip


# --- the run -------------------------------------------------------------------------------------


def run(config: Settings, progress: Callable[[str], None] | None = None) -> dict:
    """Measure everything ``config`` asks for; returns the report (see ``docs/performance.md``)."""
    say = progress or (lambda _msg: None)
    s, backend = config, config.backend
    report: dict = {"machine": machine(), "settings": {
        "batches": list(s.batches), "vector_sizes": list(s.vector_sizes),
        "block_seconds": s.block_seconds, "repeats": s.repeats, "backend": backend,
    }}  # fmt: skip

    # The mission first, in a fresh process as a user flies one: measured after the batched
    # sections (VMAS's torch included), the same code once took 2.23 s against 1.30 s.
    say("600 s mission")
    runs = [mission_wall_time(s.mission_seconds, backend) for _ in range(3)]
    walls = [r["wall_s"] for r in runs]
    report["mission"] = {**runs[0], "wall_s": statistics.median(walls), "runs": walls}

    say("core step")
    report["core"] = []
    for cluster in ("tetrahedron", "prism"):
        cases = {f"{b}": (_core_step(cluster, b, backend), b) for b in s.batches}
        rates = interleaved_rates(cases, s.block_seconds, s.repeats)
        for b in s.batches:
            r = rates[f"{b}"]
            report["core"].append({
                "cluster": cluster, "drones": N_DRONES[cluster], "batch": b,
                "cluster_steps_per_s": r["per_s"],
                "drone_steps_per_s": r["per_s"] * N_DRONES[cluster], "runs": r["runs"],
            })  # fmt: skip

    say("gym.make and PettingZoo")
    report["single_env"] = []
    for cluster in ("tetrahedron", "prism"):
        rates = interleaved_rates({
            "gym.make": (_gym_make_step(cluster, backend), 1),
            "pettingzoo": (_pettingzoo_step(cluster, backend), 1),
        }, s.block_seconds, s.repeats)  # fmt: skip
        for api, r in rates.items():
            report["single_env"].append({
                "api": api, "task": TASK_BY_CLUSTER[cluster], "drones": N_DRONES[cluster],
                "steps_per_s": r["per_s"], "runs": r["runs"],
            })  # fmt: skip

    def pair(cluster, n, base, base_case, other, other_case) -> dict:
        # Two ways of stepping n envs (interleaved_rates cases), interleaved: each one's steps/s,
        # and other over base.
        rates = interleaved_rates({base: base_case, other: other_case}, s.block_seconds,
                                  s.repeats)  # fmt: skip
        a, b = rates[base]["per_s"], rates[other]["per_s"]
        return {"task": TASK_BY_CLUSTER[cluster], "drones": N_DRONES[cluster], "num_envs": n,
                f"{base}_steps_per_s": a, f"{other}_steps_per_s": b, "ratio": b / a}  # fmt: skip

    say("SyncVectorEnv against the native vector env")
    report["vector"] = []
    for cluster in ("tetrahedron", "prism"):
        for n in s.vector_sizes:
            sync = (_vector_step(cluster, n, backend, "sync"), n)
            native = _native_in_phase(cluster, n, backend)
            report["vector"].append(pair(cluster, n, "sync", sync, "native", native))

    say("the native vector env, its clusters sampling in phase and out of phase")
    report["out_of_phase"] = []
    n = max(max(s.vector_sizes), SPREAD_STEPS)
    for cluster in ("tetrahedron", "prism"):
        cases = _native_in_phase(cluster, n, backend), _out_of_phase(cluster, n, backend)
        report["out_of_phase"].append(
            pair(cluster, n, "in_phase", cases[0], "out_of_phase", cases[1])
        )

    report["vmas"] = None
    if "vmas" in s.compare:
        say("VMAS navigation, interleaved with the native vector env")
        report["vmas"] = []
        for cluster, agents in (("tetrahedron", 4), ("prism", 9)):
            for b in s.batches:
                rates = interleaved_rates({
                    "vmas": (_vmas_step(agents, b), b),
                    "native": _native_in_phase(cluster, b, backend),
                }, s.block_seconds, s.repeats)  # fmt: skip
                report["vmas"].append({
                    "agents": agents, "batch": b,
                    "vmas_env_steps_per_s": rates["vmas"]["per_s"],
                    "vmas_agent_steps_per_s": rates["vmas"]["per_s"] * agents,
                    "native_steps_per_s": rates["native"]["per_s"],
                    "ratio": rates["native"]["per_s"] / rates["vmas"]["per_s"],
                })  # fmt: skip

    report["mpe2"] = None
    if "mpe2" in s.compare:
        say("MPE2 simple_spread, interleaved with the single envs")
        report["mpe2"] = []
        cases = {f"mpe2 {api}": (_mpe2_step(api), 1) for api in ("parallel", "aec")}
        for cluster in ("tetrahedron", "prism"):
            cases[f"gym.make {cluster}"] = (_gym_make_step(cluster, backend), 1)
        rates = interleaved_rates(cases, s.block_seconds, s.repeats)
        for api in ("parallel", "aec"):
            peer = rates[f"mpe2 {api}"]["per_s"]
            for cluster in ("tetrahedron", "prism"):
                ours = rates[f"gym.make {cluster}"]["per_s"]
                report["mpe2"].append({
                    "api": api, "agents": 4, "drones": N_DRONES[cluster],
                    "task": TASK_BY_CLUSTER[cluster], "mpe2_steps_per_s": peer,
                    "gym_make_steps_per_s": ours, "ratio": ours / peer,
                })  # fmt: skip

    say("memory")
    report["memory"] = memory_growth(s.memory_steps, s.memory_batch, backend)
    report["targets"] = targets(report)
    report["readings"] = readings(report)
    return report


def targets(report: dict) -> list[dict]:
    """Each issue target with the value this run measured (None where it was not measured)."""
    vec = {(r["drones"], r["num_envs"]): r for r in report["vector"]}
    single = {r["drones"]: r for r in report["single_env"] if r["api"] == "gym.make"}
    vm = {(r["agents"], r["batch"]): r for r in report["vmas"] or ()}

    def get(d, key, field):
        return d[key][field] if key in d else None

    values = {
        "native_4_b1024": get(vec, (4, 1024), "native_steps_per_s"),
        "native_9_b1024": get(vec, (9, 1024), "native_steps_per_s"),
        "vmas_ratio_4": get(vm, (4, 1024), "ratio"),
        "vmas_ratio_9": get(vm, (9, 1024), "ratio"),
        "gym_make_4": get(single, 4, "steps_per_s"),
        "gym_make_9": get(single, 9, "steps_per_s"),
        "sync_ratio_1024": get(vec, (4, 1024), "ratio"),
        "mission_wall_s": (report["mission"]["wall_s"] * 600.0 / report["mission"]["sim_seconds"]),
        "rss_growth_mb": (report["memory"]["growth_mb"] * 1e6 / report["memory"]["cluster_steps"]),
    }
    # The mission and memory targets are for 600 s and 1e6 steps; a shorter run (--quick) is
    # scaled to them, and says what it was scaled from.
    mission, memory = report["mission"], report["memory"]
    scaled = {
        "mission_wall_s": None if mission["sim_seconds"] == 600.0
        else f"{mission['sim_seconds']:.0f} s flown",
        "rss_growth_mb": None if memory["cluster_steps"] == 1_000_000
        else f"{memory['cluster_steps']:,} steps",
    }  # fmt: skip
    out = []
    for key, description, threshold in TARGETS:
        value = values[key]
        met = None if value is None else (
            value <= threshold if key in _AT_MOST else value >= threshold
        )  # fmt: skip
        out.append({"key": key, "measure": description, "target": threshold, "value": value,
                    "met": met, "scaled_from": scaled.get(key)})  # fmt: skip
    return out


def _side_by_side(report: dict) -> dict[tuple[str, str], tuple[float, float]]:
    """``{(target key, peer key): (ours / peer, peer's steps/s)}``, as this run measured them."""
    out = {}
    for r in report.get("vmas") or ():
        if r["batch"] == 1024:  # 4 agents beside 4 drones, 9 beside 9
            pair = (f"native_{r['agents']}_b1024", f"vmas_{r['agents']}_b1024")
            out[pair] = (r["ratio"], r["vmas_env_steps_per_s"])
    for r in report.get("mpe2") or ():
        out[(f"gym_make_{r['drones']}", f"mpe2_{r['api']}")] = (r["ratio"], r["mpe2_steps_per_s"])
    return out


def readings(report: dict) -> list[dict]:
    """Each absolute target read at the issue's machine speed, through a peer run beside it.

    The issue's absolute targets hold on a machine as fast as the one its peers were measured
    on, and a shared machine's speed drifts by 2x and more. A peer measured interleaved with
    ours slows about as ours does, so ours over the peer, times the peer's figure in the issue,
    reads the target on a machine of the issue's speed; the ratio still moves between runs (up
    to 1.5x on this machine), so read several runs. It is scaled, not measured: the targets'
    own rows keep what this run measured. ``machine_speed``, the peer's figure here over its figure
    in the issue, says how fast this run's machine was; peers that agree on it were likely
    measured as the issue measured them.
    """
    pairs = _side_by_side(report)
    thresholds = {key: threshold for key, _, threshold in TARGETS}
    descriptions = {key: description for key, description, _ in TARGETS}
    out = []
    for key, peer in READINGS:
        if (key, peer) not in pairs:
            continue
        ratio, peer_here = pairs[(key, peer)]
        name, issue_figure = ISSUE_PEERS[peer]
        value = ratio * issue_figure
        out.append({"key": key, "measure": descriptions[key], "peer": name,
                    "peer_steps_per_s": peer_here, "peer_in_issue": issue_figure,
                    "machine_speed": peer_here / issue_figure, "ratio": ratio, "value": value,
                    "target": thresholds[key], "met": value >= thresholds[key]})  # fmt: skip
    return out


def _si(x: float) -> str:
    return f"{x / 1e3:,.1f}k" if x >= 1e4 else f"{x:,.0f}"


def _table(header: tuple[str, ...], rows: list[tuple]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return out + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]


def format_report(report: dict) -> str:
    """The report as Markdown tables."""
    lines = [
        f"backend: {report['settings']['backend']}; machine: {describe(report['machine'])}",
        "", "Core step (ClusterSim.step):", "",
    ]  # fmt: skip
    lines += _table(("drones", "B", "cluster-steps/s", "drone-steps/s"), [
        (r["drones"], r["batch"], _si(r["cluster_steps_per_s"]), _si(r["drone_steps_per_s"]))
        for r in report["core"]
    ])  # fmt: skip
    lines += ["", "One env:", ""]
    lines += _table(("API", "task", "drones", "steps/s"), [
        (r["api"], r["task"], r["drones"], _si(r["steps_per_s"])) for r in report["single_env"]
    ])  # fmt: skip
    lines += ["", "Vector envs:", ""]
    lines += _table(("task", "N", "SyncVectorEnv steps/s", "native steps/s", "ratio"), [
        (r["task"], r["num_envs"], _si(r["sync_steps_per_s"]), _si(r["native_steps_per_s"]),
         f"{r['ratio']:.1f}x") for r in report["vector"]
    ])  # fmt: skip
    if report.get("out_of_phase"):
        lines += ["", "The native vector env, its clusters sampling in phase (as the targets "
                  "measure it) and out of phase (a tenth on every step, as autoreset leaves a "
                  "batch in training), interleaved:", ""]  # fmt: skip
        lines += _table(("task", "N", "in phase steps/s", "out of phase steps/s", "ratio"), [
            (r["task"], r["num_envs"], _si(r["in_phase_steps_per_s"]),
             _si(r["out_of_phase_steps_per_s"]), f"{r['ratio']:.2f}x")
            for r in report["out_of_phase"]
        ])  # fmt: skip
    if report["vmas"]:
        lines += ["", "VMAS navigation (torch CPU), interleaved with ours:", ""]
        header = ("agents / drones", "B", "VMAS env-steps/s", "VMAS agent-steps/s",
                  "ours steps/s", "ratio")  # fmt: skip
        lines += _table(header, [
            (r["agents"], r["batch"], _si(r["vmas_env_steps_per_s"]),
             _si(r["vmas_agent_steps_per_s"]), _si(r["native_steps_per_s"]), f"{r['ratio']:.1f}x")
            for r in report["vmas"]
        ])  # fmt: skip
    if report.get("mpe2"):
        lines += ["", "MPE2 simple_spread (4 agents, B = 1), interleaved with our single envs:", ""]
        lines += _table(("MPE2 API", "MPE2 steps/s", "ours", "ours steps/s", "ratio"), [
            (r["api"], _si(r["mpe2_steps_per_s"]), f"gym.make, {r['drones']} drones",
             _si(r["gym_make_steps_per_s"]), f"{r['ratio']:.2f}x") for r in report["mpe2"]
        ])  # fmt: skip
    m, mem = report["mission"], report["memory"]
    lines += [
        "", f"Mission: {m['sim_seconds']:.0f} s of seek-static-1, scripted, in {m['wall_s']:.2f} s "
        f"wall ({_si(m['steps_per_s'])} steps/s, {m['episodes']} episode(s)).",
        f"Memory: {mem['rss_before_mb']:.1f} MB -> {mem['rss_after_mb']:.1f} MB over "
        f"{mem['cluster_steps']:,} cluster-steps (growth {mem['growth_mb']:+.2f} MB).", "",
    ]  # fmt: skip
    rows = []
    for t in report["targets"]:
        sign = "<=" if t["key"] in _AT_MOST else ">="
        value = "not measured" if t["value"] is None else f"{t['value']:,.2f}"
        if t["value"] is not None and t.get("scaled_from"):
            value += f" (scaled from {t['scaled_from']})"
        met = "-" if t["met"] is None else ("yes" if t["met"] else "no")
        rows.append((t["measure"], f"{sign} {t['target']:,}", value, met))
    lines += _table(("target", "wanted", "measured", "met"), rows)
    if report.get("readings"):
        lines += ["", "The targets read at the issue's machine speed: ours over a peer run "
                  "beside it, times the peer's figure in the issue (scaled, not measured):",
                  ""]  # fmt: skip
        lines += _table(("target", "peer", "peer here", "in the issue", "machine speed", "ratio",
                         "reading", "wanted", "met at that speed"), [
            (r["measure"], r["peer"], _si(r["peer_steps_per_s"]), _si(r["peer_in_issue"]),
             f"{r['machine_speed']:.2f}x", f"{r['ratio']:.2f}x", _si(r["value"]),
             f">= {r['target']:,}", "yes" if r["met"] else "no")
            for r in report["readings"]
        ])  # fmt: skip
    return "\n".join(lines)


def to_json(report: dict) -> str:
    """The report as JSON."""
    return json.dumps(report, indent=2, default=float)
