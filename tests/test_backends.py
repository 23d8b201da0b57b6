"""The optional numba backend computes the same kinematics and the same flights as NumPy."""

import itertools

import gymnasium as gym
import numpy as np
import pytest
from test_sim import mission_like

import an_envs  # noqa: F401
from an_envs.cluster import Prism, Tetrahedron
from an_envs.cluster._numba import PARALLEL_MIN
from an_envs.sim import ClusterSetpoint, ClusterSim

pytest.importorskip("numba")


@pytest.mark.parametrize("cls", [Tetrahedron, Prism])
@pytest.mark.parametrize("batch", [1, 300])
def test_numba_kinematics_equal_numpy(cls, batch):
    ref, fast = cls(), cls(backend="numba")
    rng = np.random.default_rng(1)
    C = ref.nominal(position=(5.0, -3.0, 40.0), attitude=(0.1, -0.2, 0.7))
    C = C + 0.02 * rng.standard_normal((batch, ref.dim))
    R, V = ref.inverse(C), rng.standard_normal((batch, ref.dim))
    for a, b in zip(fast.forward_jvp(R, V), ref.forward_jvp(R, V)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fast.forward_unchecked(R), ref.forward(R), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        fast.inverse_jacobian_product(C, V), ref.inverse_jacobian_product(C, V), atol=1e-10
    )
    np.testing.assert_allclose(fast.point_velocity(R, V), ref.point_velocity(R, V), atol=1e-12)


@pytest.mark.parametrize("cluster", ["tetrahedron", "prism"])
def test_numba_flight_matches_numpy(cluster):
    def fly(backend):
        sim = ClusterSim(cluster, "plume_1", batch_size=2, rng=3, backend=backend)
        sim.reset(sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 60.0))))
        return mission_like(sim, 200)

    for step_a, step_b in zip(fly("numpy"), fly("numba")):
        for x, y in zip(step_a, step_b):
            np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9)


def test_env_backend_argument():
    obs = []
    for backend in ("numpy", "numba"):
        env = gym.make("an_envs/SourceSeeking-v0", backend=backend)
        o, _ = env.reset(seed=5)
        for _ in range(50):
            o, *_ = env.step(np.full(env.action_space.shape, 0.4, np.float32))
        obs.append(o)
    np.testing.assert_allclose(obs[0], obs[1], rtol=1e-6, atol=1e-6)
    with pytest.raises(ValueError, match="backend"):
        gym.make("an_envs/SourceSeeking-v0", backend="cuda")


@pytest.mark.parametrize("drag", ["wind", "airspeed"])
@pytest.mark.parametrize("batch", [1, 300])
def test_numba_substep_is_the_same_definition_compiled(drag, batch):
    from an_envs.dynamics import DroneState, VehicleModel, VehicleParams

    ref = VehicleModel(VehicleParams(drag=drag), 0.05)
    fast = VehicleModel(VehicleParams(drag=drag), 0.05, backend="numba")
    rng = np.random.default_rng(2)
    n = 9
    state = DroneState(rng.normal(0, 50, (batch, n, 3)), rng.uniform(-np.pi, np.pi, (batch, n)),
                       rng.normal(0, 3, (batch, n, 3)), rng.normal(0, 0.5, (batch, n)))  # fmt: skip
    u, wind = rng.uniform(-1, 1, (batch, n, 4)), rng.normal(0, 4, (batch, n, 3))
    a, b = ref.step(state, u, wind), fast.step(state, u, wind)
    for name in ("pos", "yaw", "vel", "yaw_rate"):
        # libm's tan (numba) and NumPy's can differ in the last bit; nothing else differs.
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-13, atol=1e-12)
    assert ClusterSim("prism", backend="numba").vehicle.backend == "numba"


