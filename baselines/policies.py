"""Scripted baseline policies: the paper's primitives and mission state machines.

Every policy acts only on the env's observation (decoded by ``ObservationLayout``) and on its own
memory. ``predict`` has Stable-Baselines3's signature, accepts one observation or a batch from a
VecEnv, and keeps each env's state-machine memory across calls; ``episode_start`` (or ``reset``)
clears it.
"""

from __future__ import annotations

from collections.abc import Mapping
from enum import IntEnum

import numpy as np

from an_envs._validation import (
    as_numbers,
    bool_mask,
    non_negative,
    positive,
    real,
    sign,
    wrap_angle,
)
from an_envs._vec import mean, norm
from an_envs.dynamics import clip_unit
from an_envs.envs.engine import OBS_BOUND
from an_envs.envs.spaces import ObservationLayout
from an_envs.missions import MappingParams, MappingTracker, plume_prominence

from . import primitives as P
from .state_machine import StateMachine

DEG15 = np.deg2rad(15.0)
DEG60 = np.deg2rad(60.0)


class ScriptedPolicy:
    """Base: batching, memory and the SB3 ``predict`` API. Subclasses define ``_act``."""

    #: The observation parts ``_act`` reads (``ObservationLayout.DECODED``); None: all of them.
    SENSES: tuple[str, ...] | None = None

    def __init__(self, layout: ObservationLayout, dt: float, action_dim: int) -> None:
        self.layout = layout
        self.dt = float(dt)
        self.action_dim = action_dim
        self.batch = 0
        self.steps = np.zeros(0, int)

    # memory ---------------------------------------------------------------------------------

    def _resize(self, batch: int) -> None:
        self.batch = batch
        self.steps = np.zeros(batch, int)
        self._allocate(batch)

    def _allocate(self, batch: int) -> None:
        """Allocate per-env memory for ``batch`` envs."""

    def _clear(self, mask: np.ndarray) -> None:
        """Forget the memory of the envs in ``mask``."""

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Start new episodes for the envs in ``mask`` (all if None)."""
        mask = np.ones(self.batch, bool) if mask is None else np.asarray(mask, bool)
        self.steps[mask] = 0
        self._clear(mask)

    # SB3 API ----------------------------------------------------------------------------------

    def predict(
        self, observation, state=None, episode_start=None, deterministic: bool = True
    ) -> tuple[np.ndarray, tuple | None]:
        """Actions for one observation (O,) or a batch (N, O); returns ``(actions, state)``.

        An ``obs_mode="dict"`` observation (a mapping of the parts, each ``(k,)`` or ``(N, k)``)
        gets the actions of the flat one with the same numbers.
        """
        obs, single = self._as_batch(observation)
        starts = self._episode_starts(episode_start, obs.shape[0])
        if obs.shape[0] != self.batch:
            self._resize(obs.shape[0])
        if starts is not None:
            self.reset(starts.reshape(self.batch))
        sensed = self.layout.decode(obs, self.SENSES)
        actions = clip_unit(self._act(sensed)).astype(np.float32)
        self.steps += 1
        return (actions[0] if single else actions), state

    def _as_batch(self, observation) -> tuple[np.ndarray, bool]:
        """``(observations (N, O) as float64, whether one observation was given)``."""
        if isinstance(observation, Mapping):
            obs = self.layout.flatten(observation)
        else:
            obs = as_numbers("observation", observation)
        if obs.ndim not in (1, 2):
            raise ValueError(
                f"observation must be one (O,) or a batch (N, O), got shape {obs.shape}"
            )
        if obs.shape[-1] != self.layout.size:  # before any memory is resized for the batch
            raise ValueError(
                f"observation must end in size {self.layout.size}, got shape {obs.shape}"
            )
        # The env's observations lie in its box; a NaN read as no signal (zero actions), and an
        # infinity or 1e308 gave NaN actions. (NaN fails the comparison too.)
        if not np.maximum.reduce(np.abs(obs), axis=None) <= OBS_BOUND:
            idx = tuple(int(i) for i in np.argwhere(~(np.abs(obs) <= OBS_BOUND))[0])
            raise ValueError(
                f"observation has the entry {obs[idx].item()!r} at index {idx}, outside the "
                f"observation space's [-{OBS_BOUND:g}, {OBS_BOUND:g}]"
            )
        return (obs[None], True) if obs.ndim == 1 else (obs, False)

    @staticmethod
    def _episode_starts(episode_start, batch: int) -> np.ndarray | None:
        """``episode_start`` as ``(batch,)`` bools (None stays None); ``ValueError`` otherwise.

        Booleans, or numbers that are 0 or 1 (SB3 passes its dones): 0.5 or ``"yes"`` is no
        episode start, and ``np.asarray(..., bool)`` would read either as one.
        """
        if episode_start is None:
            return None
        given = np.asarray(episode_start)
        if given.size != batch:
            raise ValueError(
                f"episode_start must have one entry per observation ({batch}), "
                f"got shape {given.shape}"
            )
        return bool_mask("episode_start", given, (given.shape,)).reshape(batch)

    @property
    def time(self) -> np.ndarray:
        """Each env's mission time as the policy counts it (s)."""
        return self.steps * self.dt

    def _act(self, sensed: dict) -> np.ndarray:
        raise NotImplementedError


