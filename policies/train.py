"""``an-envs train``: SB3 on the native vector env (cluster level) or per drone (PettingZoo).

Cluster level: ``ClusterSB3VecEnv`` (N clusters in one batched call) -> ``VecMonitor`` ->
``VecNormalize``. Per drone (``per_drone=True``): the task's PettingZoo parallel env, one agent per
drone, through SuperSuit (``pettingzoo_env_to_vec_env_v1``, ``concat_vec_envs_v1``), so one PPO
policy is shared by every drone. The run folder holds ``model.zip``, ``vecnormalize.pkl``
(normalisation statistics, needed to run the model), ``config.json`` (everything needed to rebuild
the env, the budget and the wall time), ``checkpoints/`` and, when tensorboard is installed,
``tb/``.
"""

from __future__ import annotations

import importlib.util
import inspect
import json
import platform
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from an_envs._validation import count, flag, options, seed_number
from an_envs.envs import MAX_EPISODE_STEPS, task_name

if TYPE_CHECKING:  # stable-baselines3 is the rl extra, imported where it is used
    from stable_baselines3.common.vec_env import VecEnv

ALGOS = ("ppo", "sac", "td3")

#: Hyper-parameters by algorithm, chosen for 2 CPU cores and the envs' dense progress rewards.
DEFAULT_HYPER: dict[str, dict[str, Any]] = {
    "ppo": {"n_steps": 256, "batch_size": 512, "n_epochs": 5, "learning_rate": 3e-4,
            "gamma": 0.995, "gae_lambda": 0.95, "ent_coef": 0.0,
            "policy_kwargs": {"net_arch": [64, 64]}},
    "sac": {"learning_rate": 3e-4, "buffer_size": 200_000, "batch_size": 256, "gamma": 0.995,
            "train_freq": 1, "gradient_steps": 1, "learning_starts": 2000,
            "policy_kwargs": {"net_arch": [64, 64]}},
    "td3": {"learning_rate": 3e-4, "buffer_size": 200_000, "batch_size": 256, "gamma": 0.995,
            "learning_starts": 2000, "policy_kwargs": {"net_arch": [64, 64]}},
}  # fmt: skip


def _algo_class(algo: str):
    from stable_baselines3 import PPO, SAC, TD3

    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    return {"ppo": PPO, "sac": SAC, "td3": TD3}[algo]


def make_training_env(
    task: str,
    n_envs: int,
    seed: int,
    per_drone: bool = False,
    max_episode_steps: int | None = None,
    env_kwargs: dict | None = None,
    randomize_fields: bool = False,
) -> VecEnv:
    """The SB3 ``VecEnv`` (monitored, not yet normalised) that :func:`train` learns on.

    With ``randomize_fields`` every episode gets its own field (:class:`policies.heldout.
    FieldSampler`); as the native vector env shares one field across its batch, the clusters are
    then single envs in SB3's ``DummyVecEnv`` (slower per step, but each its own field). Per drone,
    every PettingZoo env is a single cluster anyway and draws its own field.
    """
    from stable_baselines3.common.vec_env import VecMonitor

    env_kwargs = dict(env_kwargs or {})
    if randomize_fields:
        from .heldout import FieldSampler

        env_kwargs["field_sampler"] = FieldSampler(task)
    if randomize_fields and not per_drone:
        import gymnasium as gym
        from stable_baselines3.common.vec_env import DummyVecEnv

        steps = MAX_EPISODE_STEPS[task] if max_episode_steps is None else int(max_episode_steps)

        def make():
            return gym.make(f"an_envs/{task}-v0", max_episode_steps=steps, **env_kwargs)

        vec = DummyVecEnv([make] * int(n_envs))
        vec.seed(seed)
        return VecMonitor(vec)
    if per_drone:
        import supersuit as ss

        from an_envs.multiagent.parallel import ClusterParallelEnv

        penv = ClusterParallelEnv(task=task, max_cycles=max_episode_steps, **env_kwargs)
        vec = ss.pettingzoo_env_to_vec_env_v1(penv)
        from .sb3_vec_env import SeedablePerDroneVecEnv

        vec = ss.concat_vec_envs_v1(vec, n_envs, num_cpus=0, base_class="stable_baselines3")
        vec = SeedablePerDroneVecEnv(vec)
    else:
        from .sb3_vec_env import ClusterSB3VecEnv

        vec = ClusterSB3VecEnv(task, n_envs, max_episode_steps=max_episode_steps, **env_kwargs)
        vec.seed(seed)
    return VecMonitor(vec)


