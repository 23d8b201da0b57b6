"""Where one env step's time goes: each stage of the engine timed in context.

    python examples/step_breakdown.py [--backend numpy|numba] [--task SourceSeeking] [--steps N]
                                      [--num-envs B] [--out-of-phase] [--repeats K]

Each stage the engine calls per step (the simulator, the 1 Hz refresh of the measured pose and
eq 9 gradient, the truth, the reward, the info and the observation) is wrapped with a
``time.perf_counter`` pair, on this env instance only, and the whole step is timed around them;
what is left is the env's own checks, the setpoint and the wrappers. With NumPy the simulator's
own stages are timed too (they are part of its row): eq 8 with ``J`` and ``J^-1``, the substeps
of eq 2, the gust filters' normals and update, and the sensors. The numba backend runs them as
two compiled calls around one draw. The figures are means in microseconds per step.

``--num-envs 1`` (default) is one env through ``gym.make``; more is the native vector env
(``gym.make_vec``, ``vectorization_mode="vector_entry_point"``), which resets finished clusters
itself. Its clusters start together, so they take their 1 Hz samples on the same steps;
``--out-of-phase`` first resets a tenth of them on each of ten steps, so that a tenth sample on
every step, as in training once autoreset has spread them (``an_envs.bench.spread_samples``, as
``an-envs bench`` measures them out of phase).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import an_envs  # noqa: F401  (registers the envs)
from an_envs import bench

#: The simulator's own stages, timed inside its row (NumPy backend only).
SIM_STAGES = ("eq 8, J and J^-1", "substeps of eq 2", "gusts: normals and filters", "sensors")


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
              out_of_phase: bool = False, repeats: int = 1) -> dict[str, float]:  # fmt: skip
    """Mean microseconds per step of each engine stage, and of the whole step.

    With ``repeats`` blocks of ``steps`` steps, each figure is the lowest block mean: on a
    shared machine the slow blocks are the machine's.
    """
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
              "truth": (engine, "_truth"), "reward": (engine.task, "evaluate"),
              "info": (engine, "info"), "observation": (engine, "observe")}  # fmt: skip
    if backend == "numpy":
        stages.update(zip(SIM_STAGES, ((sim, "_vehicle_input"), (sim.vehicle, "advance"),
                                       (sim.wind, "step"), (sim, "_measure"))))  # fmt: skip
    totals = dict.fromkeys(stages, 0.0)
    for label, (obj, name) in stages.items():
        _timed(obj, name, totals, label)
    if out_of_phase:
        bench.spread_samples(env, action)
        if len(np.unique(sim._since_sample)) < bench.SPREAD_STEPS:  # the sensor clocks, spread
            raise RuntimeError("out of phase: the clusters still sample on the same steps")
    for _ in range(max(20, 500 // num_envs)):  # warm up (and compile, with numba)
        env.step(action)
    best: dict[str, float] = {}
    for _ in range(repeats):  # each figure is the lowest of the blocks' means
        totals.update(dict.fromkeys(stages, 0.0))
        tic = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(action)
            if num_envs == 1 and (terminated or truncated):
                env.reset()
        total = time.perf_counter() - tic
        out = {label: 1e6 * t / steps for label, t in totals.items()}
        outer = sum(t for label, t in totals.items() if label not in SIM_STAGES)
        out["env checks, setpoint, wrappers"] = 1e6 * (total - outer) / steps
        out["whole step"] = 1e6 * total / steps
        best = {k: min(v, best.get(k, v)) for k, v in out.items()}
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
    args = parser.parse_args()
    if args.out_of_phase and args.num_envs < bench.SPREAD_STEPS:
        parser.error("--out-of-phase needs --num-envs of at least 10")
    steps = args.steps or max(200, 20_000 // args.num_envs)
    out = breakdown(args.task, args.backend, steps, args.num_envs, args.out_of_phase,
                    args.repeats)  # fmt: skip
    for label, us in out.items():
        indent = "  " if label in SIM_STAGES else ""
        print(f"{indent + label:34s} {us:9.1f} us")


if __name__ == "__main__":
    main()