@pytest.mark.parametrize("cluster", ["tetrahedron", "prism"])
@pytest.mark.parametrize("batch", [1, 4, 70])
@pytest.mark.parametrize("weather", ["paper", "calm", "steady"])
def test_compiled_control_period_computes_what_the_stages_do(cluster, batch, weather):
    """numba's period (eq 8, J^-1, the gusts, eq 2, the wrap, the rate sensors) against NumPy's
    stage-by-stage step, for every kind of command an env sends: cluster setpoints (one mask
    for all or one per cluster), per-drone commands alone, and both (the residual mode); with
    the paper's wind and noise, with neither (no gust filter, no draws), and with a steady mean
    wind alone (no gusts); all through one compiled signature. The cluster heads near pi, so
    that the drones' headings cross it and the period must wrap them. A batch of 70 runs in
    chunks on numba's threads (the last one short)."""
    from an_envs.sensors import SensorConfig
    from an_envs.wind import WindConfig

    wind = {"paper": None, "calm": WindConfig.off(),
            "steady": WindConfig(model="off", mean=(3.0, -2.0, 0.5))}[weather]  # fmt: skip
    rng = np.random.default_rng(11)
    sims = [
        ClusterSim(cluster, "plume_1", batch_size=batch, rng=4, backend=b, wind=wind,
                   sensors=SensorConfig.noiseless() if weather == "calm" else None)
        for b in ("numpy", "numba")
    ]  # fmt: skip
    assert sims[0]._period is None and sims[1]._period is not None
    kin = sims[0].kin
    C0 = kin.nominal(position=(0.0, 0.0, 60.0), attitude=(0.0, 0.2, np.pi - 0.05))
    headings = []
    for sim in sims:
        sim.reset(kin.inverse(C0))
    n, dim = kin.n_robots, kin.dim
    for k in range(40):
        C_des = C0 + rng.normal(0, 0.05, (batch, dim))
        C_dot = rng.normal(0, 1.0, (batch, dim))
        if k % 5 == 1:  # a user's arrays need not be plain: read-only, or a transposed view
            C_des.setflags(write=False)
            C_dot = np.asfortranarray(C_dot)
        mask = rng.random(dim) < 0.5 if k % 2 else rng.random((batch, dim)) < 0.5
        extra = rng.uniform(-1, 1, (batch, n, 4))
        kind = k % 4
        setpoint = None if kind == 3 else ClusterSetpoint(C_des, C_dot, mask)
        robot = extra if kind >= 2 else None
        if kind == 3 and k % 8 == 7:
            robot = extra[0]  # one (n, 4) command for every cluster, broadcast
        for sim in sims:
            sim.step(setpoint, robot)
        ref, fast = sims
        for name in ("pos", "yaw", "vel", "yaw_rate"):
            np.testing.assert_allclose(
                getattr(fast.state, name), getattr(ref.state, name), rtol=1e-11, atol=1e-11
            )
        for name in ("last_input", "last_wind", "wind_state"):
            np.testing.assert_allclose(
                getattr(fast, name), getattr(ref, name), rtol=1e-11, atol=1e-11
            )
        # The same draws in the same order: the measurements match too.
        for name in ("pos", "yaw", "reading", "vel", "yaw_rate"):
            np.testing.assert_allclose(
                getattr(fast.measurement, name), getattr(ref.measurement, name), rtol=1e-9,
                atol=1e-9,
            )  # fmt: skip
        # The compiled period's true pose is the backend's own forward kinematics, bit for bit.
        np.testing.assert_array_equal(
            fast.true_cluster(), fast.kin.forward_unchecked(fast.state.robot_space)
        )
        assert np.all((fast.state.yaw >= -np.pi) & (fast.state.yaw < np.pi))
        headings.append(ref.state.yaw.copy())
    # Some drone's heading crossed pi (a jump of about 2 pi from one step to the next): the
    # wrap was needed, not only checked.
    assert np.abs(np.diff(np.array(headings), axis=0)).max() > np.pi
    # Every kind of command and weather, and every test before this one, ran one compiled
    # signature of each of the period's two calls: a second costs another 10-25 s of compile
    # time in each process with a cold cache.
    period = sims[1]._period
    assert len(period._fn.signatures) == 1
    assert len(period._draws_fn.signatures) == 1
    if batch >= PARALLEL_MIN:
        assert len(period._chunks_fn.signatures) == 1
        assert len(period._draws_chunks_fn.signatures) == 1


