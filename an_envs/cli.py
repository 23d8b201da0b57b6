"""The ``an-envs`` command line: list, run, reproduce, bench, train and evaluate.

an-envs list
an-envs run SCENARIO_OR_FILE [--policy scripted|random|PATH] [--seed N] [--out DIR]
                             [--policy-kwargs JSON]
an-envs reproduce [--out DIR] [--seeds K] [--quick] [--workers N]
an-envs bench [--json] [--quick] [--compare vmas,mpe2] [--backend numpy|numba] [--out FILE]
an-envs train TASK [--algo ppo|sac|td3] [--timesteps N] [--n-envs K] [--seed S] [--out DIR]
                   [--per-drone]
an-envs evaluate TASK [--policy scripted|random|PATH] [--episodes N] [--heldout] [--seed S]
                      [--workers N] [--policy-kwargs JSON] [--json]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from .envs import ENV_IDS, task_name
from .fields import PAPER_FIELD_NAMES
from .scenarios import SCENARIO_NAMES, ScenarioError, load_scenario


def _list(_args) -> int:
    print("tasks:")
    for env_id in ENV_IDS:
        print(f"  {env_id}")
    print("scenarios:")
    scenarios = [load_scenario(name) for name in SCENARIO_NAMES]
    width = max(map(len, SCENARIO_NAMES))
    task_width = max(len(sc.task) for sc in scenarios)
    for name, sc in zip(SCENARIO_NAMES, scenarios):
        print(f"  {name:{width}s}  {sc.task:{task_width}s}  {sc.description}")
    print("fields:")
    for name in PAPER_FIELD_NAMES:
        print(f"  {name}")
    return 0


def _run(args) -> int:
    from baselines.runner import fly, write_outputs

    scenario = load_scenario(args.scenario)
    out = Path(args.out) if args.out else Path("runs") / scenario.name
    policy_kwargs = _json_object(args.policy_kwargs, "--policy-kwargs") or None
    metrics, traj = fly(scenario, policy=args.policy, seed=args.seed, policy_kwargs=policy_kwargs)
    paths = write_outputs(out, metrics, traj, scenario)
    print(f"{scenario.name}: success={metrics['success']} sim_time={metrics['sim_time_s']:.1f} s "
          f"wall={metrics['wall_time_s']:.1f} s")  # fmt: skip
    for p in paths:
        print(f"  wrote {p}")
    return 0


def available_cpus() -> int:
    """The CPUs this process may run on (its affinity where the OS reports one)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


def _reproduce(args) -> int:
    from baselines.reproduce import reproduce

    out = Path(args.out)
    # One process per CPU unless told: the runs are seeded one by one, so the report is the
    # same for any count, and on this project's 2-core machine two flew the main job in 215 s
    # where one took 453 s.
    workers = available_cpus() if args.workers is None else args.workers
    tic = time.perf_counter()
    report = reproduce(out, seeds=args.seeds, quick=args.quick, workers=workers)
    wall = time.perf_counter() - tic
    paper = [c for c in report["checks"] if not c["departure"]]
    departures = [c for c in report["checks"] if c["departure"]]
    extra = (f" (documented departures: {sum(c['passed'] for c in departures)} of "
             f"{len(departures)})" if departures else "")  # fmt: skip
    unknown = sum(not c["passed"] and not c["cause"] for c in report["checks"])
    if unknown:  # a failure nothing in docs/paper-notes.md explains: perhaps a regression
        extra += f"; {unknown} failing without a documented cause"
    print(f"{sum(c['passed'] for c in paper)} of {len(paper)} checks pass{extra}; "
          f"{wall:.0f} s with {workers} worker process{'es' if workers > 1 else ''}; "
          f"report: {out / 'report.md'}")  # fmt: skip
    return 0


def _bench(args) -> int:
    import importlib.util

    from . import bench

    compare = [name for value in args.compare or () for name in value.split(",") if name]
    try:
        config = bench.settings(args.quick, backend=args.backend, compare=tuple(compare))
    except ValueError as exc:
        print(f"an-envs: --{exc}", file=sys.stderr)
        return 2
    for name in config.compare:
        if importlib.util.find_spec(name) is None:
            print(f"an-envs: --compare {name} needs the bench extra: pip install 'an-envs[bench]'",
                  file=sys.stderr)  # fmt: skip
            return 2
    report = bench.run(config, progress=lambda msg: print(f"bench: {msg}", file=sys.stderr))
    text = bench.to_json(report) if args.json else bench.format_report(report)
    if args.out:
        Path(args.out).write_text(text + "\n")
        print(f"wrote {args.out}", file=sys.stderr)
    print(text)
    return 0


