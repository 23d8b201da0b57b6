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


@pytest.mark.parametrize("dt, drag", [(0.1, "wind"), (0.2, "wind"), (0.2, "airspeed")])
def test_the_sampled_velocity_pole_is_how_a_drones_velocity_error_shrinks_each_period(dt, drag):
    # Eq 8 in mode="paper" on a velocity-controlled cluster, noise and wind off, heading 0 (so a
    # drone's body x is world x), commanded slowly enough that nothing saturates: each period
    # the drones' x velocity error from its steady state is the pole times the last one. Drag on
    # the airspeed damps the channel further (VehicleParams.damping).
    import gymnasium as gym

    import an_envs  # noqa: F401  (registers the ids)
    from an_envs.controller import sampled_velocity_pole

    env = gym.make("an_envs/SourceSeeking-v0", dt=dt, wind="off", noise="off", speed=0.1,
                   vehicle={"drag": drag})  # fmt: skip
    env.reset(seed=0, options={"start": (0.0, 0.0, 300.0, 0.0)})
    sim = env.unwrapped.engine.sim
    v = []
    for _ in range(40):
        env.step(np.array([1.0, 0.0, 0.0], np.float32))
        v.append(sim.state.vel[0, :, 0].mean())
    error = np.array(v[:8]) - v[-1]
    vehicle = VehicleParams(drag=drag)
    pole = sampled_velocity_pole(vehicle.ku[0] * VELOCITY_GAINS["position"], vehicle.damping[0],
                                 dt)  # fmt: skip
    np.testing.assert_allclose(error[1:] / error[:-1], pole, rtol=1e-6)
    expected = {(0.1, "wind"): 0.161, (0.2, "wind"): -0.567, (0.2, "airspeed"): -0.586}
    assert pole == pytest.approx(expected[dt, drag], abs=1e-3)


def test_the_longest_stable_period_puts_the_pole_at_minus_one():
    from an_envs.controller import longest_stable_period, sampled_velocity_pole

    for gain, k in ((12.63 * 0.6, 1.43), (2.0, 0.54), (12.63 * 0.6, 2.5)):
        limit = longest_stable_period(gain, k)
        assert sampled_velocity_pole(gain, k, limit) == pytest.approx(-1.0, abs=1e-12)
        assert sampled_velocity_pole(gain, k, 0.99 * limit) > -1.0
    assert longest_stable_period(12.63 * 0.6, 1.43) == pytest.approx(0.2671, abs=1e-4)
    # Eq 3's drag on the airspeed adds its drag per unit mass to x, y and z's damping.
    vehicle = VehicleParams(drag="airspeed")
    np.testing.assert_allclose(vehicle.damping - np.asarray(vehicle.kv),
                               [vehicle.drag_coefficient / vehicle.mass] * 3 + [0.0])  # fmt: skip
    np.testing.assert_array_equal(VehicleParams().damping, VehicleParams().kv)
    assert longest_stable_period(0.5, 1.0) == np.inf  # a loop slower than the vehicle's own decay


@pytest.mark.parametrize("k", [1e-3, 1e-9, 1e-16, 1e-20])
def test_a_lightly_damped_channel_keeps_its_stable_period(k):
    # Undamped, the pole is 1 - g dt: -1 at dt = 2 / g. log((r + 1) / (r - 1)) rounded to 0
    # once r = g / k passed 1e16, which gave a limit of 0 s in the refusal's message.
    from an_envs.controller import longest_stable_period, sampled_velocity_pole

    gain = 12.63 * 0.6
    limit = longest_stable_period(gain, k)
    assert limit == pytest.approx(2.0 / gain, rel=2 * k)
    assert sampled_velocity_pole(gain, k, limit) == pytest.approx(-1.0, abs=1e-12)


