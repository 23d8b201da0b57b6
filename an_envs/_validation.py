"""Input checks shared by the core: every rejection is a ``ValueError`` naming the bad value."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np

#: NumPy's kinds of real numbers: booleans, signed and unsigned integers, floats.
_REAL_KINDS = "biuf"

#: The longest length accepted (m): a shape length, a setpoint entry, a workspace coordinate, the
#: GPS noise. Eq 9's plane fit sums sixth powers of the robots' offsets, which overflow from
#: about 1e50 m, and float64 resolves 0.1 mm at 1e12 m; a UAV formation is nowhere near either.
MAX_LENGTH = 1e12
#: Farthest a drone may be from the origin (m), a thousand times :data:`MAX_LENGTH`, so that no
#: drone of an accepted formation in an accepted workspace comes near it. A step carrying one
#: past it has run away (eq 2 under accelerations past about 2e17 m/s^2 over a 0.1 s step), and
#: what is computed from such a state (the kinematics' squares) stops being finite soon after.
MAX_POSITION = 1e3 * MAX_LENGTH
#: Fastest a drone may spin at the end of a step (rad/s), so that no step (of at most 10 s)
#: carries a heading past :data:`MAX_POSITION` radians: past about 1e15 rad float64 keeps no
#: fraction of a turn, and the wrapped heading is no angle (R0's headings stop there too). A
#: step past it has run away (a yaw command of 1e30 with the saturation off spun a drone at
#: 1.8e29 rad/s and left its "wrapped" heading at 1.1e12 rad).
MAX_YAW_RATE = MAX_POSITION / 10.0


def real_numbers(value: object, dtype=float) -> np.ndarray:
    """``value`` as an array of ``dtype``, if it holds real numbers only.

    ``np.asarray(value, float)`` also converts what is not: complex numbers (dropping the
    imaginary part, with only a warning), strings of digits (parsed), datetimes and timedeltas
    (as counts of their unit). In an action, a position or a parameter each is a mistake, so
    each is refused here, as gymnasium's ``Box.contains`` refuses it.

    Raises:
        TypeError: if ``value`` holds anything but booleans, integers and floats.
        ValueError: if NumPy makes no array of it (a ragged sequence), or an integer in it is
            too large for a float (``10**400``).
    """
    if isinstance(value, np.ndarray) and value.dtype.kind in _REAL_KINDS:
        return np.asarray(value, dtype=dtype)
    arr = np.asarray(value)
    kind = arr.dtype.kind
    if kind == "O" and all(isinstance(x, numbers.Real) for x in arr.flat):
        kind = "f"  # Python or NumPy numbers held as objects: float() takes each
    if kind not in _REAL_KINDS:
        raise TypeError(f"not real numbers: {value!r}")
    try:
        return np.asarray(arr, dtype=dtype)
    except OverflowError as exc:  # a Python integer past float's range
        raise ValueError(f"too large for a float: {value!r}") from exc


def as_numbers(name: str, value: object, dtype=float, what: str = "numbers") -> np.ndarray:
    """:func:`real_numbers` of ``value``; ``ValueError`` "``name`` must be ``what``" otherwise.

    For the shape and finiteness checks a caller words itself (an action, a start, an
    observation); :func:`as_array` makes all three.
    """
    try:
        return real_numbers(value, dtype)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be {what}, got {value!r}") from exc


def as_array(name: str, value: object, last_dims: Sequence[int] = (), dtype=float) -> np.ndarray:
    """``value`` as a float array whose trailing dimensions are ``last_dims``, all finite.

    Raises:
        ValueError: naming ``name`` if it is not real numbers (:func:`real_numbers`), if the
            shape is wrong or if an entry is NaN or infinite.
    """
    try:
        arr = real_numbers(value, dtype)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    want = tuple(last_dims)
    if want and (arr.ndim < len(want) or arr.shape[arr.ndim - len(want) :] != want):
        spec = "(..., " + ", ".join(str(k) for k in want) + ")"
        raise ValueError(f"{name} must have shape {spec}, got shape {arr.shape}")
    check_finite(name, arr)
    return arr


def all_within(arr: np.ndarray, bound: float) -> bool:
    """True if every entry of ``arr`` is finite and within ``+-bound``."""
    if isinstance(arr, np.ndarray) and arr.size <= 64:  # Python floats, as in all_finite
        values = arr.ravel().tolist()  # (where min and max pass over a NaN: the sum does not)
        return math.isfinite(sum(values)) and -bound <= min(values) and max(values) <= bound
    return bool(-bound <= arr.min() and arr.max() <= bound)  # NaN fails both


def all_finite(arr: np.ndarray) -> bool:
    """True if no entry of ``arr`` is NaN or infinite.

    One sum instead of an element-wise test: any NaN or infinity makes the sum non-finite. (So
    does overflow past 1e308, which no state of this simulator reaches unless it already failed.)
    """
    if isinstance(arr, np.ndarray) and arr.size <= 64:
        # A small array's sum in Python floats: a fifth of a NumPy reduction's call overhead.
        return math.isfinite(sum(arr.ravel().tolist()))
    return bool(np.isfinite(np.add.reduce(arr, axis=None)))


def check_finite(name: str, arr: np.ndarray) -> None:
    """Raise ``ValueError`` naming the first non-finite entry of ``arr``."""
    if all_finite(arr):
        return
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = _first(bad)
        raise ValueError(f"{name} has a non-finite entry {arr[idx].item()!r} at index {idx}")


def check_bounded(name: str, arr: np.ndarray, bound: float) -> None:
    """Raise ``ValueError`` naming the first entry of ``arr`` (finite) beyond ``+-bound``."""
    beyond = np.abs(arr) > bound
    if beyond.any():
        idx = _first(beyond)
        raise ValueError(f"{name} has an entry {arr[idx].item()!r} at index {idx}: its entries "
                         f"must lie within +-{bound:g}")  # fmt: skip


def _first(mask: np.ndarray) -> tuple[int, ...]:
    """The index of the first True entry of ``mask``, in C order."""
    return tuple(int(i) for i in np.argwhere(mask)[0])


def _not_a_number(value: object) -> bool:
    """True for a scalar that ``float`` would convert but that is no parameter's number.

    A boolean, a string, a complex number, a NumPy datetime or timedelta.
    """
    return isinstance(value, bool | str | bytes | complex) or (
        isinstance(value, np.generic) and value.dtype.kind not in "iuf"
    )


def real(name: str, value: object) -> float:
    """``value`` as a finite float; ``ValueError`` naming ``name`` for anything else.

    Booleans, strings and complex numbers are rejected, not converted: ``dt=True``,
    ``speed="3"`` or ``speed=np.complex128(3)`` is a mistake. So are NumPy's datetimes and
    timedeltas, which ``float`` would read as counts of their unit.
    """
    if _not_a_number(value):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError) as exc:  # OverflowError: an int past 1e308
        raise ValueError(f"{name} must be a real number, got {value!r}") from exc
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def _real_that(name: str, value, holds, what: str) -> float:
    # One message for every way ``value`` fails, so a user reads what is wanted, not which test.
    try:
        v = real(name, value)
    except ValueError as exc:
        raise ValueError(f"{name} must be {what}, got {value!r}") from exc
    if not holds(v):
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return v


def positive(name: str, value: float) -> float:
    """``value`` as a float, which must be finite and > 0."""
    return _real_that(name, value, lambda v: v > 0.0, "positive and finite")


def non_negative(name: str, value: float) -> float:
    """``value`` as a float, which must be finite and >= 0."""
    return _real_that(name, value, lambda v: v >= 0.0, "non-negative and finite")


def at_most(name: str, value: float, most: float, unit: str = "") -> float:
    """``value`` (a checked number), if it is at most ``most``; ``ValueError`` naming it otherwise.

    ``unit`` follows the bound in the message (``" m"``).
    """
    if value > most:
        raise ValueError(f"{name} must be at most {most:g}{unit}, got {value!r}")
    return value


def at_least(name: str, value: float, least: float, unit: str = "") -> float:
    """``value`` (a checked number), if it is at least ``least``; ``ValueError`` otherwise."""
    if value < least:
        raise ValueError(f"{name} must be at least {least:g}{unit}, got {value!r}")
    return value


def count(name: str, value: object, at_most: int | None = None) -> int:
    """``value`` as an int >= 1 (and <= ``at_most``); ``ValueError`` naming ``name`` otherwise.

    An integral float (``2.0``) is accepted; ``2.5``, NaN and what :func:`real` refuses are not.
    """
    bound = "" if at_most is None else f" at most {at_most:,}"
    bad = ValueError(f"{name} must be a positive integer{bound}, got {value!r}")
    if _not_a_number(value):
        raise bad
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError) as exc:  # OverflowError: an int past 1e308
        raise bad from exc
    if not (math.isfinite(v) and v == int(v) and v >= 1) or (at_most is not None and v > at_most):
        raise bad
    return int(v)


def seed_number(name: str, value: object, below: int | None = None, why: str = "") -> int:
    """``value`` as a reset seed: an int >= 0 (and < ``below``); ``ValueError`` naming ``name``.

    An int keeps every digit (a seed past 2**53 is not rounded). An integral float (``3.0``) is
    accepted; ``1.5``, which ``int`` would fly as seed 1, NaN and what :func:`real` refuses are
    not. ``why`` follows the range in the message.
    """
    what = "an integer >= 0" if below is None else f"an integer in [0, {below})"
    bad = ValueError(f"{name} must be {what}{why}, got {value!r}")
    if isinstance(value, int | np.integer) and not isinstance(value, bool):
        v = int(value)
    else:
        try:
            f = real(name, value)
        except ValueError as exc:
            raise bad from exc
        if f != int(f):
            raise bad
        v = int(f)
    if v < 0 or (below is not None and v >= below):
        raise bad
    return v


def flag(name: str, value: object) -> bool:
    """``value`` as a Python bool: True or False (NumPy's too); ``ValueError`` for anything else.

    ``"no"``, ``[]`` or 0.5 would be read as truthy or falsy without a word; a switch is one of
    the two booleans.
    """
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def sequence(name: str, value: object, length: int | None = None) -> tuple:
    """``value`` as a tuple: a list, tuple or 1-D array (of ``length`` entries); ``ValueError``.

    A lone number, None or a string (which ``len`` would count the characters of) is no
    sequence of gains: NumPy sees each as 0-D.
    """
    try:
        flat = np.ndim(value) == 1
    except ValueError:  # a ragged nesting
        flat = False
    if not flat:
        raise ValueError(f"{name} must be a sequence of numbers, got {value!r}")
    vals = tuple(value)
    if length is not None and len(vals) != length:
        raise ValueError(f"{name} needs {length} entries, got {value!r}")
    return vals


def options(name: str, value: object, what: str) -> dict:
    """``value`` as a new dict of keyword arguments (``{}`` for None); ``ValueError`` otherwise.

    ``what`` says what the keywords are, for the message.
    """
    if value is None:
        return {}
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise ValueError(f"{name} must be a dict of {what} by name, got {value!r}")
    return dict(value)


def reset_options(value: object, known: Sequence[str]) -> dict:
    """``reset(options=value)`` as a dict of every ``known`` key (None where not given).

    ``ValueError`` for anything but a dict, or for a key not in ``known``.
    """
    given = options("options", value, "reset options")
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; known: {sorted(known)}")
    return {key: given.get(key) for key in known}


def optional(name: str, value: object, kind: type, default: object) -> object:
    """``value`` if it is a ``kind``, ``default`` if it is None; ``ValueError`` otherwise."""
    if value is None:
        return default
    if not isinstance(value, kind):
        raise ValueError(f"{name} must be a {kind.__name__} or None, got {value!r}")
    return value


def generator(name: str, value: object) -> np.random.Generator:
    """``value`` if it is a ``numpy.random.Generator``, else a new one seeded by it (int >= 0)."""
    if isinstance(value, np.random.Generator):
        return value
    if value is None or (
        isinstance(value, int | np.integer) and not isinstance(value, bool) and value >= 0
    ):
        return np.random.default_rng(value)
    raise ValueError(f"{name} must be a numpy Generator, an int seed >= 0 or None, got {value!r}")


def sign(name: str, value: object) -> float:
    """``value`` as +1.0 or -1.0 (an orbit or extremum direction); ``ValueError`` otherwise."""
    if _not_a_number(value) or np.ndim(value) != 0 or value not in (1, -1):
        raise ValueError(f"{name} must be +1 or -1, got {value!r}")
    return float(value)


def bool_mask(name: str, value: object, shapes: Sequence[tuple[int, ...]]) -> np.ndarray:
    """``value`` as a boolean array of one of ``shapes``: booleans, or numbers that are 0 or 1.

    A string, a weight (0.5) or an index list is not a selector, and would be read as one.
    """
    if isinstance(value, np.ndarray) and value.dtype == bool and value.shape in shapes:
        return value
    m = np.asarray(value)
    if not (m.dtype == bool or (m.dtype.kind in "iuf" and np.isin(m, (0, 1)).all())):
        raise ValueError(f"{name} must be booleans, got {value!r}")
    if m.shape not in shapes:
        want = " or ".join(str(s) for s in shapes)
        raise ValueError(f"{name} must have shape {want}, got {m.shape}")
    return m.astype(bool)


def choice(name: str, value: str, allowed: Sequence[str]) -> str:
    """``value`` if it is one of ``allowed``."""
    if value not in allowed:
        raise ValueError(f"{name} must be one of {list(allowed)}, got {value!r}")
    return value


_TWO_PI = 2.0 * np.pi


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to ``[-pi, pi)``."""
    a = np.asarray(a)
    # floor() instead of the % operator: the same result, about 6x faster on batches.
    return a - _TWO_PI * np.floor((a + np.pi) / _TWO_PI)


def wrap_angle_float(a: float) -> float:
    """:func:`wrap_angle` of one Python float, with the same bits.

    The same operations in the same order; ``x // 1.0`` is ``floor(x)`` exactly, as ``np.floor``
    is, and like it gives NaN rather than an error for a non-finite angle.
    """
    return a - _TWO_PI * ((a + math.pi) / _TWO_PI // 1.0)
