"""`an-envs bench --quick` runs and its report has the documented schema (no timing asserts)."""

import importlib.util
import json
import math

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
    assert set(report) == {"machine", "settings", "core", "single_env", "vector", "vmas",
                           "mission", "memory", "targets"}  # fmt: skip
    assert report["settings"]["backend"] == "numpy"
    assert report["vmas"] is None  # only with --compare vmas
    assert report["settings"]["repeats"] >= 3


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
    mem = report["memory"]
    assert mem["cluster_steps"] > 0
    assert mem["growth_mb"] == pytest.approx(mem["rss_after_mb"] - mem["rss_before_mb"])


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


@pytest.mark.skipif(importlib.util.find_spec("vmas") is not None, reason="vmas is installed")
def test_compare_vmas_without_the_extra_is_a_clear_error(capsys):
    assert main(["bench", "--quick", "--compare", "vmas"]) == 2
    assert "pip install 'an-envs[bench]'" in capsys.readouterr().err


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
