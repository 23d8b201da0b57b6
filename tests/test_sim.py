"""ClusterSim: one step composes everything; seeded, batched, strict about its inputs."""

import re

import numpy as np
import pytest

from an_envs.sensors import SensorConfig
from an_envs.sim import ClusterSetpoint, ClusterSim
from an_envs.wind import WindConfig


def mission_like(sim, steps, seed_shift=0.0):
    """Fly toward +x with the cluster's translational velocity, as the AN primitives do."""
    kin = sim.kin
    C0 = kin.nominal(position=(seed_shift, 0.0, 60.0))
    v = np.zeros(kin.dim)
    v[:3] = (3.0, 0.5, -0.2)
    mask = np.zeros(kin.dim, bool)
    mask[:3] = True
    trace = []
    for _ in range(steps):
        m = sim.step(ClusterSetpoint(C0, v, mask))
        trace.append((sim.state.pos.copy(), sim.state.vel.copy(), m.pos.copy(), m.reading.copy()))
    return trace


@pytest.mark.parametrize("cluster", ["tetrahedron", "prism"])
def test_same_seed_gives_bit_identical_trajectories(cluster):
    def run(seed):
        sim = ClusterSim(cluster, "plume_1", batch_size=3, rng=seed)
        sim.reset(sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 60.0))))
        return mission_like(sim, 150)

    a, b, c = run(7), run(7), run(8)
    for step_a, step_b in zip(a, b):
        for x, y in zip(step_a, step_b):
            np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[-1][0], c[-1][0])


@pytest.mark.parametrize("cluster", ["tetrahedron", "prism"])
def test_batch_of_8_equals_8_batches_of_1_without_noise_and_wind(cluster):
    # Equal to rounding, not bit for bit: a batch of one runs the kinematics on floats with the
    # math module, a batch with NumPy's ufuncs, and the two may round sin or atan2 differently.
    quiet = dict(wind=WindConfig.off(), sensors=SensorConfig.noiseless())
    probe = ClusterSim(cluster, "seek_static", **quiet)
    rng = np.random.default_rng(0)
    C = probe.kin.nominal(position=(0.0, 0.0, 60.0)) + np.where(
        probe.kin.angle_mask, rng.normal(0, 0.05, (8, probe.kin.dim)),
        rng.normal(0, 3.0, (8, probe.kin.dim)),
    )  # fmt: skip
    R0 = probe.kin.inverse(C)
    batch = ClusterSim(cluster, "seek_static", batch_size=8, **quiet)
    batch.reset(R0)
    together = mission_like(batch, 100)
    for i in range(8):
        single = ClusterSim(cluster, "seek_static", batch_size=1, **quiet)
        single.reset(R0[i])
        alone = mission_like(single, 100)
        for step_b, step_1 in zip(together, alone):
            for x, y in zip(step_b, step_1):
                np.testing.assert_allclose(x[i], y[0], rtol=0, atol=1e-9)


