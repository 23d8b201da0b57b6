"""The 4-robot tetrahedron cluster (Sec. IV.A, Fig. 4, Tables III-V, App. B).

Cluster variables, in the order of Table IV::

    X_B Y_B Z_B        point B, the centroid of robots 1-3 (B3-B5)
    Phi Theta Psi      cluster frame roll, pitch, yaw: Z_C normal to plane 1-2-3 (B10-B12),
                       X_C from B toward robot 1 (B6-B9)
    L12 L13 LB4        base sides from robot 1 and the distance B-4 (B13-B15)
    alpha beta xi      azimuth of robot 4 about Z_C (B16), the base angle at robot 1,
                       and the declination of robot 4 from Z_C (B17)
    psi1 .. psi4       robot headings relative to the cluster frame (B21)

The base triangle is side-angle-side: ``L12``, ``L13`` and ``beta`` at robot 1. Robots 1 -> 2 -> 3
run counter-clockwise seen from ``+Z_C`` (so ``Z_C`` is ``(p2 - p1) x (p3 - p1)`` normalised, as in
B10-B12); robot 2 lies on the ``+Y_C`` side. See ``docs/paper-notes.md``.
"""

from __future__ import annotations

import numpy as np

from . import _dual as d
from .base import ClusterKinematics
from .frames import euler_from_frame, frame_from_euler, relative_yaw, robot_space

_NAMES = (
    "X_B", "Y_B", "Z_B", "Phi_C", "Theta_C", "Psi_C",
    "L12", "L13", "LB4", "alpha", "beta", "xi",
    "psi_1", "psi_2", "psi_3", "psi_4",
)  # fmt: skip

#: Table V's nominal shape (lengths in m, angles in rad).
TABLE_V = {
    "L12": 30.0,
    "L13": 30.0,
    "LB4": 24.5,
    "alpha": np.deg2rad(10.0),
    "beta": np.deg2rad(60.0),
    "xi": np.deg2rad(20.0),
}


class Tetrahedron(ClusterKinematics):
    """Forward and inverse kinematics of the 4-robot tetrahedron (App. B)."""

    n_robots = 4
    names = _NAMES
    length_names = ("L12", "L13", "LB4")
    angle_names = ("Phi_C", "Theta_C", "Psi_C", "alpha", "beta", "xi",
                   "psi_1", "psi_2", "psi_3", "psi_4")  # fmt: skip
    nominal_shape = TABLE_V
    shape_rules = (
        ("beta", "sin", "makes robots 1-3 collinear (degenerate formation); beta must lie in "
         "(0, pi)"),
        ("xi", "|cos|", "puts robot 4 in the plane of robots 1-3: a flat tetrahedron, where "
         "eq 9's matrix is singular"),
        ("xi", "|sin|", "puts robot 4 on Z_C, where its azimuth alpha (B16) is undefined "
         "(kinematic singularity)"),
    )  # fmt: skip

    def _forward(self, r: list) -> list:
        p = [(r[4 * i], r[4 * i + 1], r[4 * i + 2]) for i in range(4)]
        yaw = [r[4 * i + 3] for i in range(4)]
        b = d.scale(d.add(d.add(p[0], p[1]), p[2]), 1.0 / 3.0)  # B3-B5
        e12, e13 = d.sub(p[1], p[0]), d.sub(p[2], p[0])
        normal = d.cross(e12, e13)  # (a1, a2, a3) of B10-B12
        z_axis = d.normalize(normal)
        x_axis = d.normalize(d.sub(p[0], b))
        y_axis = d.cross(z_axis, x_axis)
        phi, theta, psi = euler_from_frame(x_axis, y_axis, z_axis)
        beta = d.atan2(d.norm(normal), d.dot(e12, e13))
        r4 = d.sub(p[3], b)
        lx, ly, lz = d.dot(r4, x_axis), d.dot(r4, y_axis), d.dot(r4, z_axis)  # B18
        alpha = d.atan2(ly, lx)  # B16
        xi = d.atan2(d.sqrt(lx * lx + ly * ly), lz)  # B17
        rel = [relative_yaw(yaw[i], x_axis, y_axis) for i in range(4)]  # B21
        return [b[0], b[1], b[2], phi, theta, psi,
                d.norm(e12), d.norm(e13), d.norm(r4), alpha, beta, xi, *rel]  # fmt: skip

    def _inverse(self, c: list) -> list:
        bx, by, bz, phi, theta, psi, l12, l13, lb4, alpha, beta, xi = c[:12]
        x_axis, y_axis, z_axis = frame_from_euler(phi, theta, psi)
        # Base triangle in its own plane: robot 1 at the origin, robot 2 on the first axis.
        cb, sb = d.cos(beta), d.sin(beta)
        gx, gy = (l12 + l13 * cb) / 3.0, (l13 * sb) / 3.0  # centroid
        rg = d.sqrt(gx * gx + gy * gy)
        ux, uy = -gx / rg, -gy / rg  # unit vector centroid -> robot 1, i.e. X_C
        local = [(0.0 - gx, 0.0 - gy), (l12 - gx, 0.0 - gy), (l13 * cb - gx, l13 * sb - gy)]
        origin = (bx, by, bz)
        p = []
        for qx, qy in local:
            cx = qx * ux + qy * uy
            cy = -qx * uy + qy * ux
            p.append(d.add(origin, d.combine((cx, x_axis), (cy, y_axis))))
        sx = d.sin(xi)
        p.append(d.add(origin, d.combine(
            (lb4 * sx * d.cos(alpha), x_axis), (lb4 * sx * d.sin(alpha), y_axis),
            (lb4 * d.cos(xi), z_axis),
        )))  # fmt: skip
        return robot_space(p, c[12:16], x_axis, y_axis, z_axis)
