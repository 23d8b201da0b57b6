"""How fast a native vector env steps right after the process ran single-threaded work.

    python examples/batch_after_serial_work.py [--backend numpy|numba] [--rounds 6]
                                               [--idle 0.5] [--cluster tetrahedron]

``an-envs bench`` reads the 4-drone target from the section that interleaves the native vector
env of 1024 clusters with a SyncVectorEnv of 1024 single envs, in blocks of about half a second:
each native block starts after half a second of single-threaded Python. numba's batch runs on
both cores, and read lower there than in the bench's other sections (docs/performance.md, sets
G and H). This times it step by step after ``--idle`` seconds of a single-threaded Python loop:
the median of steps 1-10, 11-50 and 51-150 after it, and of the 150 steps after those, each the
median over ``--rounds`` rounds, in microseconds per step. ``NUMBA_NUM_THREADS=1`` runs numba's
batch on one thread, for comparison.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from an_envs import bench


def busy(seconds: float) -> None:
    """Single-threaded Python for ``seconds``, as a SyncVectorEnv block of the bench is."""
    end = time.perf_counter() + seconds
    x = 0
    while time.perf_counter() < end:
        for i in range(1000):
            x += i


def per_step(step, n: int) -> np.ndarray:
    times = np.empty(n)
    for k in range(n):
        tic = time.perf_counter()
        step()
        times[k] = (time.perf_counter() - tic) * 1e6
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", choices=("numpy", "numba"), default="numba")
    ap.add_argument("--cluster", choices=("tetrahedron", "prism"), default="tetrahedron")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--idle", type=float, default=0.5)
    args = ap.parse_args()
    step = bench._native_step(args.cluster, 1024, args.backend)
    for _ in range(200):  # warm up: compiled code, first samples
        step()
    rows = []
    for _ in range(args.rounds):
        busy(args.idle)
        after, then = per_step(step, 150), per_step(step, 150)
        rows.append((np.median(after[:10]), np.median(after[10:50]), np.median(after[50:]),
                     np.median(then)))  # fmt: skip
    first, early, later, warm = np.median(np.array(rows), axis=0)
    print(f"{args.backend} {args.cluster}, 1024 clusters, after {args.idle} s of single-threaded "
          f"Python (us per step): steps 1-10 {first:.0f}, 11-50 {early:.0f}, 51-150 {later:.0f}; "
          f"the next 150 {warm:.0f}")  # fmt: skip


if __name__ == "__main__":
    main()
