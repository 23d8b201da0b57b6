"""Learned comparators: SB3 training and evaluation on the an_envs tasks (the ``rl`` extra).

- :class:`ClusterSB3VecEnv`: the native vector env as an SB3 ``VecEnv``.
- :mod:`policies.train`: ``an-envs train`` (cluster level, or per drone with ``--per-drone``).
- :mod:`policies.evaluate`: ``an-envs evaluate`` on the training distribution or held out;
  :class:`LearnedPolicy` loads a run folder (a shipped one in ``policies/zoo``) and acts on raw
  observations with SB3's ``predict``.
- :mod:`policies.heldout`: the documented generator of held-out fields and starts.
"""

from .evaluate import LearnedPolicy
from .sb3_vec_env import ClusterSB3VecEnv

__all__ = ["ClusterSB3VecEnv", "LearnedPolicy"]
