"""Mission-progress logic: isosurface-mapping transitions (eqs 17-22) and plume prominence (eq 27).

The environments run it on ground truth to judge progress; the baselines run it on measurements.

Everything is batched over B clusters and holds no randomness.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._validation import positive, real, real_numbers
from ._vec import columns, dot, norm

LOCATE, MAP, DONE = 0, 1, 2
PHASE_NAMES = ("locate_surface", "map_slices", "mapping_complete")


@dataclass(frozen=True)
class MappingParams:
    """Isosurface-mapping mission parameters (Tables VI and VII).

    Args:
        s_des: the isosurface's scalar value.
        n_hat: navigation reference vector, normal to the slices (normalised here).
        delta_n: spacing of successive slice planes along ``n_hat`` (m), signed.
        s_threshold: eq 17's tolerance on ``|s_des - s_cluster|``.
        n_threshold: eq 18's tolerance on ``|n_des - P_B_proj|`` (m).
        delta_threshold: eq 19's tolerance on the distance between a slice's start and end (m).
        rho_threshold: eq 20's tolerance on the angle between a slice's start and end (rad).
        gamma_threshold: eq 22's tolerance on the angle between the gradient and ``n_hat`` (rad).
        min_chord: travel direction is taken from chords of the path at least this long (m), so
            position noise cannot flip it.
    """

    s_des: float = 8.0
    n_hat: tuple[float, float, float] = (0.0, 0.0, 1.0)
    delta_n: float = -110.0
    s_threshold: float = 0.25
    n_threshold: float = 10.0
    delta_threshold: float = 50.0
    rho_threshold: float = np.deg2rad(10.0)
    gamma_threshold: float = np.deg2rad(10.0)
    min_chord: float = 10.0

    def __post_init__(self) -> None:
        try:
            n = real_numbers(self.n_hat)
        except (TypeError, ValueError):
            n = np.zeros(0)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0.0:
            raise ValueError(f"MappingParams.n_hat must be a non-zero 3-vector, got {self.n_hat!r}")
        for name in ("s_threshold", "n_threshold", "delta_threshold", "rho_threshold",
                     "gamma_threshold", "min_chord"):  # fmt: skip
            object.__setattr__(self, name, positive(f"MappingParams.{name}", getattr(self, name)))
        # |s_des| is the tasks' unit of surface error (tasks.surface_error_unit); a zero spacing
        # maps no slices.
        for name in ("s_des", "delta_n"):
            value = real(f"MappingParams.{name}", getattr(self, name))
            if value == 0.0:
                raise ValueError(f"MappingParams.{name} must be non-zero, got {value!r}")
            object.__setattr__(self, name, value)

    @property
    def unit_n(self) -> np.ndarray:
        """``n_hat`` normalised."""
        n = np.asarray(self.n_hat, float)
        return n / np.linalg.norm(n)


def _plane_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


class MappingTracker:
    """The Fig. 15 state machine's transitions for B clusters.

    State 1 (``LOCATE``) ends by Transition A (eq 17), setting ``n_des = P_B_proj`` (eq 15). In
    State 2 (``MAP``) a slice starts once eqs 17 and 18 hold; it is complete (Transition B) when the
    cluster's travel direction in the slice plane (along chords of at least ``min_chord``) has
    turned one full revolution about ``n_hat`` (``|turned| >= 2 pi - rho_threshold``, eq 20)
    and the cluster is back within
    ``delta_threshold`` of the slice's start (eq 19); then ``n_des += delta_n`` (eq 21). Transition
    C (eq 22) ends the mission when the gradient is within ``gamma_threshold`` of ``n_hat``.
    """

    def __init__(self, params: MappingParams, batch: int) -> None:
        self.params = params
        self.n = params.unit_n
        self.e1, self.e2 = _plane_basis(self.n)
        # The thresholds of eqs 20 and 22 as the comparisons use them, computed once.
        self._full_turn = 2.0 * np.pi - params.rho_threshold
        self._cos_gamma = np.cos(params.gamma_threshold)
        self.batch = batch
        self.phase = np.zeros(batch, int)
        self.n_des = np.zeros(batch)
        self.started = np.zeros(batch, bool)
        self.start_pos = np.zeros((batch, 3))
        self.turned = np.zeros(batch)
        self.prev_dir = np.zeros((batch, 2))
        self.has_dir = np.zeros(batch, bool)
        self.anchor = np.zeros((batch, 2))
        self.slices = np.zeros(batch, int)

    def reset(self, mask: np.ndarray) -> None:
        """Restart the mission for the clusters in ``mask``."""
        for name in ("phase", "n_des", "started", "start_pos", "turned", "prev_dir", "has_dir",
                     "anchor", "slices"):  # fmt: skip
            getattr(self, name)[mask] = 0

    def update(self, p_b, s_cluster, gradient) -> dict[str, np.ndarray]:
        """Advance on one step's cluster point, mean reading and gradient (all (B, ...)).

        Returns:
            Boolean events ``surface_reached`` (A), ``slice_started``, ``slice_completed`` (B) and
            ``mapping_complete`` (C), each (B,).
        """
        p = self.params
        on_surface = np.abs(p.s_des - s_cluster) < p.s_threshold  # eq 17
        proj = dot(p_b, self.n)  # eq 15
        # Each block below runs only if some cluster can take part in it: a cluster is in one
        # state at a time, and the surface is reached, a slice starts, a chord completes and a
        # revolution closes on few steps. A skipped block would have left every value as it was.
        reached = (self.phase == LOCATE) & on_surface
        if np.count_nonzero(reached):
            self.n_des = np.where(reached, proj, self.n_des)
            self.phase = np.where(reached, MAP, self.phase)
        mapping = self.phase == MAP
        any_mapping = np.count_nonzero(mapping)
        start = np.zeros(self.batch, bool)
        waiting = mapping & ~self.started
        if np.count_nonzero(waiting):
            on_plane = np.abs(self.n_des - proj) < p.n_threshold  # eq 18
            start = waiting & on_surface & on_plane
            self.started |= start
        done_slice = np.zeros(self.batch, bool)
        if np.count_nonzero(self.started):
            planar_pos = columns(proj.shape, dot(p_b, self.e1), dot(p_b, self.e2))
            if np.count_nonzero(start):
                self.start_pos[start] = p_b[start]
                self.turned[start] = 0.0
                self.has_dir[start] = False
                self.anchor[start] = planar_pos[start]
            self._follow_chords(planar_pos)
            # eq 20: the travel direction is back within rho of its start after a full
            # revolution (checked as "turned at least 2 pi - rho", so coarse chords cannot skip
            # the window)
            closing = self.started & (np.abs(self.turned) >= self._full_turn)
            if np.count_nonzero(closing):
                delta = norm(p_b - self.start_pos)
                done_slice = closing & (delta < p.delta_threshold)  # eq 19
                self.slices = self.slices + done_slice
                self.n_des = np.where(done_slice, self.n_des + p.delta_n, self.n_des)  # eq 21
                self.started &= ~done_slice
        complete = np.zeros(self.batch, bool)
        if any_mapping:
            g_norm = norm(gradient)
            cos_gamma = dot(gradient, self.n) / np.maximum(g_norm, 1e-300)
            aligned = (g_norm > 0) & (cos_gamma > self._cos_gamma)  # eq 22
            complete = mapping & aligned
            if np.count_nonzero(complete):
                self.phase = np.where(complete, DONE, self.phase)
        return {
            "surface_reached": reached,
            "slice_started": start,
            "slice_completed": done_slice,
            "mapping_complete": complete,
        }

    def _follow_chords(self, planar_pos: np.ndarray) -> None:
        """Add the turn of the travel direction where a started slice's chord reached min_chord."""
        chord = planar_pos - self.anchor
        length = norm(chord)
        moving = self.started & (length >= self.params.min_chord)
        if not np.count_nonzero(moving):
            return
        direction = chord / np.maximum(length, 1e-12)[:, None]
        # sine and cosine of the turn from the previous chord's direction to this one's
        sin_turn = self.prev_dir[:, 0] * direction[:, 1] - self.prev_dir[:, 1] * direction[:, 0]
        cos_turn = np.add.reduce(self.prev_dir * direction, axis=-1)
        turn = np.where(moving & self.has_dir, np.arctan2(sin_turn, cos_turn), 0.0)
        self.turned = self.turned + turn
        self.prev_dir = np.where(moving[:, None], direction, self.prev_dir)
        self.anchor = np.where(moving[:, None], planar_pos, self.anchor)
        self.has_dir |= moving


def plume_prominence(readings: np.ndarray | list[float]) -> np.ndarray | float:
    """Eq 27's prominence ``s1 - max(s2, s4, s6, s8)`` of 9-robot clusters ``(B, 9)``: ``(B,)``.

    One cluster's nine readings as a list of Python floats (a single env's judge) give a float
    with the same bits: the same maximum and difference, and NaN if any of the four is NaN, as
    the array maximum gives.
    """
    if isinstance(readings, list):
        s1, s2, s4, s6, s8 = readings[0], readings[1], readings[3], readings[5], readings[7]
        if s2 != s2 or s4 != s4 or s6 != s6 or s8 != s8:
            return math.nan
        return s1 - max(s2, s4, s6, s8)
    return readings[..., 0] - readings[..., 1:9:2].max(axis=-1)  # robots 2, 4, 6, 8
