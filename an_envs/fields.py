"""Scalar fields: the plume of eq D1 (App. D), composition, and the paper's seven parameter sets.

A field is anything with ``value(pos, t)`` and ``gradient(pos, t)``, where ``pos`` is ``(..., 3)``
and ``t`` is a scalar or an array broadcastable to ``pos.shape[:-1]``. :func:`as_field` also takes a
plain callable ``f(pos, t) -> (...)`` (its gradient is then a central finite difference) or the name
of one of the paper's fields (:func:`paper_field`).

Eq D1, for robot position ``(x, y, z)``::

    S = p1 * exp(-|0.001 z| (sign z + 1)) / ( (r / (p4 (0.1 z + 1)))^2 + 1 ),
    r = sqrt((x - (x_p + p2))^2 + (y - (y_p + p3))^2)

D1 is singular at ``0.1 z + 1 = 0`` (``z = -10 m``), where the plume width vanishes. Every
:class:`D1Plume` therefore evaluates at ``z`` clamped to ``[z_min, z_max]`` (default ``[-9, 5000]``
m): below ``z_min`` the field is continued as constant in ``z``, so values and gradients stay
finite everywhere. ``z_max`` keeps ``exp(k z)`` parameters from overflowing.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ._validation import MAX_LENGTH, as_array, at_least, at_most, check_bounded, positive, real
from ._vec import columns, dot, norm


@runtime_checkable
class ScalarField(Protocol):
    """What the simulator needs of a field."""

    def value(self, pos: np.ndarray, t: np.ndarray | float = 0.0) -> np.ndarray:
        """Field value at ``pos`` ``(..., 3)``, shape ``(...)``."""
        ...

    def gradient(self, pos: np.ndarray, t: np.ndarray | float = 0.0) -> np.ndarray:
        """Field gradient at ``pos``, shape ``(..., 3)``."""
        ...


@dataclass(frozen=True)
class Profile:
    """A parameter that varies with one variable ``u``: time ``t`` or altitude ``z``.

    ::

        value(u) = offset + rate u + amplitude sin(2 pi u / period + phase)
                   + exp_scale e^(exp_rate u)

    It covers every dependence App. D uses: constants, ``p1 = 250 + t``, ``p3 = e^(0.035 z)``, and a
    source drifting and oscillating in time.
    """

    offset: float = 0.0
    rate: float = 0.0
    amplitude: float = 0.0
    period: float = math.inf
    phase: float = 0.0
    exp_scale: float = 0.0
    exp_rate: float = 0.0

    def __post_init__(self) -> None:
        for name in ("offset", "rate", "amplitude", "phase", "exp_scale", "exp_rate"):
            object.__setattr__(self, name, real(f"Profile.{name}", getattr(self, name)))
        period = self.period  # inf (no oscillation) is its default, so not real()'s
        try:
            ok = not isinstance(period, bool | str) and float(period) > 0.0
        except (TypeError, ValueError):
            ok = False
        if not ok:  # NaN compares False too
            raise ValueError(f"Profile.period must be positive (or inf), got {period!r}")
        object.__setattr__(self, "period", float(period))

    @classmethod
    def of(cls, value: float | Profile, name: str = "value") -> Profile:
        """A constant profile for a number; a profile unchanged. ``name`` is for errors."""
        if isinstance(value, Profile):
            return value
        return cls(offset=real(name, value))

    @property
    def is_constant(self) -> bool:
        """True if the profile does not vary."""
        return self.rate == 0.0 and self.amplitude == 0.0 and self.exp_scale == 0.0

    @property
    def coefficients(self) -> tuple[float, ...]:
        """The coefficients of :func:`profile_at`, in the order of the fields above."""
        return (self.offset, self.rate, self.amplitude, self.period, self.phase, self.exp_scale,
                self.exp_rate)  # fmt: skip

    def __call__(self, u):
        """The profile's value at ``u``."""
        return profile_at(self.coefficients, u)

    def derivative(self, u):
        """``d value / d u``."""
        out = self.rate + 0.0 * u
        if self.amplitude:
            w = 2.0 * np.pi / self.period
            out = out + self.amplitude * w * np.cos(w * u + self.phase)
        if self.exp_scale:
            out = out + self.exp_scale * self.exp_rate * np.exp(self.exp_rate * u)
        return out


