"""The paper's adaptive-navigation primitives as batched functions of sensed quantities.

Each returns a *unit* direction (or normalised rates); the env scales actions by its speeds, so
``S`` of eqs 11, 13, 16 and 25 and ``R`` of eq 26 are the env's ``speed`` and ``rot_speed``.
"""

from __future__ import annotations

import math

import numpy as np

from an_envs._vec import columns, cross, dot, norm
from an_envs.cluster.frames import frame_from_euler
from an_envs.gradient import estimate_gradient  # noqa: F401  (eq 9, re-exported)


def unit(v: np.ndarray) -> np.ndarray:
    """``v / |v|`` along the last axis, 0 where ``v`` is 0."""
    v = np.asarray(v)
    if v.shape == (1, 3) and v.dtype == np.float64:
        # One cluster's direction: the same norm and divisions in Python floats, without the
        # five ufunc calls that cost more than their arithmetic on one 3-vector.
        x, y, z = v[0].tolist()
        n = math.sqrt(x * x + y * y + z * z)
        return np.array([[x / n, y / n, z / n]]) if n > 0 else np.zeros((1, 3))
    n = norm(v)[..., None]
    return np.where(n > 0, v / np.where(n > 0, n, 1.0), 0.0)


def extrema_direction(gradient: np.ndarray, d_extrema: float = 1.0) -> np.ndarray:
    """Eq 11: ``d_extrema g / |g|`` (+1 climbs to a maximum, -1 descends to a minimum)."""
    return d_extrema * unit(gradient)


def isosurface_direction(gradient, s_cluster, s_des, n_hat, d_orbit=1.0, K_surf=30.0) -> np.ndarray:
    """Eqs 12-13: orbit ``n_hat`` within the surface, corrected toward ``s_des`` along ``g``."""
    tangent = unit(cross(gradient, n_hat))
    v = d_orbit * tangent + K_surf * (s_des - s_cluster)[..., None] * gradient
    return unit(v)


def mapping_direction(gradient, s_cluster, s_des, n_hat, n_des, p_b, d_orbit=1.0, K_surf=30.0,
                      K_n=0.05) -> np.ndarray:  # fmt: skip
    """Eqs 14-16: isosurface navigation plus ``K_n (n_des - P_B_proj) n_hat`` (eq 15)."""
    n = np.asarray(n_hat, float)
    tangent = unit(cross(gradient, n))
    proj = dot(p_b, n)
    v = (d_orbit * tangent + K_surf * (s_des - s_cluster)[..., None] * gradient
         + K_n * (n_des - proj)[..., None] * n)  # fmt: skip
    return unit(v)


def position_hold(hold: np.ndarray, position: np.ndarray, gain: float, speed: float) -> np.ndarray:
    """``gain (hold - position) / S``: the velocity, in units of ``S``, that holds ``hold``.

    The end of a mission (Sec. VI.D's "hold its position", and our reading of the end of Fig.
    15's): eq 8 velocity-controls the cluster point, so a zero command alone lets the wind carry
    the cluster off. ``gain`` is in 1/s.
    """
    return gain * (hold - position) / speed


def _ring(s: np.ndarray) -> tuple[list, bool]:
    """Robots 2-9's readings: Python floats for one cluster ``(1, 9)``, else column views.

    The plume primitives below are each one expression, which runs on either: at one cluster the
    floats give the arrays' bits without a ufunc call per operation.
    """
    if s.shape[0] == 1 and s.ndim == 2 and s.dtype == np.float64:
        return s[0, 1:9].tolist(), True
    return [s[..., i] for i in range(1, 9)], False


def _sign(x):
    """``np.sign``, a float for a float (0.0 at either zero, NaN at NaN, as ``np.sign``)."""
    if isinstance(x, float):
        return x if x != x else float((x > 0.0) - (x < 0.0))
    return np.sign(x)


def plume_differentials(s: np.ndarray) -> np.ndarray:
    """Eq 29's differentials in the cluster frame: front-back, +Y minus -Y, +Z minus -Z."""
    (s2, s3, s4, s5, s6, s7, s8, s9), one = _ring(s)
    parts = ((s3 + s5) / 2 - (s2 + s4) / 2, (s2 + s3) / 2 - (s4 + s5) / 2,
             (s8 + s9) / 2 - (s6 + s7) / 2)  # fmt: skip
    return np.array([parts]) if one else columns(s2.shape, *parts)