def test_a_batch_of_64_clusters_or_more_runs_in_chunks_and_a_smaller_one_serially():
    # README and docs/performance.md: "A batch of 64 clusters or more runs on numba's threads".
    from an_envs.cluster import _numba

    def serial(*args):
        return "serial", args

    def chunked(chunk, *args):
        return "chunks", chunk, args

    assert _numba.PARALLEL_MIN == 64
    assert _numba.for_batch(serial, chunked, 63) is serial
    assert _numba.for_batch(serial, chunked, 64)(1, 2) == ("chunks", _numba.CHUNK, (1, 2))
    assert _numba.for_batch(serial, chunked, 4096)(1) == ("chunks", _numba.CHUNK, (1,))


@pytest.mark.parametrize("cluster", ["tetrahedron", "prism"])
def test_a_batch_in_chunks_on_numbas_threads_flies_as_on_one_thread(cluster, monkeypatch):
    """A large batch's period and field values run in fixed chunks of clusters on numba's
    threads: the same bits on one thread or two (so a seed's trajectory does not depend on
    NUMBA_NUM_THREADS), and the serial call's values to rounding."""
    import numba

    from an_envs.cluster import _numba

    def fly(threads=None, serial=False):
        if serial:
            monkeypatch.setattr(_numba, "PARALLEL_MIN", 10**9)
        previous = numba.get_num_threads()
        numba.set_num_threads(threads or previous)
        try:
            sim = ClusterSim(cluster, "plume_1", batch_size=70, rng=8, backend="numba")
            C0 = sim.kin.nominal(position=(0.0, 0.0, 60.0), attitude=(0.0, 0.1, 0.3))
            sim.reset(sim.kin.inverse(C0))
            rng = np.random.default_rng(2)
            out = []
            for _ in range(25):  # 2.5 s: two samples of every cluster's field values
                C_des = C0 + rng.normal(0, 0.05, (70, sim.kin.dim))
                sim.step(ClusterSetpoint(C_des))
                m = sim.measurement
                out.append((sim.state.pos, sim.state.vel, sim.wind_state, sim.last_wind,
                            sim.true_cluster(), sim.true_readings(), m.vel, m.reading))  # fmt: skip
            return out
        finally:
            numba.set_num_threads(previous)
            monkeypatch.undo()

    two = fly()
    assert len(two[0][0]) >= PARALLEL_MIN
    if numba.config.NUMBA_NUM_THREADS >= 2:
        for a, b in zip(fly(threads=1), two):
            for x, y in zip(a, b):
                np.testing.assert_array_equal(x, y)
    for a, b in zip(fly(serial=True), two):
        for x, y in zip(a, b):
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)


def test_velocity_tracking_keeps_the_stage_by_stage_step():
    from an_envs.controller import ControllerConfig

    sim = ClusterSim("tetrahedron", backend="numba",
                     controller=ControllerConfig(mode="velocity_tracking"))  # fmt: skip
    assert sim._period is None  # the compensator is not part of the compiled period
    sim.reset(sim.kin.inverse(sim.kin.nominal(position=(0.0, 0.0, 60.0))))
    sim.step(ClusterSetpoint(sim.kin.nominal(position=(0.0, 0.0, 60.0))))
    assert np.all(np.isfinite(sim.state.pos))


