"""Fly each task's scripted baseline (the paper's primitives and state machines) and report.

    python examples/scripted_baselines.py [--tasks SourceSeeking IsosurfaceNavigation ...]
                                          [--seeds 3]

For each task and seed it prints whether the episode succeeded, the sim time it ended at, the
return, and the baseline's state-machine transitions.
"""

import argparse
import time

import gymnasium as gym

import an_envs  # noqa: F401  (registers the ids)
import baselines
from an_envs.envs import MAX_EPISODE_STEPS

PROGRESS = ("slices_completed", "n_des", "prominence", "distance_to_source", "surface_error")


def run(task: str, seed: int, max_steps: int | None = None):
    env = gym.make(f"an_envs/{task}-v0", max_episode_steps=max_steps)
    obs, _ = env.reset(seed=seed)
    policy = baselines.for_env(env)
    total, tic = 0.0, time.perf_counter()
    while True:
        action, _ = policy.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        if terminated or truncated:
            break
    log = getattr(getattr(policy, "machine", None), "log", [])
    return info, total, time.perf_counter() - tic, log


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(MAX_EPISODE_STEPS))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument(
        "--max-steps",
        type=int,
        default=None,
        help="override the registered episode length (control steps)",
    )
    args = parser.parse_args()
    for task in args.tasks:
        for seed in range(args.seeds):
            info, total, wall, log = run(task, seed, args.max_steps)
            extra = "".join(f"  {k}={float(info[k]):.1f}" for k in PROGRESS if k in info)
            print(f"{task:22s} seed {seed}: success={bool(info['is_success'])!s:5s} "
                  f"t_end={float(info['sim_time']):7.1f} s  return={total:8.1f}  "
                  f"wall={wall:5.1f} s{extra}")  # fmt: skip
            for rec in log:
                print(f"    t={rec.t:7.1f} s  {rec.source} -> {rec.target}  ({rec.cause})")


if __name__ == "__main__":
    main()
