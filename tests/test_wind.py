"""Von Karman and Dryden gusts per MIL-F-8785C (Sec. II, eq 3, Fig. 1)."""

import subprocess
import sys

import numpy as np
import pytest
from scipy import signal

from an_envs.wind import (
    FT,
    WindConfig,
    WindField,
    controller_canonical,
    shaping_filter,
    turbulence_parameters,
    van_loan,
)


def test_mil_f_8785c_low_altitude_parameters():
    sigma, length = turbulence_parameters(5.0, 100.0)
    h = 100.0 / FT  # 328.08 ft
    base = 0.177 + 0.000823 * h
    assert sigma[2] == pytest.approx(0.5)  # 0.1 W20
    assert sigma[0] == sigma[1] == pytest.approx(0.5 / base**0.4)
    assert length[2] == pytest.approx(100.0)  # L_w = h
    assert length[0] == pytest.approx(h / base**1.2 * FT)
    # h is floored at 10 ft and capped at 1000 ft (isotropic there).
    assert turbulence_parameters(5.0, 0.0)[1][2] == pytest.approx(10 * FT)
    s_top, l_top = turbulence_parameters(5.0, 2000.0)
    np.testing.assert_allclose(s_top, 0.5)
    np.testing.assert_allclose(l_top, 1000 * FT)


@pytest.mark.parametrize("model", ["von_karman", "dryden"])
def test_long_run_sigmas_within_5_percent_of_stationary(model):
    # The discretisation is exact, so 1 s steps keep the statistics of the continuous filters.
    wind = WindField(WindConfig(model=model), n_drones=1, h=1.0)
    rng = np.random.default_rng(0)
    state = wind.initial_state(rng, 400)
    samples = []
    for k in range(3000):
        state = wind.step(state, rng)
        if k % 5 == 0:
            samples.append(wind.axis_gusts(state))
    measured = np.stack(samples).reshape(-1, 3).std(axis=0)
    np.testing.assert_allclose(measured, wind.stationary_sigma, rtol=0.05)
    np.testing.assert_allclose(wind.stationary_sigma, wind.sigma, rtol=1e-9)


@pytest.mark.parametrize("model", ["von_karman", "dryden"])
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_shaping_filters_have_the_spectra_of_mil_f_8785c(model, axis):
    # The spectra's shapes in x = L omega / V (each filter is scaled to its sigma elsewhere):
    # Dryden's are rational and realised exactly; Von Karman's, with their 5/6 and 11/6 powers,
    # by the standard rational fits, within 5% over four decades.
    T = 52.0  # L / V in s: 260 m at 5 m/s
    omega = np.logspace(-3.0, 1.0, 200) / T
    x = omega * T
    num, den = shaping_filter(model, axis, T)
    fit = np.abs(np.polyval(num, 1j * omega) / np.polyval(den, 1j * omega)) ** 2
    if model == "dryden":
        spec = 1.0 / (1.0 + x**2) if axis == 0 else (1.0 + 3.0 * x**2) / (1.0 + x**2) ** 2
        tol = 1e-9
    else:
        a = (1.339 * x) ** 2
        spec = (1.0 + a) ** (-5 / 6) if axis == 0 else (1.0 + 8 / 3 * a) / (1.0 + a) ** (11 / 6)
        tol = 0.05
    ratio = (fit / fit[0]) / (spec / spec[0])
    np.testing.assert_allclose(ratio, 1.0, rtol=tol)


def test_van_loan_matches_brute_force_integral():
    A = np.array([[0.0, 1.0], [-2.0, -0.7]])
    B = np.array([[0.0], [1.3]])
    h = 0.4
    Ad, Qd = van_loan(A, B, h)
    s = np.linspace(0, h, 4001)
    from scipy.linalg import expm

    vals = np.array([expm(A * si) @ B @ B.T @ expm(A * si).T for si in s])
    np.testing.assert_allclose(Ad, expm(A * h), atol=1e-12)
    np.testing.assert_allclose(Qd, np.trapezoid(vals, s, axis=0), atol=1e-7)


def test_gusts_are_partially_coherent_across_drones():
    cfg = WindConfig(spacing=30.0)
    wind = WindField(cfg, n_drones=4, h=1.0)
    rng = np.random.default_rng(1)
    g = wind.axis_gusts(wind.initial_state(rng, 20000))
    corr = np.corrcoef(g[:, 0, 0], g[:, 1, 0])[0, 1]
    assert corr == pytest.approx(np.exp(-30.0 / wind.scale_length[0]), abs=0.02)


