"""Observation and action spaces of the task engine, and the observation layout table."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from gymnasium import spaces

from .._validation import as_numbers
from .engine import OBS_BOUND, TaskEngine

PART_DOCS = {
    "position": "measured cluster point (B, or robot 1 for the prism) minus the workspace centre, "
    "over the workspace half-size",
    "attitude": "measured cluster roll, pitch, yaw (eq B20) over pi",
    "relative_positions": "each drone's measured GPS position minus the measured cluster point, "
    "over the largest nominal length (x, y, z per drone)",
    "readings": "each drone's noisy scalar reading over the task's reading scale",
    "gradient": "eq 9 gradient estimate (least-squares plane fit for 9 drones), times length "
    "scale over reading scale; zero after a sample at which the drones' measured positions were "
    "(nearly) coplanar",
    "shape_error": "measured shape variables minus their setpoints: lengths over their nominal "
    "value, angles over pi",
    "mission": "s_des over the reading scale, then n_hat (x, y, z); zeros where unused",
    "previous_action": "the previous (clipped) action",
}


def part_sizes(engine: TaskEngine) -> dict[str, int]:
    """Number of entries in each observation part."""
    n = engine.kin.n_robots
    return {
        "position": 3, "attitude": 3, "relative_positions": 3 * n, "readings": n,
        "gradient": 3, "shape_error": engine.kin.dim - 6 - n, "mission": 4,
        "previous_action": engine.action_dim,
    }  # fmt: skip


def observation_space(engine: TaskEngine) -> spaces.Space:
    """Flat ``Box`` (or ``Dict`` with ``obs_mode="dict"``) of float32 in [-100, 100]."""
    sizes = part_sizes(engine)
    if engine.obs_mode == "dict":
        return spaces.Dict({
            k: spaces.Box(-OBS_BOUND, OBS_BOUND, (v,), np.float32) for k, v in sizes.items()
        })  # fmt: skip
    return spaces.Box(-OBS_BOUND, OBS_BOUND, (sum(sizes.values()),), np.float32)


def action_space(engine: TaskEngine) -> spaces.Box:
    """``Box([-1, 1]^A)`` float32."""
    return spaces.Box(-1.0, 1.0, (engine.action_dim,), np.float32)


def observation_table(engine: TaskEngine) -> str:
    """A Markdown table of the flat observation's slots."""
    rows, start = ["| slots | part | meaning |", "|---|---|---|"], 0
    for name, size in part_sizes(engine).items():
        rows.append(f"| {start}-{start + size - 1} | `{name}` | {PART_DOCS[name]} |")
        start += size
    return "\n".join(rows)


class DecodedParts(dict):
    """:meth:`ObservationLayout.decode`'s result: a dict whose missing part names its cause."""

    def __missing__(self, name):
        if name in ObservationLayout.DECODED:
            raise KeyError(f"observation part {name!r} was not decoded (decoded: {list(self)}); "
                           "a scripted policy decodes only the parts in its SENSES")  # fmt: skip
        raise KeyError(
            f"unknown observation part {name!r}; known: {list(ObservationLayout.DECODED)}"
        )


class ObservationLayout:
    """Where each part sits in the flat observation, and how to undo its normalisation.

    ``decode(obs, parts=None)`` turns observations back into physical quantities, which is all
    a scripted policy needs (it never touches the simulator). It takes flat observations
    ``(..., O)`` or ``obs_mode="dict"`` ones (a mapping of the parts, each ``(..., k)``):

    ``position`` (m), ``attitude`` (rad), ``relative_positions`` (..., n, 3) m, ``readings``
    (field units), ``gradient`` (units/m), ``shape_error`` (normalised), ``s_des``, ``n_hat``,
    ``previous_action`` ([-1, 1]).
    """

    def __init__(self, engine: TaskEngine) -> None:
        sizes = part_sizes(engine)
        self.slices, start = {}, 0
        for name, size in sizes.items():
            self.slices[name] = slice(start, start + size)
            start += size
        self.size = start
        self.centre, self.half = engine.task.centre, engine.task.half_size
        self.length_scale = engine.length_scale
        self.reading_scale = engine.reading_scale
        self.n_robots = engine.kin.n_robots

    #: The names :meth:`decode` gives, in the order it gives them.
    DECODED = ("position", "attitude", "relative_positions", "readings", "gradient",
               "shape_error", "s_des", "n_hat", "previous_action")  # fmt: skip

    def flatten(self, obs: Mapping) -> np.ndarray:
        """The flat observations ``(..., O)`` of ``obs_mode="dict"`` ones, as float64.

        The parts are joined in the flat layout's order, so a dict observation gives the
        numbers of the flat one. ``ValueError`` names a missing, unknown or misshapen part.
        """
        names = list(self.slices)
        missing = [name for name in names if name not in obs]
        unknown = [name for name in obs if name not in self.slices]
        if missing or unknown:
            raise ValueError(f"a dict observation has the parts {names}; missing {missing}, "
                             f"unknown {unknown}")  # fmt: skip
        parts = []
        for name in names:
            part = as_numbers(f"observation part {name!r}", obs[name])
            size = self.slices[name].stop - self.slices[name].start
            if part.ndim == 0 or part.shape[-1] != size:
                raise ValueError(
                    f"observation part {name!r} must end in size {size}, got shape {part.shape}"
                )
            if parts and part.shape[:-1] != parts[0].shape[:-1]:
                raise ValueError(
                    f"observation part {name!r} has shape {part.shape}, but {names[0]!r} has "
                    f"{parts[0].shape}: the parts must share their leading (batch) shape"
                )
            parts.append(part)
        return np.concatenate(parts, axis=-1)

    def decode(self, obs, parts: tuple[str, ...] | None = None) -> DecodedParts:
        """Physical quantities from flat observations ``(..., O)`` or dict ones.

        ``parts`` names the quantities wanted (all of :attr:`DECODED` if None): a policy that
        reads three of them need not pay for the other six on every step.
        """
        o = self.flatten(obs) if isinstance(obs, Mapping) else as_numbers("observation", obs)
        if o.shape[-1] != self.size:
            raise ValueError(f"observation must end in size {self.size}, got shape {o.shape}")
        if parts is None:
            parts = self.DECODED
        else:
            unknown = [name for name in parts if name not in self.DECODED]
            if unknown:
                raise ValueError(f"unknown observation part(s) {unknown}; known: "
                                 f"{list(self.DECODED)}")  # fmt: skip
        return DecodedParts((name, self._decode_part(o, name)) for name in parts)

    def _decode_part(self, o: np.ndarray, name: str) -> np.ndarray:
        L, S = self.length_scale, self.reading_scale
        if name == "position":
            return o[..., self.slices["position"]] * self.half + self.centre
        if name == "attitude":
            return o[..., self.slices["attitude"]] * np.pi
        if name == "relative_positions":
            return (o[..., self.slices["relative_positions"]] * L).reshape(
                o.shape[:-1] + (self.n_robots, 3)
            )
        if name == "readings":
            return o[..., self.slices["readings"]] * S
        if name == "gradient":
            return o[..., self.slices["gradient"]] * S / L
        if name == "shape_error":
            return o[..., self.slices["shape_error"]]
        if name == "s_des":
            return o[..., self.slices["mission"].start] * S
        if name == "n_hat":
            mission = self.slices["mission"]
            return o[..., mission.start + 1 : mission.start + 4]
        return o[..., self.slices["previous_action"]]
