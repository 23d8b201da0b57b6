"""What the prism's ring sees along a D1 plume (eq D1, eqs 23 and 27, Tables X and XII).

    python examples/plume_ring_profile.py [--field plume_1] [--arm 35] [--z 10 30 50 ...]

For each altitude it prints the field on the plume axis (robot 1 straddling it) and one arm's
length off the axis, horizontally and perpendicular to it (where a ring robot of the back plane
sits when the prism's arm lies along the plume's wide horizontal cross-section), and their
difference, the most eq 27's prominence can be there. Eq 23 steers by the ring robots alone, so
where the off-axis value *rises* with altitude, eq 23's "descent" leads back toward the source.
The last line gives the altitude where the off-axis value peaks.
"""

from __future__ import annotations

import argparse

import numpy as np

from an_envs.fields import paper_field

ARMS = {"plume_1": 35.0, "plume_2": 25.0}  # Table X and Table XII


def ring_profile(field_name: str, arm: float, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Field values on the axis and one ``arm`` off it (horizontal, perpendicular), at ``z``."""
    plume = paper_field(field_name)
    axis = plume.axis(z)
    tangent = plume.axis_tangent(z)
    across = np.stack([-tangent[:, 1], tangent[:, 0], np.zeros_like(z)], axis=-1)
    across /= np.linalg.norm(across, axis=-1, keepdims=True)
    on = np.column_stack([axis, z])
    return plume.value(on), plume.value(on + arm * across)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--field", default="plume_1", choices=sorted(ARMS))
    parser.add_argument("--arm", type=float, default=None, help="m; default Table X or XII")
    heights = [10, 30, 50, 70, 90, 100, 110, 130, 150, 200, 250, 300]
    parser.add_argument("--z", type=float, nargs="+", default=heights, help="altitudes, m")
    args = parser.parse_args(argv)
    arm = ARMS[args.field] if args.arm is None else args.arm
    z = np.asarray(args.z, float)
    on, off = ring_profile(args.field, arm, z)
    print(f"{args.field}, arm {arm:g} m")
    print("| z (m) | on the axis | one arm off it | prominence at most |")
    print("|---|---|---|---|")
    for row in zip(z, on, off, on - off):
        print("| {:.0f} | {:.1f} | {:.1f} | {:.1f} |".format(*row))
    fine = np.linspace(0.0, 400.0, 4001)
    _, ring = ring_profile(args.field, arm, fine)
    print(f"the off-axis value peaks at z = {fine[np.argmax(ring)]:.0f} m")


if __name__ == "__main__":
    main()
