"""What one more call costs inside the single env's stepping loop, against ``timeit`` alone.

    python examples/in_loop_cost.py [--backend numpy|numba] [--task SourceSeeking]
                                    [--rounds 8] [--steps 3000]

A call timed alone by ``timeit`` runs with its code and data hot in the caches; inside an env's
step it runs among everything else the step touches. This adds one kind of extra work to every
step of one env through ``gym.make`` (the bench's own single-env step,
:func:`an_envs.bench._gym_make_step`), in interleaved blocks of ``--steps`` steps, ``--rounds``
times, and prints each addition's median block time less the plain step's (inside the loop)
beside its own ``timeit`` figure (alone), in microseconds:

- ten ufunc calls on ``(1,)`` arrays;
- a hundred float operations (a generator expression);
- ten ``np.empty``;
- one numba call with ten arrays (with ``--backend numba``, or if numba is installed);
- one ``standard_normal(26)``, a period's gust and rate normals for four drones;
- one read of ``bit_generator.state``, the snapshot that ``ClusterSim.step`` took before every
  step until the seventh round of ``docs/performance.md``'s "A batch of one".

The extra work computes nothing the step uses. An addition's figure inside the loop is what
removing a call of its kind from the step could save; machine noise is a microsecond or two.
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import time
import timeit
from collections.abc import Callable

import numpy as np

from an_envs import bench


def additions() -> dict[str, Callable[[], object]]:
    """``{name: extra work}``, the kinds of call this measures."""
    x, y = np.ones(1), np.ones(1)
    rng = np.random.default_rng(0)
    extra = {
        "10 ufunc calls on (1,) arrays": lambda: [x + y for _ in range(10)],
        "100 float operations": lambda: sum(0.5 * i for i in range(100)),
        "10 np.empty": lambda: [np.empty((1, 4, 3)) for _ in range(10)],
    }
    if importlib.util.find_spec("numba") is not None:
        from numba import njit

        @njit
        def ten(a, b, c, d, e, f, g, h, i, j):
            return 0

        arrays = [np.zeros((1, 4, 3)) for _ in range(10)]
        ten(*arrays)  # compiled here, not in the loop
        extra["one numba call with 10 arrays"] = lambda: ten(*arrays)
    extra["one standard_normal(26)"] = lambda: rng.standard_normal(26)
    extra["one bit_generator.state"] = lambda: rng.bit_generator.state
    return extra


def costs(backend: str = "numpy", task: str = "SourceSeeking", rounds: int = 8,
          steps: int = 3000) -> list[tuple[str, float, float]]:  # fmt: skip
    """``[(addition, us inside the loop, us alone)]``, medians over ``rounds`` blocks."""
    cluster = {v: k for k, v in bench.TASK_BY_CLUSTER.items()}[task]
    step = bench._gym_make_step(cluster, backend)
    extra = additions()

    def with_extra(work):
        def stepped():
            work()
            step()

        return stepped

    cases = {"plain": step, **{name: with_extra(work) for name, work in extra.items()}}
    for case in cases.values():  # warm up: first samples, caches, compiled code
        for _ in range(300):
            case()
    blocks: dict[str, list[float]] = {name: [] for name in cases}
    for r in range(rounds):  # every case in each round, the order reversed every other round
        for name in list(cases) if r % 2 == 0 else list(reversed(cases)):
            tic = time.perf_counter()
            for _ in range(steps):
                cases[name]()
            blocks[name].append((time.perf_counter() - tic) / steps * 1e6)
    plain = statistics.median(blocks["plain"])
    out = []
    for name, work in extra.items():
        alone = min(timeit.repeat(work, number=20_000, repeat=5)) / 20_000 * 1e6
        out.append((name, statistics.median(blocks[name]) - plain, alone))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="numpy", choices=("numpy", "numba"))
    parser.add_argument(
        "--task", default="SourceSeeking", choices=("SourceSeeking", "PlumeFollowing")
    )
    parser.add_argument("--rounds", type=int, default=8)
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args()
    if args.rounds < 1 or args.steps < 1:
        parser.error(f"--rounds and --steps must be positive, got {args.rounds}, {args.steps}")
    print(f"{args.task}, one env through gym.make, backend {args.backend}:\n")
    print("| added to every step | inside the loop | alone |\n|---|---|---|")
    for name, inside, alone in costs(args.backend, args.task, args.rounds, args.steps):
        print(f"| {name} | {inside:+.1f} us | {alone:.2f} us |")


if __name__ == "__main__":
    main()