def _parent_config(init_from: str | Path, task: str, algo: str, per_drone: bool) -> dict:
    """The ``config.json`` of the run to continue from, checked against this run's settings."""
    src = Path(init_from)
    files = ("model.zip", "vecnormalize.pkl", "config.json")
    missing = [n for n in files if not (src / n).is_file()]
    if missing:
        raise ValueError(f"init_from={str(init_from)!r} is not a run folder (missing {missing})")
    parent = json.loads((src / "config.json").read_text())
    for key, value in (("task", task), ("algo", algo), ("per_drone", bool(per_drone))):
        if parent.get(key) != value:
            raise ValueError(
                f"init_from={str(init_from)!r} was trained with {key}={parent.get(key)!r}, "
                f"this run has {key}={value!r}"
            )
    return parent


def _check_hyper(algo: str, hyper: dict | None) -> None:
    """Reject hyper-parameters the algorithm's constructor does not take, naming them.

    SB3 would raise a ``TypeError`` from deep inside; this names the bad key and the good ones.
    """
    if not hyper:
        return
    params = set(inspect.signature(_algo_class(algo).__init__).parameters)
    known = sorted(params - {"self", "policy", "env", "_init_setup_model", "device", "seed",
                             "verbose", "tensorboard_log"})  # fmt: skip
    unknown = sorted(set(hyper) - set(known))
    if unknown:
        raise ValueError(f"unknown {algo} hyper-parameter(s) {unknown}; known: {known}")