def test_every_draw_uses_the_given_generator():
    gen = np.random.default_rng(123)
    sim = ClusterSim("tetrahedron", "seek_static", rng=gen)
    assert sim.rng is gen
    before = gen.bit_generator.state
    sim.reset(sim.kin.inverse(sim.kin.nominal()))
    sim.step()
    assert gen.bit_generator.state != before


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("noise", ["all", "no rates", "no samples", "no wind", "none"])
def test_a_step_takes_the_gusts_then_the_rates_then_the_samples_normals(noise, backend):
    # A seed's trajectory depends on the order of a step's draws: the gust filters', the rate
    # sensors', then the 1 Hz sample's. Each is checked against its own draw from a copy of the
    # generator, and the generator must end where those draws leave it.
    if backend == "numba":
        pytest.importorskip("numba")
    sensors = {"no rates": SensorConfig(velocity_sigma=0.0, yaw_rate_sigma=0.0),
               "no samples": SensorConfig(gps_sigma=0.0, yaw_sigma=0.0, scalar_sigma=0.0),
               "none": SensorConfig.noiseless()}.get(noise, SensorConfig())  # fmt: skip
    wind = WindConfig.off() if noise in ("no wind", "none") else WindConfig()
    sim = ClusterSim("tetrahedron", "seek_static", batch_size=2, rng=5, wind=wind,
                     sensors=sensors, backend=backend)  # fmt: skip
    sim.reset(sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 60.0))))
    ref = np.random.default_rng()
    for k in range(12):  # a 1 Hz sample on the 10th step
        ref.bit_generator.state = sim.rng.bit_generator.state
        wind_state = sim.wind_state
        sim.step()
        z = sim.wind.draws(ref, 2)
        rate_noise = sim.sensors.rate_noise(ref, (2, 4))
        sample_noise = sim.sensors.sample_noise(ref, (2, 4)) if sim.sampled.all() else None
        assert sim.sampled.all() == (k == 9)
        assert sim.rng.bit_generator.state == ref.bit_generator.state
        np.testing.assert_array_equal(sim.wind_state, sim.wind.advance(wind_state, z))
        meas = sim.measurement
        np.testing.assert_array_equal(meas.vel, sim.state.vel + rate_noise[..., :3])
        if sample_noise is not None:
            np.testing.assert_array_equal(meas.pos, sim.state.pos + sample_noise[..., :3])


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_step_in_which_some_clusters_sample_draws_their_normals_alone(backend):
    # Out of phase, a step's sample draws the normals of the clusters that sample, in row order,
    # after the gusts' and the rates'; the others keep their last sample.
    if backend == "numba":
        pytest.importorskip("numba")
    sim = ClusterSim("tetrahedron", "seek_static", batch_size=3, rng=6, backend=backend)
    R0 = sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 60.0)))
    sim.reset(R0)
    for _ in range(4):
        sim.step()
    sim.reset(R0, mask=np.array([True, False, True]))  # rows 0 and 2 now sample 4 steps later
    ref = np.random.default_rng()
    partial = 0
    for _ in range(16):
        ref.bit_generator.state = sim.rng.bit_generator.state
        before = sim.measurement
        sim.step()
        sim.wind.draws(ref, 3)
        sim.sensors.rate_noise(ref, (3, 4))
        rows = np.flatnonzero(sim.sampled)
        noise = sim.sensors.sample_noise(ref, (len(rows), 4)) if len(rows) else None
        assert sim.rng.bit_generator.state == ref.bit_generator.state
        meas, kept = sim.measurement, np.flatnonzero(~sim.sampled)
        if noise is not None:
            np.testing.assert_array_equal(meas.pos[rows], sim.state.pos[rows] + noise[..., :3])
            np.testing.assert_array_equal(meas.reading[rows], sim.true_readings()[rows]
                                          + noise[..., 4])  # fmt: skip
        np.testing.assert_array_equal(meas.pos[kept], before.pos[kept])
        np.testing.assert_array_equal(meas.reading[kept], before.reading[kept])
        partial += 0 < len(rows) < 3
    assert partial == 3  # row 1 samples on steps 10 and 20, rows 0 and 2 on step 14


def test_sampled_and_sample_time_name_only_the_clusters_that_sampled():
    sim = ClusterSim("tetrahedron", "seek_static", batch_size=3, rng=6)
    R0 = sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 60.0)))
    sim.reset(R0)
    for _ in range(4):
        sim.step()
    mask = np.array([True, False, True])
    sim.reset(R0, mask=mask)  # t = (0, 0.4, 0): rows 0 and 2 sample now, row 1 last did at 0
    np.testing.assert_array_equal(sim.sampled, mask)
    np.testing.assert_array_equal(sim.measurement.sample_time, [0.0, 0.0, 0.0])
    for k in range(6):  # to t = (0.6, 1.0, 0.6): row 1 samples on the last of these steps
        sim.step()
        if k < 5:
            assert not sim.sampled.any()
            np.testing.assert_array_equal(sim.measurement.sample_time, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(sim.sampled, [False, True, False])
    np.testing.assert_allclose(sim.measurement.sample_time, [0.0, 1.0, 0.0], atol=1e-12)


def test_a_command_or_setpoint_for_every_cluster_is_one_row_and_is_checked_as_given():
    # (n, 4) and (1, n, 4) both mean every cluster; a (B, 4 n) float64 setpoint, which skips
    # the conversion, is still checked.
    sims = [ClusterSim("tetrahedron", batch_size=3, rng=2) for _ in range(2)]
    command = np.tile([0.5, -0.2, 0.1, 0.02], (4, 1))
    for sim, given in zip(sims, (command, command[None])):
        sim.reset(sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 60.0))))
        sim.step(robot_velocity=given)
    np.testing.assert_array_equal(sims[0].robot_space, sims[1].robot_space)
    sim = sims[0]
    for name in ("position", "velocity"):
        bad = np.tile(sim.kin.nominal(), (3, 1))
        bad[1, 2] = np.nan
        parts = {"position": np.tile(sim.kin.nominal(), (3, 1)), name: bad}
        with pytest.raises(ValueError, match=rf"setpoint\.{name} has a non-finite entry nan "
                                             r"at index \(1, 2\)"):  # fmt: skip
            sim.step(ClusterSetpoint(**parts))


