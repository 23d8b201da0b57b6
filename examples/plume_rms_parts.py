"""The prism's length RMS on the paper's plume missions, taken apart by what is switched off.

    python examples/plume_rms_parts.py [--scenarios plume-1-3 plume-2] [--runs 3] [--workers 2]

Each scenario is flown as ``an-envs reproduce`` flies it (``baselines.reproduce.fly_for_report``:
to the policy's own Transition B, the env's judge out of reach), for ``--runs`` seeds from the
scenario's own, under five variants: as the paper has it; with the sensor noise off; with the
wind off; with both off; and, as a diagnostic that is not the paper's mission, with Table XI's
and XIII's rotational speed R halved to 2.5 degrees/s. For each run it prints the mean length
RMS up to Transition B (the report's check, against its band of 0.9-3.6 m), the same by state,
and Transition A1's and B's times and the number of reacquisitions (State 2 to 3).
With noise and wind both off every seed flies the same run: what is left is the error the
mission's own motion puts on the formation. docs/paper-notes.md quotes this table.
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from an_envs.scenarios import load_scenario
from baselines.reproduce import fly_for_report

#: Env kwargs over the scenario's, by variant.
VARIANTS = {
    "paper": {},
    "noise off": {"noise": "off"},
    "wind off": {"wind": "off"},
    "noise and wind off": {"noise": "off", "wind": "off"},
    "R = 2.5 deg/s": {"rot_speed": math.radians(2.5)},
}


def fly(job: tuple[str, int, str]) -> dict:
    """One run of scenario ``name``, seed offset ``k``, under ``variant``: its RMS figures."""
    name, k, variant = job
    scenario = load_scenario(name)
    metrics, _ = fly_for_report(scenario, k, **VARIANTS[variant])
    return {
        "name": name, "seed": scenario.seed + k, "variant": variant,
        "rms": float(np.mean(list(metrics["formation_rms_m"].values()))),
        "by_state": metrics["formation_rms_by_state_m"],
        "a1": metrics["time_plume_acquired_s"], "b": metrics["time_plume_end_s"],
        "reacquisitions": metrics["reacquisitions"],
    }  # fmt: skip


def _time(t: float | None) -> str:
    return "never" if t is None else f"{t:.0f} s"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["plume-1-3", "plume-2"])
    parser.add_argument("--runs", type=int, default=3, help="seeds per scenario and variant")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if args.runs < 1 or args.workers < 1:
        parser.error(f"--runs and --workers must be positive, got {args.runs} and {args.workers}")
    jobs = [(n, k, v) for n in args.scenarios for v in VARIANTS for k in range(args.runs)]
    print("| scenario | seed | variant | mean length RMS (m) | by state (m) | A1 | B | "
          "reacquisitions |\n|---|---|---|---|---|---|---|---|")  # fmt: skip
    with ProcessPoolExecutor(args.workers) as pool:
        for r in pool.map(fly, jobs):
            by = ", ".join(f"{s.lower()} {v:.1f}" for s, v in r["by_state"].items())
            print(
                f"| {r['name']} | {r['seed']} | {r['variant']} | {r['rms']:.2f} | {by} | "
                f"{_time(r['a1'])} | {_time(r['b'])} | {r['reacquisitions']} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
