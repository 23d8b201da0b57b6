"""Gradient estimate of eqs 9-10."""

import warnings

import numpy as np
import pytest

from an_envs.cluster import Prism, Tetrahedron
from an_envs.gradient import estimate_gradient


def positions(kin, batch, rng):
    C = kin.nominal(position=(5.0, 7.0, 40.0), attitude=(0.2, 0.1, 1.0))
    R = kin.inverse(C + rng.normal(0, 0.02, (batch, kin.dim)))
    return R.reshape(batch, kin.n_robots, 4)[..., :3]


@pytest.mark.parametrize("kin", [Tetrahedron(), Prism()], ids=["4", "9"])
def test_exact_for_a_linear_field(kin):
    rng = np.random.default_rng(0)
    pos = positions(kin, 5, rng)
    g = rng.normal(size=(5, 3))
    readings = np.einsum("bni,bi->bn", pos, g) + 4.0
    np.testing.assert_allclose(estimate_gradient(pos, readings), g, atol=1e-10)


def test_equals_literal_eq9_inverse():
    rng = np.random.default_rng(1)
    pos = positions(Tetrahedron(), 8, rng)
    s = rng.normal(size=(8, 4))
    A = np.concatenate([pos, np.ones((8, 4, 1))], axis=-1)
    literal = np.linalg.solve(A, s[..., None])[..., :3, 0]  # eq 9: [g; c] = A^-1 S
    np.testing.assert_allclose(estimate_gradient(pos, s), literal, atol=1e-10)


def test_flat_formation_is_rejected():
    pos = np.array([[0, 0, 0], [30, 0, 0], [0, 30, 0], [10, 10, 0]], float)
    with pytest.raises(ValueError, match="coplanar"):
        estimate_gradient(pos, np.arange(4.0))
    with pytest.raises(ValueError, match=r"coplanar.*normalised determinant 0\.0"):
        estimate_gradient(pos[None], np.arange(4.0)[None])  # one cluster: the float path
    # All robots at one point: 0 / 0 in the normalised determinant, named as NaN, not raised.
    for batch in (1, 2):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # and without a RuntimeWarning
            with pytest.raises(ValueError, match=r"coplanar.*normalised determinant nan"):
                estimate_gradient(np.zeros((batch, 4, 3)), np.zeros((batch, 4)))


def test_readings_whose_fit_overflows_are_an_error_not_a_nan_gradient():
    # Four finite readings of 1e308 sum to inf: the centred readings, and the gradient, were NaN.
    pos = np.array([[0, 0, 0], [30, 0, 0], [0, 30, 0], [0, 0, 30]], float)
    for batch in ((), (1,), (2,)):
        p, r = np.broadcast_to(pos, batch + (4, 3)), np.full(batch + (4,), 1e308)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            with pytest.raises(ValueError, match=r"fit overflowed.*largest reading 1e\+308"):
                estimate_gradient(p, r)
    np.testing.assert_allclose(estimate_gradient(pos, np.full(4, 1e300)), 0.0)  # finite: fine


def test_shape_errors():
    with pytest.raises(ValueError, match="readings"):
        estimate_gradient(np.zeros((4, 3)), np.zeros(3))
    with pytest.raises(ValueError, match="at least 4"):
        estimate_gradient(np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match="non-finite"):
        estimate_gradient(np.full((4, 3), np.nan), np.zeros(4))


@pytest.mark.parametrize("kin", [Tetrahedron(), Prism()], ids=["4", "9"])
def test_one_cluster_gets_the_bits_of_its_row_in_a_batch(kin):
    # A single env estimates its gradient on Python floats where the batch uses ufuncs (the
    # cross products of the closed-form solve); both must give the same bits, as np.cross does.
    from an_envs._vec import cross, distance, norm

    rng = np.random.default_rng(3)
    # Formations from a metre to a kilometre across, anywhere, with readings of any scale: the
    # float path's sums must take einsum's order (one ulp off in a third of these otherwise).
    size = 10.0 ** rng.uniform(0, 3, (200, 1, 1))
    pos = np.concatenate([positions(kin, 6, rng),
                          rng.normal(size=(200, kin.n_robots, 3)) * size
                          + rng.normal(size=(200, 1, 3)) * 500.0])  # fmt: skip
    readings = rng.normal(size=pos.shape[:-1]) * 10.0 ** rng.uniform(-2, 3, (len(pos), 1))
    batch = estimate_gradient(pos, readings)
    for b in range(len(pos)):
        np.testing.assert_array_equal(estimate_gradient(pos[b : b + 1], readings[b : b + 1]),
                                      batch[b : b + 1])  # fmt: skip
        np.testing.assert_array_equal(estimate_gradient(pos[b], readings[b]), batch[b])
    a, c = rng.normal(size=(2, 5, 3)) * 1e3
    # One pair whatever the shapes (a cluster's vector against a fixed (3,) axis, as eqs 12-16
    # take it), pairs, and a pair broadcast against a batch.
    for x, y in ((a[0], c[0]), (a[:1], c[:1]), (a, c), (a[:1], c), (a[:1], c[0]), (a[0], c[:1]),
                 (a[:1, None], c[0])):  # fmt: skip
        expected = np.cross(x, y)
        got = cross(x, y)
        assert got.shape == expected.shape and got.tobytes() == expected.tobytes(), (x, y)
    # So does the norm of one 3-vector, from tiny to huge, against its row in a batch, and the
    # distance of one point from another.
    v = rng.normal(size=(400, 3)) * 10.0 ** rng.uniform(-150, 150, (400, 1))
    w = rng.normal(size=(400, 3)) * 10.0 ** rng.uniform(-150, 150, (400, 1))
    rows, apart = norm(v), distance(v, w)
    assert apart.tobytes() == norm(v - w).tobytes()
    for i in range(len(v)):
        assert norm(v[i : i + 1]).tobytes() == rows[i : i + 1].tobytes(), v[i]
        for b in (w[i], w[i : i + 1]):  # a fixed source (3,) or a moving one (1, 3)
            assert distance(v[i : i + 1], b).tobytes() == apart[i : i + 1].tobytes(), (v[i], b)
    # Shapes that broadcast to more than one pair keep NumPy's broadcasting.
    assert distance(v[:1], w[:3]).tobytes() == norm(v[:1] - w[:3]).tobytes()
    assert distance(v[:1], np.ones((3, 1))).shape == (3,)
