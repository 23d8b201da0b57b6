"""Hand-made mutants of what users rely on: does some test fail for each?

    python examples/mutants.py [--only 0,3,7] [--list]

A test suite that passes says nothing about the behaviour no test looks at. Each entry of
:data:`MUTANTS` changes one line of the package the way a plausible slip would (a reward term
dropped or rescaled, ``>=`` for ``>``, a count that is not reset, a check of every run made a
check of any), and names the test files that should notice. For each, this writes the change
into the working tree, runs ``pytest -x`` on those files, puts the file back (also on Ctrl-C) and
prints ``KILLED`` (a test failed) or ``SURVIVED`` (none did: a gap in the tests, or a change
that computes the same thing). The last line counts both.

It edits tracked files in place, so it refuses to start if any file it would mutate has
uncommitted changes: ``git checkout`` then always restores it. ``tests/test_bench.py`` checks
that every mutant still applies to the code as it is (its text occurs exactly once), so the
list cannot drift silently. A full run takes about 15 minutes here.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

ENVS = "tests/test_envs.py"
ZOO = "tests/test_multiagent.py"

#: ``(file, the text it has, the text the mutant puts there, the tests that should notice)``.
MUTANTS: tuple[tuple[str, str, str, str], ...] = (
    # The envs' ends and bookkeeping.
    ("an_envs/envs/engine.py", "terminated = success | out", "terminated = success",
     f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", "reward = reward + self._penalty * out", "reward = reward",
     f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", "else self.steps >= self.max_steps",
     "else self.steps > self.max_steps", f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", "        self.prev_action[mask] = 0.0\n", "", f"{ENVS} {ZOO}"),
    ("an_envs/envs/vector_env.py", "            reward = np.where(done_before, 0.0, reward)\n",
     "", ENVS),
    ("an_envs/envs/vector_env.py",
     "truncated = truncated | (self.engine.steps >= self.max_episode_steps)",
     "truncated = truncated | ((self.engine.steps >= self.max_episode_steps) & ~terminated)",
     ENVS),
    ("an_envs/envs/vector_env.py",
     '            info["final_obs"], info["_final_obs"] = final_obs, done',
     '            info["final_obs"], info["_final_obs"] = obs, done',
     f"{ENVS} tests/test_policies.py"),
    ("policies/sb3_vec_env.py",
     'infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])',
     'infos[i]["TimeLimit.truncated"] = bool(truncated[i])', "tests/test_policies.py"),
    ("an_envs/multiagent/parallel.py",
     "        timeout = bool(truncated[0]) or self.cycles >= self.max_cycles\n",
     "        timeout = bool(truncated[0]) or (self.cycles >= self.max_cycles and not done)\n",
     ZOO),
    # The rewards and successes each task documents.
    ("an_envs/envs/tasks.py", "self.hold = np.where(arrived, self.hold + dt, 0.0)",
     "self.hold = np.where(arrived, self.hold + 2 * dt, 0.0)", ENVS),
    ("an_envs/envs/tasks.py", "self.hold = np.where(arrived, self.hold + dt, 0.0)",
     "self.hold = np.where(arrived, self.hold + dt, self.hold)", ENVS),
    ("an_envs/envs/tasks.py", "progress = (d_prev - d) / (self.speed * dt)",
     "progress = (d_prev - d) / (self.speed)", ENVS),
    ("an_envs/envs/tasks.py", "        self.hold = np.where(on, self.hold + dt, 0.0)",
     "        self.hold = np.where(on, self.hold + dt, self.hold)", ENVS),
    ("an_envs/envs/tasks.py",
     "        success = self.hold >= self.hold_time - 1e-9\n        progress = (e_prev - e)",
     "        success = self.hold > self.hold_time + 1.0\n        progress = (e_prev - e)", ENVS),
    ("an_envs/envs/tasks.py",
     '            1.0 * events["slice_completed"] + 0.2 * events["surface_reached"]',
     '            1.0 * events["slice_completed"] + 0.5 * events["surface_reached"]', ENVS),
    ("an_envs/envs/tasks.py", "np.minimum(err / self.s_des, 10.0)",
     "np.minimum(err / self.s_des, 1.0)", ENVS),
    ("an_envs/envs/tasks.py", "        follow = _where(straddling, moved / step, -0.1)",
     "        follow = _where(straddling, moved / step, 0.0)", ENVS),
    ("an_envs/envs/tasks.py", "(r_prev - r) / step) + 2.0 * newly",
     "(r_prev - r) / step) + 2.0 * acquired", ENVS),
    ("an_envs/envs/tasks.py",
     "        success = counted & (prom < self.s_term) & (progress >= self.min_follow)",
     "        success = counted & (prom < self.s_term)", f"{ENVS} tests/test_missions.py"),
    ("an_envs/envs/tasks.py", "        yaw = rng.uniform(-np.pi, np.pi, size=count)",
     "        yaw = rng.uniform(0.0, np.pi, size=count)", ENVS),
    ("an_envs/multiagent/parallel.py",
     "        return -self.formation_weight * total / np.maximum(count, 1)",
     "        return -self.formation_weight * total", ZOO),
    ("an_envs/multiagent/parallel.py", "        spread = actions - actions.mean(axis=0)",
     "        spread = actions", ZOO),
    # What the agents observe.
    ("an_envs/envs/engine.py", '            "attitude": C[:, 3:6] / np.pi,',
     '            "attitude": C[:, 3:6],', ENVS),
    ("an_envs/envs/engine.py", '            "readings": meas.reading[rows] / S,',
     '            "readings": meas.reading[rows],', ENVS),
    ("an_envs/envs/engine.py", '            "shape_error": shape_err / self._shape_scale,',
     '            "shape_error": shape_err,', ENVS),
    ("an_envs/envs/engine.py", '"true_readings": truth.readings,\n        }\n        info',
     '"true_readings": truth.readings * 1.0001,\n        }\n        info', f"{ENVS} {ZOO}"),
    ("an_envs/multiagent/parallel.py", "        rows[:, self._prev_columns] = prev", "", ZOO),
    ("an_envs/multiagent/parallel.py", "(pos - centre) / half, readings[:, None],",
     "(pos - centre) / half, readings[:, None] * 0.5,", ZOO),
    ("an_envs/multiagent/parallel.py", "readings[others], np.broadcast_to(mission",
     "readings[:, None].repeat(n - 1, axis=1), np.broadcast_to(mission", ZOO),
    # The physics (eqs 2, 3, 8, the gusts and the sensors).
    ("an_envs/dynamics.py", "math.sqrt(thrust / (2.0 * rho * area))",
     "math.sqrt(thrust / (rho * area))", "tests/test_dynamics.py"),
    ("an_envs/dynamics.py", "    fz = ku2 * uz + kd * wz", "    fz = ku2 * uz",
     "tests/test_dynamics.py tests/test_sim.py"),
    ("an_envs/controller.py", "np.where(velocity_mask, velocity_gains * vel_err,",
     "np.where(velocity_mask, position_gains * vel_err,", "tests/test_controller.py"),
    ("an_envs/wind.py", "            self._to_gusts[j + 1, :, j] = own",
     "            self._to_gusts[j + 1, :, j] = 0.5 * own", "tests/test_wind.py tests/test_sim.py"),
    ("an_envs/wind.py", "    return gusts.reshape((B, to_gusts.shape[1] // 3, 3)) + mean",
     "    return gusts.reshape((B, to_gusts.shape[1] // 3, 3))",
     "tests/test_wind.py tests/test_sim.py"),
    ("an_envs/sensors.py", "    return vel + noise[..., :3], yaw_rate + noise[..., 3]",
     "    return vel + noise[..., :3], yaw_rate", "tests/test_sensors.py tests/test_sim.py"),
    ("an_envs/sensors.py", "[c.gps_sigma] * 3 + [c.yaw_sigma, self.scalar_sigma]",
     "[c.gps_sigma] * 3 + [c.yaw_sigma, 2 * self.scalar_sigma]",
     "tests/test_sensors.py tests/test_sim.py"),
    ("an_envs/sensors.py", "[c.gps_sigma] * 3 + [c.yaw_sigma, self.scalar_sigma]",
     "[c.gps_sigma] * 2 + [0.0, c.yaw_sigma, self.scalar_sigma]",
     "tests/test_sensors.py tests/test_sim.py"),
    # The numbers the project reports about itself.
    ("an_envs/bench.py", "value <= threshold if key in _AT_MOST else value >= threshold",
     "value >= threshold", "tests/test_bench.py"),
    ("an_envs/bench.py",
     '"mission_wall_s": (report["mission"]["wall_s"] * 600.0 / report["mission"]["sim_seconds"])',
     '"mission_wall_s": (report["mission"]["wall_s"])', "tests/test_bench.py"),
    ("an_envs/bench.py", "        value = ratio * issue_figure",
     "        value = ratio / issue_figure", "tests/test_bench.py"),
    ("an_envs/bench.py", '"machine_speed": peer_here / issue_figure,',
     '"machine_speed": issue_figure / peer_here,', "tests/test_bench.py"),
    ("baselines/reproduce.py",
     "    return all(x is not None and abs(x - target) <= tol for x in values)",
     "    return any(x is not None and abs(x - target) <= tol for x in values)",
     "tests/test_scenarios_cli.py"),
    ("baselines/reproduce.py", "            ok = min(done) >= 2 and all(",
     "            ok = all(", "tests/test_scenarios_cli.py"),
    ("baselines/reproduce.py", "all(BAND[0] <= v <= BAND[1] for v in vals),",
     "all(v <= BAND[1] for v in vals),", "tests/test_scenarios_cli.py"),
    ("baselines/reproduce.py", 'all(r["terminated_by"] == "C" for r in runs),',
     'any(r["terminated_by"] == "C" for r in runs),', "tests/test_scenarios_cli.py"),
)  # fmt: skip


def stale() -> list[int]:
    """The mutants whose text no longer occurs exactly once in their file."""
    return [i for i, (path, old, _, _) in enumerate(MUTANTS)
            if (ROOT / path).read_text().count(old) != 1]  # fmt: skip


def run(index: int) -> bool:
    """Apply mutant ``index``, run its tests, restore the file: True if a test failed."""
    path, old, new, tests = MUTANTS[index]
    file = ROOT / path
    source = file.read_text()
    file.write_text(source.replace(old, new))
    try:
        result = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", *tests.split()],
                                cwd=ROOT, capture_output=True, text=True)  # fmt: skip
    finally:
        file.write_text(source)
    return result.returncode != 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", help="comma-separated mutant indices (default: all)")
    parser.add_argument("--list", action="store_true", help="print the mutants and stop")
    args = parser.parse_args()
    chosen = range(len(MUTANTS)) if args.only is None else [int(i) for i in args.only.split(",")]
    if args.list:
        for i in chosen:
            path, old, new, tests = MUTANTS[i]
            print(f"{i:2d} {path}: {old.strip()!r} -> {new.strip()!r} ({tests})")
        return
    gone = stale()
    if gone:
        sys.exit(f"mutants {gone} no longer apply to the code: update MUTANTS")
    paths = sorted({MUTANTS[i][0] for i in chosen})
    dirty = subprocess.run(["git", "status", "--porcelain", "--", *paths], cwd=ROOT,
                           capture_output=True, text=True).stdout.strip()  # fmt: skip
    if dirty:
        sys.exit(f"commit or stash these first, which the mutants edit in place:\n{dirty}")
    counts = {"KILLED": 0, "SURVIVED": 0}
    for i in chosen:
        tic = time.perf_counter()
        verdict = "KILLED" if run(i) else "SURVIVED"
        counts[verdict] += 1
        path, old, new, _ = MUTANTS[i]
        print(f"{i:2d} {verdict:8s} {time.perf_counter() - tic:4.0f} s  {path}: "
              f"{old.strip()[:50]!r} -> {new.strip()[:40]!r}", flush=True)  # fmt: skip
    print(f"KILLED: {counts['KILLED']}; SURVIVED: {counts['SURVIVED']}")


if __name__ == "__main__":
    main()