def test_partial_reset_leaves_other_clusters_alone():
    sim = ClusterSim("tetrahedron", "seek_static", batch_size=3, rng=0)
    R0 = sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 50.0)))
    sim.reset(R0)
    mission_like(sim, 20)
    kept = sim.state.copy()
    t_kept = sim.t.copy()
    # What the last step applied (diagnostics read it): the clusters not reset keep theirs.
    u_kept, wind_kept = sim.last_input.copy(), sim.last_wind.copy()
    sim.reset(R0, mask=np.array([False, True, False]))
    np.testing.assert_array_equal(sim.state.pos[[0, 2]], kept.pos[[0, 2]])
    np.testing.assert_array_equal(sim.t, [t_kept[0], 0.0, t_kept[2]])
    np.testing.assert_array_equal(sim.state.vel[1], 0.0)
    np.testing.assert_array_equal(sim.last_input[[0, 2]], u_kept[[0, 2]])
    np.testing.assert_array_equal(sim.last_wind[[0, 2]], wind_kept[[0, 2]])
    np.testing.assert_array_equal(sim.last_input[1], 0.0)
    np.testing.assert_array_equal(sim.last_wind[1], sim.wind.velocity(sim.wind_state[1:2])[0])
    with pytest.raises(ValueError, match="first reset"):
        ClusterSim("tetrahedron", batch_size=2).reset(R0, mask=np.array([True, False]))


def test_a_partial_reset_takes_the_reset_clusters_rows_alone():
    # The engine passes one row per cluster it resets; the same as a full R0's rows of them.
    def run(rows_only):
        sim = ClusterSim("tetrahedron", "seek_static", batch_size=4, rng=3)
        C = np.tile(sim.kin.nominal(position=(0.0, 0.0, 50.0)), (4, 1))
        C[:, 0] = [0.0, 10.0, 20.0, 30.0]
        R0 = sim.kin.inverse(C)
        sim.reset(R0)
        mission_like(sim, 12)
        mask = np.array([False, True, False, True])
        sim.reset(R0[mask] if rows_only else R0, mask=mask)
        return sim

    a, b = run(True), run(False)
    for name in ("pos", "yaw", "vel", "yaw_rate"):
        np.testing.assert_array_equal(getattr(a.state, name), getattr(b.state, name))
    np.testing.assert_array_equal(a.measurement.reading, b.measurement.reading)
    with pytest.raises(ValueError, match=r"or \(2, 16\) for the 2 clusters reset"):
        a.reset(np.zeros((3, 16)), mask=np.array([False, True, False, True]))


@pytest.mark.parametrize("cluster", ["tetrahedron", "prism"])
def test_held_measured_pose_follows_samples_and_resets_exactly(cluster, monkeypatch):
    # Eq 8's kinematics of the measured pose are computed once per GPS sample. A batch whose
    # clusters sample at different steps (partial resets) must fly exactly as when they are
    # computed afresh every step.
    def fly(fresh):
        sim = ClusterSim(cluster, "plume_1", batch_size=3, rng=4)
        if fresh:
            monkeypatch.setattr(sim, "_held_pose",
                                lambda m: sim.kin.hold_pose(m.pos, m.yaw))  # fmt: skip
        R0 = sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 60.0)))
        sim.reset(R0)
        trace = mission_like(sim, 14)
        sim.reset(R0, mask=np.array([False, True, False]))  # row 1 now samples out of phase
        trace += mission_like(sim, 25)
        return trace, sim

    held, sim = fly(False)
    fresh, _ = fly(True)
    for a, b in zip(held, fresh):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)
    pose = sim._held_pose(sim.measurement)
    assert sim._held_pose(sim.measurement) is pose  # reused until a sample replaces it
    np.testing.assert_array_equal(pose.cluster, sim.kin.forward_unchecked(
        sim.measurement.robot_space))  # fmt: skip


