"""The held-out evaluation set: randomised fields and starts from a documented generator.

Training uses the registered tasks as they are (the paper's field for the task) or, with
``--randomize-fields``, a new field per episode from the distribution below (:class:`FieldSampler`);
starts are drawn by the env from its seeded generator, with training seeds below
:data:`HELDOUT_SEED`. The held-out set perturbs the task's paper field (eq D1, App. D) per episode and fixes a start, all drawn from
``numpy.random.default_rng(HELDOUT_SEED + k)`` for episode ``k``; the env is reset with seed
``HELDOUT_SEED + k`` too. The ranges, per task:

| task | amplitude p1 | width p4 | bend | source (x_p, y_p) | start |
|---|---|---|---|---|---|
| SourceSeeking | x U(0.5, 2) | x U(0.6, 1.6) | axis leans ``(p2, p3) = (b_x, b_y) z``, ``b ~ U(-0.3, 0.3)`` | U(-150, 150) m each | the task's start box |
| MovingSourceSeeking | x U(0.5, 2) | x U(0.6, 1.6) | none | its moving source, offset U(-100, 100) m in x | the task's start box |
| IsosurfaceNavigation, IsosurfaceMapping | x U(0.8, 1.25) | x U(0.8, 1.25) | none | U(-30, 30) m each | the task's start box |
| PlumeFollowing | x U(0.7, 1.4) | x U(0.8, 1.25) | ``p3 = e^(k z)``, ``k = 0.035 x U(0.9, 1.1)`` | U(-20, 20) m each | the task's start box |

Start yaw is uniform in [-pi, pi). The amplitude scales keep each task's ``s_des`` inside the field
(the iso-surface ranges are narrow for that reason).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from an_envs._validation import count as positive_count
from an_envs.envs import task_name
from an_envs.envs.engine import split_task_kwargs
from an_envs.fields import D1Plume, Field, Profile, paper_field

#: First held-out seed; training seeds stay below it.
HELDOUT_SEED = 900_000_000


@dataclass(frozen=True)
class HeldoutEpisode:
    """One held-out episode: the env's field, its start and its reset seed."""

    index: int
    seed: int
    field: Field
    start: tuple[float, float, float, float]


def _scaled(p: Profile | float, k: float) -> Profile:
    p = Profile.of(p)
    return replace(p, offset=p.offset * k, rate=p.rate * k, amplitude=p.amplitude * k,
                   exp_scale=p.exp_scale * k)  # fmt: skip


def _shifted(p: Profile | float, dx: float) -> Profile:
    p = Profile.of(p)
    return replace(p, offset=p.offset + dx)


def randomised_field(task: str, rng: np.random.Generator) -> D1Plume:
    """The task's paper field with the perturbations of the module table."""
    if task == "SourceSeeking":
        base = paper_field("seek_static")
        bx, by = rng.uniform(-0.3, 0.3, 2)
        return replace(base, p1=_scaled(base.p1, rng.uniform(0.5, 2.0)),
                       p4=base.p4 * rng.uniform(0.6, 1.6), p2=Profile(rate=bx), p3=Profile(rate=by),
                       x_p=rng.uniform(-150, 150), y_p=rng.uniform(-150, 150))  # fmt: skip
    if task == "MovingSourceSeeking":
        base = paper_field("seek_moving")
        return replace(base, p1=_scaled(base.p1, rng.uniform(0.5, 2.0)),
                       p4=base.p4 * rng.uniform(0.6, 1.6),
                       x_p=_shifted(base.x_p, rng.uniform(-100, 100)))  # fmt: skip
    if task in ("IsosurfaceNavigation", "IsosurfaceMapping"):
        base = paper_field("iso_symmetric")
        return replace(base, p1=_scaled(base.p1, rng.uniform(0.8, 1.25)),
                       p4=base.p4 * rng.uniform(0.8, 1.25),
                       x_p=rng.uniform(-30, 30), y_p=rng.uniform(-30, 30))  # fmt: skip
    if task == "PlumeFollowing":
        base = paper_field("plume_1")
        p3 = Profile.of(base.p3)
        return replace(base, p1=_scaled(base.p1, rng.uniform(0.7, 1.4)),
                       p4=base.p4 * rng.uniform(0.8, 1.25),
                       p3=replace(p3, exp_rate=p3.exp_rate * rng.uniform(0.9, 1.1)),
                       x_p=rng.uniform(-20, 20), y_p=rng.uniform(-20, 20))  # fmt: skip
    raise ValueError(f"no held-out generator for task {task!r}")


@dataclass(frozen=True)
class FieldSampler:
    """``rng -> field``: :func:`randomised_field` for one task, as an env's ``field_sampler``.

    Training with it (``an-envs train --randomize-fields``) draws from the same distribution as
    the held-out set, with the env's own generator (training seeds), never the held-out seeds.
    """

    task: str

    def __post_init__(self) -> None:
        # Named here, not at the first reset of the env it is given to (its first draw).
        object.__setattr__(self, "task", task_name(self.task))

    def __call__(self, rng: np.random.Generator) -> D1Plume:
        """A new randomised field for the task."""
        return randomised_field(self.task, rng)


def heldout_episodes(task: str, count: int = 100) -> list[HeldoutEpisode]:
    """The first ``count`` held-out episodes of ``task``, a name or an id (always the same ones)."""
    task, count = task_name(task), positive_count("count", count)
    task_obj, _ = split_task_kwargs(task, {})
    box = task_obj.start_region()
    out = []
    for k in range(count):
        rng = np.random.default_rng(HELDOUT_SEED + k)
        field = randomised_field(task, rng)
        pos = rng.uniform(box[:, 0], box[:, 1])
        yaw = rng.uniform(-np.pi, np.pi)
        out.append(HeldoutEpisode(k, HELDOUT_SEED + k, field, (*map(float, pos), float(yaw))))
    return out
