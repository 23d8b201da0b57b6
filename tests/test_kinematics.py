"""Cluster-space kinematics (eqs 6-8, Apps. B and C)."""

import pickle
from functools import partial

import numpy as np
import pytest
from conftest import random_cluster, wrapped

from an_envs.cluster import Prism, Tetrahedron, _dual
from an_envs.cluster.base import robot_columns


def test_variable_counts_and_order():
    assert Tetrahedron().names[:12] == (
        "X_B", "Y_B", "Z_B", "Phi_C", "Theta_C", "Psi_C",
        "L12", "L13", "LB4", "alpha", "beta", "xi",
    )  # fmt: skip
    assert len(Tetrahedron().names) == 16
    p = Prism()
    assert len(p.names) == 36
    assert p.names[6:15] == ("L_C2", "L_23", "L_C4", "L_45", "L_C6", "L_67", "L_C8", "L_89", "zeta")
    assert p.names[27:] == tuple(f"psi_{i}" for i in range(1, 10))


def test_fk_of_ik_is_identity(kin):
    C = random_cluster(kin, np.random.default_rng(0))
    back = kin.forward(kin.inverse(C))
    np.testing.assert_allclose(kin.difference(back, C), 0.0, atol=1e-9)


def test_ik_of_fk_is_identity(kin):
    R = kin.inverse(random_cluster(kin, np.random.default_rng(1)))
    R = R + np.random.default_rng(2).normal(0.0, 0.5, R.shape)  # generic robot poses
    back = kin.inverse(kin.forward(R))
    diff = back - R
    diff[..., 3::4] = wrapped(diff[..., 3::4])
    np.testing.assert_allclose(diff, 0.0, atol=1e-9)


def test_jacobian_times_inverse_is_identity(kin):
    R = kin.inverse(random_cluster(kin, np.random.default_rng(3), batch=6))
    prod = kin.jacobian(R) @ kin.inverse_jacobian(R)
    np.testing.assert_allclose(prod, np.broadcast_to(np.eye(kin.dim), prod.shape), atol=1e-9)


def test_jacobian_matches_central_differences(kin):
    R = kin.inverse(random_cluster(kin, np.random.default_rng(4), batch=3))
    h = 1e-6
    eye = np.eye(kin.dim)
    fd = np.stack(
        [kin.difference(kin.forward(R + h * e), kin.forward(R - h * e)) / (2 * h) for e in eye],
        axis=-1,
    )
    np.testing.assert_allclose(kin.jacobian(R), fd, atol=1e-6)


def test_hot_path_products_match_full_matrices(kin):
    rng = np.random.default_rng(5)
    R = kin.inverse(random_cluster(kin, rng, batch=4))
    v = rng.normal(size=R.shape)
    C, c_dot = kin.forward_jvp(R, v)
    np.testing.assert_allclose(c_dot, np.einsum("bij,bj->bi", kin.jacobian(R), v), atol=1e-10)
    r_dot = kin.inverse_jacobian_product(C, v)
    np.testing.assert_array_equal(r_dot, kin.inverse_jvp(C, v)[1])
    np.testing.assert_allclose(
        r_dot, np.einsum("bij,bj->bi", kin.inverse_jacobian(R), v), atol=1e-10
    )


def test_tetrahedron_nominal_geometry():
    kin = Tetrahedron()
    R = kin.inverse(kin.nominal()).reshape(4, 4)
    p = R[:, :3]
    np.testing.assert_allclose(p[:3].mean(axis=0), 0.0, atol=1e-12)  # B is the centroid of 1-3
    assert p[0, 0] > 0 and abs(p[0, 1]) < 1e-12  # X_C points at robot 1
    assert p[1, 1] > 0 > p[2, 1]  # 1 -> 2 -> 3 counter-clockwise about +Z_C
    np.testing.assert_allclose(np.linalg.norm(p[1] - p[0]), 30.0)
    np.testing.assert_allclose(np.linalg.norm(p[3]), 24.5)
    np.testing.assert_allclose(np.degrees(np.arccos(p[3, 2] / 24.5)), 20.0)  # xi from Z_C


