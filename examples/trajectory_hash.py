"""A hash of env trajectories, to check that a change to the hot path keeps every bit.

    python examples/trajectory_hash.py [--backend numpy|numba] [--missions NAME,NAME,...]

Flies every task with seeded random actions: one env through ``gym.make`` (400 steps, resetting
when an episode ends), 8 native vector envs (150 steps), 300 native vector envs (120 steps),
1024 clusters of the simulator sampling out of phase (a tenth of them reset on each of ten
steps, then 40 steps), and every task's PettingZoo parallel env (150 steps, both controls, with
and without the shared gradient). The random actions never acquire a plume, so one more part
flies PlumeFollowing with its scripted policy (``baselines.for_env``), one env through
``gym.make`` and 4 native vector envs, under both progress rules (seeds 1 and 2: both acquire,
follow and succeed, in about 2,800 steps each), so that the judge's follow phase is hashed too.
It prints one hash per part, of every observation, reward, termination and info, or of the
simulator's state, measurement and commands. ``--missions``
instead flies the named shipped scenarios with their scripted policies as ``an-envs reproduce`` does
(:func:`baselines.reproduce.fly_for_report`, seed 0: plume missions to the policy's own
Transition B, every run ending 60 s after its mission's end), and prints one hash per
scenario of its whole trajectory and its metrics but the wall time. Run it before and after a
change (the old tree on ``PYTHONPATH``): equal hashes mean the same trajectories, bit for bit.

Compare on one machine: the hashes themselves can differ between CPUs, since NumPy picks its
transcendental kernels by the SIMD the CPU has. On a machine without AVX-512 (NumPy's
``X86_V4`` not found) both backends printed the same hashes for the batches of 8 and of 1024
clusters; one cluster's differ (the gym env's and the PettingZoo envs'), since NumPy holds eq
8's ``J^-1`` as a matrix for one cluster between samples, which equals the compiled period's
product to rounding only. The 300 envs differ too: OpenBLAS splits NumPy's gust matrix product
of 300 prism clusters between its threads, which changes the last bit of the rows at the
splits, while numba runs a batch in chunks whose products are too small for OpenBLAS's
threads. With ``OPENBLAS_NUM_THREADS=1`` NumPy prints numba's hash for them. Earlier machines
printed other hashes, and different ones for the two backends.
"""

from __future__ import annotations

import argparse
import hashlib

import gymnasium as gym
import numpy as np

import an_envs  # noqa: F401  (registers the envs)
from an_envs.envs.tasks import TASKS
from an_envs.sim import ClusterSetpoint, ClusterSim


def _feed(h, *xs) -> None:
    for x in xs:
        if isinstance(x, dict):
            for k in sorted(x):
                _feed(h, x[k])
        else:
            h.update(np.asarray(x).tobytes())


def env_hashes(backend: str) -> dict[str, str]:
    """One hash per way of stepping the tasks' envs."""
    out = {}
    for label, num_envs, steps in (("one env", 1, 400), ("8 envs", 8, 150),
                                   ("300 envs", 300, 120)):  # fmt: skip
        h = hashlib.sha256()
        for task in TASKS:
            if num_envs == 1:
                env = gym.make(f"an_envs/{task}-v0", backend=backend)
            else:
                env = gym.make_vec(f"an_envs/{task}-v0", num_envs=num_envs, backend=backend,
                                   vectorization_mode="vector_entry_point")  # fmt: skip
            rng = np.random.default_rng(5)
            _feed(h, *env.reset(seed=3))
            for _ in range(steps):
                out_step = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
                _feed(h, *out_step)
                if num_envs == 1 and (out_step[2] or out_step[3]):
                    _feed(h, *env.reset())
        out[label] = h.hexdigest()[:16]
    return out


def pettingzoo_hash(backend: str, steps: int = 150) -> str:
    """Every task's PettingZoo parallel env, one agent per drone, with seeded actions.

    Both controls, with and without the shared gradient; an episode that ends starts the next.
    """
    from an_envs import multiagent

    h = hashlib.sha256()
    modules = ("source_seeking_v0", "moving_source_seeking_v0", "isosurface_navigation_v0",
               "isosurface_mapping_v0", "plume_following_v0")  # fmt: skip
    for k, name in enumerate(modules):
        env = getattr(multiagent, name).parallel_env(
            backend=backend, control=("residual", "direct")[k % 2], shared_gradient=k % 2 == 0
        )
        rng = np.random.default_rng(5)
        _feed(h, *env.reset(seed=3))
        for _ in range(steps):
            actions = {a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents}
            out_step = env.step(actions)
            _feed(h, *out_step)
            if not env.agents:
                _feed(h, *env.reset())
    return h.hexdigest()[:16]


