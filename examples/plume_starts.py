"""When Fig. 23's machine acquires the plume (Transition A1) from a grid of starts.

    python examples/plume_starts.py plume-1-3 --seeds 2 3 4 --paper 99 [--workers 2]

The paper gives no start points. This flies the scenario's scripted mission from every start of
a grid (x, y in -100 ... 150 m, z = 40 or 70 m, yaw 0, 90, 180 or -90 degrees), with the env's
judge off, until A1 or ``--t-max`` seconds, and lists the starts whose A1 lies within
``--tolerance`` of the paper's time on every seed, closest first. docs/scenarios.md says which
one the shipped scenario uses and what this printed.
"""

from __future__ import annotations

import argparse
import itertools
from concurrent.futures import ProcessPoolExecutor

import gymnasium as gym
import numpy as np

import an_envs  # noqa: F401  (registers the envs)
from an_envs.scenarios import load_scenario
from baselines import PlumeState
from baselines.reproduce import PLUME_JUDGE_OFF
from baselines.runner import scripted_policy

XS, YS, ZS = (-100, -50, 0, 50, 100), (-100, -50, 0, 50, 100, 150), (40, 70)
YAWS_DEG = (0, 90, 180, -90)


def acquisition_time(name: str, start: tuple, seed: int, t_max: float) -> float | None:
    """Sim time of Transition A1 from ``start`` (x, y, z m, yaw degrees), or None by ``t_max``."""
    scenario = load_scenario(name)
    x, y, z, yaw = start
    kwargs = {**scenario.env_kwargs, **PLUME_JUDGE_OFF, "start": (x, y, z, np.radians(yaw))}
    env = gym.make(scenario.env_id, max_episode_steps=round(t_max / scenario.dt), **kwargs)
    obs, _ = env.reset(seed=seed)
    policy = scripted_policy(scenario, env)
    while True:
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        if policy.machine.state[0] != PlumeState.LOCATE_PLUME:
            return float(info["sim_time"])
        if terminated or truncated:
            return None


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--seeds", type=int, nargs="+", required=True)
    parser.add_argument("--paper", type=float, required=True, help="the paper's A1 time, s")
    parser.add_argument("--tolerance", type=float, default=60.0, help="s (the report's)")
    parser.add_argument("--t-max", type=float, default=220.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--top", type=int, default=10)
    args = parser.parse_args(argv)
    starts = list(itertools.product(XS, YS, ZS, YAWS_DEG))
    jobs = [(args.scenario, s, seed, args.t_max) for s in starts for seed in args.seeds]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        times = list(pool.map(acquisition_time, *zip(*jobs), chunksize=4))
    by_start: dict[tuple, list] = {}
    for (_, start, _, _), t in zip(jobs, times):
        by_start.setdefault(start, []).append(t)
    near = {
        s: ts for s, ts in by_start.items()
        if all(t is not None and abs(t - args.paper) <= args.tolerance for t in ts)
    }  # fmt: skip
    print(f"{args.scenario}: {len(starts)} starts, seeds {args.seeds}; A1 within "
          f"{args.tolerance:g} s of {args.paper:g} s on every seed from {len(near)}")  # fmt: skip
    print("| start (x, y, z m, yaw deg) | A1 per seed (s) |")
    print("|---|---|")
    ranked = sorted(near.items(), key=lambda kv: max(abs(t - args.paper) for t in kv[1]))
    for start, ts in ranked[: args.top]:
        print(f"| {start} | {', '.join(f'{t:.0f}' for t in ts)} |")


if __name__ == "__main__":
    main()
