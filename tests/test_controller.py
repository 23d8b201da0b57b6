"""The resolved-rate cluster-space controller (eq 8)."""

import numpy as np
import pytest

from an_envs.cluster import Prism, Tetrahedron
from an_envs.controller import VELOCITY_GAINS, ClusterController, ControllerConfig
from an_envs.dynamics import VehicleParams
from an_envs.sensors import SensorConfig
from an_envs.sim import ClusterSetpoint, ClusterSim
from an_envs.wind import WindConfig


def translational_mask(kin):
    mask = np.zeros(kin.dim, bool)
    mask[:3] = True  # Q' = diag(1, 1, 1, 0, ...) as in Secs. IV.C and V.A
    return mask


@pytest.mark.parametrize("cluster", ["tetrahedron", "prism"])
def test_noise_free_formation_converges(cluster):
    sim = ClusterSim(
        cluster, "seek_static", batch_size=3, rng=0, wind=WindConfig.off(),
        sensors=SensorConfig.noiseless(),
    )  # fmt: skip
    kin = sim.kin
    C0 = kin.nominal(position=(0.0, 0.0, 100.0), attitude=(0.0, 0.0, 0.4))
    rng = np.random.default_rng(5)
    perturbed = C0 + np.where(
        kin.angle_mask, rng.normal(0, 0.05, (3, kin.dim)), rng.normal(0, 2.0, (3, kin.dim))
    )
    sim.reset(kin.inverse(perturbed))
    before = np.abs(kin.difference(sim.true_cluster(), C0)[:, 3:]).max()
    setpoint = ClusterSetpoint(C0, None, translational_mask(kin))
    for _ in range(3000):  # 300 s
        sim.step(setpoint)
    after = np.abs(kin.difference(sim.true_cluster(), C0)[:, 3:]).max()
    assert before > 0.5
    assert after < 1e-3


@pytest.mark.parametrize(
    "cluster, pitch_deg", [("tetrahedron", 0.0), ("prism", 0.0), ("prism", -60.0)]
)
def test_hover_in_paper_noise_and_wind_gives_length_rms_in_band(cluster, pitch_deg):
    # Plume following pitches the prism 45-70 degrees (Sec. VI.C), so no prism length's gain may
    # be tuned for one attitude: gains of 1.5 on L_C6 and L_C8, vertical when level, made them
    # ring at -60 degrees (RMS up to 13 m on L_67 and L_89).
    sim = ClusterSim(cluster, "seek_static", batch_size=4, rng=11)  # defaults: paper's noise, wind
    kin = sim.kin
    C0 = kin.nominal(position=(0.0, 0.0, 100.0), attitude=(0.0, np.radians(pitch_deg), 0.0))
    sim.reset(kin.inverse(C0))
    setpoint = ClusterSetpoint(C0, None, translational_mask(kin))
    errors = []
    for _ in range(3000):  # 300 s
        sim.step(setpoint)
        errors.append(sim.true_cluster()[:, kin.length_index] - C0[kin.length_index])
    assert abs(sim.true_cluster()[:, 4].mean() - C0[4]) < 0.1  # the attitude held
    rms = np.sqrt(np.mean(np.square(errors), axis=(0, 1)))
    sigma = 1.8
    assert np.all(rms >= 0.5 * sigma), dict(zip(kin.length_names, rms))
    assert np.all(rms <= 2.0 * sigma), dict(zip(kin.length_names, rms))


def velocity_run(mode):
    sim = ClusterSim(
        "tetrahedron", "seek_static", rng=0, wind=WindConfig.off(),
        sensors=SensorConfig.noiseless(), controller=ControllerConfig(mode=mode),
    )  # fmt: skip
    C0 = sim.kin.nominal(position=(0.0, 0.0, 100.0))
    sim.reset(sim.kin.inverse(C0))
    v_des = np.zeros(16)
    v_des[0] = 1.0  # 1 m/s along +X_B
    setpoint = ClusterSetpoint(C0, v_des, translational_mask(sim.kin))
    for _ in range(300):
        sim.step(setpoint)
    _, c_dot = sim.kin.forward_jvp(sim.robot_space, sim.measurement.robot_rates)
    return c_dot[0, 0]


def test_paper_chain_tracks_velocity_with_the_p_loop_ratio():
    # u = Kp (v_des - v) into eq 2 settles where Ku Kp (v_des - v) = Kv v.
    k = VELOCITY_GAINS["position"]
    expected = 12.63 * k / (12.63 * k + 1.43)
    assert velocity_run("paper") == pytest.approx(expected, rel=1e-3)