def test_mean_wind_and_off():
    wind = WindField(WindConfig(model="off", mean=(2.0, 0.0, -1.0)), 4, 0.1)
    v = wind.velocity(wind.initial_state(np.random.default_rng(0), 3))
    np.testing.assert_array_equal(v, np.broadcast_to([2.0, 0.0, -1.0], (3, 4, 3)))


def test_airspeed_sets_the_frozen_turbulence_speed_and_nothing_else():
    # Taylor's frozen turbulence: each filter's time constant is L / V, with V the airspeed (w20
    # if None). Twice the speed, every pole twice as fast; the intensities stay w20's.
    slow, fast = (WindField(WindConfig(model=m, airspeed=v), 4, 0.1)
                  for m, v in (("dryden", None), ("dryden", 10.0)))  # fmt: skip
    poles = [np.sort(np.linalg.eigvals(w.A).real) for w in (slow, fast)]
    np.testing.assert_allclose(poles[1], 2.0 * poles[0], rtol=1e-12)
    np.testing.assert_allclose(fast.stationary_sigma, slow.stationary_sigma, rtol=1e-9)
    for bad in (0.0, -3.0, float("nan")):
        with pytest.raises(ValueError, match="WindConfig.airspeed must be positive and finite"):
            WindConfig(airspeed=bad)
    # No turbulence: no spread and no gusts, whatever the state.
    calm = WindField(WindConfig.off(), 4, 0.1)
    np.testing.assert_array_equal(calm.stationary_sigma, np.zeros(3))
    np.testing.assert_array_equal(calm.axis_gusts(calm.initial_state(np.random.default_rng(0), 2)),
                                  np.zeros((2, 4, 3)))  # fmt: skip


def test_bad_wind_config():
    with pytest.raises(ValueError, match="model"):
        WindConfig(model="gusty")
    with pytest.raises(ValueError, match="w20"):
        WindConfig(w20=-1.0)
    with pytest.raises(ValueError, match="mean"):
        WindConfig(mean=(1.0, 2.0))
    with pytest.raises(ValueError, match="WindConfig.heading must be a real number"):
        WindConfig(heading="north")
    with pytest.raises(ValueError, match=r"WindConfig.mean\[1\]"):
        WindConfig(mean=(1.0, float("nan"), 0.0))


def test_a_mean_wind_is_bounded_as_w20_is():
    # A mean of 1e300 m/s was taken, and eq 3's drag overflowed the first step into NaN.
    from an_envs.wind import MAX_WIND_SPEED

    assert WindConfig(mean=(60.0, -80.0, 0.0)).mean == (60.0, -80.0, 0.0)  # 100 m/s: the most
    for mean in ((60.0, -80.5, 0.0), (0.0, 0.0, -101.0), (1e300, 0.0, 0.0)):
        with pytest.raises(ValueError, match=f"WindConfig.mean must be at most {MAX_WIND_SPEED}"):
            WindConfig(mean=mean)


def test_world_velocity_is_the_rotated_gusts_plus_the_mean():
    # velocity() folds the output map, the coherence weights and the heading into one product.
    config = WindConfig(mean=(1.0, -2.0, 0.5), heading=0.7)
    wind = WindField(config, n_drones=4, h=0.1)
    state = wind.initial_state(np.random.default_rng(3), 6)
    c, s = np.cos(0.7), np.sin(0.7)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    expected = wind.axis_gusts(state) @ rot.T + np.array([1.0, -2.0, 0.5])
    np.testing.assert_allclose(wind.velocity(state), expected, atol=1e-12)


@pytest.mark.parametrize("model", ["von_karman", "dryden"])
def test_shaping_filters_realised_as_scipy_tf2ss_does(model):
    # The filters' state-space form is built here, not by scipy.signal.tf2ss (whose import took
    # two thirds of `import an_envs`); it must be the same matrices, to the bit.
    for axis in range(3):
        for scale_time in (0.03, 1.7, 26.0, 300.0):
            num, den = shaping_filter(model, axis, scale_time)
            for got, want in zip(controller_canonical(num, den), signal.tf2ss(num, den)):
                assert got.shape == want.shape
                np.testing.assert_array_equal(got, want)
    with pytest.raises(ValueError, match="strictly proper"):
        controller_canonical([1.0, 2.0], [1.0, 3.0])


def test_importing_the_package_leaves_scipy_signal_alone():
    code = "import sys, an_envs; print('scipy.signal' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