def test_nominal_rejects_a_short_attitude_by_name():
    # A 2-vector attitude once shifted every later variable by one and blamed xi.
    kin = Tetrahedron()
    with pytest.raises(ValueError, match=r"attitude must have shape \(\.\.\., 3\)"):
        kin.nominal(attitude=(0.0, 0.0))
    with pytest.raises(ValueError, match="relative_yaws must have shape"):
        kin.nominal(relative_yaws=[0.0, 0.0])
    # A batch of positions is not one cluster's: named, not broadcast into a batch of poses.
    with pytest.raises(
        ValueError, match=r"position must be a flat vector, got \[\[0.0, 0.0, 9.0\]\]"
    ):
        kin.nominal(position=[[0.0, 0.0, 9.0]])
    with pytest.raises(
        ValueError, match=r"backend must be one of \['numpy', 'numba'\], got 'cuda'"
    ):
        Tetrahedron(backend="cuda")


def test_nominal_takes_each_drones_relative_yaw_and_a_shape_only_as_a_dict(kin):
    yaws = np.linspace(-0.4, 0.4, kin.n_robots)
    C = kin.nominal(relative_yaws=yaws)
    names = [f"psi_{i}" for i in range(1, kin.n_robots + 1)]
    np.testing.assert_array_equal(C[[kin.index(name) for name in names]], yaws)
    # Robot i's heading is the cluster's yaw plus its own relative yaw (B21), here with Psi_C 0.
    np.testing.assert_allclose(kin.inverse(C)[3::4], yaws, atol=1e-12)
    with pytest.raises(ValueError, match="shape must be a dict of shape variables by name"):
        kin.nominal(shape=[("L12", 3.0)])


def test_prism_nominal_geometry_matches_eq23_sides():
    kin = Prism()
    p = kin.inverse(kin.nominal()).reshape(9, 4)[:, :3]
    L = 35.0
    expected = {
        1: (0, 0, 0), 2: (0, L, 0), 4: (0, -L, 0), 6: (0, 0, -L), 8: (0, 0, L),
        3: (L, L, 0), 5: (L, -L, 0), 7: (L, 0, -L), 9: (L, 0, L),
    }  # fmt: skip
    for robot, xyz in expected.items():
        np.testing.assert_allclose(p[robot - 1], xyz, atol=1e-12)


def test_prism_angle_signs_follow_appendix_c():
    kin = Prism()
    C = kin.nominal()
    # alpha_4 > 0 tips robot 4 below the X_C Y_C plane (C20); beta_4 > 0 turns it toward +X_C (C24).
    for name, axis, sign in (("alpha_4", 2, -1), ("beta_4", 0, 1), ("alpha_6", 1, 1),
                             ("beta_6", 0, -1), ("beta_3", 1, 1), ("beta_7", 2, -1)):  # fmt: skip
        robot = int(name[-1])
        Cm = C.copy()
        Cm[kin.index(name)] = 0.1
        moved = (
            kin.inverse(Cm).reshape(9, 4)[robot - 1, :3]
            - kin.inverse(C).reshape(9, 4)[robot - 1, :3]
        )
        assert np.sign(moved[axis]) == sign, name


@pytest.mark.parametrize(
    "bad, match",
    [
        (lambda C: C[:-1], "shape"),
        (lambda C: np.where(np.arange(16) == 6, -3.0, C), "L12 must be positive"),
        (lambda C: np.where(np.arange(16) == 8, 1e150, C), "LB4 must be at most 1e\\+12 m"),
        (lambda C: np.where(np.arange(16) == 11, np.pi / 2, C), "flat tetrahedron"),
        (lambda C: np.where(np.arange(16) == 10, 0.0, C), "collinear"),
        (lambda C: np.where(np.arange(16) == 0, np.nan, C), "non-finite"),
        (lambda C: np.where(np.arange(16) == 4, np.pi / 2, C), "gimbal"),
        (lambda C: C + 0j, "C must be numeric"),  # not C's real part, with a ComplexWarning
        (lambda C: C.astype(str), "C must be numeric"),  # not C parsed
    ],
)
def test_tetrahedron_rejects_bad_cluster_poses(bad, match):
    kin = Tetrahedron()
    with pytest.raises(ValueError, match=match):
        kin.inverse(bad(kin.nominal()))