def _need_rl() -> None:
    import importlib.util

    if importlib.util.find_spec("stable_baselines3") is None:
        raise ValueError("this command needs the rl extra: pip install 'an-envs[rl]'")


POLICY_KWARGS_HELP = ("the scripted policy's options, e.g. '{\"descent\": \"trend\"}' "
                      "for plume following")  # fmt: skip


def _json_object(text: str | None, option: str) -> dict:
    import json

    if text is None:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{option} must be a JSON object, got {text!r} ({exc})") from None
    if not isinstance(value, dict):
        raise ValueError(f"{option} must be a JSON object, got {text!r}")
    return value


def _train(args) -> int:
    _need_rl()
    from policies.train import train

    task = task_name(args.task)
    kind = "per-drone-ppo" if args.per_drone else args.algo
    kind += "-randomized" if args.randomize_fields else ""
    out = Path(args.out) if args.out else Path("runs") / "train" / f"{task}-{kind}-s{args.seed}"
    config = train(task, algo=args.algo, timesteps=args.timesteps, n_envs=args.n_envs,
                   seed=args.seed, out=out, per_drone=args.per_drone,
                   max_episode_steps=args.max_episode_steps, progress_bar=not args.no_progress,
                   checkpoint_every=args.checkpoint_every,
                   randomize_fields=args.randomize_fields,
                   env_kwargs=_json_object(args.env_kwargs, "--env-kwargs"),
                   hyper=_json_object(args.hyper, "--hyper") or None,
                   init_from=args.init_from)  # fmt: skip
    print(f"{task}: trained {kind} for {config['timesteps']:,} steps in "
          f"{config['wall_time_s']:.0f} s; wrote {out}")  # fmt: skip
    return 0


def _evaluate(args) -> int:
    import json

    if args.policy not in ("scripted", "random"):
        _need_rl()
    from policies.evaluate import EVAL_SEED, evaluate

    task = task_name(args.task)
    if args.heldout and args.seed is not None:
        raise ValueError("--seed does not apply with --heldout: the held-out set fixes its seeds")
    seed = EVAL_SEED if args.seed is None else args.seed
    # One process per CPU unless told, as for reproduce: the episodes are seeded one by one, so
    # the report is the same for any count; 12 episodes of the shipped SourceSeeking PPO took
    # 41-49 s with two on this project's 2-core machine, 58-68 s with one.
    workers = available_cpus() if args.workers is None else args.workers
    policy_kwargs = _json_object(args.policy_kwargs, "--policy-kwargs") or None
    report = evaluate(task, args.policy, episodes=args.episodes, heldout=args.heldout, seed=seed,
                      workers=workers, policy_kwargs=policy_kwargs)  # fmt: skip
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    t, ret, rms = report["time_to_goal_s"], report["return"], report["formation_rms_m"]
    time_text = "n/a" if t["mean"] is None else f"{t['mean']:.1f} s (sd {t['sd']:.1f}, n {t['n']})"
    who = args.policy + (f" {json.dumps(policy_kwargs)}" if policy_kwargs else "")
    who += " (per drone)" if report["per_drone"] else ""  # its return sums per-agent terms too
    print(f"{task} / {who} / {'held-out' if args.heldout else 'training distribution'}: "
          f"success {report['success_rate']:.0%} of {report['episodes']}, time to goal "
          f"{time_text}, return {ret['mean']:.1f}, formation RMS {rms['mean']:.2f} m")  # fmt: skip
    return 0


