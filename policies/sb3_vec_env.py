"""An SB3 ``VecEnv`` over the native vector env: N clusters in one batched call per step.

Stable-Baselines3 does not take a Gymnasium ``VectorEnv``. Its ``VecEnv`` contract differs in
three ways, which this adapter implements on :class:`an_envs.envs.ClusterVectorEnv` run in
same-step autoreset mode:

- ``step`` returns ``(obs, rewards, dones, infos)`` with ``dones = terminated | truncated`` and a
  list of one info dict per env;
- an env that is done is already reset: ``obs[i]`` is its new first observation, and
  ``infos[i]["terminal_observation"]`` holds the last one;
- ``infos[i]["TimeLimit.truncated"]`` is True when the episode ended by the time limit (and was
  not also terminated), so algorithms bootstrap from the terminal observation.

Seeds: SB3 seeds each env ``seed + i`` (``VecEnv.seed``); the native env draws for all clusters
from one generator, so it is seeded with the first of them. Options (``VecEnv.set_options``): the
clusters reset in one call, so the envs' starts become one row per cluster.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

import an_envs  # noqa: F401  (registers the ids)
from an_envs._validation import as_numbers, count, real_numbers
from an_envs.envs import MAX_EPISODE_STEPS, task_name

#: Info keys copied into each env's SB3 info dict (arrays are per env).
INFO_KEYS = ("is_success", "out_of_bounds", "sim_time", "phase")


class ClusterSB3VecEnv(VecEnv):
    """``num_envs`` clusters of one task as an SB3 ``VecEnv``.

    Args:
        task: a task name (``"SourceSeeking"``) or id (``"an_envs/SourceSeeking-v0"``).
        num_envs: number of clusters.
        max_episode_steps: the time limit in steps; None uses the registered one.
        render_mode: None or ``"rgb_array"``: ``render()`` then tiles one frame per cluster (and
            ``get_images()`` gives them), which SB3's ``VecVideoRecorder`` records.
        **env_kwargs: the single env's keyword arguments (field, noise, wind, ...).
    """

    def __init__(
        self, task: str, num_envs: int, max_episode_steps: int | None = None,
        render_mode: str | None = None, **env_kwargs: Any,
    ) -> None:  # fmt: skip
        self.task = name = task_name(task)
        num_envs = count("num_envs", num_envs)
        steps = (MAX_EPISODE_STEPS[name] if max_episode_steps is None
                 else count("max_episode_steps", max_episode_steps))  # fmt: skip
        self.venv = gym.make_vec(
            f"an_envs/{name}-v0", num_envs=num_envs, vectorization_mode="vector_entry_point",
            max_episode_steps=steps, autoreset_mode=AutoresetMode.SAME_STEP,
            render_mode=render_mode, **env_kwargs,
        )  # fmt: skip
        self.env_kwargs = dict(env_kwargs)
        self.render_mode = render_mode
        super().__init__(num_envs, self.venv.single_observation_space,
                         self.venv.single_action_space)  # fmt: skip
        self._actions: np.ndarray | None = None

    # --- the VecEnv contract ---------------------------------------------------------------------

    def reset(self) -> VecEnvObs:
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
        options = self._joint_options()
        obs, info = self.venv.reset(seed=seed, options=options)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = self._split(info)
        return obs

    def _joint_options(self) -> dict | None:
        """The native env's reset options from SB3's per-env ones (``set_options``).

        The native env's one reset option is ``start``; the clusters reset in one call, so the
        envs' starts become one row per cluster (each env gives one, or none does).
        """
        per_env = list(self._options or [])
        if not any(per_env):
            return None
        if len(per_env) != self.num_envs:
            raise ValueError(f"set_options needs one dict per env ({self.num_envs}), got "
                             f"{len(per_env)}")  # fmt: skip
        others = sorted({k for o in per_env for k in o if k != "start"})
        if others:  # the native env's one reset option is the start
            raise ValueError(f"unknown reset option(s) {others}; known: ['start']")
        starts = [o.get("start") for o in per_env]
        if any(s is None for s in starts):
            raise ValueError("set_options: give every env a 'start', or none")
        try:
            rows = np.array([real_numbers(s) for s in starts])
        except (TypeError, ValueError) as exc:  # ragged, or not numbers
            raise ValueError(f"set_options: the envs' starts must be rows of one length of "
                             f"numbers, got {starts}") from exc  # fmt: skip
        return {"start": rows}

    def step_async(self, actions: np.ndarray) -> None:
        want = (self.num_envs,) + self.action_space.shape
        a = as_numbers("actions", actions, np.float32)
        if a.size != int(np.prod(want)):
            raise ValueError(f"actions must have shape {want}, got {a.shape}")
        self._actions = a.reshape(want)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() without a pending step_async()")
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        dones = terminated | truncated
        infos = self._split(info.get("final_info", info) if dones.any() else info)
        final = info.get("final_obs")
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = (
                {k: v[i] for k, v in final.items()} if isinstance(final, dict) else final[i]
            )  # an obs_mode="dict" env's last observation is a dict of (N, k) parts
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), dones, infos

    def _split(self, info: dict) -> list[dict]:
        columns = {k: np.asarray(info[k]) for k in INFO_KEYS if k in info}
        return [{k: v[i].item() for k, v in columns.items()} for i in range(self.num_envs)]

    def get_images(self) -> list[np.ndarray | None]:
        if self.render_mode is None:
            return [None] * self.num_envs
        return list(self.venv.render())

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name) for _ in _slots(indices, self.num_envs)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(
            f"set_attr({attr_name!r}): the clusters share one batched env; set it at construction"
        )

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        # Once, not once per cluster: the clusters share this one batched env (as the drones of
        # a cluster share theirs in SeedablePerDroneVecEnv).
        result = getattr(self, method_name)(*args, **kwargs)
        return [result for _ in _slots(indices, self.num_envs)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in _slots(indices, self.num_envs)]


def _slots(indices, num_envs: int) -> Sequence[int]:
    """SB3's ``indices`` argument (None, an int or a sequence) as the env indices it names."""
    if indices is None:
        return range(num_envs)
    return [indices] if isinstance(indices, int) else list(indices)


