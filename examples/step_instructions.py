"""Two source trees' single-env step, counted in machine instructions under valgrind.

    python examples/step_instructions.py OLD_TREE [NEW_TREE] [--backend numpy|numba]
                                         [--api gym|pettingzoo|mission] [--steps 200]
                                         [--rate-hz HZ] [--cases a,b]

Wall-clock ratios on a shared machine need many paired rounds (``single_env_ab.py``), and still
carry a few percent of noise. ``valgrind --tool=callgrind`` counts the instructions a program
executes instead, which do not depend on what else the machine runs: the same tree, inputs and
environment give the same count. This builds the same envs as ``single_env_ab.py`` (its
``STEP_MAKERS``) in one process per tree and case, warms each up for 300 steps, then counts only
the ``--steps`` steps run inside ``functools.reduce`` (``--toggle-collect=functools_reduce``), so
that imports, code generation and warmup are left out. It prints each tree's instructions per
step and the ratio old over new.

An instruction count is not a time: a cache miss or a slow division costs more than an addition,
and valgrind runs the code about 50x slower. It is a noise-free proxy for the interpreter-bound
step of one env, where most of the time is NumPy's and Python's per-call overhead; the timed ratio
is still ``single_env_ab.py``'s. ``--steps`` should be a multiple of the sensor's period in steps
(10 by default), so that each count takes in the same share of 1 Hz samples. ``--keep DIR`` keeps
callgrind's outputs; ``callgrind_annotate --inclusive=yes DIR/callgrind.new.tetrahedron.out``
then shows which C functions (NumPy's ufunc dispatch, array creation, the interpreter) the
instructions went to. ``--field`` counts one cluster's field values at its drones (the truth's
read of eq D1, once a step; ``--stages``' "field at the drones") on both trees instead of whole
steps. ``--stages`` counts each stage of the new
tree's step alone, called as the step calls it (eq 8, the substeps, the gusts, the sensors, the
truth's kinematics and field, the reward, the observation and the refresh at a sample),
``--steps`` calls each: a map of the step in instructions.

The numba backend counts too in principle, but importing numba and loading its compiled code
under valgrind takes far longer than the NumPy run: one count of the numba single env had not
finished after 50 minutes here, against 2-3 minutes for NumPy's.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from single_env_ab import CASES, WARMED_STEP, check_trees, tree_parser  # noqa: E402

_COUNTED = (
    WARMED_STEP
    + r"""
import functools

functools.reduce(lambda _, __: step(), range(int(sys.argv[5])), None)  # only this is counted
"""
)


#: ``--stages``: what each stage of one env's step costs, each counted alone, called as the step
#: calls it, from ``sys.argv[1:]`` (backend, case, stage, calls).
_STAGE = r"""
import functools, sys
import gymnasium as gym
import numpy as np
from an_envs import bench

env = gym.make(f"an_envs/{bench.TASK_BY_CLUSTER[sys.argv[2]]}-v0", backend=sys.argv[1])
env.reset(seed=0)
action = bench._env_action(env.action_space)
for _ in range(300):
    env.step(action)
engine = env.unwrapped.engine
sim, task = engine.sim, engine.task
setpoint = engine._setpoint
arrays = (setpoint.position, setpoint.velocity, setpoint.velocity_mask)
no_sample = np.zeros(1, bool)


def refresh():
    sim.sampled = np.ones(1, bool)  # as after a 1 Hz sample, which is when it computes
    engine._refresh_measured()


STAGES = {
    "whole step": lambda: env.step(action),
    "eq 8 at the held pose": lambda: sim._vehicle_input(sim.measurement, arrays, None),
    "substeps of eq 2": lambda: sim.vehicle.advance(sim.state, sim.last_input, sim.last_wind,
                                                     sim.substeps, wrap_yaw=True),
    "gusts": lambda: (sim.wind.velocity(sim.wind_state), sim.wind.step(sim.wind_state, sim.rng)),
    "sensors, no sample": lambda: sim._measure(sim.state, sim.t, sim.measurement,
                                               sample=no_sample),
    "true KIN": lambda: sim.kin.forward_of_drones(sim.state.pos, sim.state.yaw),
    "field at the drones": lambda: sim._field_values(sim.state.pos, sim.t),
    "reward": lambda: task.evaluate(engine.truth, engine.truth, engine.dt),
    "observation": engine.observe,
    "refresh, per sample": refresh,
}
if sys.argv[3] == "all":  # a check that every stage runs, outside valgrind
    for stage in STAGES.values():
        stage()
    print("|".join(STAGES))
    sys.exit()
stage = STAGES[sys.argv[3]]
for _ in range(30):
    stage()