# The error is the answer, alone: NumPy's overflow warnings from the batch's arrays preceded it,
# and under -W error replaced it.
@pytest.mark.filterwarnings("error")
# A cluster's state on floats, a batch's on arrays, and with numba a batch in chunks.
@pytest.mark.parametrize("batch", [1, 8, PARALLEL_MIN])
@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_state_that_overflows_is_an_error_and_changes_nothing(backend, batch):
    from an_envs.dynamics import VehicleParams

    sim = ClusterSim("tetrahedron", "seek_static", batch_size=batch, rng=1, backend=backend,
                     vehicle=VehicleParams(saturate=False))  # fmt: skip
    C0 = sim.kin.nominal(position=(0.0, 0.0, 60.0))
    sim.reset(sim.kin.inverse(C0))
    before, stream = sim.state.pos.copy(), sim.rng.bit_generator.state
    # A robot-space command (action_mode="robot") of 1e308 is finite, but eq 2 overflows with
    # the saturation off, on any channel: a yaw rate's runs the heading away, which NumPy's tan
    # and the wrap of the batch's headings had warned of. (A setpoint that large is refused
    # before eq 8, by name.)
    for channel in range(4):
        command = np.zeros((batch, sim.kin.n_robots, 4))
        command[-1, 0, channel] = 1e308
        with pytest.raises(FloatingPointError, match="non-finite drone pos"):
            sim.step(None, command)
    # One of 1e30 carries the drone some 1e28 m in one step, finite, where the kinematics'
    # squares are not: the step is refused by how far it went, naming what accelerates it. On
    # the yaw channel it left every position finite, the drone spinning at 1.8e29 rad/s and its
    # "wrapped" heading at 1.1e12 rad: refused by its spin.
    refusals = {0: r"carried a drone \S+e\+2\d m from the origin in one step, past 1e\+15 m: ",
                3: r"spun a drone at 1.84e\+29 rad/s in one step, past 1e\+14 rad/s, "}  # fmt: skip
    for (channel, refusal), sign in itertools.product(refusals.items(), (1.0, -1.0)):
        command = np.zeros((batch, sim.kin.n_robots, 4))
        command[-1, 0, channel] = sign * 1e30
        with pytest.raises(FloatingPointError, match=refusal + ".*VehicleParams.ku"):
            sim.step(None, command)
    v, mask = np.zeros(sim.kin.dim), np.zeros(sim.kin.dim, bool)
    v[0], mask[0] = 1e308, True
    with pytest.raises(ValueError, match="setpoint.velocity has an entry 1e\\+308"):
        sim.step(ClusterSetpoint(C0, v, mask))
    np.testing.assert_array_equal(sim.state.pos, before)
    assert sim.rng.bit_generator.state == stream


def test_compiled_field_values_equal_numpy_for_every_paper_field():
    from an_envs.field_kernel import CompiledField
    from an_envs.fields import PAPER_FIELD_NAMES, LinePlume, as_field

    rng = np.random.default_rng(0)
    pos = rng.uniform(-300, 300, (70, 9, 3))
    pos[..., 2] = rng.uniform(-30, 900, (70, 9))  # below z_min and high up too
    t = rng.uniform(0, 600, 70)
    for name in PAPER_FIELD_NAMES:
        field = as_field(name)
        ref = field._value(pos, t[:, None])
        # A few clusters on one thread; 70 in chunks on numba's threads.
        for batch in (6, 70):
            got = CompiledField.of(field)(pos[:batch], t[:batch])
            np.testing.assert_allclose(got, ref[:batch], rtol=1e-12, atol=1e-12, err_msg=name)
    scaled = 2.0 * as_field("seek_static") + as_field("plume_1")
    np.testing.assert_allclose(CompiledField.of(scaled)(pos, t), scaled._value(pos, t[:, None]),
                               rtol=1e-12, atol=1e-12)  # fmt: skip
    assert CompiledField.of(LinePlume()) is None  # not D1: it keeps its NumPy code
    assert CompiledField.of(LinePlume() + as_field("seek_static")) is None


def test_numba_env_reads_each_sampled_field():
    """A field drawn at every reset (domain randomisation) is the one the compiled values use."""
    from an_envs.fields import D1Plume

    def sampler(rng):
        return D1Plume(p1=float(rng.uniform(100, 300)), p4=float(rng.uniform(10, 30)))

    envs = [gym.make("an_envs/SourceSeeking-v0", backend=b, field_sampler=sampler,
                     source=(0.0, 0.0, 0.0)) for b in ("numpy", "numba")]  # fmt: skip
    for seed in (1, 2):
        infos = [env.reset(seed=seed)[1] for env in envs]
        np.testing.assert_allclose(infos[1]["true_readings"], infos[0]["true_readings"],
                                   rtol=1e-12)  # fmt: skip
        for _ in range(3):
            infos = [env.step(np.zeros(3))[4] for env in envs]
        np.testing.assert_allclose(infos[1]["true_readings"], infos[0]["true_readings"],
                                   rtol=1e-9)  # fmt: skip


