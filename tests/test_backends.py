"""The optional numba backend computes the same kinematics and the same flights as NumPy."""

import gymnasium as gym
import numpy as np
import pytest
from test_sim import mission_like

import an_envs  # noqa: F401
from an_envs.cluster import Prism, Tetrahedron
from an_envs.sim import ClusterSim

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