def test_a_control_period_whose_velocity_loop_is_unstable_is_refused_on_every_front():
    # At dt = 0.5 s the x loop's pole is -2.22: it was flown, the drones swinging at up to
    # 5.2 m/s while hovering in the paper's gusts (docs/paper-notes.md, "Controller").
    import gymnasium as gym

    import an_envs  # noqa: F401  (registers the ids)
    from an_envs.multiagent import source_seeking_v0

    paper = (r"^dt=0.5 s is too long for mode='paper': with eq 8's velocity gain 0.6 "
             r"\(ControllerConfig.velocity_gains\), Ku 12.63 and damping 1.43, a drone's x "
             r"velocity loop sampled every dt has the pole -2.22, which must be above -1, so it "
             r"would oscillate between the saturation limits; use dt below 0.267 s, a smaller "
             r"gain, or mode='velocity_tracking'$")  # fmt: skip
    seek = "an_envs/SourceSeeking-v0"
    for make in (lambda **kw: gym.make(seek, **kw),
                 lambda **kw: gym.make_vec(seek, num_envs=2,
                                           vectorization_mode="vector_entry_point", **kw),
                 lambda **kw: source_seeking_v0.parallel_env(**kw)):  # fmt: skip
        with pytest.raises(ValueError, match=paper):
            make(dt=0.5)
        make(dt=0.25)  # pole -0.89
    with pytest.raises(ValueError, match=paper):
        gym.make(seek, dt=0.5, action_mode="cluster_full")
    gym.make(seek, dt=0.5, action_mode="robot")  # commands go to eq 2 as they are: no loop
    source_seeking_v0.parallel_env(dt=0.5, control="direct")
    # The largest gain of the velocity-controlled variables (x, y, z here) sets the loop.
    gym.make(seek, dt=0.5, controller={"velocity_gains": [0.2] * 16})
    with pytest.raises(ValueError, match="velocity gain 0.6"):
        gym.make(seek, dt=0.5, controller={"velocity_gains": [0.6] + [0.2] * 15})
    # The velocity-tracking compensator closes its own loop, on every command.
    gym.make(seek, dt=1.0, controller={"mode": "velocity_tracking"})
    # Drag on the airspeed damps the loop: at velocity gains of 0.65 the x loop holds to 0.246 s
    # with eq 3 as written, and to 0.252 s with the drag on the airspeed.
    with pytest.raises(ValueError, match="use dt below 0.246 s"):
        gym.make(seek, dt=0.25, controller={"velocity_gains": [0.65] * 16})
    gym.make(seek, dt=0.25, controller={"velocity_gains": [0.65] * 16},
             vehicle={"drag": "airspeed"})  # fmt: skip
    tracking = (
        r"^dt=0.5 s is too long for mode='velocity_tracking': with its compensator gain "
        r"10 \(ControllerConfig.compensator_gain\), Ku 12.63 and damping 1.43, a drone's x "
        r"velocity loop .* pole -3.08, .* use dt below 0.201 s, a smaller gain$"
    )
    fast = {"mode": "velocity_tracking", "compensator_gain": [10.0] * 4}
    with pytest.raises(ValueError, match=tracking):
        gym.make(seek, dt=0.5, action_mode="robot", controller=fast)


def test_loop_margins_prints_the_figures_paper_notes_quotes(capsys, monkeypatch):
    # docs/paper-notes.md ("Controller", "Sensors") quotes examples/loop_margins.py: the x
    # loop's pole of -2.22 at dt = 0.5 s, x's and y's radii either side of Kp = 0.25-0.3, and
    # the relative yaws' 1.136 with the GPS at 0.5 Hz.
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "loop_margins.py"
    spec = importlib.util.spec_from_file_location("loop_margins", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(sys, "argv", ["loop_margins.py"])
    module.main()
    rows = {}
    for line in capsys.readouterr().out.splitlines():
        cells = line.split()
        if len(cells) == 5 and all(c.lstrip("-").replace(".", "").isdigit() for c in cells):
            rows.setdefault(float(cells[0]), []).append([float(c) for c in cells[1:]])
    assert rows[0.5][0][0] == -2.218  # velocity loop, dt = 0.5 s, x
    assert rows[0.25][1][:2] == [0.941, 0.993] and rows[0.3][1][:2] == [1.007, 1.047]
    assert rows[2.0][-1] == [0.883, 0.998, 0.241, 1.136]  # the sensor period of 0.5 Hz
    ku, kv = VehicleParams().ku[3], VehicleParams().kv[3]
    assert module.position_loop_radius(0.5, ku, kv, 2.0) == pytest.approx(1.136, abs=5e-4)
