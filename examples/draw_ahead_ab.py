"""A NumPy batch's step with its normals drawn ahead on the worker thread and without, side by side.

    python examples/draw_ahead_ab.py [--clusters tetrahedron,prism] [--sizes 1024]
                                     [--rounds 16] [--steps 20] [--every-size]
                                     [--blas-threads N] [--backend numpy|numba]

For each cluster and batch size it builds the bench's native vector env (``an-envs bench``'s
:func:`an_envs.bench._vector_env`: ``gym.make_vec`` of SourceSeeking for the tetrahedron,
PlumeFollowing for the prism), warms it up for 200 steps, and then times blocks of ``--steps``
steps in one process, alternately with the simulator drawing ahead (:mod:`an_envs.draw_ahead`)
and drawing on the calling thread, ``--rounds`` times, alternating which goes first. It prints
both medians (microseconds per step) and the median over the rounds of the paired ratio, off
over on: the speed-up. Both ways fly the same bits (``tests/test_draw_ahead.py``), so only the
time differs.

Then, drawing ahead, it times 100 more steps from inside: how long after the step hands the draw
to the worker the draw starts (the thread's wake-up), how long the draw takes there, and how long
the step then waits for it. Medians and 90th percentiles.

``--every-size`` draws ahead at every size, below :data:`an_envs.draw_ahead.MIN_BATCH` too, to
see where the hand-off stops paying. ``--blas-threads N`` lifts the simulator's one-thread BLAS
(:mod:`an_envs._blas`) and runs BLAS on N threads instead, as before the limit: with 2 on this
2-core machine, OpenBLAS's spinning thread delays the draw's start (docs/performance.md, "Normals
drawn on the other core"). ``--backend numba`` forces the draw ahead on numba's batches, which
do not draw ahead by default (their control period already runs on both cores).
"""

from __future__ import annotations

import argparse
import gc
import statistics
import time

import numpy as np

from an_envs import bench, draw_ahead
from an_envs.sim import ClusterSim


def native_env(cluster: str, batch: int, backend: str):
    """The bench's native vector env and action: ``(step, its simulator)``."""
    env, action = bench._vector_env(cluster, batch, backend, "vector_entry_point")
    return (lambda: env.step(action)), env.unwrapped.engine.sim


def side_by_side(step, sim: ClusterSim, rounds: int, steps: int) -> dict:
    """Blocks with and without drawing ahead, alternating: ``{False: [us], True: [us]}``."""
    times = {False: [], True: []}
    for r in range(rounds):
        for ahead in (False, True) if r % 2 == 0 else (True, False):
            sim._draws_ahead = ahead
            tic = time.perf_counter()
            for _ in range(steps):
                step()
            times[ahead].append((time.perf_counter() - tic) / steps * 1e6)
    sim._draws_ahead = True
    return times


def inside(step, steps: int = 100) -> np.ndarray:
    """Per step drawn ahead: (start after hand-off, draw, wait for it), microseconds.

    Times the simulator's own DrawAhead: the job it hands to the worker is wrapped in a timer,
    and so is its wait in ``normals``.
    """
    log, times = [], {}
    real_pool, real_normals = draw_ahead._pool, draw_ahead.DrawAhead.normals

    class TimedPool:
        def submit(self, fn, *args):
            def timed():
                times["start"] = time.perf_counter()
                try:
                    return fn(*args)
                finally:
                    times["end"] = time.perf_counter()

            times["handed"] = time.perf_counter()
            return real_pool().submit(timed)

    def normals(self):
        asked = time.perf_counter()
        out = real_normals(self)
        waited = time.perf_counter() - asked
        log.append(((times["start"] - times["handed"]) * 1e6,
                    (times["end"] - times["start"]) * 1e6, waited * 1e6))  # fmt: skip
        return out

    draw_ahead._pool, draw_ahead.DrawAhead.normals = TimedPool, normals
    try:
        for _ in range(steps):
            step()
    finally:
        draw_ahead._pool, draw_ahead.DrawAhead.normals = real_pool, real_normals
    return np.array(log)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clusters", default="tetrahedron,prism")
    ap.add_argument("--sizes", default="1024")
    ap.add_argument("--rounds", type=int, default=16)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--every-size", action="store_true")
    ap.add_argument("--blas-threads", type=int, default=None)
    ap.add_argument("--backend", choices=("numpy", "numba"), default="numpy")
    args = ap.parse_args()
    if args.every_size:
        draw_ahead.MIN_BATCH = 1
    limit = None
    if args.blas_threads is not None:
        from threadpoolctl import ThreadpoolController

        limit = ThreadpoolController().limit(limits=args.blas_threads, user_api="blas")
    print("| cluster | B | normals a step | drawn here (us) | drawn ahead (us) | paired speed-up "
          "| start after hand-off | draw | wait |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for cluster in args.clusters.split(","):
        for batch in map(int, args.sizes.split(",")):
            step, sim = native_env(cluster, batch, args.backend)
            if args.blas_threads is not None:
                sim._one_blas_thread = False
            for _ in range(200):
                step()
            times = side_by_side(step, sim, args.rounds, args.steps)
            ratio = statistics.median(a / b for a, b in zip(times[False], times[True]))
            parts = inside(step)
            if len(parts):
                med, p90 = np.median(parts, axis=0), np.percentile(parts, 90, axis=0)
                cells = " | ".join(f"{m:.0f} ({p:.0f})" for m, p in zip(med, p90))
            else:  # below MIN_BATCH: the step draws here (see --every-size)
                cells = "- | - | -"
            print(f"| {cluster} | {batch} | {sim._step_normals(0):,} "
                  f"| {statistics.median(times[False]):.0f} | {statistics.median(times[True]):.0f} "
                  f"| {ratio:.2f}x | {cells} |")  # fmt: skip
            del step, sim
            gc.collect()
    if limit is not None:
        limit.restore_original_limits()
    print("\nstart, draw and wait: median (90th percentile) in microseconds, over 100 steps")


if __name__ == "__main__":
    main()