def test_an_unwritable_cache_folder_is_named(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("AN_ENVS_CACHE", str(blocker / "cache"))
    with pytest.raises(OSError, match=r"cannot be written .*set AN_ENVS_CACHE to a writable"):
        gym.make("an_envs/SourceSeeking-v0", backend="numba")


_FORKED_BATCH = """
import multiprocessing, sys
import numba
from an_envs.sim import ClusterSetpoint, ClusterSim


def fly(_=None):
    sim = ClusterSim("tetrahedron", "plume_1", batch_size=70, rng=8, backend="numba")
    C0 = sim.kin.nominal(position=(0.0, 0.0, 60.0))
    sim.reset(sim.kin.inverse(C0))
    for _ in range(3):
        sim.step(ClusterSetpoint(C0))
    return float(sim.state.pos.sum())


here = fly()  # the batch runs on numba's threads before the fork
with multiprocessing.get_context("fork").Pool(1) as pool:
    there = pool.apply_async(fly).get(timeout=60)
print(numba.threading_layer(), here == there)
"""


def test_a_process_forked_after_a_batch_on_numbas_threads_can_fly_one(tmp_path):
    """Gymnasium's AsyncVectorEnv and multiprocessing fork on Linux by default. With GNU
    OpenMP as numba's threading layer, a child forked after a parallel region is terminated
    when it starts one; the fast extra installs TBB, which numba then picks, so it is not."""
    import os
    import platform
    import subprocess
    import sys

    if not (sys.platform == "linux" and platform.machine() == "x86_64"):
        pytest.skip("the fast extra installs TBB on Linux x86-64 only")
    run = subprocess.run([sys.executable, "-c", _FORKED_BATCH], capture_output=True, text=True,
                         timeout=600, env=dict(os.environ))  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.split() == ["tbb", "True"], run.stdout + run.stderr[-2000:]


@pytest.mark.parametrize("cls", [Tetrahedron, Prism])
def test_compiled_gradient_of_a_batch_has_numpys_bits_and_its_error(cls):
    # The refresh of a numba batch fits eq 9 with the compiled plane_fit; it must give the NumPy
    # path's bits, and its error for a coplanar cluster.
    from an_envs import gradient_kernel
    from an_envs.gradient import _SINGULAR_TOL, centred, gradient_unchecked
    from an_envs.gradient_kernel import gradient_rows

    kin, rng = cls(), np.random.default_rng(4)
    C = kin.nominal(position=(5.0, -3.0, 40.0)) + 0.05 * rng.standard_normal((70, kin.dim))
    pos = kin.inverse(C).reshape(70, kin.n_robots, 4)[..., :3]
    readings = rng.normal(100.0, 20.0, (70, kin.n_robots))
    want = gradient_unchecked(pos, readings)
    np.testing.assert_array_equal(gradient_rows(pos, readings), want)
    out = np.empty((70, 3))  # the compiled fit itself, not NumPy's path behind it
    assert gradient_kernel._compiled()(*centred(pos, readings), _SINGULAR_TOL, out) == -1
    np.testing.assert_array_equal(out, want)
    flat = pos.copy()
    flat[3, :, 2] = 40.0  # cluster 3's robots in one horizontal plane
    with pytest.raises(ValueError, match=r"coplanar.*normalised determinant 0\.0"):
        gradient_unchecked(flat, readings)
    with pytest.raises(ValueError, match=r"coplanar.*normalised determinant 0\.0"):
        gradient_rows(flat, readings)


def test_a_numba_batch_refreshes_its_measured_gradient_as_numpy_does():
    kwargs = dict(num_envs=6, vectorization_mode="vector_entry_point")
    backends = ("numpy", "numba")
    envs = [gym.make_vec("an_envs/SourceSeeking-v0", backend=b, **kwargs) for b in backends]
    for env in envs:
        env.reset(seed=2)
        env.unwrapped.engine.reset(env.unwrapped.engine.sim.rng, np.arange(6) % 2 == 0)
    action = np.zeros((6, 3), np.float32)
    for _ in range(25):
        grads = []
        for env in envs:
            env.step(action)
            grads.append(env.unwrapped.engine.measured_gradient.copy())
        np.testing.assert_allclose(grads[1], grads[0], rtol=1e-9, atol=1e-12)
    assert np.abs(grads[0]).sum() > 0
