"""Where one env step's time goes: each stage of the engine timed in context.

    python examples/step_breakdown.py [--backend numpy|numba] [--task SourceSeeking] [--steps N]
                                      [--num-envs B]

Each stage the engine calls per step (the simulator, the 1 Hz refresh of the measured pose and
eq 9 gradient, the truth, the reward, the info and the observation) is wrapped with a
``time.perf_counter`` pair, on this env instance only, and the whole step is timed around them;
what is left is the env's own checks, the setpoint and the wrappers. With NumPy the simulator's
own stages are timed too (they are part of its row): eq 8 with ``J`` and ``J^-1``, the substeps
of eq 2, the gust filters' normals and update, and the sensors. The numba backend runs them as
one compiled call. The figures are means in microseconds per step.

``--num-envs 1`` (default) is one env through ``gym.make``; more is the native vector env
(``gym.make_vec``, ``vectorization_mode="vector_entry_point"``), which resets finished clusters
itself.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import an_envs  # noqa: F401  (registers the envs)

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


def breakdown(task: str, backend: str, steps: int, num_envs: int = 1) -> dict[str, float]:
    """Mean microseconds per step of each engine stage, and of the whole step."""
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
    for _ in range(max(20, 500 // num_envs)):  # warm up (and compile, with numba)
        env.step(action)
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
    return out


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
    args = parser.parse_args()
    steps = args.steps or max(200, 20_000 // args.num_envs)
    for label, us in breakdown(args.task, args.backend, steps, args.num_envs).items():
        indent = "  " if label in SIM_STAGES else ""
        print(f"{indent + label:34s} {us:9.1f} us")


if __name__ == "__main__":
    main()