@pytest.mark.parametrize("cluster", ["tetrahedron", "prism"])
@pytest.mark.parametrize("batch", [1, 5])
def test_the_measured_cluster_is_the_forward_map_of_the_measured_pose(cluster, batch):
    # Once eq 8 has held the measured pose, the measured cluster is the held pose's cluster,
    # held for the sampled rows a step early: it must keep the bits of KIN of the measured
    # pose, on every row set, and the caller's array must not be the held pose's.
    sim = ClusterSim(cluster, "plume_1", batch_size=batch, rng=2)
    R0 = sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 60.0)))
    sim.reset(R0)
    rows = [np.arange(batch), slice(None)] + ([np.array([1, 3])] if batch > 1 else [])

    def forward(r):
        meas = sim.measurement
        return sim.kin.forward_of_drones(meas.pos[r], meas.yaw[r])

    assert sim._held is None
    for r in rows:  # before any step held the pose: the forward map itself
        np.testing.assert_array_equal(sim.measured_cluster(r), forward(r))
    for k in range(25):
        mission_like(sim, 1)
        if batch > 1 and k == 6:
            sim.reset(R0, mask=np.arange(batch) % 2 == 0)  # those rows now sample out of phase
        assert sim._held is not None
        for r in rows:
            np.testing.assert_array_equal(sim.measured_cluster(r), forward(r))
    held = sim._held_pose(sim.measurement).cluster.copy()
    for r in rows:
        sim.measured_cluster(r)[:] = np.nan
    np.testing.assert_array_equal(sim._held_pose(sim.measurement).cluster, held)


@pytest.mark.parametrize("batch", [1, 3])
def test_a_sensor_sampling_every_step_flies_eq_8_at_each_fresh_pose(batch):
    # With a sample every control step there is no pose to hold: eq 8's kinematics run
    # directly on each new measured pose, as the held ones would, to rounding.
    def fly(holds):
        sim = ClusterSim("prism", "plume_1", batch_size=batch, rng=5,
                         sensors=SensorConfig(rate_hz=10.0))  # fmt: skip
        assert sim.sample_steps == 1 and not sim._holds_pose
        sim._holds_pose = holds
        sim.reset(sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 60.0))))
        return mission_like(sim, 40), sim

    direct, sim = fly(False)
    held, _ = fly(True)
    assert sim._held is None  # the direct path never held a pose
    for a, b in zip(direct, held):
        for x, y in zip(a, b):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-9)
    assert ClusterSim("prism", "plume_1")._holds_pose  # 1 Hz samples, 10 Hz control


def snapshot(sim):
    return (sim.state.copy(), sim.measurement.copy(), sim.t.copy(), sim.wind_state.copy(),
            sim.rng.bit_generator.state)  # fmt: skip


def assert_same(a, b):
    for x, y in zip(a[0].__dict__.values(), b[0].__dict__.values()):
        np.testing.assert_array_equal(x, y)
    for x, y in zip(a[1].__dict__.values(), b[1].__dict__.values()):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(a[2], b[2])
    np.testing.assert_array_equal(a[3], b[3])
    assert a[4] == b[4]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(setpoint=ClusterSetpoint(np.full(16, np.nan))), "setpoint.position has a non-finite"),
        (dict(setpoint=ClusterSetpoint(np.zeros(15))), r"setpoint.position must have shape"),
        (dict(setpoint=ClusterSetpoint(np.zeros(16), np.full(16, np.inf))), "setpoint.velocity"),
        (dict(robot_velocity=np.full((4, 4), np.nan)), "robot_velocity has a non-finite"),
        (dict(robot_velocity=np.zeros((3, 4))), "robot_velocity must have shape"),
        (
            dict(setpoint=ClusterSetpoint(np.zeros((3, 16)))),  # a batch of another size
            r"setpoint.position must have shape \(16,\) for every cluster or \(2, 16\)",
        ),
        (
            dict(robot_velocity=np.zeros((1, 2, 4, 4))),
            r"robot_velocity must have shape \(4, 4\) for every cluster or \(2, 4, 4\)",
        ),
        (dict(setpoint=ClusterSetpoint(np.zeros(16), velocity_mask="xyz")), "must be booleans"),
        (
            dict(setpoint=ClusterSetpoint(np.zeros(16), velocity_mask=np.full(16, 0.5))),
            "must be booleans",
        ),
        (
            dict(setpoint=ClusterSetpoint(np.zeros(16), velocity_mask=np.ones(3, bool))),
            r"velocity_mask must have shape \(16,\) or \(2, 16\)",
        ),
    ],
)
def test_rejected_step_raises_and_changes_nothing(kwargs, match):
    sim = ClusterSim("tetrahedron", "seek_static", batch_size=2, rng=0)
    sim.reset(sim.kin.inverse(sim.kin.nominal()))
    sim.step()
    before = snapshot(sim)
    with pytest.raises(ValueError, match=match):
        sim.step(**kwargs)
    assert_same(before, snapshot(sim))


