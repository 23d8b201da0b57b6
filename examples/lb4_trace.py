"""Robot 4 and LB4, traced: why the tetrahedron cannot fly without saturation, and LB4 with it.

    python examples/lb4_trace.py [--scenario seek-static-4] [--seed N]
                                 [--noise off] [--wind off] [--saturate]

Flies the scenario with its scripted policy and ``VehicleParams(saturate=False)`` (``--saturate``
keeps App. A's clip to [-1, 1], as shipped) and prints, whenever the true LB4 error has doubled
since the last line, and every 50 s: the time, the LB4 error, the largest autopilot command
of any drone, robot 4's command (x, y, z, yaw) and its azimuth ``alpha`` and declination ``xi``
(eq B16-B17) in degrees. It stops when the LB4 error passes 1 km or the episode ends, then
prints the LB4 error's RMS and mean over the run and the share of steps on which some drone's
vertical command was at +-1 or beyond (at the clip, with ``--saturate``), with the RMS over
those steps and over the others.
docs/paper-notes.md ("Trial IV's heading error", "Formation RMS error") quotes what it prints.
"""

from __future__ import annotations

import argparse

import numpy as np

from an_envs.scenarios import load_scenario
from baselines import for_env
from baselines.runner import make_env


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="seek-static-4")
    parser.add_argument("--seed", type=int, default=None, help="the scenario's own by default")
    parser.add_argument("--noise", choices=("paper", "off"), default="paper")
    parser.add_argument("--wind", choices=("paper", "off"), default="paper")
    parser.add_argument("--saturate", action="store_true", help="keep the clip to [-1, 1]")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    if scenario.task == "PlumeFollowing":
        parser.error("a tetrahedron scenario is needed: LB4, alpha and xi are its variables")
    # Over the scenario's own [vehicle] table (the -vertical-x2 departures' Ku_z), not instead.
    vehicle = {**scenario.env_kwargs.get("vehicle", {}), "saturate": args.saturate}
    kwargs: dict = {"vehicle": vehicle}
    kwargs.update({k: "off" for k in ("noise", "wind") if getattr(args, k) == "off"})
    env = make_env(scenario, **kwargs)
    seed = scenario.seed if args.seed is None else args.seed
    obs, _ = env.reset(seed=seed)
    policy = for_env(env)
    engine = env.unwrapped.engine
    names = list(engine.kin.names)
    lb4, alpha, xi = (names.index(n) for n in ("LB4", "alpha", "xi"))
    print(f"{args.scenario}, seed {seed}, saturate={args.saturate}, noise {args.noise}, "
          f"wind {args.wind}")  # fmt: skip
    shown, next_time = 1.0, 0.0
    errors, clipped = [], []
    done = False
    while not done:
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, _ = env.step(action)
        done = terminated or truncated
        t = float(engine.truth.t[0])
        C = engine.truth.cluster[0]
        err = float(C[lb4] - engine.targets[0, lb4])
        u = engine.sim.last_input[0]
        errors.append(err)
        clipped.append(bool(np.abs(u[:, 2]).max() >= 1.0))
        if abs(err) >= 2.0 * shown or t >= next_time or done or abs(err) > 1e3:
            print(f"t = {t:6.1f} s  LB4 error {err:10.3g} m  largest |u| {np.abs(u).max():9.3g}  "
                  f"robot 4 u {np.array2string(u[3], precision=2, suppress_small=True)}  "
                  f"alpha {np.degrees(C[alpha]):7.1f}  xi {np.degrees(C[xi]):5.1f}")  # fmt: skip
            shown = max(abs(err), 1.0)
            next_time = t + 50.0
        if abs(err) > 1e3:
            print("the LB4 error passed 1 km: diverged")
            break
    e, at_clip = np.array(errors), np.array(clipped)

    def rms(x):
        return f"{np.sqrt(np.mean(x**2)):.2f} m" if x.size else "none"

    print(f"LB4 error over {e.size * engine.dt:.0f} s: RMS {rms(e)}, mean {e.mean():+.2f} m; "
          f"a vertical command at +-1 or beyond on {100 * at_clip.mean():.0f}% of steps "
          f"(RMS {rms(e[at_clip])}), else RMS {rms(e[~at_clip])}")  # fmt: skip


if __name__ == "__main__":
    main()
