"""Matplotlib 3D view of a cluster: drones, cluster frame, trajectory and field context.

``rgb_array`` renders off-screen on an Agg canvas (works headless); ``human`` opens a pyplot
window. Matplotlib is imported lazily; without it rendering raises ``DependencyNotInstalled``.
"""

from __future__ import annotations

import numpy as np
from gymnasium import logger
from gymnasium.error import DependencyNotInstalled

from ..cluster.frames import frame_from_euler
from .field_context import draw_field_context, set_box, view_box

WIDTH, HEIGHT, DPI = 640, 480, 80


def _require_reset(engine) -> None:
    # Nothing to draw yet, on any front; through gymnasium.make, OrderEnforcing says so first.
    if engine.truth is None:
        raise RuntimeError("render() called before reset()")


def _no_render_mode() -> None:
    # Every front warns as Gymnasium's own envs do, and draws nothing.
    logger.warn("render() called without a render_mode; set one at construction")


def _matplotlib():
    try:
        import matplotlib
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise DependencyNotInstalled(
            'rendering needs matplotlib: pip install "an_envs[plot]"'
        ) from exc
    return matplotlib, Figure, FigureCanvasAgg


class ClusterViewer:
    """Draws cluster ``row`` of an engine; :meth:`record` appends to the trajectory."""

    def __init__(self, engine, row: int = 0) -> None:
        self.engine = engine
        self.row = row
        _, self._Figure, self._Canvas = _matplotlib()
        #: The true cluster points of this episode so far, a list or a ``(k, 3)`` array.
        self.trail: list[np.ndarray] | np.ndarray = []
        self._window = None

    def __getstate__(self) -> dict:
        # A copy (deepcopy, pickle) draws in a window of its own, opened when it first renders.
        return {**self.__dict__, "_window": None}

    def clear(self) -> None:
        """Forget the trajectory (a new episode)."""
        self.trail = []

    def record(self, engine) -> None:
        """Append the true cluster point."""
        self.trail.append(engine.truth.point[self.row].copy())

    def _draw(self, fig) -> None:
        eng, row = self.engine, self.row
        ax = fig.add_subplot(projection="3d")
        pos = eng.sim.state.pos[row]
        C = eng.truth.cluster[row]
        point = C[:3]
        ws = eng.task.workspace
        trail = np.asarray(self.trail) if len(self.trail) else point[None]
        # A cube around the trail and the drones, at least a quarter of the workspace's
        # narrowest side (or four cluster lengths) across on either side of the cluster.
        span = max(4 * eng.length_scale, 0.25 * float(np.min(ws[:, 1] - ws[:, 0])))
        lo, hi = view_box(np.vstack([trail, pos, point - span, point + span]), 0.0)
        t = float(eng.sim.t[row])
        draw_field_context(ax, eng.task, eng.field, lo, hi, t, plane_z=float(point[2]))
        ax.plot(trail[:, 0], trail[:, 1], trail[:, 2], color="tab:blue", lw=1.2, label="path")
        ax.scatter(pos[:, 0], pos[:, 1], pos[:, 2], color="black", s=14, label="drones")
        axes = frame_from_euler(*C[3:6])
        for vec, colour in zip(axes, ("tab:red", "tab:green", "tab:blue")):
            v = np.array(vec) * eng.length_scale
            ax.quiver(*point, *v, color=colour, lw=1.5)
        set_box(ax, lo, hi)
        ax.set_title(f"{eng.task.name}  t = {t:.1f} s")

    def render(self, mode: str) -> np.ndarray | None:
        """An (H, W, 3) uint8 frame for ``"rgb_array"``; draws a window for ``"human"``."""
        if mode == "human":
            import matplotlib.pyplot as plt

            if self._window is None:
                plt.ion()
                self._window = plt.figure(figsize=(WIDTH / DPI, HEIGHT / DPI), dpi=DPI)
            self._window.clf()
            self._draw(self._window)
            self._window.canvas.draw_idle()
            plt.pause(0.001)
            return None
        fig = self._Figure(figsize=(WIDTH / DPI, HEIGHT / DPI), dpi=DPI)
        canvas = self._Canvas(fig)
        self._draw(fig)
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        """Close the window, if any."""
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window)
            self._window = None


class Renderer:
    """A front's rendering: built with the front, records every step, draws on demand.

    The viewer (and matplotlib) is created only when a render mode is set.
    """

    def __init__(self, engine, mode: str | None) -> None:
        self.mode = mode
        self.engine = engine
        self.viewer = ClusterViewer(engine) if mode is not None else None

    def on_reset(self, engine) -> None:
        """Start a new trajectory."""
        if self.viewer is not None:
            self.viewer.clear()
            self.viewer.record(engine)

    def on_step(self, engine) -> None:
        """Record the step (and draw it, in ``human`` mode)."""
        if self.viewer is not None:
            self.viewer.record(engine)
            if self.mode == "human":
                self.render()

    def render(self) -> np.ndarray | None:
        """The frame for ``rgb_array``; None otherwise (with a warning if no mode was set)."""
        _require_reset(self.engine)
        if self.viewer is None:
            return _no_render_mode()
        return self.viewer.render(self.mode)

    def close(self) -> None:
        """Close any window."""
        if self.viewer is not None:
            self.viewer.close()


class VectorRenderer:
    """The native vector env's ``rgb_array`` rendering: one frame per cluster.

    As Gymnasium's ``SyncVectorEnv.render`` returns one per env, which is what
    ``gymnasium.wrappers.vector.RecordVideo`` and ``HumanRendering`` take.

    Every step's true cluster points are kept as one ``(B, 3)`` array, with the step each
    cluster's episode began; steps before every cluster's start are dropped.
    """

    def __init__(self, engine, mode: str | None) -> None:
        self.mode = mode
        self.engine = engine
        self.viewers = (
            [ClusterViewer(engine, row) for row in range(engine.num_envs)] if mode else None
        )  # fmt: skip
        self._points: list[np.ndarray] = []
        self._first = 0  # the step number of _points[0]
        self._start = np.zeros(engine.num_envs, int)  # the step each cluster's episode began

    def on_reset(self, engine, mask: np.ndarray | None = None) -> None:
        """Start new trajectories for the clusters in ``mask`` (all if None)."""
        if self.viewers is None:
            return
        if mask is None:
            self._points, self._first = [], 0
            self._start[:] = 0
            self._points.append(engine.truth.point.copy())
            return
        # The reset clusters' first points replace this step's last ones.
        self._start[mask] = self._first + len(self._points) - 1
        self._points[-1] = np.where(mask[:, None], engine.truth.point, self._points[-1])
        drop = int(self._start.min()) - self._first
        if drop > 0:
            del self._points[:drop]
            self._first += drop

    def on_step(self, engine) -> None:
        """Record every cluster's point."""
        if self.viewers is not None:
            self._points.append(engine.truth.point.copy())

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One ``(H, W, 3)`` uint8 frame per cluster; None (and a warning) without a render mode."""
        _require_reset(self.engine)
        if self.viewers is None:
            return _no_render_mode()
        points = np.stack(self._points)
        frames = []
        for viewer in self.viewers:
            viewer.trail = points[self._start[viewer.row] - self._first :, viewer.row]
            frames.append(viewer.render(self.mode))
        return tuple(frames)
