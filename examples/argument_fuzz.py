"""Every env constructor argument given a bad value: is it rejected by name, or accepted safely?

    python examples/argument_fuzz.py [--task SourceSeeking ...] [--shapes] [--steps N]

For each task and each argument (the engine's and the task's own), it builds the env through
``gymnasium.make`` with NaN, inf, -1, 0, a string, None, True, a 2-list, a 1-element table,
1e308, a complex number, a string of digits, a timedelta, an integer past float's range and the
smallest subnormal (5e-324) of either sign in turn (:data:`BAD`), then resets it and takes one
step. Each case prints as one of:

- ``ACCEPT``: built and stepped with finite observations and reward (``NONFINITE`` if not);
- ``UNNAMED``: a ``ValueError`` or ``TypeError`` whose message does not name the argument;
- ``CRASH``: any other exception (an ``AttributeError`` or ``OverflowError`` from deep inside),
  NumPy's ``RuntimeWarning`` among them: it runs as an error, as under ``python -W error``,
  where a step that overflowed inside raised it in place of its answer;
- ``HANG``: no answer in 5 s.

A ``ValueError`` naming the argument prints nothing: that is the wanted answer. The last line
counts each kind. Many ACCEPTs are right (0 for a tolerance, a negative ``delta_n``, None for a
default); the others are bugs.

``--steps N`` flies each case N steps instead of one (a new episode after each end), and then
N steps of the native vector env of 4 clusters (``gym.make_vec``) and N of the PettingZoo
parallel env (``ClusterParallelEnv``, random actions per agent): the batch's arrays and the
agents' observations are other code than the single env's, and a bound can hold on the first
step and not on the hundredth. ``ACCEPT`` then means every front flew finite; ``NONFINITE``,
``CRASH`` and ``HANG`` (now 5 s per front) name the front.

``--shapes`` instead gives each shape variable of the task's cluster (``shape={name: value}``)
the values of :data:`SHAPE_BAD`, lengths from 1e-300 m to 1e300 m among them, and wants a
``ValueError`` naming the variable or a finite step (``ACCEPT``, which it then prints only for
lengths no formation of UAVs takes: see :data:`SHAPE_ODD`).
"""

from __future__ import annotations

import argparse
import collections
import inspect
import signal
import warnings

import gymnasium as gym
import numpy as np

import an_envs  # noqa: F401  (registers the envs)
from an_envs.envs.engine import ENGINE_KWARGS, TaskEngine
from an_envs.envs.tasks import TASKS
from an_envs.multiagent import ClusterParallelEnv

BAD = {
    "nan": np.nan, "inf": np.inf, "neg": -1.0, "zero": 0.0, "str": "abc", "none": None,
    "bool": True, "list2": [1.0, 2.0], "table": {"a": 1}, "huge": 1e308,
    "complex": np.complex128(1.0), "digits": "1.0", "timedelta": np.timedelta64(1, "s"),
    "bigint": 10**400, "tiny": 5e-324, "-tiny": -5e-324,
}  # fmt: skip
TASK_ARGS = ("speed", "rot_speed", "workspace")
SHAPE_BAD = {
    "nan": np.nan, "inf": np.inf, "neg": -1.0, "zero": 0.0, "str": "abc", "1e-300": 1e-300,
    "1e-170": 1e-170, "1e-12": 1e-12, "1e12": 1e12, "1e150": 1e150, "1e300": 1e300,
}  # fmt: skip
#: Accepted as a length, these print: finite, but not a formation of UAVs. (An angle of any
#: finite size is an angle: the kinematics take its sine and cosine.)
SHAPE_ODD = ("1e-300", "1e-170", "1e-12", "1e150", "1e300")


class _Hang(Exception):
    pass


def _alarm(*_):
    raise _Hang


def _finite(*parts) -> bool:
    return all(np.all(np.isfinite(np.asarray(list(p.values()) if isinstance(p, dict) else p)))
               for p in parts)  # fmt: skip