def plume_translation(s: np.ndarray, ascend: np.ndarray) -> np.ndarray:
    """Eq 23's ``D_tran`` (cluster frame), with the x component negated where ``ascend``.

    ``ascend`` marks States 1 and 3 (locate, reacquire), which climb along ``X_C``.
    """
    (s2, s3, s4, s5, s6, s7, s8, s9), one = _ring(s)
    parts = [_sign((s2 - s3) + (s4 - s5)), _sign((s2 - s4) + (s3 - s5)),
             _sign((s8 - s6) + (s9 - s7))]  # fmt: skip
    if one:
        if np.reshape(ascend, -1)[0]:  # (1,) from a policy, or one bool
            parts[0] = -parts[0]
        return np.array([parts])
    d = columns(s2.shape, *parts)
    d[..., 0] = np.where(ascend, -d[..., 0], d[..., 0])
    return d


ROTATION_LAWS = ("paper", "normalised")


def _relative(a, b):
    """``(a - b) / (a + b)``, 0 where both read nothing; on numbers or arrays."""
    total = a + b
    if isinstance(total, float):
        return (a - b) / total if total > 0 else 0.0
    return np.where(total > 0, (a - b) / np.where(total > 0, total, 1.0), 0.0)


def plume_rotation(s: np.ndarray, law: str = "paper") -> np.ndarray:
    """Eq 24's ``D_rot`` (roll, pitch, yaw), normalised as in eq 26.

    ``law="paper"`` compares the front plane's cross-plume difference with the back plane's, as
    eq 24 prints. Along a plume whose strength falls outward, the front differences are smaller
    for the same offset, so an off-centre cluster turns further off (docs/paper-notes.md).
    ``law="normalised"`` compares each difference relative to its pair's sum, which cancels the
    fall in strength along the plume.
    """
    (s2, s3, s4, s5, s6, s7, s8, s9), one = _ring(s)
    if law == "paper":
        pitch, yaw = (s7 - s9) - (s6 - s8), (s3 - s5) - (s2 - s4)
    elif law == "normalised":
        pitch = _relative(s7, s9) - _relative(s6, s8)
        yaw = _relative(s3, s5) - _relative(s2, s4)
    else:
        raise ValueError(f"rotation law must be one of {ROTATION_LAWS}, got {law!r}")
    parts = (0.0, _sign(pitch), _sign(yaw))
    return unit(np.array([parts]) if one else columns(s2.shape, *parts))


def cluster_axes(attitude: np.ndarray) -> np.ndarray:
    """The cluster axes ``(X_C, Y_C, Z_C)`` in the global frame as rows, ``(..., 3, 3)`` (B20)."""
    if attitude.shape == (1, 3) and attitude.dtype == np.float64:
        # One cluster: B20 on NumPy scalars, the same sines, cosines and IEEE products as the
        # arrays, without twenty array operations and nine element writes.
        return np.array(frame_from_euler(*attitude[0].tolist()))[None]
    frame = frame_from_euler(attitude[..., 0], attitude[..., 1], attitude[..., 2])
    axes = np.empty(attitude.shape[:-1] + (3, 3))
    for i, axis in enumerate(frame):
        for j, component in enumerate(axis):
            axes[..., i, j] = component
    return axes


def to_global(
    v_cluster: np.ndarray, attitude: np.ndarray, axes: np.ndarray | None = None
) -> np.ndarray:
    """A cluster-frame vector (..., 3) in the global frame, for attitude (phi, theta, psi).

    ``axes`` (:func:`cluster_axes` of ``attitude``) may be given when several vectors share it.
    """
    axes = cluster_axes(attitude) if axes is None else axes
    if v_cluster.shape == (1, 3) and axes.shape == (1, 3, 3) and v_cluster.dtype == np.float64:
        # One cluster: einsum's own sum, 0 + v0 a0j + v1 a1j + v2 a2j, in Python floats (the
        # leading 0 is einsum's accumulator: it turns a sum of -0.0 into 0.0).
        (v0, v1, v2), (a0, a1, a2) = v_cluster[0].tolist(), axes[0].tolist()
        return np.array([[0.0 + v0 * a0[j] + v1 * a1[j] + v2 * a2[j] for j in range(3)]])
    return np.einsum("...i,...ij->...j", v_cluster, axes)
