"""PettingZoo env for SourceSeeking, one agent per drone (``an_envs.multiagent.parallel``)."""

from __future__ import annotations

from ._make import make_api

raw_env, parallel_env, env = make_api("SourceSeeking")

__all__ = ["env", "parallel_env", "raw_env"]
