"""The cluster's gradient estimate (eqs 9-10), batched.

Eq 9 fits the affine field ``s = g . p + c`` through four robots' synchronised readings. We solve it
as a least-squares plane fit over centred positions, which for four robots in a non-degenerate
tetrahedron is exactly eq 9 (the fit is then interpolating) and for more robots (the 9-robot prism)
is the least-squares plane fit. The 3 x 3 normal equations are solved in closed form.
"""

from __future__ import annotations

import math

import numpy as np

from ._validation import all_finite, as_array
from ._vec import cross, cross_of

# Below this normalised determinant the positions are treated as coplanar.
_SINGULAR_TOL = 1e-9


def estimate_gradient(pos: np.ndarray, readings: np.ndarray) -> np.ndarray:
    """Gradient estimate ``g_grad`` (eq 10) from positions (..., n, 3) and readings (..., n).

    Raises:
        ValueError: if shapes disagree, an entry is non-finite, fewer than four robots are given,
            the robots are (nearly) coplanar, where eq 9's matrix is singular, or the fit
            overflows (readings near 1e308, whose sum is infinite).
    """
    pos = as_array("pos", pos)
    readings = as_array("readings", readings)
    if pos.ndim < 2 or pos.shape[-1] != 3 or readings.shape != pos.shape[:-1]:
        raise ValueError(
            f"pos must be (..., n, 3) and readings (..., n); got {pos.shape} and {readings.shape}"
        )
    if pos.shape[-2] < 4:
        raise ValueError(f"a 3D gradient needs at least 4 robots, got {pos.shape[-2]}")
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is the error below
        g = gradient_unchecked(pos, readings)
    if not all_finite(g):
        raise ValueError(
            "eq 9's fit overflowed: readings or positions too large for floats "
            f"(largest reading {float(np.max(np.abs(readings)))!r})"
        )
    return g


