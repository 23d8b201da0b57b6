"""Every public call that takes arrays given bad ones: a ValueError, or a finite answer?

    python examples/method_fuzz.py

``argument_fuzz.py`` gives the constructors bad arguments; this gives bad arrays to the calls
made in flight: the three fronts' ``step`` and ``reset`` (its ``start`` and ``reset_mask``), the
seeds, ``ClusterSim.step`` and ``reset``, the kinematics' maps and Jacobians, a field's value and
gradient, eq 9's ``estimate_gradient`` and a scripted policy's ``predict``.
Each takes, in turn, each value of :func:`bad_values` shaped for it (NaN, inf, 1e308, a
denormal, other dtypes, None, a string, a ragged list, a masked array, a read-only view, ...),
on a copy of an env or simulator that has been reset. Each case prints as one of:

- ``CRASH``: any exception but a ``ValueError`` (or Gymnasium's own seed ``Error``): a
  ``TypeError`` or ``IndexError`` from deep inside;
- ``NONFINITE``: accepted, with a NaN or an infinity in what it returned;
- ``ACCEPT``: accepted, though the value is no array of numbers (:data:`MUST_REFUSE`: a
  complex number's real part, a string of digits parsed, ...).

An accepted call with finite results, and a ``ValueError``, print nothing. The last line counts
each kind.
"""

from __future__ import annotations

import collections
import copy
import warnings
from collections.abc import Callable

import gymnasium as gym
import numpy as np

import an_envs  # noqa: F401  (registers the envs)
import baselines
from an_envs import fields, gradient
from an_envs.cluster import Tetrahedron
from an_envs.multiagent import source_seeking_v0
from an_envs.sim import ClusterSetpoint, ClusterSim


def bad_values(shape: tuple[int, ...]) -> dict[str, object]:
    """Values for an argument of ``shape``: wrong numbers, kinds, shapes and layouts."""
    z = np.zeros(shape)
    every_other = tuple(slice(None, None, 2) for _ in shape)
    return {
        "nan": np.full(shape, np.nan), "inf": np.full(shape, np.inf),
        "1e308": np.full(shape, 1e308), "denormal": np.full(shape, 1e-320), "-0": -z,
        "int": z.astype(int), "bool": z.astype(bool), "float16": z.astype(np.float16),
        "longdouble": z.astype(np.longdouble), "complex": z + 0.5j, "digits": z.astype(str),
        "timedelta": z.astype("timedelta64[s]"), "empty": np.zeros((0,)), "scalar": 0.0,
        "none": None, "string": "x", "dict": {"a": 1}, "object": object(),
        "ragged": [[0.0], [0.0, 1.0]], "extra dim": z[None], "transposed": z.T,
        "strided": np.zeros(tuple(2 * s for s in shape))[every_other],
        "read-only": np.broadcast_to(z, shape), "masked": np.ma.masked_array(z, mask=True),
        "bigint": np.full(shape, 10**400, dtype=object).tolist(),
    }  # fmt: skip


def finite(result) -> bool:
    """Whether every float in ``result`` (arrays, numbers, tuples, dicts of them) is finite."""
    if isinstance(result, tuple | list):
        return all(finite(r) for r in result)
    if isinstance(result, dict):
        return all(finite(r) for r in result.values())
    if isinstance(result, np.ndarray) and result.dtype.kind in "fc":
        return bool(np.isfinite(result).all())
    if isinstance(result, float):
        return bool(np.isfinite(result))
    return True


#: Values no call may take: NumPy converts the first three to floats, but none is numbers.
MUST_REFUSE = ("complex", "digits", "timedelta", "string", "dict", "object", "ragged")


def outcome(call: Callable[[], object], refuse: bool = False) -> str | None:
    """``"CRASH: ..."``, ``"NONFINITE"``, ``"ACCEPT"`` (if ``refuse``), or None for what is right.

    What is right: a ValueError, or (unless ``refuse``) a finite result.
    """
    try:
        result = call()
    except (ValueError, gym.error.Error):
        return None
    except Exception as exc:  # noqa: BLE001 - the point is to catch what should not happen
        return f"CRASH: {type(exc).__name__}: {exc}"
    if refuse:
        return "ACCEPT"
    return None if finite(result) else "NONFINITE"


