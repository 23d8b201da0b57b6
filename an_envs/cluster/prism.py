"""The 9-robot four-sided prism cluster (Sec. VI.A, Fig. 22, Tables VIII-X, XII, App. C).

Appendix C is partly garbled in the paper's text; this is the one consistent definition we derived
from its legible parts (C3-C37) and eq 23's signs. ``docs/paper-notes.md`` gives the derivation.

* Robot 1 is the cluster origin (C3). Four two-link chains leave it: 1-2-3, 1-4-5, 1-6-7, 1-8-9.
* Orientation from robots 1, 2, 8 (C4-C10): ``Y_C`` points from robot 1 to robot 2,
  ``X_C = (p2 - p1) x (p8 - p1)`` normalised, ``Z_C = X_C x Y_C``; roll, pitch and yaw of B20.
  (C4 is exactly the heading of that ``X_C``; C5-C6 divide by ``L_C2 L_C8`` where ``|a x b|`` is
  meant, which agrees at the nominal ``zeta = 90 deg``.)
* ``zeta`` is the angle from ``Y_C`` to ``L_C8``, in the ``Y_C Z_C`` plane.
* "XY" links (robots 3, 4, 5) have a nominal direction ``e0`` (``+X_C`` for 3 and 5, ``-Y_C`` for
  4); ``beta`` turns the link about ``Z_C`` (parallel to the ``X_C Y_C`` plane) and ``alpha`` tips
  it out of that plane: ``alpha = -asin(d . Z_C)`` (C20, C22),
  ``beta = atan2(d . (Z_C x e0), d . e0)`` (C24-C28, C34-C35).
* "XZ" links (robots 6, 7, 9) have ``e0 = -Z_C`` for 6 and ``+X_C`` for 7 and 9; ``beta`` turns
  them about ``Y_C`` and ``alpha = +asin(d . Y_C)`` (C21, C23),
  ``beta = atan2(d . (Y_C x e0), d . e0)`` (C29-C33, C36-C37).

Nominal shape (Table X): the back plane ``x_C = 0`` holds robot 1 with 2 and 4 at ``+-Y_C`` and 8
and 6 at ``+-Z_C``; the front plane ``x_C = L`` holds 3, 5, 7, 9 one link ahead along ``+X_C``.
That is the side eq 23 implies: ``D_tran,x = sign((s2 - s3) + (s4 - s5))`` moves toward the front
when the back reads higher, i.e. away from the source.
"""

from __future__ import annotations

import numpy as np

from . import _dual as d
from .base import ClusterKinematics
from .frames import euler_from_frame, frame_from_euler, relative_yaw, robot_space

_NAMES = (
    "X_C", "Y_C", "Z_C", "Phi_C", "Theta_C", "Psi_C",
    "L_C2", "L_23", "L_C4", "L_45", "L_C6", "L_67", "L_C8", "L_89",
    "zeta",
    "alpha_3", "alpha_4", "alpha_5", "alpha_6", "alpha_7", "alpha_9",
    "beta_3", "beta_4", "beta_5", "beta_6", "beta_7", "beta_9",
    "psi_1", "psi_2", "psi_3", "psi_4", "psi_5", "psi_6", "psi_7", "psi_8", "psi_9",
)  # fmt: skip

# Axis codes: index into (X_C, Y_C, Z_C) and a sign.
_X, _Y, _Z = (0, 1.0), (1, 1.0), (2, 1.0)
_MY, _MZ = (1, -1.0), (2, -1.0)

#: The six angled links: (robot, parent, length name, plane normal, e0, normal x e0, alpha sign).
#: robot/parent are 1-based. ``p = N x e0`` is the in-plane direction beta turns e0 toward.
_LINKS = (
    (3, 2, "L_23", _Z, _X, _Y, -1.0),
    (4, 1, "L_C4", _Z, _MY, _X, -1.0),
    (5, 4, "L_45", _Z, _X, _Y, -1.0),
    (6, 1, "L_C6", _Y, _MZ, (0, -1.0), 1.0),
    (7, 6, "L_67", _Y, _X, _MZ, 1.0),
    (9, 8, "L_89", _Y, _X, _MZ, 1.0),
)


