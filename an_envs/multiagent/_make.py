"""The ``raw_env`` / ``parallel_env`` / ``env`` triple of a PettingZoo env module."""

from __future__ import annotations

from collections.abc import Callable

from pettingzoo import AECEnv
from pettingzoo.utils import wrappers
from pettingzoo.utils.conversions import parallel_to_aec

from .parallel import ClusterParallelEnv


class CheckedActions(wrappers.BaseWrapper):
    """Checks each agent's action at its own AEC step.

    ``parallel_to_aec`` buffers actions until the cycle's last agent acts, so a bad one was
    reported one step late, on another agent's call, and stayed in the buffer: every later step
    raised again until a reset. Here it is rejected when given and never buffered.
    """

    def __init__(self, env, parallel: ClusterParallelEnv) -> None:
        super().__init__(env)
        self._parallel = parallel

    def step(self, action) -> None:
        agent = self.agent_selection
        if not (self.terminations.get(agent) or self.truncations.get(agent)):
            self._parallel.check_action(agent, action)
        super().step(action)


#: A task's constructors: the raw parallel env, the parallel env, the wrapped AEC env.
EnvConstructors = tuple[
    Callable[..., ClusterParallelEnv], Callable[..., ClusterParallelEnv], Callable[..., AECEnv]
]


def make_api(task: str) -> EnvConstructors:
    """Constructors for one task: the raw parallel env, the parallel env, the wrapped AEC env."""

    def raw_env(**kwargs) -> ClusterParallelEnv:
        """The unwrapped Parallel env."""
        return ClusterParallelEnv(task=task, **kwargs)

    def parallel_env(**kwargs) -> ClusterParallelEnv:
        """The Parallel env (PettingZoo Parallel API)."""
        return ClusterParallelEnv(task=task, **kwargs)

    def env(**kwargs) -> AECEnv:
        """The AEC env, through ``parallel_to_aec`` and the order-enforcing wrapper."""
        parallel = ClusterParallelEnv(task=task, **kwargs)
        return wrappers.OrderEnforcingWrapper(CheckedActions(parallel_to_aec(parallel), parallel))

    return raw_env, parallel_env, env
