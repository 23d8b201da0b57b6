"""Where one env step's time goes: each stage of the engine timed in context.

    python examples/step_breakdown.py [--backend numpy|numba] [--task SourceSeeking] [--steps N]
                                      [--num-envs B] [--out-of-phase] [--repeats K] [--by-sample]

Each stage the engine calls per step (the simulator, the 1 Hz refresh of the measured pose and
eq 9 gradient, the truth, the reward, the info and the observation) is wrapped with a
``time.perf_counter`` pair, on this env instance only, and the whole step is timed around them;
what is left is the env's own checks, the setpoint and the wrappers. With NumPy the simulator's
own stages are timed too (they are part of its row): eq 8 with ``J`` and ``J^-1``, the substeps
of eq 2, the gust filters' normals and update, and the sensors. The numba backend runs them as
two compiled calls around one draw, and its own stages are those: the first compiled call (eq 8
to eq 2, numba's unboxing of its arguments included), the period's draws (the normals and the
second call) and the sensors (the field at the drones, at a sample, is the truth's on the other
steps, so it has no row of its own here). The figures are means in microseconds per step.

``--num-envs 1`` (default) is one env through ``gym.make``; more is the native vector env
(``gym.make_vec``, ``vectorization_mode="vector_entry_point"``), which resets finished clusters
itself. Its clusters start together, so they take their 1 Hz samples on the same steps;
``--out-of-phase`` first resets a tenth of them on each of ten steps, so that a tenth sample on
every step, as in training once autoreset has spread them (``an_envs.bench.spread_samples``, as
``an-envs bench`` measures them out of phase).

``--by-sample`` prints each stage twice: its mean over the steps on which the clusters take their
1 Hz sample (GPS, compass and readings; every tenth step by default) and over the others. A
sample's work (the field at the drones, the measured pose, eq 9, the observation rebuilt) falls
on those steps alone, so the whole step's mean hides a step of about twice the others' cost.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import an_envs  # noqa: F401  (registers the envs)
from an_envs import bench
from an_envs.cluster import _numba

#: The simulator's own stages, timed inside its row, with NumPy and with numba.
SIM_STAGES = ("eq 8, J and J^-1", "substeps of eq 2", "gusts: normals and filters", "sensors")
NUMBA_SIM_STAGES = ("compiled period, eq 8 to eq 2", "normals, filters and rates", "sensors")
_INNER = frozenset(SIM_STAGES + NUMBA_SIM_STAGES)


def _timed(obj, name: str, totals: dict[str, float], label: str) -> None:
    inner = getattr(obj, name)

    def wrapper(*args, **kwargs):
        tic = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            totals[label] += time.perf_counter() - tic

    setattr(obj, name, wrapper)


def breakdown(task: str, backend: str, steps: int, num_envs: int = 1,
              out_of_phase: bool = False, repeats: int = 1,
              by_sample: bool = False) -> dict[str, float]:  # fmt: skip
    """Mean microseconds per step of each engine stage, and of the whole step.

    With ``repeats`` blocks of ``steps`` steps, each figure is the lowest block mean: on a
    shared machine the slow blocks are the machine's. With ``by_sample`` each label ``L`` is
    two, ``"L, sampling steps"`` and ``"L, other steps"``: means over the steps on which a
    cluster sampled (any, in a batch) and over the others; ``"steps, sampling steps"`` and
    ``"steps, other steps"`` then count the steps of each kind in the last block (not
    microseconds).
    """
    if by_sample and out_of_phase:
        raise ValueError("by_sample needs clusters in phase: out of phase some sample every step")
    if num_envs == 1:
        env = gym.make(f"an_envs/{task}-v0", backend=backend)
    else:
        env = gym.make_vec(f"an_envs/{task}-v0", num_envs=num_envs,
                           vectorization_mode="vector_entry_point", backend=backend)  # fmt: skip
    env.reset(seed=0)
    engine = env.unwrapped.engine
    sim = engine.sim
    action = np.zeros(env.action_space.shape, env.action_space.dtype)
    stages = {"simulator": (sim, "step"), "refresh": (engine, "_refresh_measured"),
              "truth": (engine, "_truth"),
              "reward": (engine.task, "evaluate_one" if num_envs == 1 else "evaluate"),
              "info": (engine, "info_row" if num_envs == 1 else "info"),
              "observation": (engine, "observe")}  # fmt: skip
    if backend == "numpy":
        stages.update(zip(SIM_STAGES, ((sim, "_vehicle_input"), (sim.vehicle, "advance"),
                                       (sim.wind, "step"), (sim, "_measure"))))  # fmt: skip
    else:  # the first compiled call, serial or in chunks (an_envs.cluster._numba.for_batch)
        period = sim._period
        big = num_envs >= _numba.PARALLEL_MIN
        stages.update(zip(NUMBA_SIM_STAGES, ((period, "_chunks_fn" if big else "_fn"),
                                             (period, "draws"), (sim, "_measure"))))  # fmt: skip
    totals = dict.fromkeys(stages, 0.0)
    for label, (obj, name) in stages.items():
        _timed(obj, name, totals, label)
    if out_of_phase:
        bench.spread_samples(env, action)
        if len(np.unique(sim._since_sample)) < bench.SPREAD_STEPS:  # the sensor clocks, spread
            raise RuntimeError("out of phase: the clusters still sample on the same steps")
    for _ in range(max(20, 500 // num_envs)):  # warm up (and compile, with numba)
        env.step(action)
    kinds = ("sampling steps", "other steps") if by_sample else ("",)
    best: dict[str, float] = {}
    for _ in range(repeats):  # each figure is the lowest of the blocks' means
        sums = {kind: dict.fromkeys([*stages, "whole step"], 0.0) for kind in kinds}
        counts = dict.fromkeys(kinds, 0)
        for _ in range(steps):
            totals.update(dict.fromkeys(stages, 0.0))
            tic = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(action)
            kind = kinds[0] if not by_sample or sim.sampled.any() else kinds[1]
            if num_envs == 1 and (terminated or truncated):
                env.reset()  # timed with the step that ended the episode, as a user's loop runs
            toc = time.perf_counter()
            for label, t in totals.items():
                sums[kind][label] += t
            sums[kind]["whole step"] += toc - tic
            counts[kind] += 1
        out = {}
        for kind in kinds:
            k = max(counts[kind], 1)
            stage_sums = sums[kind]
            part = {label: 1e6 * t / k for label, t in stage_sums.items() if label != "whole step"}
            outer = sum(t for label, t in part.items() if label not in _INNER)
            part["env checks, setpoint, wrappers"] = 1e6 * stage_sums["whole step"] / k - outer
            part["whole step"] = 1e6 * stage_sums["whole step"] / k
            suffix = f", {kind}" if by_sample else ""
            out.update({label + suffix: us for label, us in part.items()})
        best = {k: min(v, best.get(k, v)) for k, v in out.items()}
    if by_sample:  # the last block's: a reset restarts the sensor clock, so blocks may differ
        best.update({f"steps, {kind}": counts[kind] for kind in kinds})
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="numpy", choices=("numpy", "numba"))
    parser.add_argument("--task", default="SourceSeeking")
    parser.add_argument(
        "--steps",
        type=int,
        default=None,
        help="steps to time (default: 20,000 for one env, fewer for a batch)",
    )
    parser.add_argument("--num-envs", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=1,
                        help="blocks of --steps; each figure is the lowest block mean")  # fmt: skip
    parser.add_argument("--out-of-phase", action="store_true",
                        help="clusters sampling on different steps (a batch only)")  # fmt: skip
    parser.add_argument("--by-sample", action="store_true",
                        help="means over the sampling steps and the others apart")  # fmt: skip
    args = parser.parse_args()
    if args.out_of_phase and args.num_envs < bench.SPREAD_STEPS:
        parser.error("--out-of-phase needs --num-envs of at least 10")
    steps = args.steps or max(200, 20_000 // args.num_envs)
    try:
        out = breakdown(args.task, args.backend, steps, args.num_envs, args.out_of_phase,
                        args.repeats, args.by_sample)  # fmt: skip
    except ValueError as exc:  # a bad combination of options, or of the env's arguments
        parser.error(str(exc))
    for label, value in out.items():
        stage = label.removesuffix(", sampling steps").removesuffix(", other steps")
        indent = "  " if stage in _INNER else ""
        unit = "" if label.startswith("steps, ") else " us"
        print(f"{indent + label:48s} {value:9.1f}{unit}")


if __name__ == "__main__":
    main()
