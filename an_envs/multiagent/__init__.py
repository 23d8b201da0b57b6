"""PettingZoo fronts: one `<task>_v0` module per task with `parallel_env`, `env`, `raw_env`."""

from . import (
    isosurface_mapping_v0,
    isosurface_navigation_v0,
    moving_source_seeking_v0,
    plume_following_v0,
    source_seeking_v0,
)
from .parallel import ClusterParallelEnv, UnknownAgentError

__all__ = [
    "ClusterParallelEnv", "isosurface_mapping_v0", "isosurface_navigation_v0",
    "moving_source_seeking_v0", "plume_following_v0", "source_seeking_v0", "UnknownAgentError",
]  # fmt: skip
