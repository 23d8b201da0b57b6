"""`an-envs bench --quick` runs and its report has the documented schema (no timing asserts)."""

import importlib.util
import json
import math
import os
import platform
import re
import statistics
import time
from pathlib import Path

import numpy as np
import pytest

from an_envs import bench
from an_envs.cli import main


def _positive(x):
    return isinstance(x, (int, float)) and math.isfinite(x) and x > 0


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    assert main(["bench", "--quick", "--json", "--out", str(out)]) == 0
    return json.loads(out.read_text())


def test_report_sections(report):
    assert set(report) == {"machine", "settings", "core", "single_env", "vector", "out_of_phase",
                           "vmas", "mpe2", "mission", "memory", "targets", "readings"}  # fmt: skip
    assert report["settings"]["backend"] == "numpy"
    assert report["vmas"] is None  # only with --compare vmas
    assert report["mpe2"] is None  # only with --compare mpe2
    assert report["readings"] == []  # no peer was run beside ours
    assert report["settings"]["repeats"] >= 3


def _cpuinfo(key: str) -> list[str]:
    """The values of ``key``'s lines in /proc/cpuinfo, one a CPU (the test skips without it)."""
    cpuinfo = Path("/proc/cpuinfo")
    if not cpuinfo.is_file():
        pytest.skip("no /proc/cpuinfo to read the CPU from")
    return [line.split(":", 1)[1].strip() for line in cpuinfo.read_text().splitlines()
            if line.startswith(key)]  # fmt: skip


def test_the_machine_a_report_was_measured_on_is_named_by_its_cpu_model(report):
    from an_envs._machine import describe

    names = _cpuinfo("model name")
    if not names:
        pytest.skip("this /proc/cpuinfo names no model")
    assert report["machine"]["cpu"] == names[0]
    assert describe(report["machine"]).startswith(f"{names[0]}, {report['machine']['cpus']} CPUs")


def test_the_simd_a_report_names_is_what_this_cpu_has():
    # The report names NumPy's SIMD targets because another machine's may fly a seed to other
    # bits: it must name those this CPU runs, not every one NumPy was built with.
    from an_envs._machine import numpy_simd

    if platform.machine() != "x86_64":
        pytest.skip("the SIMD targets checked here are x86-64's")
    flags = {flag for line in _cpuinfo("flags") for flag in line.split()}
    for name in numpy_simd():
        needs = "avx512f" if name == "X86_V4" or name.startswith("AVX512") else "avx2"
        assert needs in flags, f"{name} named, but this CPU has no {needs}"
    if "avx512f" not in flags:
        assert not any(n == "X86_V4" or n.startswith("AVX512") for n in numpy_simd())


def test_core_rows_cover_both_clusters_at_every_batch(report):
    batches = report["settings"]["batches"]
    rows = {(r["drones"], r["batch"]): r for r in report["core"]}
    assert set(rows) == {(d, b) for d in (4, 9) for b in batches}
    for (drones, _), r in rows.items():
        assert _positive(r["cluster_steps_per_s"])
        assert r["drone_steps_per_s"] == pytest.approx(drones * r["cluster_steps_per_s"])
        assert len(r["runs"]) == report["settings"]["repeats"]


def test_single_vector_mission_memory(report):
    assert {(r["api"], r["drones"]) for r in report["single_env"]} == {
        (api, d) for api in ("gym.make", "pettingzoo") for d in (4, 9)
    }
    for r in report["vector"]:
        assert r["ratio"] == pytest.approx(r["native_steps_per_s"] / r["sync_steps_per_s"])
    mission = report["mission"]
    assert mission["steps"] == round(mission["sim_seconds"] / 0.1)
    assert _positive(mission["wall_s"]) and len(mission["runs"]) == 3
    assert mission["wall_s"] == statistics.median(mission["runs"])  # the median of three flights
    mem = report["memory"]
    assert mem["cluster_steps"] > 0
    assert mem["growth_mb"] == pytest.approx(mem["rss_after_mb"] - mem["rss_before_mb"])


def test_memory_growth_is_the_resident_memory_after_the_steps_less_before(monkeypatch):
    steps = []
    monkeypatch.setattr(bench, "_native_step", lambda *a: lambda: steps.append(1))
    readings = iter([100.0, 103.5])  # MB resident before the counted steps, then after
    monkeypatch.setattr(bench, "resident_mb", lambda: next(readings))
    mem = bench.memory_growth(1000, 64, "numpy")
    assert mem["cluster_steps"] == 15 * 64 and len(steps) == 100 + 15  # after 100 warmup steps
    assert (mem["rss_before_mb"], mem["rss_after_mb"], mem["growth_mb"]) == (100.0, 103.5, 3.5)


def test_the_native_vector_env_is_timed_in_phase_and_out_of_phase(report):
    rows = report["out_of_phase"]
    assert [r["drones"] for r in rows] == [4, 9]
    for r in rows:
        # The quick run's vector envs are 8 clusters, too few to spread over ten steps.
        assert r["num_envs"] == max(max(report["settings"]["vector_sizes"]), bench.SPREAD_STEPS)
        assert _positive(r["in_phase_steps_per_s"]) and _positive(r["out_of_phase_steps_per_s"])
        assert r["ratio"] == pytest.approx(
            r["out_of_phase_steps_per_s"] / r["in_phase_steps_per_s"]
        )
    assert "| task | N | in phase steps/s | out of phase steps/s | ratio |" in (
        bench.format_report(report)
    )


