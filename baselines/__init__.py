"""Scripted baselines: the paper's adaptive-navigation primitives and mission state machines.

``baselines.for_env(env)`` builds the right policy for a Gymnasium env (single or vector) from the
env's task configuration. Every policy acts only on observations and its own memory, and has
Stable-Baselines3's ``predict`` signature, so ``evaluate_policy`` works with it.
"""

from __future__ import annotations

import inspect

from an_envs.envs.engine import TaskEngine
from an_envs.envs.spaces import ObservationLayout
from an_envs.envs.tasks import (
    IsosurfaceMapping,
    IsosurfaceNavigation,
    MovingSourceSeeking,
    PlumeFollowing,
    SourceSeeking,
)

from .policies import (
    ExtremaSeekingPolicy,
    IsosurfaceMappingPolicy,
    IsosurfaceNavigationPolicy,
    LawnmowerSearch,
    MappingState,
    PlumeFollowingPolicy,
    PlumeState,
    ScriptedPolicy,
)
from .state_machine import StateMachine, TransitionRecord


def for_env(env, search: bool = False, policy_kwargs: dict | None = None,
            **search_kwargs) -> ScriptedPolicy:  # fmt: skip
    """The scripted policy for ``env``'s task, configured from the env (cluster actions).

    ``policy_kwargs`` override the policy's own options (for example
    ``{"rotation_law": "normalised"}`` for plume following). With ``search=True`` it is wrapped
    in Sec. VII's lawnmower search (``LawnmowerSearch``, configured by ``search_kwargs``) for
    fields too flat for the primitive to react to.
    """
    if policy_kwargs is not None and not isinstance(policy_kwargs, dict):
        raise ValueError(f"policy_kwargs must be a dict of policy options, got {policy_kwargs!r}")
    policy = _primitive_for(env, dict(policy_kwargs or {}))
    return LawnmowerSearch(policy, **search_kwargs) if search else policy


def _primitive_for(env, extra: dict) -> ScriptedPolicy:
    engine = getattr(env, "engine", None) or getattr(
        getattr(env, "unwrapped", None), "engine", None
    )
    if not isinstance(engine, TaskEngine):
        raise ValueError(
            "for_env needs an an_envs env (gymnasium.make('an_envs/...') or its native vector "
            f"env), got {env!r}"
        )
    if engine.action_mode != "cluster":
        raise ValueError(
            f"scripted policies need action_mode='cluster', got {engine.action_mode!r}"
        )
    task, layout, dt = engine.task, ObservationLayout(engine), engine.dt
    if isinstance(task, IsosurfaceMapping):
        cls, args = IsosurfaceMappingPolicy, (task.params, task.speed)
        options = {"d_orbit": task.d_orbit, "K_surf": task.K_surf, "K_n": task.K_n}
    elif isinstance(task, IsosurfaceNavigation):
        cls, args = IsosurfaceNavigationPolicy, ()
        options = {"d_orbit": task.d_orbit, "K_surf": task.K_surf}
    elif isinstance(task, PlumeFollowing):
        cls, args = PlumeFollowingPolicy, (task.rot_speed,)
        options = {"s_prom": task.s_prom, "s_term": task.s_term,
                   "delta_threshold": task.delta_threshold, "psi_threshold": task.psi_threshold,
                   "K_rot_hold": task.K_rot_hold, "speed": task.speed}  # fmt: skip
    elif isinstance(task, SourceSeeking | MovingSourceSeeking):
        cls, args, options = ExtremaSeekingPolicy, (), {}
    else:
        raise ValueError(f"no scripted policy for task {type(task).__name__}")
    # Options are what follows self, layout, dt and the positional arguments the env fills in.
    names = list(inspect.signature(cls.__init__).parameters)[3 + len(args) :]
    known = set(names) - {"_"}
    unknown = sorted(set(extra) - known)
    if unknown:
        raise ValueError(f"{cls.__name__} has no option(s) {unknown}; known: {sorted(known)}")
    return cls(layout, dt, *args, **{**options, **extra})


__all__ = [
    "ExtremaSeekingPolicy", "IsosurfaceMappingPolicy", "IsosurfaceNavigationPolicy",
    "LawnmowerSearch", "MappingState", "PlumeFollowingPolicy", "PlumeState", "ScriptedPolicy",
    "StateMachine", "TransitionRecord", "for_env",
]  # fmt: skip