def test_a_masked_setpoint_is_taken_as_its_numbers():
    # What np.asarray makes of it, as every other input: the fast path for a (B, 4 n) float64
    # array read its tolist(), whose masked entries are None, and raised a TypeError.
    runs = []
    for masked in (False, True):
        sim = ClusterSim("tetrahedron", "seek_static", batch_size=2, rng=0)
        C = np.tile(sim.kin.nominal(position=(5.0, 0.0, 100.0)), (2, 1))
        sim.reset(sim.kin.inverse(sim.kin.nominal()))
        runs.append(sim.step(ClusterSetpoint(np.ma.masked_array(C, mask=True) if masked else C)))
    np.testing.assert_array_equal(runs[0].pos, runs[1].pos)


def test_the_longest_control_period_flies():
    sim = ClusterSim("tetrahedron", dt=10.0, sensors=SensorConfig(rate_hz=0.1), rng=0)
    sim.reset(sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 100.0))))
    sim.step(ClusterSetpoint(sim.kin.nominal(position=(5.0, 0.0, 100.0))))
    assert np.all(np.isfinite(sim.robot_space)) and sim.t[0] == 10.0


def test_a_field_without_a_documented_sigma_is_read_without_noise_unless_one_is_given():
    # SensorConfig.scalar_sigma None: a paper field's default, 0 for any other field.
    from an_envs.fields import D1Plume, default_sensor_sigma

    plume = D1Plume(250.0, 0.0, 0.0, 25.0)
    for field, sigma in ((plume, 0.0), (lambda p, t: p[..., 2], 0.0),
                         ("seek_static", default_sensor_sigma("seek_static"))):  # fmt: skip
        sim = ClusterSim("tetrahedron", field, rng=0)
        assert sim.sensors.scalar_sigma == sigma
        sim.reset(sim.kin.inverse(sim.kin.nominal(position=(20.0, 10.0, 100.0))))
        exact = np.array_equal(sim.measurement.reading, sim.true_readings())
        assert exact == (sigma == 0.0)
    sim = ClusterSim("tetrahedron", plume, sensors=SensorConfig(scalar_sigma=0.5), rng=0)
    assert sim.sensors.scalar_sigma == 0.5


def test_a_cluster_definition_takes_the_backend_asked_for():
    from an_envs.cluster import Tetrahedron
    from an_envs.sim import make_cluster

    kin = Tetrahedron()
    assert make_cluster(kin) is kin and make_cluster(kin, "numpy") is kin
    other = make_cluster(kin, "numba")
    assert type(other) is Tetrahedron and other.backend == "numba" and kin.backend == "numpy"
    assert ClusterSim(kin, backend="numba").kin.backend == "numba"
    assert make_cluster("prism").backend == "numpy"