@pytest.mark.parametrize("cluster", ["tetrahedron", "prism"])
def test_spreading_the_samples_leaves_a_tenth_of_the_clusters_sampling_on_each_step(cluster):
    import gymnasium as gym

    env = gym.make_vec(f"an_envs/{bench.TASK_BY_CLUSTER[cluster]}-v0", num_envs=30,
                       vectorization_mode="vector_entry_point")  # fmt: skip
    env.reset(seed=0)
    action = bench._env_action(env.action_space)
    bench.spread_samples(env, action)
    sim = env.unwrapped.engine.sim
    for _ in range(bench.SPREAD_STEPS):
        env.step(action)
        assert sim.sampled.sum() == 3
    with pytest.raises(ValueError, match="at least 10 clusters, got 8"):
        small = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=8,
                             vectorization_mode="vector_entry_point")  # fmt: skip
        small.reset(seed=0)
        bench.spread_samples(small, bench._env_action(small.action_space))


def test_a_case_is_prepared_untimed_before_its_calibration_and_each_block(monkeypatch):
    log = []
    # Each perf_counter read is logged, so the order shows what fell inside a timed block.
    clock = time.perf_counter
    monkeypatch.setattr(bench.time, "perf_counter", lambda: log.append("clock") or clock())
    rates = bench.interleaved_rates({
        "prepared": (lambda: log.append("step"), 2, lambda: log.append("prepare")),
        "plain": (lambda: log.append("other"), 1),
    }, seconds=0.001, repeats=3)  # fmt: skip
    assert set(rates) == {"prepared", "plain"} and len(rates["prepared"]["runs"]) == 3
    events = "".join({"prepare": "P", "clock": "|", "step": "s", "other": "o"}[e] for e in log)
    assert events.startswith("Psss|")  # prepared, then calibrated (3 warmup steps, then timed)
    # Then each timed block: prepared, and only then the clock started, its steps, the clock.
    assert events.count("P") == 1 + 3
    assert len(re.findall(r"P\|s+\|", events)) == 3


@pytest.mark.parametrize("num_envs", [None, 3])
def test_the_bench_times_clusters_flying_not_hovering(num_envs):
    # A hovering cluster would time a step with nothing moving; the bench's command flies
    # every cluster, as a policy would: SourceSeeking's first action entry is X_B's velocity.
    import gymnasium as gym

    env = (gym.make("an_envs/SourceSeeking-v0", wind="off", noise="off") if num_envs is None
           else gym.make_vec("an_envs/SourceSeeking-v0", num_envs=num_envs, wind="off",
                             noise="off", vectorization_mode="vector_entry_point"))  # fmt: skip
    env.reset(seed=0)
    action = bench._env_action(env.action_space)
    assert action.shape == env.action_space.shape and env.action_space.contains(action)
    engine = env.unwrapped.engine
    start = engine.truth.point.copy()
    for _ in range(100):  # 10 s
        env.step(action)
    moved = engine.truth.point - start
    assert np.all(moved[:, 0] > 5.0), moved


def test_a_cases_rate_is_the_median_of_its_blocks_units_per_second(monkeypatch):
    # On a clock that only the steps move: each step takes 1 s while calibrating (8 calls to
    # a block of 8 s), then 1, 2 and 4 s in the three blocks.
    now, steps = [0.0], []
    per_step = iter([1.0, 1.0, 2.0, 4.0])
    took = [None]
    monkeypatch.setattr(bench.time, "perf_counter", lambda: now[0])

    def step():
        steps.append(took[0])
        now[0] += took[0]

    def prepare():
        took[0] = next(per_step)

    rates = bench.interleaved_rates({"case": (step, 2, prepare)}, seconds=8.0, repeats=3)
    assert rates["case"]["runs"] == [2.0, 1.0, 0.5]  # 2 units a call over 1, 2 and 4 s a call
    assert rates["case"]["per_s"] == 1.0  # their median, neither the best nor the mean
    # 3 warmup calls and 2 timed (a quarter of the block, but at least 2), then 8 a block.
    assert steps == [1.0] * 5 + [1.0] * 8 + [2.0] * 8 + [4.0] * 8


def test_resident_memory_is_read_in_mib_from_proc():
    status = Path("/proc/self/status")
    if not status.is_file():
        pytest.skip("no /proc here: the peak from getrusage is reported instead")
    (kib,) = [int(line.split()[1]) for line in status.read_text().splitlines()
              if line.startswith("VmRSS:")]  # fmt: skip
    assert bench.resident_mb() == pytest.approx(kib / 1024.0, rel=2e-3)