def test_prism_rejects_bad_cluster_poses():
    kin = Prism()
    C = kin.nominal()
    with pytest.raises(ValueError, match="L_C4 must be positive"):
        kin.inverse(np.where(np.arange(36) == kin.index("L_C4"), -1.0, C))
    with pytest.raises(ValueError, match="zeta"):
        kin.inverse(np.where(np.arange(36) == kin.index("zeta"), np.pi, C))
    with pytest.raises(ValueError, match="shape"):
        kin.forward(np.zeros((2, 35)))


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("batch", [None, 3])  # one row on math's functions, a batch on NumPy's
@pytest.mark.parametrize("length", [1e-170, 1e-300])
def test_inverse_refuses_lengths_whose_arithmetic_underflows_instead_of_giving_nan(
    backend, batch, length
):
    # Positive, so the checks pass, but the base triangle's centroid distance underflows to 0:
    # the map divides by it. A pose of NaN (what the dual numbers gave) must not come back.
    if backend == "numba":
        pytest.importorskip("numba")
    kin = Tetrahedron(backend=backend)
    C = kin.nominal(shape={"L12": length, "L13": length})
    with pytest.raises(ValueError, match="C is a degenerate formation: inverse kinematics"):
        kin.inverse(C if batch is None else np.tile(C, (batch, 1)))


def test_public_maps_give_numpys_bits_on_the_numba_backend(kin):
    # A reset maps its starts with the backend's own generated map. Without AVX-512, NumPy's
    # sin and cos are libm's, as numba's are, and a start has the same bits on either backend;
    # with it NumPy has kernels of its own, and the two agree to rounding.
    pytest.importorskip("numba")
    from an_envs._machine import numpy_simd

    C = random_cluster(kin, np.random.default_rng(13), batch=5)
    compiled = type(kin)(backend="numba")
    same = (np.testing.assert_array_equal if not any("AVX512" in s or s == "X86_V4"
                                                     for s in numpy_simd())
            else partial(np.testing.assert_allclose, rtol=0, atol=1e-9))  # fmt: skip
    for rows in (C[:1], C[:2], C):
        same(compiled.inverse(rows), kin.inverse(rows))
        R = kin.inverse(rows)
        same(compiled.forward(R), kin.forward(R))


def _first_failed_rule(kin, row, tol=1e-6):
    """The formation rules of paper-notes ("Rejected as degenerate"), written out here: the
    name of the first that ``row`` fails, or None."""
    for key in kin.length_names:
        if not 0.0 < row[kin.index(key)] <= 1e12:
            return key
    theta, phi = row[kin.index("Theta_C")], row[kin.index("Phi_C")]
    if abs(np.cos(theta)) < tol:
        return "Theta_C"
    if abs(np.cos(phi) * np.cos(theta)) < tol:
        return "Phi_C"
    if isinstance(kin, Tetrahedron):
        beta, xi = row[kin.index("beta")], row[kin.index("xi")]
        tests = [("beta", np.sin(beta)), ("xi", abs(np.cos(xi))), ("xi", abs(np.sin(xi)))]
    else:
        tests = [("zeta", np.sin(row[kin.index("zeta")]))] + [
            (key, abs(np.cos(row[kin.index(key)])))
            for key in ("alpha_3", "alpha_4", "alpha_5", "alpha_6", "alpha_7", "alpha_9")
        ]
    return next((key for key, value in tests if value < tol), None)


def test_the_formation_check_refuses_exactly_the_poses_its_rules_name(kin):
    # Poses near every degenerate angle and length limit: refused exactly when a rule fails,
    # naming the first that does, one pose at a time and as a batch.
    rng = np.random.default_rng(14)
    base = random_cluster(kin, rng, batch=400)
    tol = 1e-6
    near = np.array([0.0, np.pi / 2, np.pi, -np.pi / 2])
    columns = [kin.index(k) for k in ("Theta_C", "Phi_C")] + [
        kin.index(k) for k, _, _ in kin.shape_rules
    ]
    for row in base:
        j = rng.choice(columns)
        row[j] = rng.choice(near) + rng.choice([-2, -1, -0.5, 0.5, 1, 2]) * tol
    # A frame whose Z_C is near horizontal by roll and pitch together, neither alone.
    phi, theta = kin.index("Phi_C"), kin.index("Theta_C")
    base[40:60, phi] = np.pi / 2 - rng.uniform(1.0, 3.0, 20) * tol
    base[40:60, theta] = rng.uniform(-1.2, 1.2, 20)
    lengths = rng.choice(kin.length_index, size=40)
    base[np.arange(40), lengths] = rng.choice([-1.0, 0.0, 1e-300, 1e12, 1.0000001e12], size=40)
    failed = [_first_failed_rule(kin, row) for row in base]
    for row, key in zip(base, failed):
        if key is None:
            kin._check_cluster(row, "C")
        else:
            with pytest.raises(ValueError, match=rf"^C: (length )?{key} "):
                kin._check_cluster(row, "C")
    refused = sum(key is not None for key in failed)
    assert 50 < refused < 390  # both kinds were made, near the boundaries
    with pytest.raises(ValueError, match=r"^C: "):
        kin._check_cluster(base, "C")
    kin._check_cluster(base[[i for i, key in enumerate(failed) if key is None]], "C")


