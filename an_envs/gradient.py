"""The cluster's gradient estimate (eqs 9-10), batched.

Eq 9 fits the affine field ``s = g . p + c`` through four robots' synchronised readings. We solve it
as a least-squares plane fit over centred positions, which for four robots in a non-degenerate
tetrahedron is exactly eq 9 (the fit is then interpolating) and for more robots (the 9-robot prism)
is the least-squares plane fit. The 3 x 3 normal equations are solved in closed form.
"""

from __future__ import annotations

import numpy as np

from ._validation import as_array
from ._vec import cross

# Below this normalised determinant the positions are treated as coplanar.
_SINGULAR_TOL = 1e-9


def estimate_gradient(pos: np.ndarray, readings: np.ndarray) -> np.ndarray:
    """Gradient estimate ``g_grad`` (eq 10) from positions (..., n, 3) and readings (..., n).

    Raises:
        ValueError: if shapes disagree, an entry is non-finite, fewer than four robots are given,
            or the robots are (nearly) coplanar, where eq 9's matrix is singular.
    """
    pos = as_array("pos", pos)
    readings = as_array("readings", readings)
    if pos.ndim < 2 or pos.shape[-1] != 3 or readings.shape != pos.shape[:-1]:
        raise ValueError(
            f"pos must be (..., n, 3) and readings (..., n); got {pos.shape} and {readings.shape}"
        )
    if pos.shape[-2] < 4:
        raise ValueError(f"a 3D gradient needs at least 4 robots, got {pos.shape[-2]}")
    return gradient_unchecked(pos, readings)


def gradient_unchecked(pos: np.ndarray, readings: np.ndarray) -> np.ndarray:
    """:func:`estimate_gradient` without the shape and finiteness checks (the hot path)."""
    n = pos.shape[-2]
    # Means as sums over n (what np.mean computes, without its wrapper's cost at small batches).
    a = pos - np.add.reduce(pos, axis=-2, keepdims=True) / n
    y = readings - np.add.reduce(readings, axis=-1, keepdims=True) / n
    m = np.einsum("...ni,...nj->...ij", a, a)
    rhs = np.einsum("...ni,...n->...i", a, y)
    r0, r1, r2 = m[..., 0, :], m[..., 1, :], m[..., 2, :]
    c0, c1, c2 = cross(r1, r2), cross(r2, r0), cross(r0, r1)
    det = np.einsum("...i,...i->...", r0, c0)
    scale = ((m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]) / 3.0) ** 3  # the trace, in order
    if not (np.abs(det) > _SINGULAR_TOL * scale).all():
        raise ValueError(
            "degenerate formation: the robots are (nearly) coplanar, so eq 9's matrix is "
            f"singular (normalised determinant {float(np.min(np.abs(det) / scale))!r})"
        )
    g = c0 * rhs[..., :1] + c1 * rhs[..., 1:2] + c2 * rhs[..., 2:3]
    return g / det[..., None]