class SeedablePerDroneVecEnv(VecEnvWrapper):
    """SuperSuit's SB3 ``VecEnv`` (one slot per drone) with a working ``seed`` and ``get_attr``.

    SuperSuit's wrapper cannot ``seed`` (SB3 calls it when a model is built with a seed). This
    hands the seed to its ``ConcatVecEnv``, which seeds copy ``i`` with ``seed + i`` at the next
    reset; later resets continue from those generators. ``get_attr`` and ``env_method`` reach
    the PettingZoo env of each slot's cluster; ``set_attr`` is refused, as the drones of a
    cluster share that env.
    """

    def __init__(self, venv: VecEnv) -> None:
        super().__init__(venv)
        self._pending_seed: int | None = None

    def seed(self, seed: int | None = None) -> list[int | None]:
        self._pending_seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def reset(self) -> VecEnvObs:
        if self._pending_seed is None:
            return self.venv.reset()
        obs, self.venv.reset_infos = self.venv.venv.reset(seed=self._pending_seed)
        self._pending_seed = None
        return obs

    def step_wait(self) -> VecEnvStepReturn:
        return self.venv.step_wait()

    # SuperSuit's wrapper forwards get_attr to its ConcatVecEnv, which has none (SuperSuit 3.11),
    # so SB3's own call for ``render_mode`` at construction warned and every later call raised.
    # A slot's env is the ParallelEnv of its copy: slots [k c, k c + k) are copy c's k drones.

    def _copies(self, indices) -> list[tuple[Any, list[int]]]:
        """The ParallelEnvs behind slots ``indices``, each with its slots among them, in order."""
        concat = self.venv.venv
        per_copy = concat.vec_envs[0].num_envs
        copies: dict[int, list[int]] = {}
        for i in _slots(indices, self.num_envs):
            copies.setdefault(i // per_copy, []).append(i)
        return [(concat.vec_envs[c].par_env, slots) for c, slots in copies.items()]

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(env, attr_name) for env, slots in self._copies(indices) for _ in slots]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(
            f"set_attr({attr_name!r}): the drones of a cluster share one env; set it at "
            "construction"
        )

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        # Once per cluster, not once per drone: its drones share the env.
        out = []
        for env, slots in self._copies(indices):
            result = getattr(env, method_name)(*args, **kwargs)
            out += [result] * len(slots)
        return out
