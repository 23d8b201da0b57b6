"""The field around a flight, drawn on 3D matplotlib axes: what each task steers by.

Both the env's frames (:mod:`an_envs.envs.viewer`) and ``an-envs run``'s ``path3d.png``
(:mod:`baselines.runner`) draw it, inside a box ``[lo, hi]`` around the flight. Matplotlib's 3D
axes do not clip lines to their limits, so everything here is cut to the box: D1's plume axes
bend away exponentially with altitude (App. D: plume 1's axis is 1.2e6 m off at z = 400 m) and
would otherwise fill the frame.

* Source seeking (Sec. IV): the source, or for a moving one its path over the flight, and the
  field's contours on a horizontal plane.
* Isosurface navigation and mapping (Sec. V): the ``s_des`` isosurface as horizontal contour
  slices.
* Plume following (Sec. VI): the plume axis.
"""

from __future__ import annotations

import numpy as np

from ..fields import D1Plume, LinePlume
from .tasks import (
    IsosurfaceMapping,
    IsosurfaceNavigation,
    MovingSourceSeeking,
    PlumeFollowing,
    SourceSeeking,
)

#: Grid points per side of a horizontal field slice.
GRID = 40
#: Horizontal planes the isosurface is sliced in.
ISO_SLICES = 7
#: Points along a drawn curve (a plume axis, a moving source's path).
CURVE_POINTS = 400
#: The context's colour: tab10's tenth, which no drone of a 4- or 9-drone cluster is drawn in.
COLOUR = "tab:cyan"


def view_box(points: np.ndarray, min_half: float) -> tuple[np.ndarray, np.ndarray]:
    """A cube ``(lo, hi)`` around ``points`` (k, 3): their bounding box's centre, a tenth of margin.

    Its half-side is at least ``min_half``. Equal sides keep a formation's true shape on axes
    drawn with equal aspect (:func:`set_box`).
    """
    points = np.asarray(points, float).reshape(-1, 3)
    a, b = points.min(axis=0), points.max(axis=0)
    half = max(1.1 * float(np.max(b - a)) / 2.0, float(min_half))
    centre = (a + b) / 2.0
    return centre - half, centre + half


def set_box(ax, lo: np.ndarray, hi: np.ndarray) -> None:
    """Limit the 3D ``ax`` to the box ``[lo, hi]``, drawn with equal aspect, and label it."""
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(np.asarray(hi) - np.asarray(lo)))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")


def clipped(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``points`` (k, 3) with every point outside the box ``[lo, hi]`` set to NaN.

    Matplotlib breaks a line at NaN, so a curve leaving the box and coming back is drawn as its
    pieces inside.
    """
    points = np.array(points, float)
    outside = ~((points >= lo) & (points <= hi)).all(axis=-1)
    points[outside] = np.nan
    return points


def plume_axis_points(plume: D1Plume | LinePlume, lo: np.ndarray, hi: np.ndarray,
                      t: float) -> np.ndarray:  # fmt: skip
    """Points (k, 3) along ``plume``'s axis at time ``t``, clipped to the box ``[lo, hi]``.

    A D1 axis is a function of altitude (its horizontal offsets ``p2(z)``, ``p3(z)``), sampled
    over the box's altitudes; a :class:`~an_envs.fields.LinePlume`'s runs from its source along
    its direction for its length.
    """
    if isinstance(plume, LinePlume):
        s = np.linspace(0.0, plume.length, CURVE_POINTS)[:, None]
        points = np.asarray(plume.source) + s * np.asarray(plume.direction)
    else:
        z = np.linspace(max(lo[2], plume.z_min), min(hi[2], plume.z_max), CURVE_POINTS)
        points = np.column_stack([plume.axis(z, t), z])
    return clipped(points, lo, hi)


def draw_field_context(ax, task, field, lo, hi, t: float, *, plane_z: float,
                       t_end: float | None = None) -> None:  # fmt: skip
    """Draw the field context of ``task`` on ``field`` inside the box ``[lo, hi]`` on ``ax``.

    ``t`` is the time the field is drawn at; ``plane_z`` the altitude of the source-seeking
    contours; ``t_end``, if given, the end of the flight, over which a moving source's path is
    drawn.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if isinstance(task, PlumeFollowing):
        axis = plume_axis_points(task.plume, lo, hi, t)
        if np.isfinite(axis).any():
            ax.plot(axis[:, 0], axis[:, 1], axis[:, 2], "--", color=COLOUR, lw=2.0,
                    label="plume axis")  # fmt: skip
        return
    x = np.linspace(lo[0], hi[0], GRID)
    y = np.linspace(lo[1], hi[1], GRID)
    X, Y = np.meshgrid(x, y)

    def slice_at(z):
        return field.value(np.stack([X, Y, np.full_like(X, z)], axis=-1), t)

    if isinstance(task, IsosurfaceNavigation | IsosurfaceMapping):
        for z in np.linspace(lo[2], hi[2], ISO_SLICES + 2)[1:-1]:
            S = slice_at(z)
            if S.min() < task.s_des < S.max():
                ax.contour(X, Y, S, levels=[task.s_des], zdir="z", offset=z,
                           colors=COLOUR, linewidths=1.5)  # fmt: skip
        return
    if isinstance(task, SourceSeeking):
        S = slice_at(plane_z)
        if np.ptp(S) > 0.0:  # a flat slice has no contours to draw
            ax.contour(X, Y, S, levels=8, zdir="z", offset=plane_z, cmap="viridis",
                       alpha=0.5)  # fmt: skip
        moving = isinstance(task, MovingSourceSeeking) and t_end is not None and t_end > t
        times = np.linspace(t, t_end, CURVE_POINTS) if moving else np.array([t])
        path = clipped(task.source(times), lo, hi)
        if moving:
            ax.plot(path[:, 0], path[:, 1], path[:, 2], "--", color=COLOUR, lw=2.0,
                    label="source path")  # fmt: skip
        end = path[-1]
        if np.isfinite(end).all():
            ax.scatter(*end, marker="*", s=160, color=COLOUR, edgecolors="black",
                       label="source")  # fmt: skip
