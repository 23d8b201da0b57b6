"""Matplotlib 3D view of a cluster: drones, cluster frame, trajectory and field context.

``rgb_array`` renders off-screen on an Agg canvas (works headless); ``human`` opens a pyplot
window. Matplotlib is imported lazily; without it rendering raises ``DependencyNotInstalled``.
"""

from __future__ import annotations

import numpy as np
from gymnasium.error import DependencyNotInstalled

from ..cluster.frames import frame_from_euler
from .tasks import IsosurfaceMapping, IsosurfaceNavigation, PlumeFollowing

WIDTH, HEIGHT, DPI = 640, 480, 80
GRID = 40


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
    """Draws cluster 0 of an engine; :meth:`record` appends to the trajectory."""

    def __init__(self, engine) -> None:
        self.engine = engine
        self._mpl, self._Figure, self._Canvas = _matplotlib()
        self.trail: list[np.ndarray] = []
        self._window = None

    def clear(self) -> None:
        """Forget the trajectory (a new episode)."""
        self.trail = []

    def record(self, engine) -> None:
        """Append the true cluster point."""
        self.trail.append(engine.truth.point[0].copy())

    def _draw(self, fig) -> None:
        eng = self.engine
        ax = fig.add_subplot(projection="3d")
        pos = eng.sim.state.pos[0]
        C = eng.truth.cluster[0]
        point = C[:3]
        ws = eng.task.workspace
        self._field_context(ax, eng, point, ws)
        trail = np.array(self.trail) if self.trail else point[None]
        ax.plot(trail[:, 0], trail[:, 1], trail[:, 2], color="tab:blue", lw=1.2, label="path")
        ax.scatter(pos[:, 0], pos[:, 1], pos[:, 2], color="black", s=14, label="drones")
        axes = frame_from_euler(*C[3:6])
        for vec, colour in zip(axes, ("tab:red", "tab:green", "tab:blue")):
            v = np.array(vec) * eng.length_scale
            ax.quiver(*point, *v, color=colour, lw=1.5)
        span = max(4 * eng.length_scale, 0.25 * float(np.max(ws[:, 1] - ws[:, 0])))
        lo = np.minimum(trail.min(axis=0), point - span)
        hi = np.maximum(trail.max(axis=0), point + span)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.set_title(f"{eng.task.name}  t = {eng.sim.t[0]:.1f} s")

    def _field_context(self, ax, eng, point, ws) -> None:
        task = eng.task
        if isinstance(task, PlumeFollowing):
            z = np.linspace(max(ws[2, 0], task.plume.z_min), min(ws[2, 1], 400.0), 200)
            xy = task.plume.axis(z, eng.sim.t[0])
            ax.plot(xy[:, 0], xy[:, 1], z, "--", color="tab:orange", label="plume axis")
            return
        half = 0.5 * float(np.max(ws[:2, 1] - ws[:2, 0]))
        x = np.linspace(point[0] - half / 2, point[0] + half / 2, GRID)
        y = np.linspace(point[1] - half / 2, point[1] + half / 2, GRID)
        X, Y = np.meshgrid(x, y)
        P = np.stack([X, Y, np.full_like(X, point[2])], axis=-1)
        S = eng.field.value(P, eng.sim.t[0])
        if isinstance(task, IsosurfaceNavigation | IsosurfaceMapping):
            if S.min() < task.s_des < S.max():
                ax.contour(X, Y, S, levels=[task.s_des], zdir="z", offset=point[2],
                           colors="tab:orange")  # fmt: skip
            return
        ax.contour(X, Y, S, levels=8, zdir="z", offset=point[2], cmap="viridis", alpha=0.6)

    def render(self, mode: str):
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

    def render(self):
        """The frame for ``rgb_array``; None otherwise."""
        if self.viewer is None:
            return None
        return self.viewer.render(self.mode)

    def close(self) -> None:
        """Close any window."""
        if self.viewer is not None:
            self.viewer.close()
