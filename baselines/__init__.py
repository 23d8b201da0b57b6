"""Scripted baselines: the paper's adaptive-navigation primitives and mission state machines.

``baselines.for_env(env)`` builds the right policy for a Gymnasium env (single or vector) from the
env's task configuration. Every policy acts only on observations and its own memory, and has
Stable-Baselines3's ``predict`` signature, so ``evaluate_policy`` works with it.
"""

from __future__ import annotations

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


def for_env(env, search: bool = False, **search_kwargs) -> ScriptedPolicy:
    """The scripted policy for ``env``'s task, configured from the env (cluster actions).

    With ``search=True`` it is wrapped in Sec. VII's lawnmower search (``LawnmowerSearch``,
    configured by ``search_kwargs``) for fields too flat for the primitive to react to.
    """
    policy = _primitive_for(env)
    return LawnmowerSearch(policy, **search_kwargs) if search else policy


def _primitive_for(env) -> ScriptedPolicy:
    engine = getattr(env, "engine", None) or env.unwrapped.engine
    if engine.action_mode != "cluster":
        raise ValueError(
            f"scripted policies need action_mode='cluster', got {engine.action_mode!r}"
        )
    task, layout, dt = engine.task, ObservationLayout(engine), engine.dt
    if isinstance(task, IsosurfaceMapping):
        return IsosurfaceMappingPolicy(layout, dt, task.params, task.speed, d_orbit=task.d_orbit,
                                       K_surf=task.K_surf, K_n=task.K_n)  # fmt: skip
    if isinstance(task, IsosurfaceNavigation):
        return IsosurfaceNavigationPolicy(layout, dt, d_orbit=task.d_orbit, K_surf=task.K_surf)
    if isinstance(task, PlumeFollowing):
        return PlumeFollowingPolicy(layout, dt, task.rot_speed, s_prom=task.s_prom,
                                    s_term=task.s_term, delta_threshold=task.delta_threshold,
                                    psi_threshold=task.psi_threshold,
                                    K_rot_hold=task.K_rot_hold)  # fmt: skip
    if isinstance(task, SourceSeeking | MovingSourceSeeking):
        return ExtremaSeekingPolicy(layout, dt)
    raise ValueError(f"no scripted policy for task {type(task).__name__}")


__all__ = [
    "ExtremaSeekingPolicy", "IsosurfaceMappingPolicy", "IsosurfaceNavigationPolicy",
    "LawnmowerSearch", "MappingState", "PlumeFollowingPolicy", "PlumeState", "ScriptedPolicy",
    "StateMachine", "TransitionRecord", "for_env",
]  # fmt: skip
