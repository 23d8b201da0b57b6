"""Norms and cross products of 3-vectors along the last axis, for the per-step hot paths.

``np.linalg.norm`` and ``np.cross`` are general (any axis, any dimension, complex input), and on the
small batches of a step their argument handling costs more than their arithmetic (about 5 and 15
us). These do the same operations in the same order, so their results are bit for bit the same.
"""

from __future__ import annotations

import numpy as np


def norm(v: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis (``np.linalg.norm(v, axis=-1)`` for real ``v``)."""
    v = np.asarray(v)
    return np.sqrt(np.add.reduce(v * v, axis=-1))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` for 3-vectors on the last axis, with broadcasting."""
    a, b = np.asarray(a), np.asarray(b)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack(np.broadcast_arrays(a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0),
                    axis=-1)  # fmt: skip