@pytest.mark.parametrize("make", [bench._native_in_phase, bench._out_of_phase])
def test_the_native_cases_measure_the_same_sampling_mix_in_every_block(make, monkeypatch):
    # Started together, 64 tetrahedra sample on the same steps until one ends its episode early
    # (step 1358 here): after that some cluster samples on every step. Each block must start
    # from the case's own mix again: all or none sampling in phase, a tenth out of phase.
    envs = []
    vector_env = bench._vector_env
    monkeypatch.setattr(bench, "_vector_env", lambda *a: envs.append(vector_env(*a)) or envs[-1])
    step, units, prepare = make("tetrahedron", 64, "numpy")
    assert units == 64
    env, action = envs[0]
    engine = env.unwrapped.engine
    drifted = np.zeros(64, bool)
    drifted[[3, 17, 40]] = True
    for _ in range(3):
        step()
    engine.reset(engine.sim.rng, drifted)  # as three clusters ending early would leave them
    prepare()
    counts = set()
    for _ in range(2 * bench.SPREAD_STEPS):
        step()
        counts.add(int(np.count_nonzero(engine.sim.sampled)))
    assert counts == ({0, 64} if make is bench._native_in_phase else {64 // 10, 64 // 10 + 1})


def test_every_target_is_reported(report):
    keys = [t["key"] for t in report["targets"]]
    assert keys == [k for k, _, _ in bench.TARGETS]
    for t in report["targets"]:
        assert (t["value"] is None) == (t["met"] is None)
    # The quick run measures no B = 1024, so those targets say so instead of inventing a value.
    assert next(t for t in report["targets"] if t["key"] == "native_4_b1024")["value"] is None
    # Its mission and memory runs are shorter than the targets' 600 s and 1e6 steps: scaled,
    # and the report says from what.
    scaled = {t["key"]: t["scaled_from"] for t in report["targets"]}
    assert scaled["mission_wall_s"] == f"{report['mission']['sim_seconds']:.0f} s flown"
    assert scaled["rss_growth_mb"] == f"{report['memory']['cluster_steps']:,} steps"
    assert scaled["gym_make_4"] is None


def test_markdown_report_lists_the_targets(report):
    text = bench.format_report(report)
    assert "| target | wanted | measured | met |" in text
    assert "not measured" in text
    assert "(scaled from 20 s flown)" in text


@pytest.mark.parametrize("peer", ["vmas", "mpe2"])
def test_compare_without_the_extra_is_a_clear_error(peer, capsys, monkeypatch):
    find_spec = importlib.util.find_spec
    # As on a machine without the bench extra, whether or not this one has it.
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == peer else find_spec(name, *a))  # fmt: skip
    assert main(["bench", "--quick", "--compare", peer]) == 2
    err = capsys.readouterr().err
    assert f"--compare {peer} needs the bench extra: pip install 'an-envs[bench]'" in err


def test_compare_names_an_unknown_peer(capsys):
    assert main(["bench", "--quick", "--compare", "mpe2,pyflyt"]) == 2
    assert "--compare takes vmas, mpe2, got 'pyflyt'" in capsys.readouterr().err
    with pytest.raises(ValueError, match="'VMAS'"):
        bench.settings(True, compare=("VMAS",))
    # Named twice, run once.
    assert bench.settings(True, compare=("mpe2", "vmas", "mpe2")).compare == ("mpe2", "vmas")


def _fake_report():
    """A report's peer rows as a run with --compare vmas,mpe2 writes them, with round numbers."""
    vmas = [{"agents": a, "batch": b, "vmas_env_steps_per_s": rate, "ratio": ratio}
            for a, b, rate, ratio in ((4, 64, 9e3, 9.0), (4, 1024, 48_400.0, 4.0),
                                      (4, 4096, 6e4, 5.0), (9, 1024, 11_200.0, 4.0))]  # fmt: skip
    mpe2 = [{"api": api, "agents": 4, "drones": d, "mpe2_steps_per_s": rate, "ratio": ratio}
            for api, rate, d, ratio in (("parallel", 1350.0, 4, 5.0), ("parallel", 1350.0, 9, 2.0),
                                        ("aec", 2700.0, 4, 3.0),
                                        ("aec", 2700.0, 9, 2.5))]  # fmt: skip
    return {"vmas": vmas, "mpe2": mpe2}


def test_targets_judge_at_least_and_at_most_and_scale_short_runs_to_their_length():
    # Throughput is met at or above its threshold; the mission's wall time and the memory's
    # growth at or below theirs, each scaled from a shorter run to 600 s and 1e6 cluster-steps.
    def judged(native, mission_wall_s, growth_mb):
        report = {
            "vector": [{"drones": 4, "num_envs": 1024, "native_steps_per_s": native, "ratio": 25}],
            "single_env": [], "vmas": None,
            "mission": {"wall_s": mission_wall_s, "sim_seconds": 20.0},
            "memory": {"growth_mb": growth_mb, "cluster_steps": 20_000},
        }  # fmt: skip
        return {t["key"]: (t["value"], t["met"]) for t in bench.targets(report)}

    fast = judged(300_000.0, 0.06, 0.05)  # 1.8 s over 600 s, 2.5 MB over 1e6 steps
    assert fast["native_4_b1024"] == (300_000.0, True) and fast["sync_ratio_1024"] == (25, True)
    assert fast["mission_wall_s"] == (pytest.approx(1.8), True)
    assert fast["rss_growth_mb"] == (pytest.approx(2.5), True)
    slow = judged(299_999.0, 0.07, 0.2)  # 2.1 s, 10 MB
    assert slow["native_4_b1024"] == (299_999.0, False)
    assert slow["mission_wall_s"] == (pytest.approx(2.1), False)
    assert slow["rss_growth_mb"] == (pytest.approx(10.0), False)
    assert slow["gym_make_4"] == (None, None)  # not measured: no verdict


def test_readings_scale_each_target_by_its_peer_in_the_issue():
    rows = {(r["key"], r["peer"]): r for r in bench.readings(_fake_report())}
    vmas4 = rows[("native_4_b1024", "VMAS navigation, 4 agents, B=1024")]
    # 4.0x VMAS, whose figure in the issue is 96.8k: 387k, met; the machine ran at half speed.
    assert vmas4["value"] == pytest.approx(387_200.0) and vmas4["met"]
    assert vmas4["machine_speed"] == pytest.approx(0.5) and vmas4["target"] == 300_000
    vmas9 = rows[("native_9_b1024", "VMAS navigation, 9 agents, B=1024")]
    assert vmas9["value"] == pytest.approx(89_600.0) and not vmas9["met"]  # 4.0 x 22.4k < 100k
    parallel = "MPE2 simple_spread, 4 agents, B=1, parallel API"
    aec = "MPE2 simple_spread, 4 agents, B=1, AEC API"
    assert rows[("gym_make_4", parallel)]["value"] == pytest.approx(13_500.0)
    assert rows[("gym_make_4", parallel)]["met"]
    assert not rows[("gym_make_9", parallel)]["met"]  # 2.0 x 2.7k = 5.4k < 6k
    assert rows[("gym_make_4", aec)]["value"] == pytest.approx(8_100.0)
    assert not rows[("gym_make_4", aec)]["met"]
    assert rows[("gym_make_9", aec)]["met"]  # 2.5 x 2.7k = 6.75k
    assert rows[("gym_make_4", aec)]["machine_speed"] == pytest.approx(1.0)
    # B = 64 and 4096 are no target's batch: only the six pairs the issue's targets have.
    assert len(rows) == 6
    # A run without a peer reads nothing.
    assert bench.readings({"vmas": None, "mpe2": None}) == []
    assert len(bench.readings({"vmas": None, "mpe2": _fake_report()["mpe2"]})) == 4


@pytest.mark.parametrize("api", ["parallel", "aec"])
def test_mpe2_steps_on_across_its_episodes_ends(api):
    pytest.importorskip("mpe2")
    step = bench._mpe2_step(api)
    # Its episodes end after 25 cycles: every step must still move all four agents.
    assert [step() for _ in range(60)] == [4] * 60


@pytest.fixture(scope="module")
def peers_report(tmp_path_factory):
    """A quick run with both peers beside ours (one run: each costs the whole quick bench)."""
    pytest.importorskip("mpe2")
    pytest.importorskip("vmas")
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    assert main(["bench", "--quick", "--json", "--compare", "vmas,mpe2", "--out", str(out)]) == 0
    return json.loads(out.read_text())


def test_compare_vmas_runs_it_beside_the_native_vector_env(peers_report):
    report = peers_report
    rows = {(r["agents"], r["batch"]): r for r in report["vmas"]}
    batches = report["settings"]["batches"]
    assert set(rows) == {(a, b) for a in (4, 9) for b in batches}
    for (agents, _), r in rows.items():
        assert _positive(r["vmas_env_steps_per_s"]) and _positive(r["native_steps_per_s"])
        assert r["vmas_agent_steps_per_s"] == pytest.approx(agents * r["vmas_env_steps_per_s"])
        assert r["ratio"] == pytest.approx(r["native_steps_per_s"] / r["vmas_env_steps_per_s"])
    text = bench.format_report(report)
    assert "VMAS navigation (torch CPU), interleaved with ours:" in text


def test_compare_mpe2_runs_it_beside_the_single_envs(peers_report):
    report = peers_report
    rows = {(r["api"], r["drones"]): r for r in report["mpe2"]}
    assert set(rows) == {(api, d) for api in ("parallel", "aec") for d in (4, 9)}
    for r in rows.values():
        assert _positive(r["mpe2_steps_per_s"]) and _positive(r["gym_make_steps_per_s"])
        assert r["ratio"] == pytest.approx(r["gym_make_steps_per_s"] / r["mpe2_steps_per_s"])
    # Each API's block is timed once, beside both single envs.
    for api in ("parallel", "aec"):
        assert rows[(api, 4)]["mpe2_steps_per_s"] == rows[(api, 9)]["mpe2_steps_per_s"]
    readings = report["readings"]
    assert {r["key"] for r in readings} == {"gym_make_4", "gym_make_9"} and len(readings) == 4
    for r in readings:
        assert r["value"] == pytest.approx(r["ratio"] * 2_700)
        assert r["met"] == (r["value"] >= r["target"])
    text = bench.format_report(report)
    assert "MPE2 simple_spread (4 agents, B = 1), interleaved with our single envs:" in text
    assert "| target | peer | peer here | in the issue | machine speed | ratio | reading |" in text


def test_step_breakdown_times_every_engine_stage():
    """examples/step_breakdown.py wraps the stages the engine really calls each step: every
    stage is timed (a renamed stage would fail here), and they add up to less than the step."""
    module = _example("step_breakdown")
    stages = ["simulator", "refresh", "truth", "reward", "info", "observation"]
    for num_envs in (1, 8):  # one env through gym.make, and the native vector env
        out = module.breakdown("SourceSeeking", "numpy", 300, num_envs)
        assert all(out[s] > 0.0 for s in stages)
        assert sum(out[s] for s in stages) < out["whole step"]
        # The simulator's own stages are inside its row.
        assert all(out[s] > 0.0 for s in module.SIM_STAGES)
        assert sum(out[s] for s in module.SIM_STAGES) < out["simulator"]
    # Clusters out of phase: a tenth of them sample on each step.
    out = module.breakdown("SourceSeeking", "numpy", 20, 20, out_of_phase=True, repeats=2)
    assert all(out[s] > 0.0 for s in stages + list(module.SIM_STAGES))
    # Split by sample: one step in ten samples (1 Hz against 10 Hz), and each kind of step has
    # every stage and a whole step that holds them.
    out = module.breakdown("SourceSeeking", "numpy", 300, 1, by_sample=True)
    assert (out["steps, sampling steps"], out["steps, other steps"]) == (30, 270)
    for kind in ("sampling steps", "other steps"):
        assert all(out[f"{s}, {kind}"] > 0.0 for s in stages)
        assert sum(out[f"{s}, {kind}"] for s in stages) < out[f"whole step, {kind}"]
    with pytest.raises(ValueError, match="in phase"):  # out of phase, every step would sample
        module.breakdown("SourceSeeking", "numpy", 20, 20, out_of_phase=True, by_sample=True)


def test_step_breakdown_times_the_numba_periods_own_stages():
    """With numba the simulator's row holds its compiled period, serial for one env and in
    chunks on numba's threads for a batch of PARALLEL_MIN: a renamed call would fail here."""
    pytest.importorskip("numba")
    from an_envs.cluster import _numba

    module = _example("step_breakdown")
    for num_envs in (1, _numba.PARALLEL_MIN):
        out = module.breakdown("SourceSeeking", "numba", 100, num_envs)
        assert all(out[s] > 0.0 for s in module.NUMBA_SIM_STAGES)
        assert sum(out[s] for s in module.NUMBA_SIM_STAGES) < out["simulator"]


def _example(name: str):
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_step_instructions_counts_only_the_reduce_loop():
    """examples/step_instructions.py counts the steps run inside functools.reduce and nothing
    else: twice the loop, twice the count, whatever the program did before it."""
    import os
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    module = _example("step_instructions")
    tree = Path(__file__).resolve().parents[1]
    # The counted program itself, without valgrind: it builds the env and steps it.
    run = subprocess.run([sys.executable, "-c", module._COUNTED, "numpy", "tetrahedron", "gym",
                          "none", "10"], cwd=tree.anchor, capture_output=True, text=True,
                         env=dict(os.environ, PYTHONPATH=str(tree)))  # fmt: skip
    assert run.returncode == 0, run.stderr
    # --stages: every stage it names runs as the step calls it.
    run = subprocess.run([sys.executable, "-c", module._STAGE, "numpy", "tetrahedron", "all", "1"],
                         cwd=tree.anchor, capture_output=True, text=True,
                         env=dict(os.environ, PYTHONPATH=str(tree)))  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip().splitlines()[-1].split("|") == list(module.STAGES)
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed")
    program = (
        "import functools, sys\n"
        "sum(i * i for i in range(200_000))  # not counted\n"
        "functools.reduce(lambda a, b: a + b * b, range(int(sys.argv[1])), 0)\n"
    )
    one, two = (module.callgrind_count(program, [str(n)], dict(os.environ), str(tree.anchor))
                for n in (20_000, 40_000))  # fmt: skip
    assert 1.9 < two / one < 2.1


def test_single_env_ab_times_the_native_vector_env_too():
    """examples/single_env_ab.py --api vector and vector-out-of-phase: both workers step a
    1024-cluster native vector env of each cluster in paired blocks (with a pause before each),
    one figure per block; out of phase, a tenth of the clusters sample on each step."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    module = _example("single_env_ab")
    tree = Path(__file__).resolve().parents[1]
    tic = time.perf_counter()
    times = module.compare(tree, tree, "numpy", rounds=2, steps=1, api="vector-out-of-phase",
                           pause=0.2)  # fmt: skip
    assert time.perf_counter() - tic > 8 * 0.2  # a pause before each of the eight blocks
    assert set(times) == {"tetrahedron", "prism"}
    for t in times.values():
        assert len(t["old"]) == len(t["new"]) == 2
        assert all(x > 0.0 for x in t["old"] + t["new"])
    # What the workers step is a batch of 1024 clusters: one reward each.
    program = module.STEP_MAKERS + "print(*(len(step()[1]) for step in steps.values()))"
    spread = module.STEP_MAKERS + (
        "print(*(len(set(step.env.unwrapped.engine.sim._since_sample.tolist()))"
        " for step in steps.values()))"
    )  # fmt: skip
    for code, api, want in ((program, "vector", "1024"), (program, "vector-out-of-phase", "1024"),
                            (spread, "vector-out-of-phase", "10")):  # fmt: skip
        run = subprocess.run([sys.executable, "-c", code, "numpy", "tetrahedron,prism", api,
                              "none"], cwd=tree.anchor, capture_output=True, text=True,
                             env=dict(os.environ, PYTHONPATH=str(tree)))  # fmt: skip
        assert run.returncode == 0, run.stderr
        assert run.stdout.split() == [want, want], api


def test_in_loop_cost_adds_each_call_to_the_step_and_times_it_alone():
    """examples/in_loop_cost.py: one row per kind of call, each timed inside the stepping loop
    (against the plain step) and alone."""
    module = _example("in_loop_cost")
    rows = module.costs("numpy", "SourceSeeking", rounds=2, steps=5)
    assert [name for name, _, _ in rows] == list(module.additions())
    assert "one bit_generator.state" in module.additions()
    assert all(math.isfinite(inside) and alone > 0.0 for _, inside, alone in rows)


def test_step_profile_counts_only_the_stepping_loop_and_charges_our_lines():
    """examples/step_profile.py reads py-spy's raw stacks: only samples inside the stepping loop
    count, a function once per sample, and a line's share goes to its deepest frame of ours."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    module = _example("step_profile")
    raw = "\n".join([
        # Construction, outside the loop: not counted.
        "<module> (<string>:1);make (an_envs/bench.py:140) 50",
        # A step whose time NumPy spends for one of our lines, and a recursive function.
        "<module> (<string>:3);_profiled_loop (<string>:9);step (an_envs/sim.py:20);"
        "norm (an_envs/_vec.py:24);sum (numpy/_core/fromnumeric.py:9) 30",
        "<module> (<string>:3);_profiled_loop (<string>:9);step (an_envs/sim.py:20);"
        "f (a.py:1);f (a.py:1) 10",
        "<module> (<string>:3);_profiled_loop (<string>:9) 10",
        "garbage",
    ])  # fmt: skip
    total, functions, lines = module.shares(raw)
    assert total == 50
    assert dict((what, pct) for pct, what in functions) == {
        "step (an_envs/sim.py)": 80.0, "norm (an_envs/_vec.py)": 60.0,
        "sum (numpy/_core/fromnumeric.py)": 60.0, "f (a.py)": 20.0,
    }  # fmt: skip
    assert lines == [(60.0, "norm (an_envs/_vec.py:24)"), (20.0, "step (an_envs/sim.py:20)"),
                     (20.0, "_profiled_loop (<string>:9)")]  # fmt: skip
    assert module.shares("", 5) == (0, [], [])
    # The profiled program itself runs, without py-spy, for a moment of stepping.
    tree = Path(__file__).resolve().parents[1]
    run = subprocess.run([sys.executable, "-c", module._PROFILED, "numpy", "tetrahedron", "gym",
                          "none", "0.05"], cwd=tree.anchor, capture_output=True, text=True,
                         env=dict(os.environ, PYTHONPATH=str(tree)))  # fmt: skip
    assert run.returncode == 0, run.stderr


def test_numba_threads_with_torch_times_each_way_and_leaves_the_backend_as_it_was():
    """examples/numba_threads_with_torch.py: the product, the step and the two in turn, with a
    batch's period on numba's threads and on one; the serial way's switch is undone after."""
    pytest.importorskip("numba")
    pytest.importorskip("torch")
    from an_envs.cluster import _numba

    module = _example("numba_threads_with_torch")
    before = _numba.PARALLEL_MIN
    for threads in (True, False):
        out = module.timings(threads, 64, 16, steps=2, blocks=1)
        assert set(out) == {"product", "step", "both"}
        assert all(math.isfinite(v) and v > 0.0 for v in out.values())
        assert _numba.PARALLEL_MIN == before


def test_draw_ahead_ab_times_both_ways_and_puts_the_draw_back(monkeypatch):
    """examples/draw_ahead_ab.py: blocks with and without the draw ahead, then the draw timed
    from inside; the simulator draws ahead again after, and DrawAhead is its own again."""
    from an_envs import draw_ahead

    monkeypatch.setattr(draw_ahead, "MIN_BATCH", 1)  # a small batch, so that the test is quick
    module = _example("draw_ahead_ab")
    step, sim = module.native_env("tetrahedron", 16, "numpy")
    assert sim._draws_ahead
    times = module.side_by_side(step, sim, rounds=2, steps=2)
    assert sorted(times) == [False, True]
    assert all(len(v) == 2 and min(v) > 0.0 for v in times.values())
    assert sim._draws_ahead
    real = (draw_ahead._pool, draw_ahead.DrawAhead.normals)
    parts = module.inside(step, steps=3)
    assert parts.shape == (3, 3) and np.isfinite(parts).all() and (parts >= 0.0).all()
    assert (draw_ahead._pool, draw_ahead.DrawAhead.normals) == real


def test_reset_cost_times_resets_and_a_batch_whose_episodes_end():
    """examples/reset_cost.py: one reset of each count of clusters, and a batch whose episodes
    (of 5 steps here) are staggered so that about a sixth of its clusters end on every step."""
    module = _example("reset_cost")
    times = module.reset_times("tetrahedron", 16, [1, 16], "numpy")
    assert set(times) == {"reset 1", "reset 16", "step"}
    assert all(t > 0.0 for t in times.values())
    rate, per_step = module.staggered_rate("tetrahedron", 20, 5, 4, "numpy")
    assert rate > 0.0
    # Each cluster's cycle is its 5 steps and the step that resets it (next-step autoreset).
    assert per_step == pytest.approx(20 / 6, abs=0.2)
    assert module.single_reset_time("prism", "numpy", number=2) > 0.0
    assert module.single_reset_time("tetrahedron", "numpy", number=2, start=module.START) > 0.0


def test_phase_drift_reports_each_block_from_one_reset():
    """examples/phase_drift.py: blocks stepped on from one reset, within the first episode."""
    module = _example("phase_drift")
    rows = module.drift("tetrahedron", 16, "numpy", blocks=2, block_steps=5)
    assert [r[0] for r in rows] == [1, 6]  # the first step of each block
    for _, rate, partial, common, ended in rows:
        assert rate > 0.0 and partial == 0.0 and common == 16 and ended == 0
    assert module.first_end("tetrahedron", 4, "numpy", max_steps=3) == "none within 3 steps"


def test_argument_fuzz_judges_a_shape_variable_by_its_own_name(monkeypatch):
    """examples/argument_fuzz.py --shapes: a shape entry's bad value is wanted refused naming the
    entry; a finite length is an ACCEPT, which it prints when no formation takes it."""
    import signal

    module = _example("argument_fuzz")
    # Its 5 s alarm must raise its _Hang, not end the test process (main() installs this).
    previous = signal.signal(signal.SIGALRM, module._alarm)
    try:
        _shape_outcomes(module)
        # --steps: the vector and PettingZoo envs fly too, each named in what it found.
        assert module.outcome("SourceSeeking", "reading_scale", 1e300, steps=3) == "ACCEPT"
        monkeypatch.setattr(module, "_fly_zoo", lambda env, steps: False)
        assert module.outcome("SourceSeeking", "reading_scale", 1e300, steps=3) == (
            "NONFINITE (pettingzoo)"
        )
        assert module.outcome("SourceSeeking", "reading_scale", 1e300) == "ACCEPT"  # 1 step
    finally:
        signal.signal(signal.SIGALRM, previous)


def test_method_fuzz_finds_every_public_call_answering_bad_arrays_by_name(capsys):
    """examples/method_fuzz.py: each call's bad arrays are refused with a ValueError, or give
    finite results; at 97c3a85 it printed 21 CRASHes, 3 NONFINITEs and 39 ACCEPTs."""
    module = _example("method_fuzz")
    counts = module.main()
    out = capsys.readouterr().out
    assert not (counts["CRASH"] or counts["NONFINITE"] or counts["ACCEPT"]), out
    assert set(counts) == {"ok"} and counts["ok"] > 500
    # Its judge: a TypeError is a crash, a NaN returned is non-finite, a complex taken wrong.
    assert module.outcome(lambda: None + 1).startswith("CRASH: TypeError")
    assert module.outcome(lambda: np.array([np.nan])) == "NONFINITE"
    assert module.outcome(lambda: np.zeros(3), refuse=True) == "ACCEPT"
    assert module.outcome(lambda: int("x")) is None  # a ValueError is the answer wanted


def _shape_outcomes(module) -> None:
    assert module.outcome("SourceSeeking", "shape", {"LB4": 1e150}, name="LB4") is None
    assert module.outcome("SourceSeeking", "shape", {"LB4": np.nan}, name="LB4") is None
    assert module.outcome("SourceSeeking", "shape", {"LB4": 1e-12}, name="LB4") == "ACCEPT"
    # A message that names another variable is not the answer wanted.
    assert module.outcome("SourceSeeking", "shape", {"LB4": -1.0}, name="L12").startswith("UNNAMED")


def test_every_hand_made_mutant_still_applies_to_the_code():
    # examples/mutants.py rewrites each line it names; a line that changed since would make its
    # mutant a no-op that "survives" or fails to apply, so the list must follow the code.
    module = _example("mutants")
    if module.MUTATED in os.environ:
        pytest.skip("a mutant is in place: its own text is not in its file")
    assert module.stale() == []
    files = {path for path, _, _, _ in module.MUTANTS}
    tests = {t for _, _, _, names in module.MUTANTS for t in names.split()}
    root = module.ROOT
    assert all((root / f).is_file() for f in files | tests)
    assert all(old != new for _, old, new, _ in module.MUTANTS)
    # Each is a change of its own: two that leave a file the same would count one slip twice.
    mutated = [(path, (root / path).read_text().replace(old, new))
               for path, old, new, _ in module.MUTANTS]  # fmt: skip
    twice = [i for i, m in enumerate(mutated) if m in mutated[:i]]
    assert twice == [], f"mutants {twice} repeat earlier ones"
    # A mutant that leaves its file unparsable (a line cut from a block of one) is "killed" by
    # every test, however little the slip it stands for is looked at.
    unparsable = []
    for i, (path, text) in enumerate(mutated):
        if path.endswith(".py"):
            try:
                compile(text, path, "exec")
            except SyntaxError:
                unparsable.append(i)
    assert unparsable == [], f"mutants {unparsable} leave their file unparsable"


def test_every_hand_made_mutant_has_a_recorded_killer_among_its_tests():
    # docs/testing.md says every mutant is killed, and examples/mutant_killers.json is the record
    # of it: a mutant added or rewritten without its killer run copied back has no entry (six
    # had none after session 45, found in session 46), and a killer from outside the mutant's
    # own test files would not be run by its next run.
    module = _example("mutants")
    if module.MUTATED in os.environ:
        pytest.skip("a mutant is in place: the run in progress records its killer")
    killers = module.read_killers(module.ROOT / "examples" / "mutant_killers.json")
    missing = [i for i in range(len(module.MUTANTS)) if i not in killers]
    assert missing == [], f"mutants {missing} have no recorded killer: run them with --killers"
    outside = [i for i, test in killers.items()
               if test.split("::")[0] not in module.MUTANTS[i][3].split()]  # fmt: skip
    assert outside == [], f"mutants {outside} were killed by a test outside their test files"


def test_mutants_only_takes_indices_and_ranges():
    indices = _example("mutants")._indices
    assert indices("0,3,7-9") == [0, 3, 7, 8, 9]
    assert indices("5-5") == [5]
    for bad in ("5-2", "1-x", "-3", "", "1,,2"):
        with pytest.raises(ValueError):
            indices(bad)


@pytest.mark.parametrize("cluster", ["Tetrahedron", "Prism"])
def test_held_pose_cost_times_a_stacked_product_equal_to_the_held_one(cluster):
    """examples/held_pose_cost.py --matrices: the J^-1 matrices it times a stacked product by,
    built from the generated entries, give the held nodes' J^-1 C_dot to rounding, so the two
    per-step timings it prints are of the same product."""
    from an_envs import cluster as clusters

    module = _example("held_pose_cost")
    kin = getattr(clusters, cluster)()
    rng = np.random.default_rng(3)
    C = kin.nominal(position=(1.0, 2.0, 60.0)) + rng.normal(0.0, 0.01, (5, kin.dim))
    R = kin.inverse(C).reshape(5, kin.n_robots, 4)
    counts, calls = module.inverse_matrix_calls(kin, R[..., :3].copy(), R[..., 3].copy())
    assert counts["entries"] > counts["held nodes"] > 0
    held = calls["held product"]()
    stacked = calls["matmul"]()
    assert stacked.shape == (5, kin.dim, 1)
    np.testing.assert_allclose(stacked[..., 0], held, rtol=1e-10, atol=1e-10)
    assert np.count_nonzero(calls["entries"]()[0]) < kin.dim * kin.dim  # J^-1 is sparse


def test_mutants_killers_are_recorded_per_mutant_and_parsed_from_pytest(tmp_path):
    """examples/mutants.py --killers: an entry is read back only for the mutant it was written
    for (index, file and both texts), and the first failing test's node id is what pytest names."""
    module = _example("mutants")
    path = tmp_path / "killers.json"
    assert module.read_killers(path) == {}
    module.write_killers(path, {0: "tests/test_envs.py::test_a", 5: "tests/test_envs.py::test_b"})
    assert module.read_killers(path) == {0: "tests/test_envs.py::test_a",
                                         5: "tests/test_envs.py::test_b"}  # fmt: skip
    # An entry of a mutant whose text has changed since is not that mutant's any more.
    entries = json.loads(path.read_text())
    entries[1]["mutant"][3] += " # changed"
    path.write_text(json.dumps(entries))
    assert module.read_killers(path) == {0: "tests/test_envs.py::test_a"}
    suite = tmp_path / "test_sample.py"
    suite.write_text("def test_passes():\n    pass\n\n\ndef test_fails():\n    assert 1 == 2\n")
    failed, killer = module._pytest([str(suite)])
    assert failed and killer.endswith("test_sample.py::test_fails")
    assert module._pytest([f"{suite}::test_passes"]) == (False, None)
    with pytest.raises(SystemExit, match="no test ran"):
        module._pytest([f"{suite}::test_passes", "-k", "no_such_test"])


def test_the_mutant_lists_own_check_skips_itself_while_a_mutant_is_in_place(tmp_path, monkeypatch):
    # It fails under any mutant (that mutant's text is gone from its file), so it would kill
    # every mutant run with tests/test_bench.py: the mutants' runs tell it one is in place.
    module = _example("mutants")
    told = tmp_path / "test_told.py"
    told.write_text(f"import os\n\n\ndef test_told():\n    assert os.environ['{module.MUTATED}']\n")
    assert module._pytest([str(told)]) == (False, None)
    monkeypatch.setenv(module.MUTATED, "1")
    with pytest.raises(pytest.skip.Exception):
        test_every_hand_made_mutant_still_applies_to_the_code()
