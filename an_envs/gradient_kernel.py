"""The numba backend's eq 9 gradient for a batch, compiled from :func:`~an_envs.gradient.plane_fit`.

At a sample the refresh fits eq 9's plane through each sampled cluster's readings. With NumPy that
is a score of array operations (einsum, cross products, the determinant), whose per-call cost is
most of their cost at the tenth of a batch that samples on each step out of phase. The numba
backend compiles :func:`~an_envs.gradient.plane_fit` and the ``_vec.cross_of`` it calls from their
source text, so eq 9 keeps one definition; only the loop over clusters is written here. The
centring stays NumPy's (:func:`~an_envs.gradient.centred`), so the sums are the same and so are
the bits.
"""

from __future__ import annotations

import functools
import inspect

import numpy as np

from . import _vec, gradient
from .cluster import _numba

_LOOP = """
@njit(cache=True)
def fit_rows(a, y, tol, out):
    # Each cluster's gradient into out; the first singular cluster's index, or -1.
    for b in range(a.shape[0]):
        g0, g1, g2, det, scale = plane_fit(a[b], y[b])
        if not abs(det) > tol * scale:
            return b
        out[b, 0], out[b, 1], out[b, 2] = g0 / det, g1 / det, g2 / det
    return -1
"""


@functools.cache
def _compiled():
    _numba.require()
    shared = "".join(
        "\n\n@njit(cache=True)\n" + inspect.getsource(fn)
        for fn in (_vec.cross_of, gradient.plane_fit)
    )
    text = "from numba import njit\n" + shared + _LOOP
    return _numba.load_module(text, "gradient").fit_rows


def gradient_rows(pos: np.ndarray, readings: np.ndarray) -> np.ndarray:
    """:func:`~an_envs.gradient.gradient_unchecked` of a batch ``(B, n, 3)``, ``(B, n)``, compiled.

    Raises:
        ValueError: NumPy's, naming the batch's smallest normalised determinant, if a cluster's
            robots are (nearly) coplanar.
    """
    a, y = gradient.centred(pos, readings)  # new arrays, C-contiguous: one compiled signature
    out = np.empty(pos.shape[:-2] + (3,))
    if _compiled()(a, y, gradient._SINGULAR_TOL, out) >= 0:
        # NumPy's path names the batch's smallest ratio as it raises; should its test of the
        # determinant differ in the last bit and pass, its values are the answer.
        return gradient.gradient_unchecked(pos, readings)
    return out