def profile_at(c, u):
    """A :class:`Profile` with :attr:`~Profile.coefficients` ``c`` at ``u`` (numbers or arrays).

    Also compiled, from this source, by the numba backend's field values
    (:mod:`an_envs.field_kernel`).
    """
    out = c[0] + c[1] * u
    if c[2]:
        out = out + c[2] * np.sin(2.0 * np.pi * u / c[3] + c[4])
    if c[5]:
        out = out + c[5] * np.exp(c[6] * u)
    return out


def d1_terms(x, y, z, ax, ay, p4):
    """Eq D1's pieces at ``(x, y, z)``: ``(decay, width, dx, dy, q)``, numbers or arrays.

    ``z`` is already clipped to the plume's range and ``(ax, ay)`` is the axis at that altitude;
    the value is :func:`d1_value` of them. Also compiled, from this source, by the numba backend.
    """
    width, dx, dy, q = d1_section(x, y, z, ax, ay, p4)
    return d1_decay(z), width, dx, dy, q


def d1_decay(z):
    """Eq D1's altitude decay ``e^(-|0.001 z| (sign z + 1))`` at the clipped ``z``."""
    return np.exp(-0.002 * np.maximum(z, 0.0))


def d1_section(x, y, z, ax, ay, p4):
    """Eq D1's cross-section at ``(x, y, z)``: ``(width, dx, dy, q)``, ``q = (r / width)^2``.

    Only ``+ - * /``: on Python floats as on arrays, with the same bits.
    """
    width = p4 * (0.1 * z + 1.0)
    dx = x - ax
    dy = y - ay
    q = (dx * dx + dy * dy) / (width * width)
    return width, dx, dy, q


def d1_value(amp, decay, q):
    """Eq D1: ``p1 e^(-|0.001 z| (sign z + 1)) / (q + 1)`` from :func:`d1_terms`."""
    return amp * decay / (q + 1.0)