functools.reduce(lambda _, __: stage(), range(int(sys.argv[4])), None)
"""

#: The stages ``--stages`` counts, in the order it prints them (``_STAGE``'s ``STAGES``).
STAGES = ("whole step", "eq 8 at the held pose", "substeps of eq 2", "gusts",
          "sensors, no sample", "true KIN", "field at the drones", "reward", "observation",
          "refresh, per sample")  # fmt: skip


def callgrind_count(program: str, args: list[str], env: dict[str, str], cwd: str,
                    keep: Path | None = None) -> int:  # fmt: skip
    """Instructions executed inside ``functools.reduce`` by ``python -c program *args``.

    ``keep``, if given, is where callgrind's own output is copied, for ``callgrind_annotate``.
    """
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        # One BLAS thread: an idle OpenBLAS worker spins, and valgrind counts its spinning.
        run_env = dict(env, OPENBLAS_NUM_THREADS="1", PYTHONHASHSEED="0")
        cmd = ["valgrind", "--tool=callgrind", "--collect-atstart=no",
               "--toggle-collect=functools_reduce", f"--callgrind-out-file={out}",
               sys.executable, "-c", program, *args]  # fmt: skip
        run = subprocess.run(cmd, cwd=cwd, env=run_env, capture_output=True, text=True)
        if run.returncode != 0 or not out.is_file():
            raise RuntimeError(f"callgrind failed ({' '.join(args)}):\n{run.stderr[-2000:]}")
        if keep is not None:
            shutil.copyfile(out, keep)
        for line in out.read_text().splitlines():
            if line.startswith(("summary:", "totals:")):
                return int(line.split()[1])
    raise RuntimeError(f"callgrind wrote no total ({' '.join(args)})")


def count(tree: Path, backend: str, api: str, case: str, steps: int,
          rate_hz: float | None = None, keep: Path | None = None,
          field: bool = False) -> int:  # fmt: skip
    """Instructions executed by ``steps`` steps of ``case`` on ``tree``, under callgrind.

    With ``field``, ``steps`` calls of the field values at the drones instead (``--field``).
    """
    if field:  # the stage of --stages, on both trees
        program, args = _STAGE, [backend, case, "field at the drones", str(steps)]
    else:
        program = _COUNTED
        args = [backend, case, api, "none" if rate_hz is None else repr(rate_hz), str(steps)]
    env = dict(os.environ, PYTHONPATH=str(tree))
    # Started outside both trees, so that each imports an_envs from its own PYTHONPATH only.
    return callgrind_count(program, args, env, tree.anchor, keep)


def print_stages(tree: Path, backend: str, cases: tuple[str, ...], calls: int) -> None:
    """Instructions per call of each of :data:`STAGES`, for each case, on ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    jobs = [(case, stage) for case in cases for stage in STAGES]
    with ThreadPoolExecutor(max_workers=2) as pool:
        counts = list(pool.map(lambda job: callgrind_count(
            _STAGE, [backend, job[0], job[1], str(calls)], env, tree.anchor), jobs))  # fmt: skip
    for (case, stage), n in zip(jobs, counts):
        print(f"{case} {backend}: {stage:24s} {n / calls:>11,.0f} instructions per call")


def main(argv: list[str] | None = None) -> None:
    parser = tree_parser(__doc__)
    parser.add_argument(
        "--cases", default=None, help="comma-separated subset of the api's cases (default: all)"
    )
    parser.add_argument("--keep", type=Path, default=None,
                        help="a folder to keep callgrind's outputs in, one per tree and case, "
                             "for callgrind_annotate")  # fmt: skip
    parser.add_argument("--stages", action="store_true",
                        help="count each stage of one env's step alone, on NEW_TREE only "
                             "(--api gym); OLD_TREE is still checked")  # fmt: skip
    parser.add_argument("--field", action="store_true",
                        help="count one cluster's field values at its drones, the truth's call "
                             "of eq D1 each step, instead of whole steps (--api gym)")  # fmt: skip
    args = parser.parse_args(argv)
    if (args.field or args.stages) and (args.api != "gym" or args.rate_hz is not None):
        parser.error("--field and --stages count parts of the gym envs' step: they take --api "
                     "gym alone")  # fmt: skip
    if args.field and args.stages:
        parser.error("--field is one of --stages' stages: give one or the other")
    if shutil.which("valgrind") is None:
        parser.error("valgrind is not installed (Debian: apt-get install valgrind)")
    check_trees(parser, args)
    cases = CASES[args.api] if args.cases is None else tuple(args.cases.split(","))
    unknown = [c for c in cases if c not in CASES[args.api]]
    if unknown:
        parser.error(f"--cases {unknown} not among {args.api}'s cases {CASES[args.api]}")
    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
    if args.stages:
        print_stages(args.new.resolve(), args.backend, cases, args.steps)
        return
    jobs = [(name, tree.resolve(), case) for case in cases
            for name, tree in (("old", args.old), ("new", args.new))]  # fmt: skip

    def run(job):
        name, tree, case = job
        keep = None if args.keep is None else args.keep / f"callgrind.{name}.{case}.out"
        return count(tree, args.backend, args.api, case, args.steps, args.rate_hz, keep,
                     args.field)  # fmt: skip

    # Two at a time: each valgrind process runs on one core.
    with ThreadPoolExecutor(max_workers=2) as pool:
        counts = list(pool.map(run, jobs))
    for i, case in enumerate(cases):
        old, new = counts[2 * i] / args.steps, counts[2 * i + 1] / args.steps
        what = "field call" if args.field else "step"
        print(f"{args.api} {args.backend} {case}: old {old:,.0f} instructions per {what}, "
              f"new {new:,.0f}; old/new {old / new:.3f}x")  # fmt: skip


if __name__ == "__main__":
    main()