def centred(pos: np.ndarray, readings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions (..., n, 3) and readings (..., n) less their means over the robots (eq 9's fit).

    Means as sums over n (what np.mean computes, without its wrapper's cost at small batches).
    """
    n = pos.shape[-2]
    a = pos - np.add.reduce(pos, axis=-2, keepdims=True) / n
    y = readings - np.add.reduce(readings, axis=-1, keepdims=True) / n
    return a, y


def gradient_unchecked(pos: np.ndarray, readings: np.ndarray) -> np.ndarray:
    """:func:`estimate_gradient` without the shape and finiteness checks (the hot path)."""
    a, y = centred(pos, readings)
    if pos.ndim == 3 and pos.shape[0] == 1:
        return _one_cluster(a[0].tolist(), y[0].tolist())
    (c0, c1, c2), det, scale = _cofactors(a)
    if not (np.abs(det) > _SINGULAR_TOL * scale).all():
        with np.errstate(divide="ignore", invalid="ignore"):  # robots at one point: 0 / 0
            _degenerate(float(np.min(np.abs(det) / scale)))
    rhs = np.einsum("...ni,...n->...i", a, y)
    g = c0 * rhs[..., :1] + c1 * rhs[..., 1:2] + c2 * rhs[..., 2:3]
    return g / det[..., None]


def _cofactors(a: np.ndarray) -> tuple[tuple[np.ndarray, ...], np.ndarray, np.ndarray]:
    """Eq 9's normal matrix ``a^T a`` of centred positions ``a``: cofactor rows, determinant.

    Also the cube of its trace's mean, which the determinant is judged against.
    """
    m = np.einsum("...ni,...nj->...ij", a, a)
    r0, r1, r2 = m[..., 0, :], m[..., 1, :], m[..., 2, :]
    c0, c1, c2 = cross(r1, r2), cross(r2, r0), cross(r0, r1)
    # r0 . c0 as NumPy's einsum summed it here (x86-64 without AVX-512: its SIMD kernel adds
    # the first and the third product, then the second), written out so that one cluster's
    # floats (_one_cluster) take the same order on any CPU, and trajectories keep their bits.
    p = r0 * c0
    det = (p[..., 0] + p[..., 2]) + p[..., 1]
    scale = ((m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]) / 3.0) ** 3  # the trace, in order
    return (c0, c1, c2), det, scale


def coplanar(pos: np.ndarray) -> np.ndarray:
    """Which clusters ``(..., n, 3)`` have (nearly) coplanar robots, where eq 9 is undefined.

    Where :func:`gradient_unchecked` raises for a batch: the same determinant, the same bound.
    """
    n = pos.shape[-2]
    _, det, scale = _cofactors(pos - np.add.reduce(pos, axis=-2, keepdims=True) / n)
    return ~(np.abs(det) > _SINGULAR_TOL * scale)  # robots at one point: 0 > 0, coplanar


def _degenerate(ratio: float) -> None:
    raise ValueError(
        "degenerate formation: the robots are (nearly) coplanar, so eq 9's matrix is singular "
        f"(normalised determinant {ratio!r})"
    )


def plane_fit(a, y) -> tuple[float, float, float, float, float]:
    """Eq 9's plane fit of one cluster from centred positions and readings, before the division.

    ``a`` is ``n`` rows of 3 (a list of lists, or an ``(n, 3)`` array) and ``y`` ``n`` values.
    Returns ``(g0 det, g1 det, g2 det, det, scale)``: the gradient times the determinant of
    ``a^T a``, the determinant, and the cube of the mean of its trace, against which the caller
    judges the determinant singular before it divides. The operations of :func:`gradient_unchecked`
    on arrays, in their order, so the same bits (``tests/test_gradient.py``): einsum sums the
    products of ``a^T a`` and ``a^T y`` over the robots one by one from zero, the cross products
    are ``_vec.cross_of``, which ``_vec.cross`` runs for one pair, and the determinant is summed
    as written there. Written on indices, so that the numba backend compiles this source for its
    batches (:mod:`an_envs.gradient_kernel`) while one cluster runs it on Python floats.
    """
    m00 = m01 = m02 = m11 = m12 = m22 = r0 = r1 = r2 = 0.0
    for k in range(len(y)):
        x0, x1, x2, yk = a[k][0], a[k][1], a[k][2], y[k]
        m00 += x0 * x0
        m01 += x0 * x1
        m02 += x0 * x2
        m11 += x1 * x1
        m12 += x1 * x2
        m22 += x2 * x2
        r0 += x0 * yk
        r1 += x1 * yk
        r2 += x2 * yk
    # m is symmetric bit for bit (IEEE products commute), so its rows are these.
    row0, row1, row2 = (m00, m01, m02), (m01, m11, m12), (m02, m12, m22)
    c0, c1, c2 = cross_of(row1, row2), cross_of(row2, row0), cross_of(row0, row1)
    det = (m00 * c0[0] + m02 * c0[2]) + m01 * c0[1]
    scale = ((m00 + m11 + m22) / 3.0) ** 3
    return (
        c0[0] * r0 + c1[0] * r1 + c2[0] * r2,
        c0[1] * r0 + c1[1] * r1 + c2[1] * r2,
        c0[2] * r0 + c1[2] * r1 + c2[2] * r2,
        det,
        scale,
    )


def _one_cluster(a: list, y: list) -> np.ndarray:
    """The rest of :func:`gradient_unchecked` for one cluster, on Python floats: ``(1, 3)``.

    ``a`` are the centred positions and ``y`` the centred readings. At a sample of a single env
    its twenty-odd ufunc and einsum calls on 3-vectors cost more than their arithmetic
    (:func:`plane_fit`, with the same bits).
    """
    g0, g1, g2, det, scale = plane_fit(a, y)
    if not abs(det) > _SINGULAR_TOL * scale:
        _degenerate(abs(det) / scale if scale else math.nan)  # robots at one point: 0 / 0
    return np.array([[g0 / det, g1 / det, g2 / det]])