class Field:
    """Base of the fields shipped here: composition by ``+`` (and ``sum``), scaling by ``*``."""

    def value(self, pos, t=0.0) -> np.ndarray:
        """Field value at ``pos`` ``(..., 3)`` and time ``t``.

        Shaped as ``pos[..., 0]`` and ``t`` broadcast together, for a field constant in time too.
        """
        pos = as_array("pos", pos, (3,))
        t, shape = _times(t, pos)
        return _shaped(self._value(pos, t), shape)

    def gradient(self, pos, t=0.0) -> np.ndarray:
        """Analytic gradient at ``pos`` and ``t`` as :meth:`value`, with a last axis of 3."""
        pos = as_array("pos", pos, (3,))
        t, shape = _times(t, pos)
        return _shaped(self._gradient(pos, t), shape + (3,))

    def axis_offset(self, point, t=0.0) -> tuple[np.ndarray, np.ndarray]:
        """A plume's distance from its axis at ``point`` ``(B, 3)``, and the axis's outward tangent.

        Shapes ``(B,)`` and ``(B, 3)``. Only fields with an axis (one plume) have it.
        """
        p = as_array("point", point)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"point must have shape (B, 3), got {p.shape}")
        return self._axis_offset(p, as_array("t", t))[:2]

    def _value(self, pos: np.ndarray, t: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _gradient(self, pos: np.ndarray, t: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _axis_offset(self, point: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, ...]:
        # The distance (B,) from the axis, its unit outward tangent (B, 3), and how far the point
        # lies along the axis from its point at the point's (clipped) altitude (B,): the second
        # part of the potential progress (PlumeFollowing(progress="potential")).
        raise NotImplementedError(f"a {type(self).__name__} has no plume axis")

    def _axis_arc(self, z_before, z_after):
        # The potential progress's first part: the axis's arc length between two altitudes.
        raise NotImplementedError(f"a {type(self).__name__} has no plume axis")

    def _axis_offset_one(self, point: list[float], t: float) -> tuple[float, ...]:
        # One point's axis offset (r, tx, ty, tz, along) as Python floats, with its batch row's
        # bits.
        r, tangent, along = self._axis_offset(np.array([point]), np.array([t]))
        return (r.item(), *tangent[0].tolist(), along.item())

    # NumPy defers to these operators, so that an array times a field is Python's TypeError
    # rather than an object array of scaled fields.
    __array_ufunc__ = None

    def __add__(self, other: object) -> Field:
        if not isinstance(other, Field):
            return NotImplemented
        return SumField((self, other))

    def __radd__(self, other: object) -> Field:
        # sum(fields) starts from the int 0.
        if isinstance(other, int) and not isinstance(other, bool) and other == 0:
            return self
        return NotImplemented

    def __mul__(self, k: object) -> Field:
        if isinstance(k, bool) or not isinstance(k, numbers.Real):
            return NotImplemented
        # A NaN or infinite scale would be a field of NaN everywhere, found only in flight.
        return ScaledField(self, real("a field's scale factor", k))

    __rmul__ = __mul__


def _times(t, pos: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
    """``t`` checked (finite numbers broadcasting with ``pos[..., 0]``), and the joint shape."""
    t = as_array("t", t)
    try:
        shape = np.broadcast_shapes(t.shape, pos.shape[:-1])
    except ValueError:
        raise ValueError(f"t must broadcast with the positions' shape {pos.shape[:-1]}, got "
                         f"shape {t.shape}") from None  # fmt: skip
    return t, shape


def _shaped(out, shape: tuple[int, ...]) -> np.ndarray:
    # A field constant in time gives pos's shape alone; one point at several times still wants
    # a value per time.
    out = np.asarray(out)
    return out if out.shape == shape else np.broadcast_to(out, shape).copy()


def _sqrt(v):
    """``np.sqrt``; of one float, ``math.sqrt``: IEEE's correctly rounded root, the same bits."""
    return math.sqrt(v) if isinstance(v, float) else np.sqrt(v)


def _at(profile, u):
    """A D1 parameter at ``u``: a constant one is already a number (``D1Plume._c``).

    At one float ``u`` (a single env's judge) a profile's value is a Python float: NumPy's
    ``sin`` and ``exp`` give a NumPy scalar, and every operation on one after it cost a few
    times a float's, with the same bits.
    """
    if isinstance(profile, float):
        return profile
    return float(profile(u)) if isinstance(u, float) else profile(u)


def _slope_at(profile, z):
    """``d profile / dz`` at ``z``: 0 for a constant one (a number in ``D1Plume._c``).

    As :func:`_at`, a Python float at one float ``z``.
    """
    if isinstance(profile, float):
        return 0.0
    return float(profile.derivative(z)) if isinstance(z, float) else profile.derivative(z)


#: 3-point Gauss-Legendre nodes on [-1, 1] and their weights.
_GAUSS_3 = ((-math.sqrt(0.6), 5.0 / 9.0), (0.0, 8.0 / 9.0), (math.sqrt(0.6), 5.0 / 9.0))

#: Narrowest plume width scale ``p4`` accepted (m). Eq D1 divides the squared distance from the
#: axis by the squared width, and its gradient by the width again: a ``p4`` of 1e-300 m gave a
#: ``ZeroDivisionError``, and below about 1e-152 m the gradient is inf times 0, NaN.
MIN_PLUME_WIDTH = 1e-12


@dataclass(frozen=True, eq=False)
class D1Plume(Field):
    """One plume of eq D1.

    Args:
        p1: amplitude, constant or a :class:`Profile` in time ``t``.
        p2: x offset of the plume axis, constant or a :class:`Profile` in altitude ``z``.
        p3: y offset of the plume axis, constant or a :class:`Profile` in altitude ``z``.
        p4: width scale (m) at ``z = 0``; the width grows as ``p4 (0.1 z + 1)``. From
            :data:`MIN_PLUME_WIDTH` (1e-12 m) to ``MAX_LENGTH`` (1e12 m).
        x_p: source x, constant or a :class:`Profile` in time.
        y_p: source y, constant or a :class:`Profile` in time.
        z_min: the field is evaluated at ``max(z, z_min)``; must exceed -10 m (D1's singularity).
        z_max: the field is evaluated at ``min(z, z_max)``.

    The axis parameters ``p2``, ``p3``, ``x_p`` and ``y_p`` are lengths: a constant one, and a
    profile's ``offset``, ``amplitude`` and ``exp_scale``, lie within ``+-MAX_LENGTH`` (an axis
    1e300 m off made D1's gradient NaN everywhere). A profile's growth (``rate``, ``exp_rate``)
    is not bounded.
    """

    p1: Profile | float = 1.0
    p2: Profile | float = 0.0
    p3: Profile | float = 0.0
    p4: float = 1.0
    x_p: Profile | float = 0.0
    y_p: Profile | float = 0.0
    z_min: float = -9.0
    z_max: float = 5000.0
    _p: tuple = field(init=False, repr=False)
    _c: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p4 = positive("D1Plume.p4 (plume width)", self.p4)
        if not MIN_PLUME_WIDTH <= p4 <= MAX_LENGTH:
            raise ValueError(f"D1Plume.p4 (plume width) must be from {MIN_PLUME_WIDTH:g} to "
                             f"{MAX_LENGTH:g} m, got {self.p4!r}")  # fmt: skip
        object.__setattr__(self, "p4", p4)
        z_min, z_max = real("D1Plume.z_min", self.z_min), real("D1Plume.z_max", self.z_max)
        if not (z_min > -10.0 and z_max > z_min):
            raise ValueError(
                f"D1Plume needs -10 < z_min < z_max < inf (D1 is singular at z = -10 m), "
                f"got z_min={self.z_min!r}, z_max={self.z_max!r}"
            )
        object.__setattr__(self, "z_min", z_min)
        object.__setattr__(self, "z_max", z_max)
        profiles = tuple(Profile.of(getattr(self, n), f"D1Plume.{n}")
                         for n in ("p1", "p2", "p3", "x_p", "y_p"))  # fmt: skip
        for name, profile in zip(("p2", "p3", "x_p", "y_p"), profiles[1:]):
            for term in ("offset", "amplitude", "exp_scale"):
                value = getattr(profile, term)
                if abs(value) > MAX_LENGTH:
                    what = f"D1Plume.{name}" + ("" if profile.is_constant else f"'s {term}")
                    raise ValueError(f"{what} must lie within +-{MAX_LENGTH:g} m, got {value!r}")
        object.__setattr__(self, "_p", profiles)
        # Constant profiles enter the hot path as plain numbers (a profile call is a few ufuncs).
        object.__setattr__(self, "_c", tuple(p.offset if p.is_constant else p for p in profiles))

    @property
    def source_is_static(self) -> bool:
        """True if the source (the axis at ``z = 0``) never moves: ``x_p`` and ``y_p`` constant."""
        return self._p[3].is_constant and self._p[4].is_constant

    def _clip_z(self, z):
        if isinstance(z, float):
            # One point's altitude (a Python or NumPy float: the plume and mapping judges' one
            # cluster, every step): the same value, at a fifth of the two ufunc calls' cost.
            # NaN stays NaN, as with the ufuncs, since it comes first in each comparison.
            return min(max(z, self.z_min), self.z_max)
        return np.minimum(np.maximum(z, self.z_min), self.z_max)

    def _axis_xy(self, z, t):
        # The axis at the (clipped) altitude z: constant profiles as plain numbers.
        _, p2, p3, xp, yp = self._c
        return _at(xp, t) + _at(p2, z), _at(yp, t) + _at(p3, z)

    def _axis_slopes(self, z):
        # d(axis x)/dz and d(axis y)/dz at the (clipped) altitude z.
        _, p2, p3, _, _ = self._c
        return _slope_at(p2, z), _slope_at(p3, z)

    def axis(self, z, t=0.0) -> np.ndarray:
        """The plume axis's horizontal position ``(..., 2)`` at altitude ``z`` and time ``t``."""
        z = self._clip_z(as_array("z", z))
        return np.stack(np.broadcast_arrays(*self._axis_xy(z, as_array("t", t)), z, t)[:2],
                        axis=-1)  # fmt: skip

    def axis_tangent(self, z) -> np.ndarray:
        """Unit tangent ``(..., 3)`` of the axis at altitude ``z``, pointing up (outward)."""
        z = self._clip_z(as_array("z", z))
        tangent = np.stack(np.broadcast_arrays(*self._axis_slopes(z), 1.0, z)[:3], axis=-1)
        return tangent / norm(tangent)[..., None]

    def _axis_offset(self, point, t):
        # The distance is perpendicular to the axis to first order: the horizontal offset at the
        # point's altitude, projected off the tangent.
        if point.shape[0] == 1 and np.size(t) == 1:
            r, tx, ty, tz, along = self._axis_offset_one(point[0].tolist(),
                                                         np.reshape(t, -1)[0].item())  # fmt: skip
            return np.array([r]), np.array([[tx, ty, tz]]), np.array([along])
        r, tx, ty, tz, along = self._offset_terms(point[:, 0], point[:, 1], point[:, 2], t)
        return r, columns(np.shape(r), tx, ty, tz), along

    def _axis_offset_one(self, point, t):
        # One cluster (the plume judge's, every step): the same arithmetic on Python floats, the
        # same bits, without a ufunc call.
        return self._offset_terms(*point, t)

    def _axis_arc(self, z_before, z_after):
        """The axis's arc length from altitude ``z_before`` to ``z_after`` (each clipped).

        By 3-point Gauss-Legendre on ``sqrt(1 + x'(z)^2 + y'(z)^2)``; negative downward. With the
        change of the point's offset along the tangent (``_axis_offset``'s third part) it is the
        change of a potential, so that a closed path gains nothing
        (``PlumeFollowing(progress="potential")``). On numbers or arrays alike.
        """
        zcb, zca = self._clip_z(z_before), self._clip_z(z_after)
        mid, half = 0.5 * (zca + zcb), 0.5 * (zca - zcb)
        arc = 0.0
        for node, weight in _GAUSS_3:
            sx, sy = self._axis_slopes(mid + half * node)
            arc = arc + weight * _sqrt(sx * sx + sy * sy + 1.0)
        return arc * half

    def _offset_terms(self, x, y, z_raw, t):
        # _axis_offset's distance, tangent components and offset along the tangent, on numbers
        # or arrays alike.
        z = self._clip_z(z_raw)
        ax, ay = self._axis_xy(z, t)
        hx, hy = x - ax, y - ay  # the horizontal offset h = (hx, hy, 0)
        sx, sy = self._axis_slopes(z)
        length = _sqrt(sx * sx + sy * sy + 1.0)
        tx, ty, tz = sx / length, sy / length, 1.0 / length
        along = hx * tx + hy * ty  # h . tangent
        px, py, pz = hx - along * tx, hy - along * ty, -along * tz
        # Above z_max or below z_min the axis point is the clipped altitude's.
        return _sqrt(px * px + py * py + pz * pz), tx, ty, tz, along + (z_raw - z) * tz

    def _parts(self, x, y, z_raw, t):
        # Eq D1's pieces at (x, y, z_raw), on numbers or arrays alike.
        z = self._clip_z(z_raw)
        amp = _at(self._c[0], t)
        ax, ay = self._axis_xy(z, t)
        return (z, amp, *d1_terms(x, y, z, ax, ay, self.p4))

    def _value(self, pos, t):
        if pos.ndim == 3 and pos.shape[0] == 1 and np.size(t) == 1:
            return self._cluster_value(pos[0], np.reshape(t, -1)[0])
        _, amp, decay, _, _, _, q = self._parts(pos[..., 0], pos[..., 1], pos[..., 2], t)
        return d1_value(amp, decay, q)

    def _cluster_value(self, pos, t):
        # One cluster's drones (n, 3) at one time (a single env's truth and samples, every step):
        # the altitude clip, the decay and any profile on one (n,) array each, the rest of eq D1
        # (d1_section, d1_value: + - * / only) on Python floats, drone by drone. The same
        # operations on the same numbers as _parts, so the same bits, in a fraction of the
        # ufunc calls: on arrays of one cluster's drones each of them costs more than its
        # arithmetic.
        z = self._clip_z(pos[:, 2])
        ax, ay = self._axis_xy(z, t)
        n = z.shape[0]
        amp, p4 = float(_at(self._c[0], t)), self.p4
        axes = (ax.tolist() if isinstance(ax, np.ndarray) else [float(ax)] * n,
                ay.tolist() if isinstance(ay, np.ndarray) else [float(ay)] * n)  # fmt: skip
        values = []
        for (x, y), zi, decay, axi, ayi in zip(pos[:, :2].tolist(), z.tolist(),
                                               d1_decay(z).tolist(), *axes):  # fmt: skip
            q = d1_section(x, y, zi, axi, ayi, p4)[3]
            values.append(d1_value(amp, decay, q))
        return np.array([values])

    def _gradient(self, pos, t):
        if pos.shape == (1, 3) and np.size(t) == 1:
            # One point (the mapping judge's true gradient at the cluster, every step): the same
            # arithmetic on Python floats, the same bits, for a fraction of the cost of (1,)
            # arrays, where each of its forty-odd operations costs a ufunc call.
            x, y, z = pos[0].tolist()
            gx, gy, gz = self._gradient_terms(x, y, z, np.asarray(t).item())
            return np.array([[gx, gy, float(gz)]])
        gx, gy, gz = self._gradient_terms(pos[..., 0], pos[..., 1], pos[..., 2], t)
        return columns(np.broadcast_shapes(np.shape(gx), np.shape(gy), np.shape(gz)), gx, gy, gz)

    def _gradient_terms(self, x, y, z_raw, t):
        # The analytic gradient's components at (x, y, z_raw), on numbers or arrays alike.
        z, amp, decay, width, dx, dy, q = self._parts(x, y, z_raw, t)
        sx, sy = self._axis_slopes(z)
        q1 = q + 1.0
        s_over = amp * decay / (q1 * q1)  # -dS/dq
        w2 = width * width
        gx = -s_over * 2.0 * dx / w2
        gy = -s_over * 2.0 * dy / w2
        dq_dz = (-2.0 * dx * sx - 2.0 * dy * sy) / w2 - 2.0 * q * (0.1 * self.p4) / width
        d_decay = np.where(z > 0.0, -0.002 * decay, 0.0)
        gz = amp * d_decay / q1 - s_over * dq_dz
        inside = (z_raw > self.z_min) & (z_raw < self.z_max)
        return gx, gy, np.where(inside, gz, 0.0)


@dataclass(frozen=True, eq=False)
class LinePlume(Field):
    """A straight plume with an end: the synthetic plume the plume-following tests fly.

    D1's plumes bend with altitude and never end (their axis is a function of ``z``, so a nearly
    horizontal one is a ribbon a few metres thick). This one runs from ``source`` along
    ``direction`` for ``length`` metres, with D1's Lorentzian cross-section::

        S = p1 a(d) / ((r / width)^2 + 1),
        a(d) = min(1, (length - d) / taper)   for 0 <= d <= length,
        a(d) = 1 / ((d / width)^2 + 1)        upstream of the source (d < 0),
        a(d) = 0                              beyond the end,

    where ``d`` is the distance along the axis and ``r`` the distance from it: the source is the
    maximum, the strength is constant, then falls linearly to zero over the last ``taper``
    metres, and so does the prominence of eq 27 along the axis.

    Args:
        source: the upstream end of the axis (x, y, z).
        direction: the axis direction, outward (normalised here).
        length: axis length (m).
        p1: amplitude on the constant part.
        width: cross-section half-width (m).
        taper: length of the fall to zero at the end (m), at most ``length``; None (default)
            for all of it, a strength falling linearly from the source to the end.
    """

    source: tuple = (0.0, 0.0, 50.0)
    direction: tuple = (1.0, 0.0, 0.0)
    length: float = 500.0
    p1: float = 300.0
    width: float = 30.0
    taper: float | None = None

    def __post_init__(self) -> None:
        if self.taper is None:
            object.__setattr__(self, "taper", self.length)
        for name in ("length", "p1", "width", "taper"):
            object.__setattr__(self, name, positive(f"LinePlume.{name}", getattr(self, name)))
        for name in ("length", "width", "taper"):  # squared: 1e300 m was an OverflowError
            at_most(f"LinePlume.{name}", getattr(self, name), MAX_LENGTH, " m")
        at_least("LinePlume.width", self.width, MIN_PLUME_WIDTH, " m")
        if self.taper > self.length:
            raise ValueError(
                f"LinePlume.taper ({self.taper!r}) must not exceed its length ({self.length!r})"
            )
        src = as_array("source", self.source, (3,))
        check_bounded("LinePlume.source", src, MAX_LENGTH)
        u = as_array("direction", self.direction, (3,))
        big = np.abs(u).max()
        if big > 1e150 or 0.0 < big < 1e-150:
            # Scaled, where its norm would over- or underflow: (1e300, 1e300, 0)'s was inf, and
            # u / n read 0; (5e-324, 0, 0)'s is 0.
            u = u / big
        n = float(np.linalg.norm(u))
        if not n > 0.0:
            raise ValueError(f"LinePlume.direction must be non-zero, got {self.direction!r}")
        object.__setattr__(self, "source", tuple(src.tolist()))
        object.__setattr__(self, "direction", tuple((u / n).tolist()))

    def _along_across(self, pos):
        rel = pos - np.asarray(self.source)
        u = np.asarray(self.direction)
        d = dot(rel, u)  # not ``@``: BLAS would give a row in a batch other bits than alone
        perp = rel - d[..., None] * u
        return d, perp

    def _axis_arc(self, z_before, z_after):
        # A straight axis's potential is the distance along it alone (_axis_offset's third part).
        return 0.0 * z_after

    def _axis_offset(self, point, t):
        # The distance from the axis line, the line's direction, and the distance along it.
        d, perp = self._along_across(point)
        tangent = np.broadcast_to(np.asarray(self.direction), point.shape)
        return norm(perp), tangent, d

    def _strength(self, d):
        """``p1 a(d)`` and its derivative along the axis."""
        inside = (d >= 0.0) & (d <= self.length)
        tapering = inside & (d > self.length - self.taper)
        up = 1.0 / ((d / self.width) ** 2 + 1.0)
        amp = np.where(inside, self.p1 * np.minimum(1.0, (self.length - d) / self.taper), 0.0)
        amp = np.where(d < 0.0, self.p1 * up, amp)
        slope = np.where(tapering, -self.p1 / self.taper, 0.0)
        slope = np.where(d < 0.0, -2.0 * self.p1 * up * up * d / self.width**2, slope)
        return amp, slope

    def _value(self, pos, t):
        d, perp = self._along_across(pos)
        q = np.sum(perp * perp, axis=-1) / self.width**2
        return self._strength(d)[0] / (q + 1.0) + 0.0 * np.asarray(t)

    def _gradient(self, pos, t):
        d, perp = self._along_across(pos)
        u = np.asarray(self.direction)
        w2 = self.width**2
        q = np.sum(perp * perp, axis=-1) / w2
        amp, d_amp = self._strength(d)
        grad = (d_amp / (q + 1.0))[..., None] * u - (amp / (q + 1.0) ** 2 * 2.0 / w2)[
            ..., None
        ] * perp
        return grad + 0.0 * np.asarray(t)[..., None]


@dataclass(frozen=True, eq=False)
class SumField(Field):
    """The sum of fields (overlapping plumes, Sec. V.D scenario B)."""

    terms: tuple

    def __post_init__(self) -> None:
        if not isinstance(self.terms, tuple | list):
            raise ValueError(
                f"SumField.terms must be a tuple or list of fields, got {self.terms!r}"
            )
        terms = tuple(self.terms)
        if not terms:
            raise ValueError("SumField.terms must hold at least one field, got none")
        for i, f in enumerate(terms):
            field_object(f"SumField.terms[{i}]", f)
        object.__setattr__(self, "terms", terms)

    def _value(self, pos, t):
        return sum(raw_value(f, pos, t) for f in self.terms)

    def _gradient(self, pos, t):
        return sum(raw_gradient(f, pos, t) for f in self.terms)


@dataclass(frozen=True, eq=False)
class ScaledField(Field):
    """A field times a constant."""

    base: object
    k: float

    def __post_init__(self) -> None:
        field_object("ScaledField.base", self.base)
        object.__setattr__(self, "k", real("ScaledField.k", self.k))

    def _value(self, pos, t):
        return self.k * raw_value(self.base, pos, t)

    def _gradient(self, pos, t):
        return self.k * raw_gradient(self.base, pos, t)


@dataclass(frozen=True, eq=False)
class CallableField(Field):
    """Any callable ``f(pos, t) -> (...)``; its gradient is a central finite difference.

    Args:
        fn: the field function, vectorised over ``pos`` ``(..., 3)``.
        step: finite-difference step (m).
    """

    fn: Callable
    step: float = 1e-3

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise ValueError(f"CallableField.fn must be a callable f(pos, t), got {self.fn!r}")
        object.__setattr__(self, "step", positive("CallableField.step", self.step))

    def _value(self, pos, t):
        out = np.asarray(self.fn(pos, t), float)
        if out.shape != pos.shape[:-1]:
            raise ValueError(
                f"field callable returned shape {out.shape}, expected {pos.shape[:-1]} "
                f"for pos of shape {pos.shape}"
            )
        return out

    def _gradient(self, pos, t):
        grads = []
        for i in range(3):
            e = np.zeros(3)
            e[i] = self.step
            grads.append((self._value(pos + e, t) - self._value(pos - e, t)) / (2 * self.step))
        return np.stack(grads, axis=-1)


def value_bounds(f: object) -> tuple[float, float] | None:
    """Bounds ``(lo, hi)`` on ``f``'s values anywhere and at any time, or None if none is known.

    Eq D1 is ``p1`` times a decay of at most 1 over ``q + 1 >= 1``, so a plume of constant
    amplitude lies between 0 and ``p1`` (reached on its axis, at or below ``z = 0``); a sum lies
    within its terms' bounds summed, and a scaled field within its base's times ``k``.
    """
    if isinstance(f, D1Plume):
        amp = f._p[0]
        return (min(amp.offset, 0.0), max(amp.offset, 0.0)) if amp.is_constant else None
    if isinstance(f, SumField):
        parts = [value_bounds(term) for term in f.terms]
        if any(part is None for part in parts):
            return None
        return sum(lo for lo, _ in parts), sum(hi for _, hi in parts)
    if isinstance(f, ScaledField):
        base = value_bounds(f.base)
        return None if base is None else tuple(sorted((f.k * base[0], f.k * base[1])))
    return None


def field_object(name: str, value: object) -> ScalarField:
    """``value`` if it is a field (``value(pos, t)``, ``gradient(pos, t)``); else ``ValueError``."""
    if isinstance(value, type) or not isinstance(value, ScalarField):  # a class has them too
        raise ValueError(
            f"{name} must be a field, with value(pos, t) and gradient(pos, t), got {value!r}"
        )
    return value


def raw_value(f: ScalarField, pos: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``f``'s value at ``pos`` (..., 3) and ``t``, both already float arrays, finite.

    A :class:`Field` skips the checks of :meth:`Field.value`, which the hot paths have made once.
    """
    return f._value(pos, t) if isinstance(f, Field) else np.asarray(f.value(pos, t), float)


def raw_gradient(f: ScalarField, pos: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``f``'s gradient at ``pos`` (..., 3) and ``t``, as :func:`raw_value`."""
    return f._gradient(pos, t) if isinstance(f, Field) else np.asarray(f.gradient(pos, t), float)


# --- the paper's parameter sets (App. D) --------------------------------------------------------

#: Source motion for ``seek_moving`` (Sec. IV.D.2, Fig. 8): the source drifts along +x and
#: oscillates in y in the z = 0 plane. Its speed lies in [1.25, 2.93] m/s with a time-mean of
#: 2.21 m/s, 74 % of the cluster's 3 m/s ("approximately 75 %"), and it stays inside the 800 m
#: workspace for 600 s (x from -375 m to +375 m). See docs/paper-notes.md.
MOVING_SOURCE = {
    "x_p": Profile(offset=-375.0, rate=1.25),
    "y_p": Profile(amplitude=160.0, period=380.0),
}

#: Plume centres for ``iso_overlapping``: two 15/0/0/10 plumes 200 m apart along x, so that the
#: s = 7 isosurface of their sum is one connected surface above z ~ 50 m (Fig. 18).
OVERLAP_CENTRES = (-100.0, 100.0)


def _paper_fields() -> dict[str, tuple[Callable[[], Field], float, str]]:
    exp = Profile
    return {
        "seek_static": (lambda: D1Plume(250.0, 0.0, 0.0, 25.0), 1.0, "Sec. IV.D.1"),
        "seek_moving": (
            lambda: D1Plume(Profile(offset=250.0, rate=1.0), 0.0, 0.0, 25.0, **MOVING_SOURCE),
            1.0,
            "Sec. IV.D.2",
        ),
        "iso_symmetric": (lambda: D1Plume(30.0, 0.0, 0.0, 8.0), 0.1, "Secs. V.B, V.D"),
        "iso_asymmetric": (
            lambda: D1Plume(300.0, 0.0, exp(exp_scale=1.0, exp_rate=0.03), 30.0),
            0.1,
            "Sec. V.D",
        ),
        "iso_overlapping": (
            lambda: SumField(tuple(D1Plume(15.0, 0.0, 0.0, 10.0, x_p=x) for x in OVERLAP_CENTRES)),
            0.1,
            "Sec. V.D scenario B",
        ),
        "plume_1": (
            lambda: D1Plume(300.0, 0.0, exp(exp_scale=1.0, exp_rate=0.035), 10.0),
            0.5,
            "Sec. VI.D scenario 1",
        ),
        "plume_2": (
            lambda: D1Plume(1000.0, exp(exp_scale=1.0, exp_rate=0.035), 0.0, 10.0),
            1.0,
            "Sec. VI.D scenario 2",
        ),
    }


_PAPER = _paper_fields()

#: Names accepted by :func:`paper_field`.
PAPER_FIELD_NAMES = tuple(_PAPER)


def paper_field(name: str) -> Field:
    """One of App. D's seven parameter sets, by name (see ``PAPER_FIELD_NAMES``).

    Raises:
        ValueError: for an unknown name.
    """
    try:
        return _PAPER[name][0]()
    except KeyError:
        raise ValueError(f"unknown field name {name!r}; known: {list(PAPER_FIELD_NAMES)}") from None


def default_sensor_sigma(name: str) -> float:
    """Our default scalar-sensor noise sigma (field units) for a paper field.

    The paper gives none; these are 0.03-0.7 % of each field's peak (docs/paper-notes.md).
    """
    paper_field(name)  # validates the name
    return _PAPER[name][1]


def as_field(spec: object) -> ScalarField:
    """A field from a paper name, a field object, or a callable ``f(pos, t)``."""
    if isinstance(spec, str):
        return paper_field(spec)
    if isinstance(spec, type):  # D1Plume for D1Plume(): a class has value and gradient too
        raise ValueError(f"field must be a field object, not the class {spec.__name__}")
    if isinstance(spec, ScalarField):
        return spec
    if callable(spec):
        return CallableField(spec)
    raise ValueError(
        f"field must be a paper field name, a field object or a callable, got {spec!r}"
    )