class ExtremaSeekingPolicy(ScriptedPolicy):
    """Eq 11 on the eq 9 gradient estimate: static and moving sources (Sec. IV)."""

    SENSES = ("gradient",)

    def __init__(self, layout, dt, d_extrema: float = 1.0, **_) -> None:
        super().__init__(layout, dt, 3)
        self.d_extrema = sign("d_extrema", d_extrema)

    def _act(self, sensed):
        return P.extrema_direction(sensed["gradient"], self.d_extrema)


class IsosurfaceNavigationPolicy(ScriptedPolicy):
    """Eqs 12-13: reach the ``s_des`` isosurface, then orbit ``n_hat`` within it (Sec. V.A)."""

    SENSES = ("readings", "gradient", "s_des", "n_hat")

    def __init__(self, layout, dt, d_orbit: float = 1.0, K_surf: float = 30.0, **_) -> None:
        super().__init__(layout, dt, 3)
        # Checked as the task checks its own (a policy_kwargs value overrides the env's).
        self.d_orbit, self.K_surf = sign("d_orbit", d_orbit), non_negative("K_surf", K_surf)

    def _act(self, sensed):
        s_cluster = mean(sensed["readings"])
        return P.isosurface_direction(sensed["gradient"], s_cluster, sensed["s_des"],
                                      sensed["n_hat"], self.d_orbit, self.K_surf)  # fmt: skip


class MappingState(IntEnum):
    """Fig. 15."""

    LOCATE_SURFACE = 1
    MAP_SLICES = 2
    DONE = 3


