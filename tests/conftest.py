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