def train(
    task: str,
    *,
    algo: str = "ppo",
    timesteps: int = 200_000,
    n_envs: int = 16,
    seed: int = 0,
    out: str | Path,
    per_drone: bool = False,
    max_episode_steps: int | None = None,
    env_kwargs: dict | None = None,
    hyper: dict | None = None,
    checkpoint_every: int = 100_000,
    progress_bar: bool = True,
    randomize_fields: bool = False,
    init_from: str | Path | None = None,
) -> dict:
    """Train one agent; returns the ``config.json`` it writes.

    Args:
        task: a task name, e.g. ``"SourceSeeking"``.
        algo: ``"ppo"``, ``"sac"`` or ``"td3"`` (per drone: PPO only).
        timesteps: total env steps (agent steps per drone when ``per_drone``).
        n_envs: parallel clusters.
        seed: seeds the model and the envs (training seeds stay below the held-out ones).
        out: run folder.
        per_drone: one shared policy per drone over the PettingZoo env.
        max_episode_steps: the training time limit; None uses the registered one.
        env_kwargs: the env's keyword arguments.
        hyper: overrides of :data:`DEFAULT_HYPER`.
        checkpoint_every: steps between checkpoints; 0 writes none.
        progress_bar: show SB3's progress bar (needs tqdm and rich).
        randomize_fields: a new field per episode, from the held-out set's distribution
            (:class:`policies.heldout.FieldSampler`) with the training seeds.
        init_from: a run folder of an earlier ``train`` to continue from (a curriculum stage):
            its model and normalisation statistics are loaded and trained further on this
            call's env (the task, per-drone flag and algorithm must match; ``hyper`` overrides
            the loaded model's hyper-parameters). Its ``config.json`` is kept under ``parent``.
    """
    from stable_baselines3.common.callbacks import CheckpointCallback
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecNormalize

    from .heldout import HELDOUT_SEED

    task = task_name(task)
    per_drone, progress_bar = flag("per_drone", per_drone), flag("progress_bar", progress_bar)
    randomize_fields = flag("randomize_fields", randomize_fields)
    if per_drone and algo != "ppo":
        raise ValueError(f"per-drone training is parameter-shared PPO; got algo={algo!r}")
    env_kwargs = options("env_kwargs", env_kwargs, "the env's keyword arguments")
    hyper = options("hyper", hyper, "hyper-parameters")
    if checkpoint_every not in (0, None):  # 0 (or None) writes none
        checkpoint_every = count("checkpoint_every", checkpoint_every)
    seed = seed_number("seed", seed, below=HELDOUT_SEED, why=" (held-out seeds start there)")
    timesteps, n_envs = count("timesteps", timesteps), count("n_envs", n_envs)
    if max_episode_steps is not None:
        max_episode_steps = count("max_episode_steps", max_episode_steps)
    if (env_kwargs or {}).get("obs_mode", "flat") != "flat":
        # The learned policies' normalisation, checkpoints and evaluation are the flat vector's;
        # the dict mode's parts are the same numbers (ObservationLayout.flatten).
        raise ValueError(
            f"train learns on the flat observation; got env_kwargs obs_mode="
            f"{env_kwargs['obs_mode']!r} (drop it, or pass 'flat')"
        )
    _check_hyper(algo, hyper)
    cls = _algo_class(algo)
    parent = _parent_config(init_from, task, algo, per_drone) if init_from is not None else None
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    venv = make_training_env(task, n_envs, seed, per_drone, max_episode_steps, env_kwargs,
                             randomize_fields)  # fmt: skip
    tb = str(out / "tb") if importlib.util.find_spec("tensorboard") else None
    if parent is None:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=0.995)
        params = {**DEFAULT_HYPER[algo], **(hyper or {})}
        if algo == "ppo":
            params["batch_size"] = min(params["batch_size"], params["n_steps"] * venv.num_envs)
        model = cls("MlpPolicy", venv, seed=seed, verbose=0, tensorboard_log=tb,
                    device="cpu", **params)  # fmt: skip
    else:
        src = Path(init_from)
        venv = VecNormalize.load(str(src / "vecnormalize.pkl"), venv)
        venv.training, venv.norm_reward = True, True
        params = {**parent["hyper"], **(hyper or {})}
        # Loading with env= makes SB3 check that the observation and action spaces match.
        model = cls.load(src / "model.zip", env=venv, device="cpu", tensorboard_log=tb,
                         custom_objects=dict(hyper or {}))  # fmt: skip
        model.set_random_seed(seed)
    if tb is None:
        # SB3 would otherwise make an empty log folder in the system temp dir on every learn().
        model.set_logger(Logger(folder=None, output_formats=[]))
    checkpoints = None
    if checkpoint_every:
        checkpoints = CheckpointCallback(
            save_freq=max(1, checkpoint_every // venv.num_envs), save_path=str(out / "checkpoints"),
            name_prefix=algo, save_vecnormalize=True,
        )  # fmt: skip
    show = progress_bar and all(importlib.util.find_spec(m) for m in ("tqdm", "rich"))
    if progress_bar and not show:
        warnings.warn("no progress bar: it needs tqdm and rich (pip install 'an-envs[rl]')",
                      stacklevel=2)  # fmt: skip
    tic = time.perf_counter()
    model.learn(total_timesteps=timesteps, callback=checkpoints, progress_bar=show)
    wall = time.perf_counter() - tic
    model.save(out / "model.zip")
    venv.save(str(out / "vecnormalize.pkl"))
    config = {
        "task": task, "algo": algo, "per_drone": bool(per_drone), "timesteps": timesteps,
        "n_envs": n_envs, "seed": seed, "max_episode_steps": max_episode_steps,
        "randomize_fields": bool(randomize_fields),
        "env_kwargs": env_kwargs or {}, "hyper": params, "wall_time_s": wall,
        "init_from": None if init_from is None else str(init_from), "parent": parent,
        "machine": {"python": platform.python_version(), "numpy": np.__version__},
    }  # fmt: skip
    (out / "config.json").write_text(json.dumps(config, indent=2, default=str) + "\n")
    venv.close()
    return config