class IsosurfaceMappingPolicy(ScriptedPolicy):
    """Fig. 15's mission: State 1 (eqs 12-13) then State 2 (eqs 14-16) with Transitions A-C.

    The transitions run ``an_envs.missions.MappingTracker`` on measured quantities: the measured
    cluster point, the mean reading and the eq 9 gradient. After Transition C the cluster holds
    the measured position it had then, by a proportional command (gain ``K_pos_hold`` in 1/s),
    as the plume mission ends: the paper does not say, and a zero command would let the wind
    carry it off (docs/paper-notes.md).
    """

    SENSES = ("gradient", "position", "readings")
    TABLE = {
        (MappingState.LOCATE_SURFACE, "A: surface reached (eq 17)"): MappingState.MAP_SLICES,
        (MappingState.MAP_SLICES, "C: mapping complete (eq 22)"): MappingState.DONE,
    }

    def __init__(self, layout, dt, params: MappingParams, speed: float, d_orbit=1.0,
                 K_surf=30.0, K_n=0.05, K_pos_hold=0.2, **_) -> None:  # fmt: skip
        super().__init__(layout, dt, 3)
        self.params, self.speed = params, positive("speed", speed)
        self._n_hat = params.unit_n  # normalised once: the params are frozen
        # Checked as the task checks its own (a policy_kwargs value overrides the env's).
        self.K_pos_hold = non_negative("K_pos_hold", K_pos_hold)
        self.d_orbit = sign("d_orbit", d_orbit)
        self.K_surf, self.K_n = non_negative("K_surf", K_surf), non_negative("K_n", K_n)
        self.machine = StateMachine(MappingState, self.TABLE, MappingState.LOCATE_SURFACE, 0)
        self.slice_log: list[tuple[int, float, float]] = []

    def _allocate(self, batch):
        self.tracker = MappingTracker(self.params, batch)
        self.machine.resize(batch)
        self.hold_position = np.zeros((batch, 3))

    def _clear(self, mask):
        self.tracker.reset(mask)
        self.machine.reset(mask)

    def _act(self, sensed):
        g, p_b, readings = sensed["gradient"], sensed["position"], sensed["readings"]
        s_cluster = mean(readings)
        events = self.tracker.update(p_b, s_cluster, g)
        t = self.time
        self.machine.fire("A: surface reached (eq 17)", events["surface_reached"], t)
        if np.count_nonzero(events["slice_completed"]):
            for env in np.flatnonzero(events["slice_completed"]):
                self.slice_log.append((int(env), float(t[env]), float(self.tracker.n_des[env])))
        complete = events["mapping_complete"]
        m = self.machine
        m.fire("C: mapping complete (eq 22)", complete, t)
        n_hat = self._n_hat
        # Each law only where some env needs it: one env is always in one state.
        locating, mapping = m.is_in(MappingState.LOCATE_SURFACE), m.is_in(MappingState.MAP_SLICES)
        done = m.is_in(MappingState.DONE)
        out = np.zeros((len(m.state), 3))
        if np.count_nonzero(done):
            ended = complete & done
            self.hold_position[ended] = p_b[ended]
            stay = P.position_hold(self.hold_position, p_b, self.K_pos_hold, self.speed)
            out = np.where(done[:, None], stay, out)
        if np.count_nonzero(locating):
            locate = P.isosurface_direction(g, s_cluster, self.params.s_des, n_hat,
                                            self.d_orbit, self.K_surf)  # fmt: skip
            out = np.where(locating[:, None], locate, out)
        if np.count_nonzero(mapping):
            slices = P.mapping_direction(g, s_cluster, self.params.s_des, n_hat,
                                         self.tracker.n_des, p_b, self.d_orbit, self.K_surf,
                                         self.K_n)  # fmt: skip
            out = np.where(mapping[:, None], slices, out)
        return out


class PlumeState(IntEnum):
    """Fig. 23."""

    LOCATE_PLUME = 1
    FOLLOW_OUTWARD = 2
    REACQUIRE = 3
    DONE = 4


#: Readings of Transition B (eq 36), docs/paper-notes.md.
TRANSITION_B_READINGS = ("read", "printed")
#: What sets State 2's direction along ``X_C``: eq 23's ring (the paper) or robot 1's trend.
DESCENTS = ("ring", "trend")


