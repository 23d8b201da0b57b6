"""Norms, dot and cross products, means and stacking on the last axis, for the per-step hot paths.

``np.linalg.norm``, ``np.cross`` and ``np.mean`` are general (any axis, any dimension, complex
input), and on the small batches of a step their argument handling costs more than their
arithmetic (about 5 and 15 us for the first two; ``np.mean``'s wrapper doubles the cost of its sum
and division on one cluster). These do the same operations in the same order, so their results
are bit for bit the same.
"""

from __future__ import annotations

import math

import numpy as np


def length_of(x: float, y: float, z: float) -> float:
    """One 3-vector's length on Python floats, with :func:`norm`'s bits.

    The same squares summed in the same order, and IEEE's correctly rounded square root.
    """
    return math.sqrt(x * x + y * y + z * z)


def dot_of(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    """``a . b`` of two 3-vectors on Python floats, with :func:`dot`'s bits.

    The three products summed left to right, as ``np.add.reduce`` sums a row of three.
    """
    (a0, a1, a2), (b0, b1, b2) = a, b
    return a0 * b0 + a1 * b1 + a2 * b2


def cross_of(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, ...]:
    """``a x b`` of two 3-vectors on Python floats, with :func:`cross`'s bits.

    The same IEEE products and differences as on arrays.
    """
    (a0, a1, a2), (b0, b1, b2) = a, b
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


def norm(v: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis (``np.linalg.norm(v, axis=-1)`` for real ``v``)."""
    v = np.asarray(v)
    if v.shape == (1, 3) and v.dtype == np.float64:
        # One 3-vector (a single cluster's): on floats, without three ufunc calls.
        return np.array([length_of(*v[0].tolist())])
    return np.sqrt(np.add.reduce(v * v, axis=-1))


def distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``norm(a - b)``: the distances between 3-vectors ``a`` (..., 3) and ``b``, broadcast.

    One pair (a single cluster's point and a source) on Python floats: the same differences,
    squares and root as :func:`norm` of the difference, without the subtraction's ufunc call.
    """
    a, b = np.asarray(a), np.asarray(b)
    if a.shape == (1, 3) and b.shape in ((3,), (1, 3)) and a.dtype == b.dtype == np.float64:
        (x, y, z), (u, v, w) = a[0].tolist(), b.reshape(3).tolist()
        return np.array([length_of(x - u, y - v, z - w)])
    return norm(a - b)


def mean(v: np.ndarray) -> np.ndarray:
    """Mean over the last axis: ``np.mean(v, axis=-1)``'s sum and division, without its wrapper."""
    return np.add.reduce(v, axis=-1) / v.shape[-1]


def dot(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """``v @ axis``: the projections of 3-vectors ``v`` (..., 3) on one ``axis`` (3,).

    The three products summed left to right for every row, as ``v @ axis`` does for one row. A
    matmul of several rows goes through BLAS, whose kernels give some rows other bits than the
    same row alone: with ``@``, a cluster in a batch of four could be judged on another slice
    coordinate (eq 15) than alone.
    """
    v, axis = np.asarray(v), np.asarray(axis)
    if v.shape == (1, 3) and v.dtype == axis.dtype == np.float64:
        return np.array([dot_of(v[0].tolist(), axis.tolist())])
    return np.add.reduce(v * axis, axis=-1)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` for 3-vectors on the last axis, with broadcasting."""
    a, b = np.asarray(a), np.asarray(b)
    if (a.size == 3 and b.size == 3 and a.dtype == b.dtype == np.float64
            and a.shape[-1] == b.shape[-1] == 3):  # fmt: skip
        # One pair (a single cluster's, or one against a fixed axis such as n_hat): in Python
        # floats, a tenth of the ufuncs' call overhead, and the same IEEE products and
        # differences. Two shapes of size 3 broadcast to the one with more axes.
        shape = a.shape if a.ndim >= b.ndim else b.shape
        return np.array(cross_of(a.reshape(3).tolist(), b.reshape(3).tolist())).reshape(shape)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    c0, c1, c2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    return columns(np.broadcast_shapes(c0.shape, c1.shape, c2.shape), c0, c1, c2)


def columns(shape: tuple[int, ...], *parts) -> np.ndarray:
    """``parts`` (arrays or numbers, each broadcast to ``shape``) stacked on a new last axis.

    ``np.stack(np.broadcast_arrays(*parts), axis=-1)``, filled in place: a quarter of its cost on
    the small batches of a step.
    """
    out = np.empty(tuple(shape) + (len(parts),))
    for i, part in enumerate(parts):
        out[..., i] = part
    return out