def cases() -> dict[str, Callable[[object], object]]:
    """Each call, by name, as a function of its bad argument, on a fresh copy each time."""
    env = gym.make("an_envs/SourceSeeking-v0")
    obs, _ = env.reset(seed=0)
    vec = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2,
                       vectorization_mode="vector_entry_point")  # fmt: skip
    vec.reset(seed=0)
    zoo = source_seeking_v0.parallel_env()
    zoo.reset(seed=0)
    kin = Tetrahedron()
    C = kin.nominal(position=(0.0, 0.0, 100.0))
    sim = ClusterSim(batch_size=2, rng=0)
    sim.reset(np.tile(kin.inverse(C), (2, 1)))
    field = fields.paper_field("plume_1")
    policy = baselines.for_env(env)
    drones = np.array([[0, 0, 0], [30, 0, 0], [0, 30, 0], [0, 0, 30]], float)

    def zoo_step(v):
        return copy.deepcopy(zoo).step({a: v if a == "uav_1" else np.zeros(4)
                                        for a in zoo.agents})  # fmt: skip

    def setpoint(i):
        def step(v):
            parts = [np.tile(C, (2, 1)), np.zeros((2, 16)), np.zeros(16, bool)]
            parts[i] = v
            return copy.deepcopy(sim).step(ClusterSetpoint(*parts))

        return step

    return {
        "env.step (3,)": lambda v: copy.deepcopy(env).step(v),
        "env.reset start (3,)": lambda v: copy.deepcopy(env).reset(options={"start": v}),
        "env.reset seed (2,)": lambda v: copy.deepcopy(env).reset(seed=v),
        "vector.step (2, 3)": lambda v: copy.deepcopy(vec).step(v),
        "vector.reset start (2, 3)": lambda v: copy.deepcopy(vec).reset(options={"start": v}),
        "vector.reset reset_mask (2,)": lambda v: copy.deepcopy(vec).reset(
            options={"reset_mask": v}
        ),
        "pettingzoo.step (4,)": zoo_step,
        "pettingzoo.reset start (3,)": lambda v: copy.deepcopy(zoo).reset(options={"start": v}),
        "kin.inverse (16,)": kin.inverse,
        "kin.forward (16,)": kin.forward,
        "kin.jacobian (16,)": kin.jacobian,
        "kin.inverse_jacobian (16,)": kin.inverse_jacobian,
        "field.value (4, 3)": lambda v: field.value(v, 0.0),
        "field.gradient (4, 3)": lambda v: field.gradient(v, 0.0),
        "estimate_gradient pos (4, 3)": lambda v: gradient.estimate_gradient(v, np.arange(4.0)),
        "estimate_gradient readings (4,)": lambda v: gradient.estimate_gradient(drones, v),
        "sim.step robot_velocity (2, 4, 4)": lambda v: copy.deepcopy(sim).step(None, v),
        "sim.step setpoint position (2, 16)": setpoint(0),
        "sim.step setpoint velocity (2, 16)": setpoint(1),
        "sim.step setpoint mask (16,)": setpoint(2),
        "sim.reset R0 (2, 16)": lambda v: copy.deepcopy(sim).reset(v),
        f"policy.predict {obs.shape}": lambda v: copy.deepcopy(policy).predict(v),
    }


def _shape(name: str) -> tuple[int, ...]:
    inside = name[name.rindex("(") + 1 : name.rindex(")")]
    return tuple(int(k) for k in inside.split(",") if k.strip())


def main() -> collections.Counter:
    warnings.simplefilter("ignore")
    counts: collections.Counter = collections.Counter()
    for name, call in cases().items():
        for label, value in bad_values(_shape(name)).items():
            kind = outcome(lambda c=call, v=value: c(v), refuse=label in MUST_REFUSE)
            head, _, detail = (kind or "ok").partition(": ")
            counts[head] += 1
            if kind is not None:
                print(f"{head} {name}={label}" + (f": {detail[:140]}" if detail else ""))
    print("; ".join(f"{k}: {v}" for k, v in sorted(counts.items())))
    return counts


if __name__ == "__main__":
    main()
