"""How a native vector env started in phase drifts out of phase, and what that does to its speed.

    python examples/phase_drift.py [--backend numpy|numba] [--clusters tetrahedron,prism]
                                   [--sizes 64,1024] [--max-steps 5000] [--blocks 8]
                                   [--block-steps 400]

The bench's native vector env (``an-envs bench``'s :func:`an_envs.bench._vector_env`, flown with
its steady forward action) starts every cluster together, so their 1 Hz sensor samples fall on
the same steps. That lasts only until the first cluster ends its episode early (out of bounds or
at the source), at a step of its own: autoreset restarts its sensor clock, and before long some
cluster samples on every step, the out-of-phase case, which costs more per step.

For each cluster and batch size this prints the first step at which any cluster ended (and how:
out of bounds, at the source, or truncated), or that none did within ``--max-steps``. Then, for
the first cluster at the largest size, it steps ``--blocks`` blocks of ``--block-steps`` steps
from a fresh reset, without resetting between them, and prints for each block its cluster-steps
per second, the share of its steps on which only part of the batch sampled, how many clusters
share the commonest sensor phase, and how many clusters ended an episode in it (autoreset
restarts each on the next step). ``an-envs bench`` resets its in-phase cases before
every timed block for this reason (:func:`an_envs.bench._native_in_phase`).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from an_envs import bench


def first_end(cluster: str, n: int, backend: str, max_steps: int) -> str:
    """The first step at which any of ``n`` clusters ended its episode, and how."""
    env, action = bench._vector_env(cluster, n, backend, "vector_entry_point")
    for k in range(1, max_steps + 1):
        _, _, terminated, truncated, info = env.step(action)
        if (terminated | truncated).any():
            out = int(np.count_nonzero(info["out_of_bounds"]))
            success = int(np.count_nonzero(info["is_success"]))
            return (f"step {k}: {out} out of bounds, {success} at the source, "
                    f"{int(np.count_nonzero(truncated))} truncated")  # fmt: skip
    return f"none within {max_steps} steps"


def drift(cluster: str, n: int, backend: str, blocks: int, block_steps: int) -> list[tuple]:
    """Per block from a reset: (first step, cluster-steps/s, partial share, commonest, ends)."""
    env, action = bench._vector_env(cluster, n, backend, "vector_entry_point")
    sim = env.unwrapped.engine.sim
    for _ in range(20):  # warm up, within the first episode
        env.step(action)
    env.reset(seed=0)
    rows, step = [], 0
    for _ in range(blocks):
        partial = ended = 0
        tic = time.perf_counter()
        for _ in range(block_steps):
            _, _, terminated, truncated, _ = env.step(action)
            partial += 0 < np.count_nonzero(sim.sampled) < n
            ended += np.count_nonzero(terminated | truncated)
        rate = n * block_steps / (time.perf_counter() - tic)
        phases = np.bincount(np.asarray(sim._since_sample, int) % bench.SPREAD_STEPS)
        rows.append((step + 1, rate, partial / block_steps, int(phases.max()), ended))
        step += block_steps
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", choices=("numpy", "numba"), default="numpy")
    ap.add_argument("--clusters", default="tetrahedron,prism")
    ap.add_argument("--sizes", default="64,1024")
    ap.add_argument("--max-steps", type=int, default=5000)
    ap.add_argument("--blocks", type=int, default=8)
    ap.add_argument("--block-steps", type=int, default=400)
    args = ap.parse_args()
    clusters, sizes = args.clusters.split(","), [int(s) for s in args.sizes.split(",")]
    print("| cluster | B | first episode to end |")
    print("|---|---|---|")
    for cluster in clusters:
        for n in sizes:
            print(f"| {cluster} | {n} | {first_end(cluster, n, args.backend, args.max_steps)} |")
    cluster, n = clusters[0], max(sizes)
    head = f"{cluster}, B = {n}, {args.backend}, blocks of {args.block_steps} steps from a reset"
    print(f"\n{head}:\n")
    print("| steps | cluster-steps/s | steps with part of the batch sampling | commonest phase "
          "| episodes ended |")  # fmt: skip
    print("|---|---|---|---|---|")
    for first, rate, partial, common, ended in drift(cluster, n, args.backend, args.blocks,
                                                     args.block_steps):  # fmt: skip
        last = first + args.block_steps - 1
        print(f"| {first}-{last} | {rate / 1e3:.0f}k | {partial:.0%} | {common} of {n} | {ended} |")


if __name__ == "__main__":
    main()
