"""The README's scripted-versus-learned table: 100 held-out episodes per policy and task.

    python examples/rl_table.py --episodes 100 --workers 2 --out runs/rl-table

Each row's full report is written to ``OUT/<task>-<policy>.json`` (rows already there are reused,
so an interrupted run resumes); the Markdown table is printed at the end. A row may fly the
scripted policy with options of its own (:data:`OPTIONS`).
"""

import argparse
import json
from pathlib import Path

from policies.evaluate import evaluate

ZOO = Path(__file__).resolve().parents[1] / "policies" / "zoo"
ROWS = [
    ("SourceSeeking", "scripted"), ("SourceSeeking", "SourceSeeking-ppo"),
    ("SourceSeeking", "SourceSeeking-per-drone-ppo"), ("SourceSeeking", "random"),
    ("MovingSourceSeeking", "scripted"), ("MovingSourceSeeking", "MovingSourceSeeking-ppo"),
    ("MovingSourceSeeking", "random"),
    ("IsosurfaceNavigation", "scripted"), ("IsosurfaceNavigation", "IsosurfaceNavigation-ppo"),
    ("IsosurfaceNavigation", "random"),
    ("PlumeFollowing", "scripted"), ("PlumeFollowing", "scripted-trend"),
    ("PlumeFollowing", "PlumeFollowing-ppo"), ("PlumeFollowing", "random"),
]  # fmt: skip
#: Rows of the scripted policy with options: the row's name, and its ``policy_kwargs``.
OPTIONS = {"scripted-trend": {"descent": "trend"}}


def _cell(summary, fmt="{:.1f}"):
    if summary["mean"] is None:
        return "-"
    return f"{fmt.format(summary['mean'])} (sd {fmt.format(summary['sd'])})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="runs/rl-table")
    parser.add_argument("--tasks", nargs="*", default=None, help="only these tasks")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["| task | policy | success | time to goal (s) | return | formation RMS (m) |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for task, policy in ROWS:
        if args.tasks and task not in args.tasks:
            continue
        path = out / f"{task}-{policy}.json"
        if path.is_file() and json.loads(path.read_text())["episodes"] == args.episodes:
            report = json.loads(path.read_text())
        else:
            options = OPTIONS.get(policy)
            spec = ("scripted" if options else policy if policy in ("scripted", "random")
                    else str(ZOO / policy))  # fmt: skip
            report = evaluate(task, spec, episodes=args.episodes, heldout=True,
                              workers=args.workers, policy_kwargs=options)  # fmt: skip
            report["policy"] = policy
            path.write_text(json.dumps(report, indent=2) + "\n")
        t = report["time_to_goal_s"]
        time_cell = "-" if t["mean"] is None else f"{_cell(t)}, n={t['n']}"
        rms = _cell(report["formation_rms_m"], "{:.2f}")
        label = policy if policy not in OPTIONS else f"scripted, {json.dumps(OPTIONS[policy])}"
        lines.append(f"| {task} | {label} | {report['success_rate']:.0%} | {time_cell} | "
                     f"{_cell(report['return'])} | {rms} |")  # fmt: skip
        print(lines[-1], flush=True)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
