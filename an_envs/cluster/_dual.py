"""Forward-mode differentiation for the cluster kinematics.

The forward kinematics (eq 6, Apps. B and C) and our analytic inverse kinematics are each written
once, as element-wise code over batched arrays. Evaluating that code on :class:`Dual` numbers gives
exact derivatives: the Jacobian ``J`` of eq 7 from the forward kinematics, and ``J^-1`` of eq 8 from
the inverse kinematics, either as full matrices (one tangent per input) or as a single
Jacobian-vector product (one tangent), which is all the controller's hot path needs. No 16 x 16 or
36 x 36 system is ever solved.

A ``Dual`` holds a value of shape ``(...)`` and tangents of shape ``(..., K)``. Plain NumPy arrays
and floats mix freely with it; the helper functions (:func:`sin`, :func:`atan2`, ...) accept both,
so the kinematics run unchanged on plain arrays when no derivative is wanted.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ._trace import Traced


class Dual:
    """A batched dual number: value ``(...)`` and tangents ``(..., K)``."""

    __slots__ = ("val", "tan")
    # Make NumPy defer to our reflected operators (ndarray + Dual -> Dual.__radd__).
    __array_ufunc__ = None

    def __init__(self, val: np.ndarray, tan: np.ndarray) -> None:
        self.val = val
        self.tan = tan

    def __add__(self, other: object) -> Dual:
        if isinstance(other, Dual):
            return Dual(self.val + other.val, self.tan + other.tan)
        return Dual(self.val + other, self.tan)

    __radd__ = __add__

    def __sub__(self, other: object) -> Dual:
        if isinstance(other, Dual):
            return Dual(self.val - other.val, self.tan - other.tan)
        return Dual(self.val - other, self.tan)

    def __rsub__(self, other: object) -> Dual:
        return Dual(other - self.val, -self.tan)

    def __neg__(self) -> Dual:
        return Dual(-self.val, -self.tan)

    def __mul__(self, other: object) -> Dual:
        if isinstance(other, Dual):
            return Dual(
                self.val * other.val,
                self.tan * other.val[..., None] + other.tan * self.val[..., None],
            )
        o = np.asarray(other)
        return Dual(self.val * o, self.tan * o[..., None])

    __rmul__ = __mul__

    def __truediv__(self, other: object) -> Dual:
        if isinstance(other, Dual):
            inv = 1.0 / other.val
            q = self.val * inv
            return Dual(q, (self.tan - other.tan * q[..., None]) * inv[..., None])
        inv = 1.0 / np.asarray(other)
        return Dual(self.val * inv, self.tan * inv[..., None])

    def __rtruediv__(self, other: object) -> Dual:
        inv = 1.0 / self.val
        q = np.asarray(other) * inv
        return Dual(q, -self.tan * (q * inv)[..., None])


def value(x: object) -> np.ndarray:
    """The value part of a dual number, or the array itself."""
    return x.val if isinstance(x, Dual) else np.asarray(x)


def sqrt(x):
    """Square root."""
    if isinstance(x, Traced):
        return x.graph.apply("sqrt", x)
    if isinstance(x, Dual):
        r = np.sqrt(x.val)
        return Dual(r, x.tan * (0.5 / r)[..., None])
    return np.sqrt(x)


def sin(x):
    """Sine."""
    if isinstance(x, Traced):
        return x.graph.apply("sin", x)
    if isinstance(x, Dual):
        return Dual(np.sin(x.val), x.tan * np.cos(x.val)[..., None])
    return np.sin(x)


def cos(x):
    """Cosine."""
    if isinstance(x, Traced):
        return x.graph.apply("cos", x)
    if isinstance(x, Dual):
        return Dual(np.cos(x.val), -x.tan * np.sin(x.val)[..., None])
    return np.cos(x)


def atan2(y, x):
    """Four-quadrant arctangent ``atan2(y, x)``."""
    traced = y if isinstance(y, Traced) else x if isinstance(x, Traced) else None
    if traced is not None:
        return traced.graph.apply("atan2", y, x)
    if not isinstance(y, Dual) and not isinstance(x, Dual):
        return np.arctan2(y, x)
    yv, xv = value(y), value(x)
    inv = 1.0 / (xv * xv + yv * yv)
    tan = 0.0
    if isinstance(y, Dual):
        tan = y.tan * (xv * inv)[..., None]
    if isinstance(x, Dual):
        tan = tan - x.tan * (yv * inv)[..., None]
    return Dual(np.arctan2(yv, xv), tan)


# --- 3-vectors as tuples of batched scalars --------------------------------------------------


Vec = tuple


def add(a: Vec, b: Vec) -> Vec:
    """Vector sum."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a: Vec, b: Vec) -> Vec:
    """Vector difference ``a - b``."""
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(a: Vec, k) -> Vec:
    """Vector times scalar."""
    return (a[0] * k, a[1] * k, a[2] * k)


def dot(a: Vec, b: Vec):
    """Dot product."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec, b: Vec) -> Vec:
    """Cross product ``a x b``."""
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def norm(a: Vec):
    """Euclidean norm."""
    return sqrt(dot(a, a))


def normalize(a: Vec) -> Vec:
    """Unit vector along ``a``."""
    return scale(a, 1.0 / norm(a))


def combine(*terms: tuple[object, Vec]) -> Vec:
    """Linear combination ``sum_k c_k v_k`` of vectors."""
    out = scale(terms[0][1], terms[0][0])
    for c, v in terms[1:]:
        out = add(out, scale(v, c))
    return out


# --- evaluation helpers ----------------------------------------------------------------------


def _stack(outputs: Sequence[object], batch_shape: tuple[int, ...], k: int):
    vals = np.stack([np.broadcast_to(value(o), batch_shape) for o in outputs], axis=-1)
    tans = np.zeros(batch_shape + (len(outputs), k))
    for i, o in enumerate(outputs):
        if isinstance(o, Dual):
            tans[..., i, :] = o.tan
    return vals, tans


def evaluate(fn: Callable[[list], Sequence[object]], x: np.ndarray) -> np.ndarray:
    """``fn`` on the last axis of ``x`` (a list of batched scalars), values only."""
    outputs = fn([x[..., i] for i in range(x.shape[-1])])
    return np.stack([np.broadcast_to(value(o), x.shape[:-1]) for o in outputs], axis=-1)


def jvp(fn, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Value ``fn(x)`` and the Jacobian-vector product ``(d fn / dx) v``, batched."""
    inputs = [Dual(x[..., i], v[..., i, None]) for i in range(x.shape[-1])]
    vals, tans = _stack(fn(inputs), x.shape[:-1], 1)
    return vals, tans[..., 0]


def jacobian(fn, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Value ``fn(x)`` and the full Jacobian ``d fn / dx`` of shape ``(..., m, n)``."""
    n = x.shape[-1]
    eye = np.eye(n)
    inputs = [Dual(x[..., i], np.broadcast_to(eye[i], x.shape[:-1] + (n,))) for i in range(n)]
    return _stack(fn(inputs), x.shape[:-1], n)
