"""Scripted baselines: the paper's adaptive-navigation primitives and mission state machines.

``baselines.for_env(env)`` builds the right policy for a Gymnasium env (single or vector) from the
env's task configuration. Every policy acts only on observations and its own memory, and has
Stable-Baselines3's ``predict`` signature, so ``evaluate_policy`` works with it.
"""

from __future__ import annotations

import inspect

from an_envs._validation import flag, options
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

    ``env`` is a Gymnasium env (``gymnasium.make``), a vector env of them (the native one,
    ``SyncVectorEnv``, ``AsyncVectorEnv``), or an SB3 ``VecEnv`` of them (``DummyVecEnv``,
    ``SubprocVecEnv``, ``policies.ClusterSB3VecEnv``, under ``VecMonitor`` and the like), which
    ``evaluate_policy`` then flies batched. A ``VecNormalize`` is refused: the baselines act on
    raw observations.

    ``policy_kwargs`` override the policy's own options (for example
    ``{"rotation_law": "normalised"}`` for plume following). With ``search=True`` it is wrapped
    in Sec. VII's lawnmower search (``LawnmowerSearch``, configured by ``search_kwargs``) for
    fields too flat for the primitive to react to.
    """
    search = flag("search", search)
    policy = _primitive_for(env, options("policy_kwargs", policy_kwargs, "policy options"))
    return LawnmowerSearch(policy, **search_kwargs) if search else policy


def _engine_of(env) -> TaskEngine:
    """The task engine behind ``env``: a Gymnasium env or vector env, or an SB3 ``VecEnv``.

    SB3's wrappers (``VecMonitor``, ...) hold theirs in ``venv``; ``DummyVecEnv`` and
    Gymnasium's ``SyncVectorEnv`` their envs in ``envs`` (the first is read); ``SubprocVecEnv``
    and ``AsyncVectorEnv`` hand a copy of the first over by ``get_attr``.
    """
    if isinstance(env, TaskEngine):  # the engine itself (a scenario file's check builds one)
        return env
    given = env
    for _ in range(64):  # wrappers nest; the bound only stops a cycle
        engine = getattr(env, "engine", None) or getattr(
            getattr(env, "unwrapped", None), "engine", None
        )
        if isinstance(engine, TaskEngine):
            return engine
        if getattr(env, "norm_obs", False):  # SB3's VecNormalize
            raise ValueError(
                "the scripted baselines act on raw observations, and this VecNormalize "
                "normalises them; build and evaluate the policy on the env it wraps (its venv)"
            )
        if getattr(env, "venv", None) is not None:
            env = env.venv
        elif getattr(env, "envs", None):
            env = env.envs[0]
        elif hasattr(env, "get_attr"):
            # Every Gymnasium env has "unwrapped", so its worker survives the question even if
            # the env is not ours (asked for an attribute it lacks, SB3's worker process dies).
            try:
                try:
                    env = env.get_attr("unwrapped", indices=[0])[0]
                except TypeError:  # Gymnasium's AsyncVectorEnv: get_attr takes no indices
                    env = env.get_attr("unwrapped")[0]
            except Exception:  # not a vector env of Gymnasium envs: named below
                break
        else:
            break
    raise ValueError(
        "for_env needs an an_envs env (gymnasium.make('an_envs/...'), its native vector env, "
        f"or an SB3 VecEnv of them), got {given!r}"
    )


def _primitive_for(env, extra: dict) -> ScriptedPolicy:
    engine = _engine_of(env)
    if engine.action_mode != "cluster":
        raise ValueError(
            f"scripted policies steer the whole cluster and need action_mode='cluster' (the "
            f"Gymnasium envs' default), got {engine.action_mode!r}; the PettingZoo envs take "
            f"per-drone actions, so fly gymnasium.make('an_envs/{engine.task.name}-v0') instead"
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