class PlumeFollowingPolicy(ScriptedPolicy):
    """Fig. 23's mission: locate (eq 23 with x negated), follow (eqs 23-26), reacquire (eq 28).

    Transitions: A1 needs eq 29 (differentials below ``delta_threshold``), eq 27 (prominence above
    ``s_prom``) and eqs 30-31 (cluster yaw within ``psi_threshold`` of the downstream heading);
    B is ``0 < prominence < s_term`` while eq 29's two differentials across the prism (``+Y``
    minus ``-Y``, ``+Z`` minus ``-Z``) are below ``delta_threshold`` (eq 36 as read in
    docs/paper-notes.md); C1 is eq 34, C2 eq 35.
    At the end the cluster holds the measured position and attitude it had at Transition B, by
    proportional commands (gain ``K_pos_hold`` in 1/s on position, ``K_rot_hold`` on attitude):
    a zero velocity command alone would let the wind carry it off. ``rotation_law`` selects eq
    24 as printed (``"paper"``) or with relative differences (``"normalised"``, see
    :func:`baselines.primitives.plume_rotation`). Eq 24 never commands pitch beyond
    ``pitch_limit`` (60 degrees; None for none): at +-90 degrees B20's roll-pitch-yaw angles lock,
    and the prism's formation control falls apart there. ``transition_b="printed"`` fires B by
    eq 36 as printed, ``max(s2, s4, s6, s8) - s1 >= s_term``, checked before C1 so that it can
    fire at all (C1 takes any prominence <= 0); the default ``"read"`` is the reading above.
    ``descent="trend"`` sets State 2's direction along ``X_C`` by robot 1's readings instead of
    eq 23's ring robots: it starts along ``+X_C`` (downstream by eqs 30-31) and reverses each
    time robot 1, on the axis, reads more than ``trend_margin`` (a fraction) above what it read
    ``trend_window`` seconds before, as it does flying toward the source. Below the ring's peak
    the ring robots read more outward, so eq 23 (the default ``"ring"``) leads back toward the
    source there (docs/paper-notes.md).
    """

    SENSES = ("readings", "attitude", "position")
    TABLE = {
        (PlumeState.LOCATE_PLUME, "A1: plume acquired (eqs 27, 29-31)"): PlumeState.FOLLOW_OUTWARD,
        (PlumeState.FOLLOW_OUTWARD, "C1: plume lost (eq 34)"): PlumeState.REACQUIRE,
        (PlumeState.REACQUIRE, "C2: plume regained (eq 35)"): PlumeState.FOLLOW_OUTWARD,
        (PlumeState.FOLLOW_OUTWARD, "B: plume ended (eq 36)"): PlumeState.DONE,
    }

    def __init__(self, layout, dt, rot_speed: float, s_prom=20.0, s_term=2.0,
                 delta_threshold=10.0, psi_threshold=DEG15, K_rot_hold=0.5, speed=5.0,
                 K_pos_hold=0.2, rotation_law="paper", pitch_limit=DEG60,
                 transition_b="read", descent="ring", trend_window=10.0, trend_margin=0.01,
                 **_) -> None:  # fmt: skip
        super().__init__(layout, dt, 5)
        if rotation_law not in P.ROTATION_LAWS:
            raise ValueError(f"rotation_law must be one of {P.ROTATION_LAWS}, got {rotation_law!r}")
        self.rotation_law = rotation_law
        if transition_b not in TRANSITION_B_READINGS:
            raise ValueError(
                f"transition_b must be one of {TRANSITION_B_READINGS}, got {transition_b!r}"
            )
        self.transition_b = transition_b
        if descent not in DESCENTS:
            raise ValueError(f"descent must be one of {DESCENTS}, got {descent!r}")
        self.descent = descent
        self.trend_window = positive("trend_window", trend_window)
        self.trend_margin = non_negative("trend_margin", trend_margin)
        # Checked as the task checks its own (a policy_kwargs value overrides the env's).
        self.rot_speed, self.speed = positive("rot_speed", rot_speed), positive("speed", speed)
        self.K_pos_hold = non_negative("K_pos_hold", K_pos_hold)
        if pitch_limit is not None:
            try:
                in_range = 0.0 < real("pitch_limit", pitch_limit) < np.pi / 2
            except ValueError:  # a string or NaN: the one message below, not real()'s
                in_range = False
            if not in_range:
                raise ValueError(
                    f"pitch_limit must lie in (0, pi/2) rad or be None, got {pitch_limit!r}"
                )
            pitch_limit = float(pitch_limit)
        self.pitch_limit = pitch_limit
        self.s_prom, self.s_term = positive("s_prom", s_prom), positive("s_term", s_term)
        self.delta_threshold = positive("delta_threshold", delta_threshold)
        self.psi_threshold = positive("psi_threshold", psi_threshold)
        self.K_rot_hold = non_negative("K_rot_hold", K_rot_hold)
        self.machine = StateMachine(PlumeState, self.TABLE, PlumeState.LOCATE_PLUME, 0)
        self._allocate(0)  # reset() may come before the first predict sizes the memory

    def _allocate(self, batch):
        self.machine.resize(batch)
        self.hold = np.zeros((batch, 3))
        self.hold_position = np.zeros((batch, 3))
        self.along = np.ones(batch)  # descent="trend": State 2's sign along X_C
        self.trend_since = np.zeros(batch)  # ... and when and what robot 1 read at its last check
        self.trend_reading = np.zeros(batch)

    def _clear(self, mask):
        self.machine.reset(mask)

    def _trend(self, s1, t, acquired, regained, following) -> None:
        """``descent="trend"``: reverse ``along`` where robot 1's reading rose over the window.

        An episode enters State 2 first by A1, which sets ``along`` to ``+X_C``.
        """
        entered = acquired | regained
        self.along[acquired] = 1.0
        self.trend_since[entered], self.trend_reading[entered] = t[entered], s1[entered]
        due = following & ~entered & (t - self.trend_since >= self.trend_window - 0.5 * self.dt)
        if not np.count_nonzero(due):
            return
        rose = due & (s1 > self.trend_reading * (1.0 + self.trend_margin))
        self.along[rose] = -self.along[rose]
        self.trend_since[due], self.trend_reading[due] = t[due], s1[due]

    @staticmethod
    def downstream_heading(differentials, attitude, axes=None) -> np.ndarray:
        """Eq 31: ``atan2(-D_y, -D_x)`` of eq 29's ``differentials`` rotated to the global frame.

        ``axes``: :func:`~baselines.primitives.cluster_axes` of ``attitude``, if at hand.
        """
        d = P.to_global(differentials, attitude, axes)
        return np.arctan2(-d[..., 1], -d[..., 0])

    def _act(self, sensed):
        s, att = sensed["readings"], sensed["attitude"]
        t = self.time
        prom = plume_prominence(s)
        differentials = P.plume_differentials(s)
        diff = norm(differentials)
        axes = P.cluster_axes(att)  # both of this step's rotations to the global frame use it
        aligned = (
            np.abs(wrap_angle(self.downstream_heading(differentials, att, axes) - att[:, 2]))
            < self.psi_threshold
        )
        m = self.machine
        acquired = m.fire(
            "A1: plume acquired (eqs 27, 29-31)",
            (diff < self.delta_threshold) & (prom > self.s_prom) & aligned,
            t,
        )
        if self.transition_b == "printed":  # before C1, which would take it to State 3 first
            ended = m.fire("B: plume ended (eq 36)", prom <= -self.s_term, t)
        else:
            # Still straddling, so a low prominence is the plume's, not an offset's. Only the
            # differentials across the prism say so: the one along it is the plume's own fall.
            centred = norm(differentials[:, 1:]) < self.delta_threshold
            ended = m.fire("B: plume ended (eq 36)", (prom > 0) & (prom < self.s_term) & centred, t)
        lost = m.fire("C1: plume lost (eq 34)", (prom <= 0) & ~ended, t)
        self.hold[lost | ended] = att[lost | ended]
        self.hold_position[ended] = sensed["position"][ended]
        regained = m.fire("C2: plume regained (eq 35)", (prom > 0) & ~lost, t)
        # The masks against each state's int: an IntEnum member costs NumPy a conversion.
        ascend = m.is_in(PlumeState.LOCATE_PLUME) | m.is_in(PlumeState.REACQUIRE)
        d_tran = P.plume_translation(s, ascend)
        if self.descent == "trend":
            following = m.is_in(PlumeState.FOLLOW_OUTWARD)
            self._trend(s[:, 0], t, acquired, regained, following)
            d_tran[:, 0] = np.where(following, self.along, d_tran[:, 0])
        v = P.to_global(P.unit(d_tran), att, axes)
        rates = P.plume_rotation(s, self.rotation_law)
        if self.pitch_limit is not None:  # keep clear of B20's gimbal lock at pitch +-90 deg
            pitch = att[:, 1]
            stop = ((pitch >= self.pitch_limit) & (rates[:, 1] > 0)) | (
                (pitch <= -self.pitch_limit) & (rates[:, 1] < 0)
            )
            rates[stop, 1] = 0.0
            rates = P.unit(rates)
        rates = rates[:, 1:]
        hold = self.K_rot_hold * wrap_angle(self.hold[:, 1:] - att[:, 1:]) / self.rot_speed
        done = m.is_in(PlumeState.DONE)
        holding = m.is_in(PlumeState.REACQUIRE) | done
        rates = np.where(holding[:, None], hold, rates)  # eq 28
        stay = P.position_hold(self.hold_position, sensed["position"], self.K_pos_hold,
                               self.speed)  # fmt: skip
        v = np.where(done[:, None], stay, v)
        return np.concatenate([v, rates], axis=-1)


