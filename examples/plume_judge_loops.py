"""How much outward progress the plume judge credits a closed loop that goes nowhere.

    python examples/plume_judge_loops.py [--field plume_1 ...]

PlumeFollowing's judge under ``progress="tangent"`` (its default until 2026-12-25) sums each
step's displacement of the cluster point along the true axis's outward tangent while robot 1
straddles the plume (``tasks.PlumeFollowing``, ``info["outward_progress"]``). The default,
``progress="potential"``, credits the same loops nothing (``tests/test_missions.py`` flies the
loop found here under both). The tangent is taken at the point's own altitude, and a D1 axis bends,
so the sum is not a difference of positions: around a closed path inside the straddling tube
(within ``centre_tolerance`` of the axis) it need not be zero. For each paper plume this tries
square loops centred on the axis, in the plane of the tangent and the bend, of half-sides 5 to
12 m every 2.5 m of altitude over 0-600 m, keeps those that straddle all the way round, and
prints the one credited most: its gain in metres, its path length and where it is. What it
prints is what ``docs/paper-notes.md`` ("The env's plume judge counts only outward progress")
quotes.
"""

from __future__ import annotations

import argparse

import numpy as np

from an_envs.envs.tasks import PlumeFollowing
from an_envs.fields import paper_field

HALF_SIDES = (5.0, 8.0, 10.0, 12.0)  # m
ALTITUDES = np.linspace(0.0, 600.0, 6001)  # m: the loops' centres, every 25th


def loop_gain(judge: PlumeFollowing, centre: np.ndarray, tangent: np.ndarray,
              normal: np.ndarray, half: float,
              points_per_side: int = 200) -> tuple[float, float]:  # fmt: skip
    """``judge``'s credit around one square loop, and its largest distance from the axis."""
    corners = [centre + half * (a * tangent + b * normal)
               for a, b in ((1, 1), (-1, 1), (-1, -1), (1, -1), (1, 1))]  # fmt: skip
    sides = [np.linspace(corners[k], corners[k + 1], points_per_side, endpoint=False)
             for k in range(4)]  # fmt: skip
    path = np.concatenate([*sides, corners[-1][None]])
    reach = judge.axis_offset(path, np.zeros(len(path)))[0].max()
    return float(judge.path_moves(path, np.zeros(len(path))).sum()), float(reach)


def best_loop(field, tolerance: float) -> tuple[float, float, float]:
    """``(gain m, path length m, altitude m)`` of the straddling loop credited most.

    Credited by the tangent rule (``PlumeFollowing(progress="tangent")``).
    """
    judge = PlumeFollowing(progress="tangent")
    judge.bind(field, 1)
    z = ALTITUDES
    axis = np.stack([*np.broadcast_arrays(*field._axis_xy(z, 0.0)), z], axis=-1)
    _, tangents = field.axis_offset(axis, np.zeros(len(z)))
    best = (0.0, 0.0, float("nan"))
    for j in range(1, len(z) - 1, 25):
        bend = tangents[j + 1] - tangents[j - 1]
        bend -= bend.dot(tangents[j]) * tangents[j]
        if np.linalg.norm(bend) < 1e-12:
            continue
        bend /= np.linalg.norm(bend)
        for half in HALF_SIDES:
            for normal in (bend, -bend):  # both ways round
                gain, reach = loop_gain(judge, axis[j], tangents[j], normal, half)
                if reach < tolerance and gain > best[0]:
                    best = (gain, 8.0 * half, float(z[j]))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--field", nargs="+", default=["plume_1", "plume_2"])
    args = parser.parse_args()
    tolerance = PlumeFollowing().centre_tolerance
    for name in args.field:
        gain, length, z = best_loop(paper_field(name), tolerance)
        print(f"{name}: a {length:.0f} m square loop at z = {z:.1f} m, within {tolerance} m of "
              f"the axis, is credited {gain:.2f} m of outward progress")  # fmt: skip


if __name__ == "__main__":
    main()