def test_forward_rejects_degenerate_robot_poses():
    kin = Tetrahedron()
    R = np.zeros(16)  # every robot on one point
    with pytest.raises(ValueError, match="degenerate"):
        kin.forward(R)


def test_jacobians_refuse_a_degenerate_formation_by_name():
    # J and J^-1 of every robot on one point would be numbers of no formation.
    kin = Tetrahedron()
    for method in (kin.jacobian, kin.inverse_jacobian):
        with pytest.raises(ValueError, match="degenerate"):
            method(np.zeros(16))


def test_angle_differences_lie_in_minus_pi_to_pi_and_lengths_are_not_wrapped():
    # [-pi, pi), as eq 8's error terms are documented: an odd multiple of pi is -pi.
    kin = Tetrahedron()
    a, b = kin.nominal(), kin.nominal()
    psi, l12 = kin.index("Psi_C"), kin.index("L12")
    for angle in (np.pi, -np.pi, 3 * np.pi, -3 * np.pi):
        a[psi], b[psi] = angle, 0.0
        assert kin.difference(a, b)[psi] == -np.pi
    a[psi], b[psi] = np.pi - 1e-9, 0.0
    assert kin.difference(a, b)[psi] == pytest.approx(np.pi - 1e-9, abs=1e-15)
    a[l12], b[l12] = 3.0 + 2 * np.pi, 3.0
    assert kin.difference(a, b)[l12] == pytest.approx(2 * np.pi)


def test_nominal_rejects_unknown_shape_variable():
    with pytest.raises(ValueError, match="unknown Tetrahedron shape variable .L14."):
        Tetrahedron().nominal(shape={"L14": 3.0})
    with pytest.raises(ValueError, match="unknown cluster variable"):
        Prism().index("L_C9")


@pytest.mark.parametrize("batch", [1, 5])  # one row runs on floats, a batch on arrays
def test_compiled_kinematics_equal_the_dual_number_definitions(kin, batch):
    # The hot path runs generated straight-line code; it must be the same map as the definition.
    rng = np.random.default_rng(6)
    C = random_cluster(kin, rng, batch=batch)
    R = _dual.evaluate(kin._inverse, C)
    C_ref = _dual.evaluate(kin._forward, R)
    np.testing.assert_allclose(kin.forward_unchecked(R), C_ref, rtol=0, atol=1e-12)
    R_hot, _ = kin.inverse_jvp(C, np.zeros_like(C))
    np.testing.assert_allclose(R_hot, R, rtol=0, atol=1e-12)
    # The public maps run the generated code too (resets map and check their starts with it).
    np.testing.assert_allclose(kin.inverse(C), R, rtol=0, atol=1e-12)
    np.testing.assert_allclose(kin.forward(R), C_ref, rtol=0, atol=1e-12)
    clone = pickle.loads(pickle.dumps(kin))
    np.testing.assert_array_equal(clone.forward_jvp(R, C)[1], kin.forward_jvp(R, C)[1])


def test_point_velocity_is_the_first_rows_of_the_jvp(kin):
    rng = np.random.default_rng(7)
    R = kin.inverse(random_cluster(kin, rng, batch=3))
    v = rng.normal(size=R.shape)
    np.testing.assert_allclose(
        kin.point_velocity(R, v), kin.forward_jvp(R, v)[1][:, :3], atol=1e-12
    )


def test_batched_kinematics_write_into_registers_without_changing_a_bit(kin):
    # The batched path runs each statement as a ufunc into a preallocated register. It must give
    # exactly what the same statements give as plain array expressions, call after call, and a
    # result must not change when the registers are reused.
    from an_envs.cluster._trace import NUMPY_NAMESPACE

    rng = np.random.default_rng(8)
    cm = kin._compiled("forward")
    plain = dict(NUMPY_NAMESPACE)
    exec(cm.value_source + cm.jvp_source, plain)
    first = None
    for batch in ((5,), (5,), (2, 3)):
        R = kin.inverse(random_cluster(kin, rng, batch=int(np.prod(batch)))).reshape(
            batch + (kin.dim,)
        )
        V = rng.normal(size=R.shape)
        cols = np.moveaxis(np.concatenate([R, V], axis=-1), -1, 0)
        want = cm._stack(plain["jvp"](*cols), batch)
        value, tangent = cm.jvp(R, V)
        np.testing.assert_array_equal(np.concatenate([value, tangent], axis=-1), want)
        if first is None:
            first, kept = tangent, tangent.copy()
    np.testing.assert_array_equal(first, kept)


