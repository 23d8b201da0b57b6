"""What resetting some clusters of a batch costs, and what it does to a batch whose episodes end.

    python examples/reset_cost.py [--backend numpy|numba] [--clusters tetrahedron,prism]
                                  [--batch 1024] [--rows 1,10,100,1024] [--episode-steps 200]
                                  [--steps 300]

A native vector env resets the clusters whose episodes ended on the step after (Gymnasium's
next-step autoreset), a few at a time in a batch whose episodes end at steps of their own, as
in training. For each cluster this builds the bench's native vector env of ``--batch`` clusters
(:func:`an_envs.bench._vector_env`), and prints:

- the time of one reset of ``--rows`` of its clusters (the vector env's own ``_reset_rows``,
  best of 5 repeats of 10), beside the time of one step;
- the time of one ``env.reset()`` of one env through ``gym.make`` (best of 5 repeats of 100),
  as a single env pays at each episode's end, and of one ``env.reset(options={"start": ...})``,
  which checks the start it is given both ways first (as evaluations from fixed starts do);
- the steps per second of the same env given episodes of ``--episode-steps`` steps
  (``max_episode_steps``), with its clusters' episodes staggered over that many steps first, so
  that about ``batch / (episode-steps + 1)`` of them end on every step and are reset on the next
  (the reset takes a step of its own), as autoreset leaves a training batch; the median of 5
  blocks of ``--steps`` steps, and how many clusters ended per step.

Run it on two trees in turn (``PYTHONPATH=OLD_TREE python examples/reset_cost.py``) to compare a
change; the two are separate processes, so compare the medians of several alternating runs.
"""

from __future__ import annotations

import argparse
import statistics
import time
import timeit

import numpy as np

from an_envs import bench


def reset_times(cluster: str, batch: int, rows: list[int], backend: str) -> dict[str, float]:
    """Microseconds for one reset of each count of ``rows`` clusters, and for one step."""
    env, action = bench._vector_env(cluster, batch, backend, "vector_entry_point")
    for _ in range(50):
        env.step(action)
    vec = env.unwrapped
    out = {}
    for k in rows:
        mask = np.zeros(batch, bool)
        mask[np.linspace(0, batch - 1, k).astype(int)] = True
        out[f"reset {k}"] = min(timeit.repeat(lambda m=mask: vec._reset_rows(m, {}), number=10,
                                              repeat=5)) / 10 * 1e6  # fmt: skip
    out["step"] = min(timeit.repeat(lambda: env.step(action), number=10, repeat=5)) / 10 * 1e6
    return out


#: The start given to :func:`single_reset_time`'s reset with a start: ``(x, y, z)`` in m.
START = (10.0, -20.0, 300.0)


def single_reset_time(cluster: str, backend: str, number: int = 100,
                      start: tuple | None = None) -> float:  # fmt: skip
    """Microseconds for one ``reset()`` of one env through ``gym.make`` (best of 5 repeats).

    ``start`` is passed as ``options={"start": start}`` if given.
    """
    import gymnasium as gym

    env = gym.make(f"an_envs/{bench.TASK_BY_CLUSTER[cluster]}-v0", backend=backend)
    env.reset(seed=0)
    options = None if start is None else {"start": start}
    return min(timeit.repeat(lambda: env.reset(options=options), number=number,
                             repeat=5)) / number * 1e6  # fmt: skip


def staggered_rate(cluster: str, batch: int, episode_steps: int, steps: int,
                   backend: str) -> tuple[float, float]:  # fmt: skip
    """``(cluster-steps/s, clusters reset per step)`` with episodes of ``episode_steps`` steps."""
    import gymnasium as gym

    env = gym.make_vec(f"an_envs/{bench.TASK_BY_CLUSTER[cluster]}-v0", num_envs=batch,
                       vectorization_mode="vector_entry_point", backend=backend,
                       max_episode_steps=episode_steps)  # fmt: skip
    env.reset(seed=0)
    action = bench._env_action(env.action_space)
    engine = env.unwrapped.engine
    for k in range(episode_steps):  # stagger the episodes: a share restarted on each step
        rows = np.zeros(batch, bool)
        rows[k::episode_steps] = True
        engine.reset(engine.sim.rng, rows)
        env.step(action)
    rates, resets = [], 0
    for _ in range(5):
        tic = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(action)
            resets += np.count_nonzero(terminated | truncated)
        rates.append(batch * steps / (time.perf_counter() - tic))
    return statistics.median(rates), resets / (5 * steps)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", choices=("numpy", "numba"), default="numpy")
    ap.add_argument("--clusters", default="tetrahedron,prism")
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--rows", default="1,10,100,1024")
    ap.add_argument("--episode-steps", type=int, default=200)
    ap.add_argument("--steps", type=int, default=300)
    args = ap.parse_args()
    rows = [int(r) for r in args.rows.split(",")]
    print(f"| cluster | {' | '.join(f'reset {k} (us)' for k in rows)} | step (us) "
          f"| steps/s, episodes of {args.episode_steps} | reset per step "
          "| one env's reset (us) | with a start (us) |")  # fmt: skip
    print("|---" * (len(rows) + 6) + "|")
    for cluster in args.clusters.split(","):
        t = reset_times(cluster, args.batch, rows, args.backend)
        rate, per_step = staggered_rate(cluster, args.batch, args.episode_steps, args.steps,
                                        args.backend)  # fmt: skip
        single = single_reset_time(cluster, args.backend)
        started = single_reset_time(cluster, args.backend, start=START)
        cells = " | ".join(f"{t[f'reset {k}']:,.0f}" for k in rows)
        print(f"| {cluster} | {cells} | {t['step']:,.0f} | {rate / 1e3:.0f}k | {per_step:.1f} "
              f"| {single:,.0f} | {started:,.0f} |")  # fmt: skip


if __name__ == "__main__":
    main()
