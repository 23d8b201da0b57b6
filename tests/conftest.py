import numpy as np
import pytest

from an_envs.cluster import Prism, Tetrahedron


@pytest.fixture(params=["tetrahedron", "prism"])
def kin(request):
    return Tetrahedron() if request.param == "tetrahedron" else Prism()


def wrapped(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def random_cluster(kin, rng, batch=16):
    """Cluster poses scattered around the nominal shape (lengths +-20 %, angles +-0.15 rad)."""
    C0 = kin.nominal(position=(50.0, -20.0, 120.0), attitude=(0.1, -0.15, 0.7))
    noise = np.where(
        kin.angle_mask,
        rng.uniform(-0.15, 0.15, (batch, kin.dim)),
        rng.uniform(-0.2, 0.2, (batch, kin.dim)) * np.abs(C0).clip(min=1.0),
    )
    return C0 + noise


def axes_box(ax) -> tuple[np.ndarray, np.ndarray]:
    """The 3D matplotlib ``ax``'s limits as ``(lo, hi)`` corners."""
    lims = (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())
    return np.array([lim[0] for lim in lims]), np.array([lim[1] for lim in lims])


def assert_lines_inside_limits(ax) -> None:
    """Every finite point of every line on the 3D ``ax`` lies inside its axis limits."""
    lo, hi = axes_box(ax)
    for line in ax.lines:
        points = np.column_stack([np.asarray(v, float) for v in line.get_data_3d()])
        points = points[np.isfinite(points).all(axis=1)]
        assert ((points >= lo - 1e-6) & (points <= hi + 1e-6)).all(), line.get_label()
