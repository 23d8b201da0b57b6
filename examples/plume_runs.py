"""Fig. 23's plume mission on the paper's scenarios, judged by the policy's own state machine.

    python examples/plume_runs.py [--scenarios plume-1-1 ...] [--seeds 0 1 2]
                                  [--transition-b read|printed] [--descent ring|trend]
                                  [--workers 2]
    python examples/plume_runs.py --scenarios plume-1-3 --seeds 4 --samples 120 160
    python examples/plume_runs.py --scenarios plume-2-vertical-x2 --start 0 150 70 90

The env's own judge (ground truth) is switched off (``min_follow`` beyond reach), so each run
lasts until the scripted policy's Transition B or the scenario's time limit. For each run it
prints Transition A1's and B's times, the number of transitions, and how far the cluster point
moved outward along the true plume axis in each of States 1, 2 and 3, as the env's judge counts
it (``baselines.runner.outward_by_state``; negative: toward the source), then where it ended:
its altitude and its distance from the axis, and the mean length RMS up to Transition B
(``baselines.runner.formation_rms``, as the report's).
``--start X Y Z YAW_DEG`` flies every listed scenario from that start instead of its own.
``--samples T0 T1`` instead prints every 1 Hz sample of each run between T0 and T1 seconds: the
policy's state, eq 27's prominence measured and true, eq 29's differentials (along the prism,
and the magnitude of the two across it), robot 1's distance from the true axis and its altitude.
docs/paper-notes.md quotes these tables.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import gymnasium as gym
import numpy as np

import an_envs  # noqa: F401  (registers the envs)
from an_envs.missions import plume_prominence
from an_envs.scenarios import load_scenario
from baselines import PlumeState
from baselines.primitives import plume_differentials
from baselines.reproduce import PLUME_JUDGE_OFF
from baselines.runner import formation_rms, outward_by_state, scripted_policy

SCENARIOS = ("plume-1-1", "plume-1-2", "plume-1-3", "plume-1-4", "plume-2")


def fly(name: str, seed: int, options: dict, window: tuple | None = None,
        start: tuple | None = None) -> dict:  # fmt: skip
    """One run; the outward displacement per state, in m, and the policy's transition times.

    ``options`` go over the scenario's own ``[policy]`` ones. With ``window = (t0, t1)`` the
    result also lists the samples taken in it (``"samples"``).
    """
    scenario = load_scenario(name)
    kwargs = {**scenario.env_kwargs, **PLUME_JUDGE_OFF}
    if start is not None:
        x, y, z, yaw_deg = start
        kwargs["start"] = (x, y, z, np.radians(yaw_deg))
    env = gym.make(scenario.env_id, max_episode_steps=scenario.max_episode_steps, **kwargs)
    engine = env.unwrapped.engine
    obs, _ = env.reset(seed=seed)
    policy = scripted_policy(scenario, env, options)
    plume = engine.task.plume
    # The path as baselines.runner records it: the step to points[k] flown in states[k].
    points, states, times = [engine.truth.point[0].copy()], [0], [0.0]
    lengths = [engine.truth.cluster[0, engine.kin.length_index]]
    samples = []
    done = False
    while not done:
        action, _ = policy.predict(obs)
        states.append(int(policy.machine.state[0]))
        obs, _, terminated, truncated, _ = env.step(action)
        point = engine.truth.point
        t = float(engine.truth.t[0])
        points.append(point[0].copy())
        times.append(t)
        lengths.append(engine.truth.cluster[0, engine.kin.length_index])
        if window is not None and window[0] <= t <= window[1] and engine.sim.sampled[0]:
            readings = engine.sim.measurement.reading
            d = plume_differentials(readings)[0]
            off, _ = plume.axis_offset(point, 0.0)
            prominence = plume_prominence(readings)[0], plume_prominence(engine.truth.readings)[0]
            samples.append(
                (
                    t,
                    int(policy.machine.state[0]),
                    *map(float, prominence),
                    float(d[0]),
                    float(np.hypot(d[1], d[2])),
                    float(off[0]),
                    float(point[0, 2]),
                )
            )
        done = terminated or truncated or policy.machine.state[0] == PlumeState.DONE
    path = {"point": np.array(points), "state": np.array(states), "t": np.array(times)}
    outward = outward_by_state(engine.task, path)
    prev = path["point"][-1:]
    offset, _ = plume.axis_offset(prev, 0.0)
    setpoints = engine.targets[0, engine.kin.length_index]
    rms = formation_rms("PlumeFollowing", np.array(lengths), setpoints, path["state"])
    log = policy.machine.log
    a1 = [r.t for r in log if r.cause.startswith("A1")]
    b = [r.t for r in log if r.cause.startswith("B")]
    return {
        "scenario": name, "seed": seed, "A1": a1[0] if a1 else None, "B": b[0] if b else None,
        "transitions": len(log), "outward": outward, "z": float(prev[0, 2]),
        "offset": float(offset[0]), "rms": float(np.mean(rms)), "samples": samples,
    }  # fmt: skip


def _row(r: dict) -> str:
    def t(v):
        return "-" if v is None else f"{v:.0f}"

    moved = " / ".join(f"{r['outward'][s]:+.0f}" for s in PlumeState if s != PlumeState.DONE)
    return (f"| {r['scenario']} | {r['seed']} | {t(r['A1'])} | {t(r['B'])} | {r['transitions']} "
            f"| {moved} | {r['z']:.0f} | {r['offset']:.0f} | {r['rms']:.2f} |")  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    # Unset, each keeps the scenario's own (plume-1-3-trend's descent) or the policy's default.
    parser.add_argument("--transition-b", default=None, choices=("read", "printed"))
    parser.add_argument("--descent", default=None, choices=("ring", "trend"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--samples", type=float, nargs=2, metavar=("T0", "T1"), default=None)
    parser.add_argument("--start", type=float, nargs=4, metavar=("X", "Y", "Z", "YAW_DEG"),
                        help="fly from this start instead of the scenario's")  # fmt: skip
    args = parser.parse_args(argv)
    window = None if args.samples is None else tuple(args.samples)
    start = None if args.start is None else tuple(args.start)
    given = {"transition_b": args.transition_b, "descent": args.descent}
    options = {k: v for k, v in given.items() if v is not None}
    jobs = [(n, s, options, window, start) for n in args.scenarios for s in args.seeds]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(fly, *zip(*jobs)))
    print(f"policy options over each scenario's own: {options or 'none'}")
    if window is not None:
        for r in rows:
            print(f"{r['scenario']}, seed {r['seed']}")
            print("| t (s) | state | prominence measured / true | eq 29 along / across "
                  "| off the axis (m) | z (m) |")  # fmt: skip
            print("|---|---|---|---|---|---|")
            for t, st, pm, pt, along, across, off, z in r["samples"]:
                print(f"| {t:.0f} | {PlumeState(st).name} | {pm:.2f} / {pt:.2f} | "
                      f"{along:.1f} / {across:.1f} | {off:.1f} | {z:.1f} |")  # fmt: skip
        return
    print("| scenario | seed | A1 (s) | B (s) | transitions | outward in States 1 / 2 / 3 (m) "
          "| final z (m) | off the axis (m) | length RMS to B (m) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(_row(r))


if __name__ == "__main__":
    main()
