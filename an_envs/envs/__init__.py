"""Gymnasium fronts over the core: five single-cluster tasks and their native vector envs.

Importing ``an_envs`` registers ``an_envs/<Task>-v0`` for each task, with ``vector_entry_point``
set so ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` runs N
clusters in one batched core call.
"""

from __future__ import annotations

import gymnasium

from .cluster_env import (
    ClusterEnv,
    IsosurfaceMappingEnv,
    IsosurfaceNavigationEnv,
    MovingSourceSeekingEnv,
    PlumeFollowingEnv,
    SourceSeekingEnv,
)
from .engine import TaskEngine
from .vector_env import ClusterVectorEnv

#: Registered episode lengths in control steps (dt = 0.1 s): seconds x 10.
MAX_EPISODE_STEPS = {
    "SourceSeeking": 8000,  # 800 s: trial IV reaches the source near 530 s (Fig. 7)
    "MovingSourceSeeking": 8000,  # 800 s: the paper catches the source near 390 s
    "IsosurfaceNavigation": 6000,  # 600 s: the surface is reached near 200 s (Fig. 13)
    "IsosurfaceMapping": 50000,  # 5000 s: Scenario A takes 6 slices and ends near 3300 s
    "PlumeFollowing": 6000,  # 600 s: plume 1 ends near 163 s, plume 2 near 179 s
}

ENV_IDS = tuple(f"an_envs/{name}-v0" for name in MAX_EPISODE_STEPS)


def task_name(task: object) -> str:
    """A task's name from its name or its id (``"an_envs/SourceSeeking-v0"``).

    ``ValueError`` naming the known tasks for anything else.
    """
    name = task.removeprefix("an_envs/").removesuffix("-v0") if isinstance(task, str) else None
    if name not in MAX_EPISODE_STEPS:
        raise ValueError(f"unknown task {task!r}; known: {list(MAX_EPISODE_STEPS)}")
    return name


def register_envs() -> None:
    """Register every task id (idempotent)."""
    for name, steps in MAX_EPISODE_STEPS.items():
        env_id = f"an_envs/{name}-v0"
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point=f"an_envs.envs.cluster_env:{name}Env",
            vector_entry_point=f"an_envs.envs.vector_env:{name}VectorEnv",
            max_episode_steps=steps,
        )


__all__ = [
    "ENV_IDS", "MAX_EPISODE_STEPS", "ClusterEnv", "ClusterVectorEnv", "IsosurfaceMappingEnv",
    "IsosurfaceNavigationEnv", "MovingSourceSeekingEnv", "PlumeFollowingEnv", "SourceSeekingEnv",
    "TaskEngine", "register_envs", "task_name",
]  # fmt: skip
