"""``an-envs evaluate``: success rate, time to goal, return and formation RMS of a policy.

A policy is ``"scripted"`` (the paper's baseline, :func:`baselines.for_env`), ``"random"``
(uniform actions from the env's seeded action space) or the path of a run folder written by
``an-envs train`` (``model.zip``, ``vecnormalize.pkl``, ``config.json``). Every policy flies the
same episodes with the same speed cap (the task's ``speed``): by default the registered task with
reset seeds ``seed, seed + 1, ...``; with ``heldout=True`` the fixed set of
:mod:`policies.heldout`.

The JSON report (``--json``) has the keys ``task``, ``policy``, ``policy_kwargs``, ``per_drone``
(whether the policy flew one agent per drone, on the PettingZoo env), ``heldout``, ``episodes``,
``success_rate``, ``time_to_goal_s`` (mean, sd, n over successes), ``return`` (mean, sd),
``formation_rms_m`` (mean, sd over episodes of the RMS length error) and ``per_episode`` (a
list of ``seed``, ``success``, ``time_to_goal_s``, ``return``, ``formation_rms_m``, ``steps``).
Each ``sd`` is the sample standard deviation (over n - 1; 0 for one value). A per-drone
episode's return sums, over its steps, the mean of the drones' rewards.
"""

from __future__ import annotations

import json
import os
import pickle
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import an_envs  # noqa: F401  (registers the ids)
from an_envs._validation import count, flag, options, seed_number
from an_envs.envs import task_name

#: Default first reset seed of a non-held-out evaluation (training runs use seeds from 0).
EVAL_SEED = 500_000_000


