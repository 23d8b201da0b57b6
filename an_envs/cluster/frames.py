"""Cluster-frame attitude and relative yaw, shared by both cluster definitions.

Both the 4-robot (App. B) and the 9-robot (App. C) clusters describe their frame by roll, pitch
and yaw with the rotation of eq B20, ``G_C R = Rz(Psi) Ry(Theta) Rx(Phi)`` (its transpose is the
matrix printed in B20), and each robot's heading relative to the cluster frame by eq B21. The
functions here work on plain arrays and on :class:`~an_envs.cluster._dual.Dual` numbers alike.
"""

from __future__ import annotations

from . import _dual as d


def frame_from_euler(phi, theta, psi):
    """Cluster axes ``(X_C, Y_C, Z_C)`` in the global frame, the columns of ``Rz Ry Rx`` (B20)."""
    cf, sf = d.cos(phi), d.sin(phi)
    ct, st = d.cos(theta), d.sin(theta)
    cp, sp = d.cos(psi), d.sin(psi)
    x_axis = (cp * ct, sp * ct, -st)
    y_axis = (cp * st * sf - sp * cf, sp * st * sf + cp * cf, ct * sf)
    z_axis = (cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf)
    return x_axis, y_axis, z_axis


def euler_from_frame(x_axis, y_axis, z_axis):
    """Roll, pitch, yaw ``(Phi_C, Theta_C, Psi_C)`` of an orthonormal frame (inverse of B20).

    Pitch is taken as ``atan2(-X_z, |X_xy|)`` rather than ``asin(-X_z)``: the same angle, but with a
    finite derivative everywhere except the gimbal-lock poles.
    """
    theta = d.atan2(-x_axis[2], d.sqrt(x_axis[0] * x_axis[0] + x_axis[1] * x_axis[1]))
    psi = d.atan2(x_axis[1], x_axis[0])
    phi = d.atan2(y_axis[2], z_axis[2])
    return phi, theta, psi


def relative_yaw(yaw, x_axis, y_axis):
    """Robot heading relative to the cluster frame, eq B21.

    ``C_Psi_n = atan2(Y_C . h_n, X_C . h_n)`` with ``h_n = (cos psi_n, sin psi_n, 0)`` the robot's
    heading axis (the robots' own roll and pitch are zero in the 4-DOF model of eq 1).
    """
    c, s = d.cos(yaw), d.sin(yaw)
    return d.atan2(y_axis[0] * c + y_axis[1] * s, x_axis[0] * c + x_axis[1] * s)


def yaw_from_relative(rel_yaw, x_axis, y_axis, z_axis):
    """Global heading whose B21 relative yaw is ``rel_yaw`` (inverse of :func:`relative_yaw`).

    The wanted direction in the cluster's X-Y plane is ``u = cos(r) X_C + sin(r) Y_C``; the
    horizontal heading that projects onto it is ``h = u - (u_z / Z_Cz) Z_C``.
    """
    u = d.combine((d.cos(rel_yaw), x_axis), (d.sin(rel_yaw), y_axis))
    k = u[2] / z_axis[2]
    return d.atan2(u[1] - k * z_axis[1], u[0] - k * z_axis[0])


def robot_space(positions, rel_yaws, x_axis, y_axis, z_axis) -> list:
    """``R`` of eq 5 as a flat list: ``(x, y, z, psi)`` per robot from positions and B21 yaws."""
    out = []
    for p, rel in zip(positions, rel_yaws):
        out.extend(p)
        out.append(yaw_from_relative(rel, x_axis, y_axis, z_axis))
    return out