class SearchState(IntEnum):
    """Sec. VII's extra mission state for flat fields."""

    SEARCH = 1
    PRIMITIVE = 2


class LawnmowerSearch(ScriptedPolicy):
    """Sweep a lawnmower pattern until the signal is significant, then hand over (Sec. VII).

    The pattern runs lanes of ``lane_length`` along +-x, ``lane_spacing`` apart in +y, from where
    the search starts. The signal is significant once the eq 9 gradient estimate times the
    formation size exceeds ``significance`` (field units across the cluster); the wrapped
    primitive then flies for the rest of the episode.
    """

    SENSES = ("position", "gradient")
    TABLE = {(SearchState.SEARCH, "signal significant"): SearchState.PRIMITIVE}

    def __init__(self, inner: ScriptedPolicy, lane_length=500.0, lane_spacing=150.0,
                 significance=1.0, waypoint_radius=15.0) -> None:  # fmt: skip
        super().__init__(inner.layout, inner.dt, inner.action_dim)
        self.inner = inner
        self.lane_length = positive("lane_length", lane_length)
        self.lane_spacing = positive("lane_spacing", lane_spacing)
        self.significance = non_negative("significance", significance)
        self.waypoint_radius = positive("waypoint_radius", waypoint_radius)
        self.machine = StateMachine(SearchState, self.TABLE, SearchState.SEARCH, 0)

    def _allocate(self, batch):
        self.machine.resize(batch)
        self.origin = np.full((batch, 2), np.nan)
        self.waypoint = np.zeros(batch, int)

    def _clear(self, mask):
        self.machine.reset(mask)
        self.origin[mask] = np.nan
        self.waypoint[mask] = 0
        if self.inner.batch == self.batch:
            self.inner.reset(mask)

    def waypoints(self, k: np.ndarray) -> np.ndarray:
        """The ``k``-th corner of the pattern relative to its origin, (B, 2).

        The corners run (L, 0), (L, d), (0, d), (0, 2d), (L, 2d), (L, 3d), ...
        """
        k = np.asarray(k)
        x = np.where((k // 2) % 2 == 0, self.lane_length, 0.0)
        return np.stack([x, ((k + 1) // 2) * self.lane_spacing], axis=-1)

    def predict(
        self, observation, state=None, episode_start=None, deterministic: bool = True
    ) -> tuple[np.ndarray, tuple | None]:
        """As :meth:`ScriptedPolicy.predict`; the wrapped primitive runs every step too."""
        obs, single = self._as_batch(observation)
        starts = self._episode_starts(episode_start, obs.shape[0])  # checked before any change
        # Both memories sized, and the new episodes cleared once, before either acts: handing
        # episode_start to both predicts cleared the primitive a second time after it acted.
        if obs.shape[0] != self.batch:
            self._resize(obs.shape[0])
        if obs.shape[0] != self.inner.batch:
            self.inner._resize(obs.shape[0])
        if starts is not None:
            self.reset(starts.reshape(self.batch))  # this search's memory and the primitive's
        self._inner_action, _ = self.inner.predict(obs)
        actions, state = super().predict(obs, state, None, deterministic)
        return (actions[0] if single else actions), state

    def _act(self, sensed):
        pos = sensed["position"][:, :2]
        fresh = np.isnan(self.origin[:, 0])
        self.origin[fresh] = pos[fresh]
        strong = norm(sensed["gradient"]) * self.layout.length_scale
        self.machine.fire("signal significant", strong > self.significance, self.time)
        target = self.origin + self.waypoints(self.waypoint)
        reached = norm(target - pos) < self.waypoint_radius
        self.waypoint = self.waypoint + reached
        target = self.origin + self.waypoints(self.waypoint)
        heading = target - pos
        heading /= np.maximum(norm(heading), 1e-9)[:, None]
        sweep = np.zeros((self.batch, self.action_dim))
        sweep[:, :2] = heading
        searching = self.machine.is_in(SearchState.SEARCH)[:, None]
        return np.where(searching, sweep, self._inner_action)
