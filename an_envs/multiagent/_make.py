"""The ``raw_env`` / ``parallel_env`` / ``env`` triple of a PettingZoo env module."""

from __future__ import annotations

from pettingzoo.utils import wrappers
from pettingzoo.utils.conversions import parallel_to_aec

from .parallel import ClusterParallelEnv


def make_api(task: str):
    """Constructors for one task: the raw parallel env, the parallel env, the wrapped AEC env."""

    def raw_env(**kwargs) -> ClusterParallelEnv:
        """The unwrapped Parallel env."""
        return ClusterParallelEnv(task=task, **kwargs)

    def parallel_env(**kwargs) -> ClusterParallelEnv:
        """The Parallel env (PettingZoo Parallel API)."""
        return ClusterParallelEnv(task=task, **kwargs)

    def env(**kwargs):
        """The AEC env, through ``parallel_to_aec`` and the order-enforcing wrapper."""
        return wrappers.OrderEnforcingWrapper(
            parallel_to_aec(ClusterParallelEnv(task=task, **kwargs))
        )

    return raw_env, parallel_env, env