def test_construction_and_reset_errors():
    with pytest.raises(ValueError, match="dt must be positive"):
        ClusterSim("tetrahedron", dt=0.0)
    with pytest.raises(ValueError, match="dt must be positive"):
        ClusterSim("tetrahedron", dt=-0.1)
    with pytest.raises(ValueError, match="cluster must be"):
        ClusterSim("octahedron")
    with pytest.raises(ValueError, match="unknown field name"):
        ClusterSim("tetrahedron", "seek_dynamic")
    with pytest.raises(ValueError, match="batch_size"):
        ClusterSim("tetrahedron", batch_size=0)
    for kwargs, match in [
        ({"batch_size": 2.5}, "batch_size must be a positive integer"),
        ({"substeps": 10**9}, "substeps must be a positive integer at most 1,000"),  # would hang
        ({"dt": 1e4}, "dt must be at most"),  # the gust filters' discretisation failed
        ({"dt": 10.5, "sensors": SensorConfig(rate_hz=1 / 10.5)}, "dt must be at most 10.0 s"),
        ({"dt": "0.1"}, "dt must be positive"),
        ({"rng": "seed"}, "rng must be a numpy Generator"),
        ({"rng": -1}, "rng must be a numpy Generator"),
        ({"backend": "cuda"}, "backend must be one of"),
        ({"vehicle": {"ku": 1.0}}, "vehicle must be a VehicleParams or None"),
        ({"controller": "paper"}, "controller must be a ControllerConfig or None"),
    ]:
        with pytest.raises(ValueError, match=match):
            ClusterSim("tetrahedron", **kwargs)
    sim = ClusterSim("tetrahedron", batch_size=3)
    R0 = sim.kin.inverse(sim.kin.nominal())
    with pytest.raises(ValueError, match=r"R0 must have shape \(16,\) or \(3, 16\)"):
        sim.reset(np.stack([R0, R0]))  # was NumPy's broadcast error
    sim.reset(R0)
    with pytest.raises(ValueError, match="mask must be booleans"):
        sim.reset(R0, mask=np.array([0.5, 1.0, 0.0]))  # 0.5 was read as True
    with pytest.raises(ValueError, match="setpoint must be a ClusterSetpoint"):
        sim.step((sim.kin.nominal(), None, None))  # was an AttributeError
    sim = ClusterSim("tetrahedron")
    with pytest.raises(RuntimeError, match="before reset"):
        sim.step()
    # Reading the state before there is one was an AttributeError on None.
    reads = {"robot_space": lambda: sim.robot_space, "true_cluster()": sim.true_cluster,
             "true_readings()": sim.true_readings,
             "measured_cluster()": lambda: sim.measured_cluster(slice(None))}  # fmt: skip
    for name, read in reads.items():
        with pytest.raises(RuntimeError, match=rf"^ClusterSim.{re.escape(name)} called before "):
            read()
    with pytest.raises(ValueError, match="R0 must have shape"):
        sim.reset(np.zeros(12))
    far = sim.kin.inverse(sim.kin.nominal(position=(0.0, 2e15, 0.0)))  # beyond MAX_POSITION
    with pytest.raises(ValueError, match=r"R0 has an entry 2\d+\.0 at index \(0, 1\): .*1e\+15"):
        sim.reset(far)  # its first step would be refused as an overflow
    flat = sim.kin.inverse(sim.kin.nominal())
    flat[14] = 0.0  # robot 4 dropped into the base plane (z = 0)
    with pytest.raises(ValueError, match="flat tetrahedron"):
        sim.reset(flat)
    assert sim.state is None
    # A masked reset reads the rows it resets alone: a flat row elsewhere is not looked at.
    sim = ClusterSim("tetrahedron", batch_size=3)
    sim.reset(R0)
    with pytest.raises(ValueError, match="flat tetrahedron"):
        sim.reset(np.stack([R0, flat, R0]), mask=np.array([False, True, False]))
    sim.reset(np.stack([R0, flat, R0]), mask=np.array([True, False, True]))
    np.testing.assert_array_equal(sim.state.pos[1], sim.state.pos[0])  # all three at R0


def test_callable_field_that_returns_nan_is_reported():
    sim = ClusterSim("tetrahedron", lambda p, t: np.full(p.shape[:-1], np.nan))
    with pytest.raises(ValueError, match="non-finite"):
        sim.reset(sim.kin.inverse(sim.kin.nominal()))


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_step_that_fails_inside_sensing_changes_nothing_not_even_the_stream(backend):
    # The field is read at a sample after the period's new state: before the step's first
    # draw, since nothing snapshots the stream to undo the draws.
    if backend == "numba":
        pytest.importorskip("numba")
    calls = {"n": 0}

    def flaky(p, t):
        calls["n"] += 1
        return np.full(p.shape[:-1], np.nan if calls["n"] > 1 else 1.0)

    sim = ClusterSim("tetrahedron", flaky, batch_size=2, rng=0, backend=backend)
    sim.reset(sim.kin.inverse(sim.kin.nominal()))
    for _ in range(9):  # up to the step before the next 1 Hz sample
        sim.step()
    before = snapshot(sim)
    with pytest.raises(ValueError, match="non-finite"):
        sim.step()
    assert_same(before, snapshot(sim))