def _shape_table(link: float) -> dict[str, float]:
    shape = {name: link for name in _NAMES[6:14]}
    shape["zeta"] = np.pi / 2.0
    shape.update({name: 0.0 for name in _NAMES[15:27]})
    return shape


#: Table X's nominal shape (35 m links, zeta = 90 deg, all alpha and beta 0).
TABLE_X = _shape_table(35.0)
#: Table XII's nominal shape (25 m links).
TABLE_XII = _shape_table(25.0)


def _axis(frame, code):
    i, sign = code
    return frame[i] if sign > 0 else d.scale(frame[i], -1.0)


class Prism(ClusterKinematics):
    """Forward and inverse kinematics of the 9-robot prism (App. C, as re-derived)."""

    n_robots = 9
    names = _NAMES
    length_names = _NAMES[6:14]
    angle_names = ("Phi_C", "Theta_C", "Psi_C", *_NAMES[14:27], *_NAMES[27:36])
    nominal_shape = TABLE_X
    shape_rules = (
        ("zeta", "sin", "makes robots 1, 2 and 8 collinear, leaving X_C undefined; zeta must lie "
         "in (0, pi)"),
        *((key, "|cos|", f"stands its link on the plane normal, where beta_{key[6:]} is "
           "undefined") for key in _NAMES[15:21]),
    )  # fmt: skip

    def _forward(self, r: list) -> list:
        p = [(r[4 * i], r[4 * i + 1], r[4 * i + 2]) for i in range(9)]
        yaw = [r[4 * i + 3] for i in range(9)]
        a, b = d.sub(p[1], p[0]), d.sub(p[7], p[0])
        x_axis = d.normalize(d.cross(a, b))
        y_axis = d.normalize(a)
        z_axis = d.cross(x_axis, y_axis)
        frame = (x_axis, y_axis, z_axis)
        phi, theta, psi = euler_from_frame(x_axis, y_axis, z_axis)
        lengths = {"L_C2": d.norm(a), "L_C8": d.norm(b)}
        alphas, betas = [], []
        for robot, parent, lname, normal, e0, perp, sign in _LINKS:
            link = d.sub(p[robot - 1], p[parent - 1])
            lengths[lname] = d.norm(link)
            u0 = d.dot(link, _axis(frame, e0))
            up = d.dot(link, _axis(frame, perp))
            un = d.dot(link, _axis(frame, normal))
            alphas.append(d.atan2(sign * un, d.sqrt(u0 * u0 + up * up)))
            betas.append(d.atan2(up, u0))
        zeta = d.atan2(d.dot(b, z_axis), d.dot(b, y_axis))
        rel = [relative_yaw(yaw[i], x_axis, y_axis) for i in range(9)]  # B21
        return [p[0][0], p[0][1], p[0][2], phi, theta, psi,
                *(lengths[n] for n in _NAMES[6:14]), zeta, *alphas, *betas, *rel]  # fmt: skip

    def _inverse(self, c: list) -> list:
        x_axis, y_axis, z_axis = frame_from_euler(c[3], c[4], c[5])
        frame = (x_axis, y_axis, z_axis)
        length = dict(zip(_NAMES[6:14], c[6:14]))
        zeta = c[14]
        p = [None] * 9
        p[0] = (c[0], c[1], c[2])
        p[1] = d.add(p[0], d.scale(y_axis, length["L_C2"]))
        p[7] = d.add(p[0], d.combine(
            (length["L_C8"] * d.cos(zeta), y_axis), (length["L_C8"] * d.sin(zeta), z_axis)
        ))  # fmt: skip
        for k, (robot, parent, lname, normal, e0, perp, sign) in enumerate(_LINKS):
            alpha, beta = c[15 + k], c[21 + k]
            ca = d.cos(alpha)
            direction = d.combine(
                (ca * d.cos(beta), _axis(frame, e0)),
                (ca * d.sin(beta), _axis(frame, perp)),
                (sign * d.sin(alpha), _axis(frame, normal)),
            )
            p[robot - 1] = d.add(p[parent - 1], d.scale(direction, length[lname]))
        return robot_space(p, c[27:36], x_axis, y_axis, z_axis)