def plume_follow_hash(backend: str) -> str:
    """PlumeFollowing flown by its scripted policy through the follow phase, both progress rules.

    One env through ``gym.make`` flies seeds 1 and 2 to their ends, and 4 native vector envs
    (seed 1) 3,000 steps, resetting as they end (same-step autoreset): every step's
    observation, reward, ends and info, the judge's ``outward_progress`` among them.
    """
    from baselines import for_env

    h = hashlib.sha256()
    for progress in ("potential", "tangent"):
        env = gym.make("an_envs/PlumeFollowing-v0", backend=backend, progress=progress)
        agent = for_env(env)
        for seed in (1, 2):
            obs, info = env.reset(seed=seed)
            agent.reset()
            _feed(h, obs, info)
            done = False
            while not done:
                out_step = env.step(agent.predict(obs)[0])
                _feed(h, *out_step)
                obs, done = out_step[0], out_step[2] or out_step[3]
        # Same-step autoreset: an observation after an episode's end is the next one's first,
        # and the policy is told so.
        env = gym.make_vec("an_envs/PlumeFollowing-v0", num_envs=4, backend=backend,
                           progress=progress, autoreset_mode="SameStep",
                           vectorization_mode="vector_entry_point")  # fmt: skip
        agent = for_env(env)
        obs, info = env.reset(seed=1)
        _feed(h, obs, info)
        starts = None
        for _ in range(3000):
            out_step = env.step(agent.predict(obs, episode_start=starts)[0])
            _feed(h, *out_step)
            obs, starts = out_step[0], out_step[2] | out_step[3]
    return h.hexdigest()[:16]


def out_of_phase_hash(backend: str, batch: int = 1024) -> str:
    """The simulator's trajectory with its clusters sampling on different steps."""
    sim = ClusterSim("tetrahedron", "seek_static", batch_size=batch, rng=0, backend=backend)
    kin = sim.kin
    C0 = kin.nominal(position=(0.0, 0.0, 60.0))
    R0 = kin.inverse(C0)
    sim.reset(R0)
    velocity = np.zeros(kin.dim)
    velocity[:3] = (3.0, 0.5, -0.2)
    mask = np.zeros(kin.dim, bool)
    mask[:3] = True
    setpoint = ClusterSetpoint(np.tile(C0, (batch, 1)), np.tile(velocity, (batch, 1)), mask)
    for k in range(10):
        rows = np.zeros(batch, bool)
        rows[k::10] = True
        sim.reset(R0, mask=rows)
        sim.step(setpoint)
    h = hashlib.sha256()
    for _ in range(40):
        meas = sim.step(setpoint)
        _feed(h, sim.state.pos, sim.state.vel, meas.pos, meas.vel, meas.reading, sim.last_input)
    return h.hexdigest()[:16]


def mission_hash(name: str, backend: str) -> tuple[int, str]:
    """``(steps, hash)`` of a shipped scenario flown by its scripted policy, metrics included."""
    import json

    from an_envs.scenarios import load_scenario
    from baselines.reproduce import fly_for_report

    metrics, traj = fly_for_report(load_scenario(name), backend=backend)
    metrics.pop("wall_time_s")
    # Always "scripted" here; the key came after the quoted hashes, which stay comparable.
    metrics.pop("policy", None)
    metrics.pop("policy_kwargs", None)
    h = hashlib.sha256()
    for key in sorted(traj):
        h.update(key.encode())
        h.update(np.ascontiguousarray(traj[key]).tobytes())
    h.update(json.dumps(metrics, sort_keys=True, default=str).encode())
    return len(traj["t"]), h.hexdigest()[:16]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="numpy", choices=("numpy", "numba"))
    parser.add_argument("--missions", help="comma-separated shipped scenario names")
    args = parser.parse_args()
    if args.missions:
        for name in args.missions.split(","):
            steps, digest = mission_hash(name, args.backend)
            print(f"{name:24s} {steps:6d} steps {digest}", flush=True)
        return
    for label, digest in env_hashes(args.backend).items():
        print(f"{label:24s} {digest}")
    print(f"{'1024 clusters out of phase':24s} {out_of_phase_hash(args.backend)}")
    print(f"{'pettingzoo':24s} {pettingzoo_hash(args.backend)}")
    print(f"{'plume follow, scripted':24s} {plume_follow_hash(args.backend)}")


if __name__ == "__main__":
    main()