class LearnedPolicy:
    """A trained SB3 model with its observation normalisation, acting on raw observations."""

    def __init__(self, path: str | Path) -> None:
        from .train import _algo_class

        if not isinstance(path, str | os.PathLike):
            raise ValueError(f"policy must be 'scripted', 'random' or a run folder of an-envs "
                             f"train, got {path!r}")  # fmt: skip
        path = Path(path)
        config_file = path / "config.json"
        if not config_file.is_file():
            raise ValueError(f"{path} is not a run folder of an-envs train (no config.json)")
        self.config = json.loads(config_file.read_text())
        self.model = _algo_class(self.config["algo"]).load(path / "model.zip", device="cpu")
        with open(path / "vecnormalize.pkl", "rb") as f:
            self._norm = pickle.load(f)
        self.per_drone = bool(self.config["per_drone"])
        self.task = self.config["task"]

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic actions for raw observations ``(..., obs_dim)``."""
        return self.predict(obs)[0]

    def predict(
        self, observation, state=None, episode_start=None, deterministic: bool = True
    ) -> tuple[np.ndarray, tuple | None]:
        """SB3's ``predict`` on raw observations, one ``(O,)`` or a batch ``(N, O)``.

        The training normalisation is applied first, so ``evaluate_policy(policy, env)`` takes
        the env as it is, as it does a scripted baseline (a bare SB3 model would need the
        ``VecNormalize`` it was trained under). Per drone, the rows are the drones' observations.
        """
        mean = self._norm.obs_rms.mean
        try:
            obs = np.asarray(observation)
            shaped = obs.ndim in (1, 2) and obs.shape[-1] == mean.shape[-1]
        except (TypeError, ValueError):  # a ragged or non-numeric observation
            shaped = False
        if not shaped or not np.issubdtype(obs.dtype, np.number):
            raise ValueError(f"observation must be one ({mean.shape[-1]},) or a batch (N, "
                             f"{mean.shape[-1]}) of numbers, got {observation!r}")  # fmt: skip
        o = np.clip((obs - mean) / np.sqrt(self._norm.obs_rms.var + 1e-8),
                    -self._norm.clip_obs, self._norm.clip_obs)  # fmt: skip
        return self.model.predict(o.astype(np.float32), state=state, episode_start=episode_start,
                                  deterministic=deterministic)  # fmt: skip


def _summary(values: list[float]) -> dict:
    if not values:
        return {"mean": None, "sd": None, "n": 0}
    a = np.asarray(values, float)
    return {"mean": float(a.mean()), "sd": float(a.std(ddof=1)) if a.size > 1 else 0.0,
            "n": int(a.size)}  # fmt: skip


def _episodes(task: str, episodes: int, heldout: bool, seed: int):
    if heldout:
        from .heldout import heldout_episodes

        return [(ep.seed, {"field": ep.field}, ep.start) for ep in heldout_episodes(task, episodes)]
    return [(seed + k, {}, None) for k in range(episodes)]


def _formation_rms(errors: list[np.ndarray]) -> float:
    e = np.asarray(errors)
    return float(np.sqrt(np.mean(e**2)))


def run_cluster_episode(task: str, policy: Any, reset_seed: int, env_kwargs: dict, start,
                        policy_kwargs: dict | None = None) -> dict:  # fmt: skip
    """One single-env episode with a cluster-level policy (scripted, random or learned).

    ``policy_kwargs`` are the scripted policy's own options (:func:`baselines.for_env`).
    """
    from baselines import for_env

    env = gym.make(f"an_envs/{task}-v0", **env_kwargs)
    engine = env.unwrapped.engine
    obs, info = env.reset(seed=reset_seed, options={"start": start} if start else None)
    if policy == "scripted":
        agent = for_env(env, policy_kwargs=policy_kwargs)

        def act(o):
            return agent.predict(o)[0]
    elif policy == "random":
        env.action_space.seed(reset_seed)

        def act(_o):
            return env.action_space.sample()
    else:
        act = policy.act
    targets = engine.targets[0, engine.kin.length_index]
    ret, steps, errors = 0.0, 0, []
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(act(obs))
        ret += float(reward)
        steps += 1
        errors.append(np.asarray(info["true_cluster"])[engine.kin.length_index] - targets)
        done = terminated or truncated
    success = bool(info["is_success"])
    env.close()
    return {"seed": reset_seed, "success": success,
            "time_to_goal_s": float(info["sim_time"]) if success else None, "return": ret,
            "formation_rms_m": _formation_rms(errors), "steps": steps}  # fmt: skip


def run_per_drone_episode(task: str, policy: LearnedPolicy, reset_seed: int, env_kwargs: dict,
                          start) -> dict:  # fmt: skip
    """One episode of the PettingZoo env with a shared per-drone policy."""
    from an_envs.multiagent.parallel import ClusterParallelEnv

    kwargs = {**policy.config.get("env_kwargs", {}), **env_kwargs}
    env = ClusterParallelEnv(task=task, **kwargs)
    obs, _ = env.reset(seed=reset_seed, options={"start": start} if start else None)
    engine = env.engine
    targets = engine.targets[0, engine.kin.length_index]
    ret, steps, errors, info = 0.0, 0, [], {}
    while env.agents:
        agents = list(env.agents)
        actions = policy.act(np.stack([obs[a] for a in agents]))
        obs, rewards, _, _, infos = env.step(dict(zip(agents, actions)))
        ret += float(np.mean(list(rewards.values())))
        steps += 1
        info = next(iter(infos.values()))
        errors.append(np.asarray(info["true_cluster"])[engine.kin.length_index] - targets)
    success = bool(info.get("is_success", False))
    return {"seed": reset_seed, "success": success,
            "time_to_goal_s": float(info["sim_time"]) if success else None, "return": ret,
            "formation_rms_m": _formation_rms(errors), "steps": steps}  # fmt: skip


_LOADED: dict[str, LearnedPolicy] = {}


def _one_thread() -> None:
    # A worker's policy is a small MLP: one torch thread each, so workers do not oversubscribe.
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass


def _check_policy_kwargs(task: str, policy_kwargs: dict) -> None:
    """Build the scripted policy once here, so an unknown or bad option fails before any work."""
    from an_envs.envs.engine import TaskEngine
    from baselines import for_env

    for_env(TaskEngine(task, 1), policy_kwargs=policy_kwargs)


def _run_one(task: str, policy: str, reset_seed: int, kwargs: dict, start,
             policy_kwargs: dict | None = None) -> dict:  # fmt: skip
    """One episode, for any policy spec (a worker process loads a learned policy once)."""
    learned = None
    if policy not in ("scripted", "random"):
        if policy not in _LOADED:
            _LOADED[policy] = LearnedPolicy(policy)
        learned = _LOADED[policy]
    if learned is not None and learned.per_drone:
        if "max_episode_steps" in kwargs:
            kwargs = dict(kwargs)
            kwargs["max_cycles"] = kwargs.pop("max_episode_steps")
        return run_per_drone_episode(task, learned, reset_seed, kwargs, start)
    if learned is not None:
        kwargs = {**learned.config.get("env_kwargs", {}), **kwargs}
    return run_cluster_episode(task, learned or policy, reset_seed, kwargs, start, policy_kwargs)


def evaluate(task: str, policy: str = "scripted", *, episodes: int = 20, heldout: bool = False,
             seed: int = EVAL_SEED, env_kwargs: dict | None = None,
             max_episode_steps: int | None = None, workers: int = 1,
             policy_kwargs: dict | None = None) -> dict:  # fmt: skip
    """Fly ``episodes`` episodes of ``task`` with ``policy``; returns the report (module doc).

    ``max_episode_steps`` caps each episode (default: the registered length); ``env_kwargs`` are
    the env's keyword arguments (a learned policy's own training kwargs apply first). ``workers``
    processes share the episodes; each episode is seeded by itself, so the report is the same.
    ``policy_kwargs`` are the scripted policy's own options (``baselines.for_env``), e.g.
    ``{"descent": "trend"}`` for plume following; the report records them.
    """
    task = task_name(task)
    env_kwargs = options("env_kwargs", env_kwargs, "the env's keyword arguments")
    heldout = flag("heldout", heldout)
    episodes, workers = count("episodes", episodes), count("workers", workers)
    seed = seed_number("seed", seed)
    if max_episode_steps is not None:
        max_episode_steps = count("max_episode_steps", max_episode_steps)
    per_drone = False
    if policy not in ("scripted", "random"):
        learned = LearnedPolicy(policy)
        per_drone = learned.per_drone
        if learned.task != task:
            raise ValueError(f"{policy} was trained on {learned.task}, not {task}")
        _LOADED[policy] = learned
    if policy_kwargs is not None:
        if policy != "scripted":
            raise ValueError(f"policy_kwargs are the scripted policy's options; {policy!r} "
                             "takes none")  # fmt: skip
        _check_policy_kwargs(task, policy_kwargs)
    jobs = []
    for reset_seed, extra, start in _episodes(task, episodes, heldout, seed):
        kwargs = {**(env_kwargs or {}), **extra}
        if max_episode_steps is not None:
            kwargs["max_episode_steps"] = max_episode_steps
        jobs.append((task, str(policy), reset_seed, kwargs, start, policy_kwargs))
    if workers == 1:
        rows = [_run_one(*job) for job in jobs]
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # spawn, not fork: a forked child of a process that has started torch's threads can hang.
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(int(workers), mp_context=context,
                                 initializer=_one_thread) as pool:  # fmt: skip
            rows = list(pool.map(_run_one, *zip(*jobs)))
    return {
        "task": task, "policy": str(policy), "policy_kwargs": policy_kwargs or {},
        "per_drone": per_drone, "heldout": bool(heldout), "episodes": len(rows),
        "success_rate": float(np.mean([r["success"] for r in rows])),
        "time_to_goal_s": _summary([r["time_to_goal_s"] for r in rows if r["success"]]),
        "return": _summary([r["return"] for r in rows]),
        "formation_rms_m": _summary([r["formation_rms_m"] for r in rows]),
        "per_episode": rows,
    }  # fmt: skip