@pytest.mark.parametrize("batch", [1, 6])
@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_per_drone_entry_points_give_the_bits_of_joined_robot_space(kin, batch, backend):
    # The simulator passes its per-drone state (pos (B, n, 3), yaw (B, n)) straight to the
    # kinematics; that must be exactly the map of the joined R of eq 5.
    if backend == "numba":
        pytest.importorskip("numba")
        kin = type(kin)(backend="numba")
    rng = np.random.default_rng(10)
    R = kin.inverse(random_cluster(kin, rng, batch=batch))
    V = rng.normal(size=R.shape)
    drones = R.reshape(batch, kin.n_robots, 4)
    rates = V.reshape(batch, kin.n_robots, 4)
    pos, yaw = drones[..., :3].copy(), drones[..., 3].copy()
    vel, yaw_rate = rates[..., :3].copy(), rates[..., 3].copy()
    np.testing.assert_array_equal(robot_columns((pos, yaw)), R.T)
    # Strided views, as the measurement's slices are; one cluster's columns take a path of
    # their own.
    np.testing.assert_array_equal(robot_columns((drones[..., :3], drones[..., 3])), R.T)
    np.testing.assert_array_equal(robot_columns((pos, yaw), (vel, yaw_rate)),
                                  np.concatenate([R.T, V.T]))  # fmt: skip
    np.testing.assert_array_equal(kin.forward_of_drones(pos, yaw), kin.forward_unchecked(R))
    for got, want in zip(kin.forward_jvp_of_drones(pos, yaw, vel, yaw_rate),
                         kin.forward_jvp(R, V)):  # fmt: skip
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("batch", [1, 6])
def test_held_pose_products_equal_the_direct_ones(kin, batch):
    # Eq 8's kinematics split at the pose: what depends on R alone is computed once per GPS
    # sample, the rest every step. A batch's products must be exactly J R_dot and J^-1 C_dot;
    # one cluster holds J and J^-1 as matrices, whose products sum in another order.
    rng = np.random.default_rng(11)
    R = kin.inverse(random_cluster(kin, rng, batch=batch)).reshape(batch, kin.n_robots, 4)
    pos, yaw = R[..., :3].copy(), R[..., 3].copy()
    held = kin.hold_pose(pos, yaw)
    assert held.is_matrix == (batch == 1)
    C, _ = kin.forward_jvp_of_drones(pos, yaw, pos, yaw)
    np.testing.assert_array_equal(held.cluster, C)
    same = np.testing.assert_array_equal if batch > 1 else partial(
        np.testing.assert_allclose, rtol=1e-12, atol=1e-12
    )  # fmt: skip
    for _ in range(3):  # several rates at the same held pose
        vel, yaw_rate = rng.normal(size=pos.shape), rng.normal(size=yaw.shape)
        want = kin.forward_jvp_of_drones(pos, yaw, vel, yaw_rate)[1]
        same(kin.held_jacobian_product(held, vel, yaw_rate), want)
        C_dot = rng.normal(size=C.shape)
        same(kin.held_inverse_jacobian_product(held, C_dot), kin.inverse_jacobian_product(C, C_dot))


def test_one_clusters_held_matrices_are_the_dual_number_jacobians(kin):
    # The generated entries of J and J^-1 (every nonzero one, and zeros elsewhere) against the
    # dual-number definitions, which share no code with them.
    rng = np.random.default_rng(12)
    for _ in range(4):
        R = kin.inverse(random_cluster(kin, rng, batch=1)[0])
        held = kin.hold_pose(R.reshape(1, kin.n_robots, 4)[..., :3],
                             R.reshape(1, kin.n_robots, 4)[..., 3])  # fmt: skip
        np.testing.assert_allclose(held.forward, kin.jacobian(R), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(held.inverse, kin.inverse_jacobian(R), rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(held.forward @ held.inverse, np.eye(kin.dim), atol=1e-9)


def test_register_buffers_do_not_pile_up_over_batch_shapes(kin):
    # Partial resets and resampled rows give the batched path many one-off batch sizes; the
    # preallocated registers for them must stay bounded.
    rng = np.random.default_rng(9)
    cm = kin._compiled("forward")
    for size in range(2, 30):
        cm.value(kin.inverse(random_cluster(kin, rng, batch=size)))
    assert len(cm._registers) <= 8