def _seed(text: str) -> int:
    """An argparse type: a seed is an integer >= 0 (what ``reset(seed=...)`` accepts)."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"a seed must be an integer >= 0, got {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``an-envs`` console script."""
    parser = argparse.ArgumentParser(prog="an-envs", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="tasks, shipped scenarios and field names").set_defaults(fn=_list)
    run = sub.add_parser("run", help="fly a scenario and write metrics, trajectory and figures")
    run.add_argument("scenario", help="a shipped scenario name or a TOML file")
    run.add_argument("--policy", default="scripted",
                     help="scripted, random, or a run folder of an-envs train")  # fmt: skip
    run.add_argument("--seed", type=_seed, default=None, help="defaults to the scenario's seed")
    run.add_argument("--policy-kwargs", default=None, metavar="JSON", help=POLICY_KWARGS_HELP)
    run.add_argument("--out", default=None, help="output folder (default runs/<scenario>)")
    run.set_defaults(fn=_run)
    rep = sub.add_parser("reproduce", help="every paper scenario, and a report on each figure")
    rep.add_argument("--out", default="runs/reproduce", help="output folder")
    rep.add_argument("--seeds", type=int, default=1, help="seeds per scenario")
    rep.add_argument("--quick", action="store_true", help="two short scenarios (for tests)")
    rep.add_argument("--workers", type=int, default=None,
                     help="processes flying the runs (default: one per available CPU)")  # fmt: skip
    rep.set_defaults(fn=_reproduce)
    ben = sub.add_parser("bench", help="throughput and memory, side by side (and against peers)")
    ben.add_argument("--json", action="store_true", help="print the report as JSON")
    ben.add_argument("--quick", action="store_true", help="small sizes and short blocks (tests)")
    ben.add_argument("--compare", action="append", metavar="vmas,mpe2",
                     help="also run VMAS navigation and/or MPE2 simple_spread beside ours "
                     "(comma-separated or repeated; needs the bench extra)")  # fmt: skip
    ben.add_argument(
        "--backend",
        default="numpy",
        choices=["numpy", "numba"],
        help="backend to measure (numba needs the fast extra)",
    )
    ben.add_argument("--out", default=None, help="also write the report to this file")
    ben.set_defaults(fn=_bench)
    tr = sub.add_parser("train", help="train an SB3 agent on a task (the rl extra)")
    tr.add_argument("task", help="task name or id, e.g. SourceSeeking")
    tr.add_argument("--algo", default="ppo", choices=["ppo", "sac", "td3"])
    tr.add_argument("--timesteps", type=int, default=200_000)
    tr.add_argument("--n-envs", type=int, default=16, help="parallel clusters")
    tr.add_argument("--seed", type=_seed, default=0)
    tr.add_argument("--out", default=None, help="run folder (default runs/train/...)")
    tr.add_argument("--per-drone", action="store_true",
                    help="one shared PPO policy per drone (PettingZoo + SuperSuit)")  # fmt: skip
    tr.add_argument("--max-episode-steps", type=int, default=None,
                    help="training time limit in steps (default: the registered one)")  # fmt: skip
    tr.add_argument("--checkpoint-every", type=int, default=100_000,
                    help="steps between checkpoints (0: none)")  # fmt: skip
    tr.add_argument("--randomize-fields", action="store_true",
                    help="a new field per episode, from the held-out distribution")  # fmt: skip
    tr.add_argument("--env-kwargs", default=None, metavar="JSON",
                    help='env keyword arguments, e.g. \'{"formation_weight": 1.0}\'')  # fmt: skip
    tr.add_argument("--hyper", default=None, metavar="JSON",
                    help='hyper-parameter overrides, e.g. \'{"learning_rate": 1e-4}\'')  # fmt: skip
    tr.add_argument("--init-from", default=None, metavar="RUN",
                    help="continue an earlier run folder (a curriculum stage)")  # fmt: skip
    tr.add_argument("--no-progress", action="store_true", help="no progress bar")
    tr.set_defaults(fn=_train)
    ev = sub.add_parser("evaluate", help="success, time to goal, return and formation RMS")
    ev.add_argument("task", help="task name or id")
    ev.add_argument("--policy", default="scripted",
                    help="scripted, random, or a run folder of an-envs train")  # fmt: skip
    ev.add_argument("--episodes", type=int, default=20)
    ev.add_argument("--heldout", action="store_true", help="the fixed held-out fields and starts")
    ev.add_argument("--seed", type=_seed, default=None,
                    help="first reset seed (not with --heldout)")  # fmt: skip
    ev.add_argument("--workers", type=int, default=None,
                    help="processes sharing the episodes (default: one per CPU)")  # fmt: skip
    ev.add_argument("--policy-kwargs", default=None, metavar="JSON", help=POLICY_KWARGS_HELP)
    ev.add_argument("--json", action="store_true", help="print the report as JSON")
    ev.set_defaults(fn=_evaluate)
    args = parser.parse_args(argv)
    try:
        return args.fn(args)
    except (ScenarioError, ValueError) as exc:
        print(f"an-envs: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # an output folder that cannot be made or written
        print(f"an-envs: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
