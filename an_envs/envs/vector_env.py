"""Native vector environments: N clusters in one batched core call per step."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .._validation import bool_mask, count, reset_options
from .engine import Observation, StepResult, TaskEngine
from .spaces import action_space, observation_space
from .viewer import VectorRenderer


class ClusterVectorEnv(VectorEnv):
    """``num_envs`` clusters on one task, stepped together (Gymnasium 1.x).

    Per-env observations, rewards, ``terminated`` and ``truncated`` mean exactly what they mean in
    the single env. ``max_episode_steps`` truncates by step count, as ``TimeLimit`` does for the
    single env. Every other keyword is the single env's; ``start`` (the keyword, or
    ``reset(options={"start": ...})``) may also give each cluster its own, one row per cluster.

    ``render_mode="rgb_array"`` makes :meth:`render` return one frame per cluster, each the
    single env's frame of that cluster (drawing them all costs what drawing that many single
    envs does); ``gymnasium.wrappers.vector.RecordVideo`` records them.

    ``autoreset_mode`` (Gymnasium's ``AutoresetMode`` or its value):

    - ``NEXT_STEP`` (default): after an env ends, the *next* ``step`` resets it (its action is
      ignored) and returns its first observation with reward 0.
    - ``SAME_STEP``: an env that ends is reset within the same ``step``, which returns its first
      observation; the last one is ``info["final_obs"]`` and the last info
      ``info["final_info"]``, batched (``(N, ...)`` arrays valid where ``info["_final_obs"]``).
      This is what SB3's ``VecEnv`` contract needs (``policies.ClusterSB3VecEnv``).
    - ``DISABLED``: no env is reset by ``step``; once an env ends, the caller resets it with
      ``reset(options={"reset_mask": mask})`` before the next ``step``, which otherwise raises
      ``RuntimeError`` naming it.

    ``reset(options={"reset_mask": mask})`` (any mode, as Gymnasium's ``SyncVectorEnv`` takes it)
    resets only the envs where the boolean ``(N,)`` mask is True: the others keep their episode,
    and their rows of the returned observation are the ones they have now. The info's ``_key``
    masks are then the reset mask. A ``seed`` with it reseeds the batch's one generator, from
    which the envs reset draw.

    The batch draws from that one generator (``reset(seed=s)`` seeds it): the same seed gives
    the same batch, bit for bit, but env ``i`` does not fly the single env's episode of seed
    ``s + i``, as a ``SyncVectorEnv`` seeded with ``s`` would.
    """

    metadata = {
        "autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 10,
    }  # fmt: skip

    def __init__(
        self,
        num_envs: int = 1,
        task: str = "SourceSeeking",
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **kwargs: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None for the "
                f'native vector env ("human" is a single env\'s), got {render_mode!r}'
            )
        modes = {m.value: m for m in AutoresetMode}
        mode = autoreset_mode.value if isinstance(autoreset_mode, AutoresetMode) else autoreset_mode
        if mode not in modes:
            raise ValueError(
                f"autoreset_mode must be one of {list(modes)} (AutoresetMode.NEXT_STEP, "
                f"SAME_STEP or DISABLED), got {autoreset_mode!r}"
            )
        self.autoreset_mode = modes[mode]
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.num_envs = count("num_envs", num_envs)
        self.engine = TaskEngine(task, self.num_envs, **kwargs)
        self.max_episode_steps = (
            None if max_episode_steps is None else count("max_episode_steps", max_episode_steps)
        )
        self.single_observation_space = observation_space(self.engine)
        self.single_action_space = action_space(self.engine)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self._renderer = VectorRenderer(self.engine, render_mode)
        self._autoreset = np.zeros(self.num_envs, bool)
        self._ready = False

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        given = reset_options(options, ("start", "reset_mask"))
        start, mask = given["start"], given["reset_mask"]
        if mask is not None:
            mask = bool_mask("options['reset_mask']", mask, ((self.num_envs,),))
            if not mask.any():
                raise ValueError("options['reset_mask'] must reset at least one env, got none")
            if mask.all():
                mask = None  # a reset of every env, as without the option
            elif not self._ready:
                raise ValueError("the first reset must reset every env: reset_mask all True")
        start = self.engine.parse_start(start)
        # Reseeded once the options are checked: a rejected reset keeps the generator.
        if seed is not None or self._np_random is None:
            self._np_random, self._np_random_seed = seeding.np_random(seed)
        obs = self.engine.reset(self.np_random, mask=mask, start=start, start_checked=True)
        if mask is None:
            self._autoreset[:] = False
        else:
            self._autoreset[mask] = False
        self._ready = True
        self._renderer.on_reset(self.engine, mask)
        return obs, _with_masks(self.engine.reset_info(), mask)

    def step(self, actions: np.ndarray) -> StepResult:
        if not self._ready:
            raise RuntimeError("call reset() before step()")
        if self.autoreset_mode == AutoresetMode.DISABLED and self._autoreset.any():
            raise RuntimeError(
                f"env(s) {np.flatnonzero(self._autoreset).tolist()} ended; with autoreset_mode "
                "DISABLED, reset them (reset(options={'reset_mask': mask})) before step()"
            )
        obs, reward, terminated, truncated, info = self.engine.step(actions)
        self._renderer.on_step(self.engine)
        if self.max_episode_steps is not None:  # as TimeLimit: truncated, terminated or not
            truncated = truncated | (self.engine.steps >= self.max_episode_steps)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            return self._reset_done_now(obs, reward, terminated, truncated, info)
        # NEXT_STEP resets now what ended on the last step. With DISABLED none is left to
        # reset here (the check above), and what ends now waits for the caller's reset.
        done_before = self._autoreset
        if done_before.any():
            obs, info = self._reset_rows(done_before, info)
            reward = np.where(done_before, 0.0, reward)
            terminated = terminated & ~done_before
            truncated = truncated & ~done_before
        self._autoreset = terminated | truncated
        return obs, reward.astype(np.float64), terminated, truncated, _with_masks(info)

    def _reset_done_now(self, obs, reward, terminated, truncated, info):
        done = terminated | truncated
        info = _with_masks(info)
        if done.any():
            final_obs, final_info = obs, info
            obs, info = self._reset_rows(done, info)
            info["final_obs"], info["_final_obs"] = final_obs, done
            info["final_info"], info["_final_info"] = final_info, done
        return obs, reward.astype(np.float64), terminated, truncated, info

    def _reset_rows(self, mask: np.ndarray, info: dict) -> tuple[np.ndarray, dict]:
        """Reset the clusters in ``mask``: new observations, and their reset info spliced in."""
        obs = self.engine.reset(self.np_random, mask=mask)
        self._renderer.on_reset(self.engine, mask)
        fresh = self.engine.reset_info()
        info = {k: np.where(_col(mask, v), fresh[k], v) if k in fresh else v
                for k, v in info.items()}  # fmt: skip
        return obs, info

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One ``(H, W, 3)`` uint8 frame per cluster with ``render_mode="rgb_array"``, else None."""
        return self._renderer.render()


def _col(mask, v):
    return mask.reshape((-1,) + (1,) * (np.ndim(v) - 1))


def _with_masks(info: dict, mask: np.ndarray | None = None) -> dict:
    """``info`` with Gymnasium's ``_key`` masks: every env's entries valid, or those in ``mask``."""
    out = dict(info)
    for k in info:
        out[f"_{k}"] = np.ones(len(np.atleast_1d(info[k])), bool) if mask is None else mask.copy()
    return out


def _task_vector_class(name: str) -> type[ClusterVectorEnv]:
    """``ClusterVectorEnv`` with ``task=name``, as a class of its own name.

    The registered ``vector_entry_point`` is then a ``"module:attr"`` string: an ``EnvSpec``
    holding a callable there cannot be written as JSON (``EnvSpec.to_json``).
    """

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        ClusterVectorEnv.__init__(self, num_envs, task=kwargs.pop("task", name), **kwargs)

    return type(f"{name}VectorEnv", (ClusterVectorEnv,), {
        "__init__": __init__, "__module__": __name__,
        "__doc__": f"The native vector env of ``an_envs/{name}-v0``: :class:`ClusterVectorEnv`.",
    })  # fmt: skip


SourceSeekingVectorEnv = _task_vector_class("SourceSeeking")
MovingSourceSeekingVectorEnv = _task_vector_class("MovingSourceSeeking")
IsosurfaceNavigationVectorEnv = _task_vector_class("IsosurfaceNavigation")
IsosurfaceMappingVectorEnv = _task_vector_class("IsosurfaceMapping")
PlumeFollowingVectorEnv = _task_vector_class("PlumeFollowing")
