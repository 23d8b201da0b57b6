"""GPS, compass, scalar and onboard velocity sensors (Sec. II)."""

import numpy as np
import pytest

from an_envs.sensors import SensorConfig
from an_envs.sim import ClusterSim
from an_envs.wind import WindConfig


def hovering_sim(batch=32, **sensor_kw):
    sim = ClusterSim(
        "tetrahedron", "seek_static", batch_size=batch, rng=3, wind=WindConfig.off(),
        sensors=SensorConfig(**sensor_kw),
    )  # fmt: skip
    sim.reset(sim.kin.inverse(sim.kin.nominal(position=(10.0, 0.0, 80.0))))
    return sim


def test_gps_noise_sigma_within_3_percent():
    sim = hovering_sim(scalar_sigma=0.5)
    gps_err, scalar_err = [], []
    for _ in range(400):
        meas = sim.step()
        if np.all(meas.sample_time == sim.t):
            gps_err.append(meas.pos - sim.state.pos)
            scalar_err.append(meas.reading - sim.true_readings())
    assert len(gps_err) == 40  # 1 Hz over 40 s
    sigma = np.stack(gps_err).std(axis=(0, 1, 2))
    np.testing.assert_allclose(sigma, 1.8, rtol=0.03)
    assert np.stack(scalar_err).std() == pytest.approx(0.5, rel=0.03)


def test_samples_are_synchronised_and_held():
    sim = hovering_sim(batch=2)
    held = sim.measurement
    for k in range(1, 21):
        meas = sim.step()
        if k % 10:  # 1 Hz sensor clock, 10 Hz control: held between samples
            np.testing.assert_array_equal(meas.pos, held.pos)
            np.testing.assert_array_equal(meas.reading, held.reading)
        else:
            assert not np.array_equal(meas.pos, held.pos)
            np.testing.assert_allclose(meas.sample_time, sim.t)
        assert not np.array_equal(meas.vel, held.vel)  # onboard velocity refreshes every step
        held = meas


def test_velocity_estimate_noise():
    sim = hovering_sim()  # the default: 0.1 m/s per axis (docs/paper-notes.md, Sensors)
    err = [sim.step().vel - sim.state.vel for _ in range(100)]
    assert np.stack(err).std() == pytest.approx(0.1, rel=0.05)


def test_gyro_and_compass_noise():
    # The yaw rate estimate refreshes every step with yaw_rate_sigma; the compass heading comes
    # with the GPS, on the sensor clock, with yaw_sigma.
    sim = hovering_sim()  # the defaults: 0.01 rad/s and 0.02 rad (docs/paper-notes.md, Sensors)
    rate_err, heading_err = [], []
    for _ in range(400):
        meas = sim.step()
        rate_err.append(meas.yaw_rate - sim.state.yaw_rate)
        if np.all(meas.sample_time == sim.t):
            heading_err.append(meas.yaw - sim.state.yaw)
    assert np.stack(rate_err).std() == pytest.approx(0.01, rel=0.03)
    assert np.stack(heading_err).std() == pytest.approx(0.02, rel=0.05)


def test_sensor_period_must_divide_into_control_steps():
    with pytest.raises(ValueError, match="rate_hz=3"):
        ClusterSim("tetrahedron", "seek_static", sensors=SensorConfig(rate_hz=3.0))
    with pytest.raises(ValueError, match="gps_sigma"):
        SensorConfig(gps_sigma=-1.0)


def test_every_noise_sigma_is_bounded_and_the_bound_flies():
    # A GPS sigma of 1e100 m overflowed eq 9's fit (an OverflowError from deep inside), one of
    # 1e300 m, or a scalar one of 1e300, gave NaN observations. At the bound every sensor
    # still gives finite observations: the noise swamps them, the arithmetic holds.
    import gymnasium as gym

    import an_envs  # noqa: F401
    from an_envs.sensors import MAX_SIGMA

    names = ("gps_sigma", "scalar_sigma", "velocity_sigma", "yaw_sigma", "yaw_rate_sigma")
    for name in names:
        with pytest.raises(ValueError, match=f"SensorConfig.{name} must be at most 1e\\+12"):
            SensorConfig(**{name: 2 * MAX_SIGMA})
    loudest = SensorConfig(**dict.fromkeys(names, MAX_SIGMA))
    for task in ("SourceSeeking", "PlumeFollowing"):
        env = gym.make(f"an_envs/{task}-v0", noise=loudest)
        obs, _ = env.reset(seed=0)
        for _ in range(30):  # three samples, each through eq 9's fit
            obs, reward, *_ = env.step(env.action_space.sample())
            assert np.isfinite(obs).all() and np.isfinite(reward)
