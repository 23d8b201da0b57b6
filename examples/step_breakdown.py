"""Where one env step's time goes: each stage of the engine timed in context.

    python examples/step_breakdown.py [--backend numpy|numba] [--task SourceSeeking] [--steps N]

Each stage the engine calls per step (the simulator, the 1 Hz refresh of the measured pose and
eq 9 gradient, the truth, the reward, the info and the observation) is wrapped with a
``time.perf_counter`` pair, on this env instance only, and the whole ``env.step`` through
``gym.make`` is timed around them; what is left is the env's own checks, the setpoint and
Gymnasium's wrappers. The figures are means in microseconds per step.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import an_envs  # noqa: F401  (registers the envs)


def _timed(obj, name: str, totals: dict[str, float], label: str) -> None:
    inner = getattr(obj, name)

    def wrapper(*args, **kwargs):
        tic = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            totals[label] += time.perf_counter() - tic

    setattr(obj, name, wrapper)


def breakdown(task: str, backend: str, steps: int) -> dict[str, float]:
    """Mean microseconds per step of each engine stage, and of the whole step."""
    env = gym.make(f"an_envs/{task}-v0", backend=backend)
    env.reset(seed=0)
    engine = env.unwrapped.engine
    action = np.zeros(env.action_space.shape, env.action_space.dtype)
    stages = {"simulator": (engine.sim, "step"), "refresh": (engine, "_refresh_measured"),
              "truth": (engine, "_truth"), "reward": (engine.task, "evaluate"),
              "info": (engine, "info"), "observation": (engine, "observe")}  # fmt: skip
    totals = dict.fromkeys(stages, 0.0)
    for label, (obj, name) in stages.items():
        _timed(obj, name, totals, label)
    for _ in range(500):  # warm up (and compile, with numba)
        env.step(action)
    totals.update(dict.fromkeys(stages, 0.0))
    tic = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    total = time.perf_counter() - tic
    out = {label: 1e6 * t / steps for label, t in totals.items()}
    out["env checks, setpoint, wrappers"] = 1e6 * (total - sum(totals.values())) / steps
    out["whole step"] = 1e6 * total / steps
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="numpy", choices=("numpy", "numba"))
    parser.add_argument("--task", default="SourceSeeking")
    parser.add_argument("--steps", type=int, default=20_000)
    args = parser.parse_args()
    for label, us in breakdown(args.task, args.backend, args.steps).items():
        print(f"{label:32s} {us:8.1f} us")


if __name__ == "__main__":
    main()