def test_velocity_tracking_mode_reaches_the_commanded_velocity():
    assert velocity_run("velocity_tracking") == pytest.approx(1.0, rel=1e-3)


@pytest.mark.parametrize("kin", [Tetrahedron(), Prism()], ids=["tetrahedron", "prism"])
def test_default_gains_are_the_documented_ones(kin):
    # docs/paper-notes.md, Controller: 0.15 for the position, the attitude and the shape angles,
    # 0.1 for lengths, 0.5 for relative yaws (psi_1 ...); the tetrahedron's LB4 0.5 by name;
    # 0.6 for every velocity-controlled variable. Written from the variables' names, not from
    # the controller's own classification of them.
    ctl = ClusterController(kin, ControllerConfig(), VehicleParams())
    expected = [0.5 if name.startswith("psi_") or name == "LB4"
                else 0.1 if name in kin.length_names else 0.15 for name in kin.names]  # fmt: skip
    np.testing.assert_array_equal(ctl.position_gains, expected)
    np.testing.assert_array_equal(ctl.velocity_gains, np.full(kin.dim, 0.6))


@pytest.mark.parametrize("mode", ["paper", "velocity_tracking"])
def test_cluster_rates_are_eq8_in_the_paper_chain_and_feed_forward_in_velocity_tracking(mode):
    # paper: Kp [Q (C_des - C_act) + Q' (C_dot_des - C_dot_act)], a gain per selector;
    # velocity_tracking: Q Kp (C_des - C_act) + Q' C_dot_des, the rate fed forward.
    kin = Tetrahedron()
    rng = np.random.default_rng(3)
    kp, kv = rng.uniform(0.1, 2.0, kin.dim), rng.uniform(0.1, 2.0, kin.dim)
    config = ControllerConfig(position_gains=tuple(kp), velocity_gains=tuple(kv), mode=mode)
    ctl = ClusterController(kin, config, VehicleParams())
    C_act = kin.nominal(position=(1.0, 2.0, 50.0)) + rng.normal(0, 0.05, (5, kin.dim))
    C_des = kin.nominal(position=(4.0, -1.0, 55.0)) + rng.normal(0, 0.05, (5, kin.dim))
    C_dot_act, C_dot_des = rng.normal(0, 1, (5, kin.dim)), rng.normal(0, 1, (5, kin.dim))
    mask = translational_mask(kin)
    got = ctl.cluster_rates(C_act, C_dot_act, C_des, C_dot_des, mask)
    pos_err = kin.difference(C_des, C_act)
    velocity_term = kv * (C_dot_des - C_dot_act) if mode == "paper" else C_dot_des
    np.testing.assert_allclose(got[:, 3:], (kp * pos_err)[:, 3:], rtol=1e-15)
    np.testing.assert_allclose(got[:, :3], velocity_term[:, :3], rtol=1e-15)


def test_angle_errors_are_wrapped():
    kin = Tetrahedron()
    a, b = kin.nominal(), kin.nominal()
    a[5], b[5] = np.pi - 0.05, -np.pi + 0.05
    assert kin.difference(a, b)[5] == pytest.approx(-0.1)


def test_bad_controller_config():
    with pytest.raises(ValueError, match="mode"):
        ControllerConfig(mode="pid")
    with pytest.raises(ValueError, match="position_gains must have 16 entries"):
        ClusterSim("tetrahedron", controller=ControllerConfig(position_gains=(1.0,) * 15))
    with pytest.raises(ValueError, match="velocity_gains"):
        ControllerConfig(velocity_gains=(-1.0,) * 16)
    # One gain per channel (x, y, z, yaw): three would leave yaw's to NumPy's broadcasting.
    with pytest.raises(
        ValueError, match=r"compensator_gain needs 4 entries, got \(1.0, 2.0, 3.0\)"
    ):
        ControllerConfig(compensator_gain=(1.0, 2.0, 3.0))
    # None is the paper's gains for Kp, but K_c has no such default: it was len()'s TypeError.
    for bad in (None, 2.0, "2222"):
        with pytest.raises(
            ValueError, match=r"^ControllerConfig.compensator_gain must be a sequence of numbers"
        ):
            ControllerConfig(compensator_gain=bad)
    with pytest.raises(ValueError, match=r"^ControllerConfig.position_gains must be a sequence"):
        ControllerConfig(position_gains=[[1.0], [1.0, 2.0]])  # was NumPy's "inhomogeneous shape"