def _fly_single(env, steps: int) -> bool:
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        if not _finite(obs, reward):
            return False
        if terminated or truncated:
            env.reset()
    return True


def _fly_vector(env, steps: int) -> bool:
    env.reset(seed=0)
    env.action_space.seed(0)
    return all(_finite(*env.step(env.action_space.sample())[:2]) for _ in range(steps))


def _fly_zoo(env, steps: int) -> bool:
    env.reset(seed=0)
    for i, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(i)
    for _ in range(steps):
        if not env.agents:
            env.reset()
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rewards, *_ = env.step(actions)
        if not _finite(np.concatenate(list(obs.values())), rewards):
            return False
    return True


def outcome(task: str, arg: str, value, name: str | None = None, steps: int = 1) -> str | None:
    """The case's kind (see the module docstring), or None for a ValueError naming ``name``.

    ``name`` is ``arg`` unless given (a shape variable's, for ``shape={name: value}``). With
    ``steps`` above 1 the native vector env and the PettingZoo env fly too.
    """
    name = arg if name is None else name
    fronts = [("", lambda: gym.make(f"an_envs/{task}-v0", **{arg: value}), _fly_single)]
    if steps > 1:
        fronts += [
            (" (vector)", lambda: gym.make_vec(f"an_envs/{task}-v0", num_envs=4,
                                               vectorization_mode="vector_entry_point",
                                               **{arg: value}), _fly_vector),
            (" (pettingzoo)", lambda: ClusterParallelEnv(task=task, **{arg: value}), _fly_zoo),
        ]  # fmt: skip
    for front, make, fly in fronts:
        signal.alarm(5)
        try:
            if not fly(make(), steps):
                return f"NONFINITE{front}"
        except (ValueError, TypeError) as exc:
            return None if name in str(exc) else f"UNNAMED{front}: {type(exc).__name__}: {exc}"
        except _Hang:
            return f"HANG{front}"
        except Exception as exc:  # noqa: BLE001 - the point is to catch what should not happen
            return f"CRASH{front}: {type(exc).__name__}: {exc}"
        finally:
            signal.alarm(0)
    return "ACCEPT"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", nargs="+", default=list(TASKS), choices=list(TASKS))
    parser.add_argument(
        "--shapes",
        action="store_true",
        help="fuzz each shape variable instead of the constructor arguments",
    )
    parser.add_argument(
        "--steps",
        type=int,
        default=1,
        help="steps per case; above 1 the vector and PettingZoo envs fly too",
    )
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error(f"--steps must be at least 1, got {args.steps}")
    warnings.simplefilter("ignore")
    warnings.simplefilter("error", RuntimeWarning)
    signal.signal(signal.SIGALRM, _alarm)
    counts: collections.Counter = collections.Counter()

    def record(kind: str | None, case: str, show_accept: bool = True) -> None:
        head, _, detail = (kind or "named").partition(": ")
        counts[head] += 1
        if kind is not None and (head != "ACCEPT" or show_accept):
            print(f"{head} {case}" + (f": {detail[:140]}" if detail else ""))

    for task in args.task:
        if args.shapes:
            kin = TaskEngine(task, 1).kin
            for var in kin.nominal_shape:
                for label, value in SHAPE_BAD.items():
                    odd = label in SHAPE_ODD and var in kin.length_names
                    record(outcome(task, "shape", {var: value}, name=var, steps=args.steps),
                           f"{task}.shape[{var}]={label}", show_accept=odd)  # fmt: skip
            continue
        own = [p for p in inspect.signature(TASKS[task].__init__).parameters if p != "self"]
        for arg in dict.fromkeys([*ENGINE_KWARGS, *TASK_ARGS, *own]):
            for label, value in BAD.items():
                record(outcome(task, arg, value, steps=args.steps), f"{task}.{arg}={label}")
    print("; ".join(f"{k}: {v}" for k, v in sorted(counts.items())))


if __name__ == "__main__":
    main()
