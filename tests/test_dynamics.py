"""AR.Drone vehicle model (eq 2, App. A) and ram drag (eq 3)."""

import numpy as np
import pytest

from an_envs.dynamics import DroneState, VehicleModel, VehicleParams, ram_drag_coefficient


def test_eq3_drag_coefficient_from_table_ii():
    assert ram_drag_coefficient() == pytest.approx(0.4506, abs=1e-4)


def test_max_climb_rate_is_ku_over_kv():
    assert VehicleParams().max_speeds[2] == pytest.approx(6.63 / 7.56)
    assert VehicleParams().max_speeds[2] == pytest.approx(0.877, abs=1e-3)


def run(params, u, wind, h, steps, yaw0=0.3):
    model = VehicleModel(params, h)
    state = DroneState.at_rest(np.zeros((1, 1, 3)), np.full((1, 1), yaw0))
    for _ in range(steps):
        state = model.step(state, u, wind)
    return state


def test_steady_speed_under_constant_command_matches_the_model():
    p = VehicleParams()
    u = np.array([[[0.5, -0.3, 0.4, 0.0]]])
    s = run(p, u, np.zeros((1, 1, 3)), 0.1, 400, yaw0=0.0)
    expected = np.asarray(p.ku[:3]) / np.asarray(p.kv[:3]) * u[0, 0, :3]
    np.testing.assert_allclose(s.vel[0, 0], expected, rtol=1e-9)


def test_a_drone_with_no_command_drifts_downwind_at_d_over_m_kv():
    # Eqs 2-3 with Sec. II's M = 0.42 kg, App. A's Kv and Table II's ram drag: in a steady wind
    # V with u = 0 (heading 0, so body and world axes agree), Kv v = D / M once settled.
    wind = np.array([[[2.0, -1.0, 0.5]]])
    s = run(VehicleParams(), np.zeros((1, 1, 4)), wind, 0.1, 2000, yaw0=0.0)
    expected = ram_drag_coefficient() * wind[0, 0] / (0.42 * np.array([1.43, 0.84, 7.56]))
    np.testing.assert_allclose(s.vel[0, 0], expected, rtol=1e-9)


def test_yaw_rate_settles_at_ku_over_kv():
    p = VehicleParams()
    s = run(p, np.array([[[0.0, 0.0, 0.0, 0.2]]]), np.zeros((1, 1, 3)), 0.1, 400)
    assert s.yaw_rate[0, 0] == pytest.approx(1.89 / 0.54 * 0.2, rel=1e-9)


def test_heading_follows_its_channel_of_eq_2_in_closed_form():
    # psi'' = Ku_psi u - Kv_psi psi' from rest: psi' = (Ku u / Kv)(1 - e^{-Kv t}) and
    # psi = psi0 + (Ku u / Kv)(t - (1 - e^{-Kv t}) / Kv), whatever the substep.
    p = VehicleParams()
    ku, kv, u, T = p.ku[3], p.kv[3], 0.2, 4.0
    s = run(p, np.array([[[0.0, 0.0, 0.0, u]]]), np.zeros((1, 1, 3)), 2.0, 2, yaw0=0.3)
    settled = ku * u / kv
    assert s.yaw_rate[0, 0] == pytest.approx(settled * (1 - np.exp(-kv * T)), rel=1e-12)
    assert s.yaw[0, 0] == pytest.approx(0.3 + settled * (T - (1 - np.exp(-kv * T)) / kv),
                                        rel=1e-12)  # fmt: skip


def _held_response_to_800_digits(k, h):
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = 800  # h - gain, about k h^2 / 2, takes 600 of them at k h = 1e-300
        k, h = Decimal(k), Decimal(h)
        decay = (-k * h).exp()
        gain = (1 - decay) / k
        return float(decay), float(gain), float((h - gain) / k)


@pytest.mark.parametrize("h", [0.05, 0.01, 2.0])
def test_held_command_response_is_exact_to_rounding_at_any_damping(h):
    # 1 - e^{-k h} and h - gain cancel as k h falls: written as the closed form, the position
    # term was 3e-5 off at k h = 1e-6, 22 % at 1e-8 and of the wrong sign at 1e-10.
    from an_envs.dynamics import held_command_response

    ks = np.array([7.56, 1.43, 0.54, 1e-2, 1e-4, 1e-6, 1e-9, 1e-12, 1e-20, 1e-300])
    want = np.array([_held_response_to_800_digits(k, h) for k in ks]).T
    np.testing.assert_allclose(held_command_response(ks, h), want, rtol=1e-12, atol=0)
    for k, row in zip(ks, want.T):  # a number as its row of an array
        np.testing.assert_allclose(held_command_response(float(k), h), row, rtol=1e-12, atol=0)


def test_a_lightly_damped_drone_flies_as_the_undamped_integrator():
    # Kv must be positive; at 1e-9 a held command from rest gives v = Ku u t and p = Ku u t^2 / 2
    # to 1e-9. The closed form's cancellation moved that drone 52 m backwards a 0.05 s substep.
    p = VehicleParams(kv=(1e-9,) * 4)
    ku, T = np.asarray(p.ku), 2.0
    for u in ([0.4, -0.7, 0.9, 0.0], [0.0, 0.0, 0.0, 0.2]):  # turning, the body frame turns
        u = np.array(u)
        s = run(p, u[None, None], np.zeros((1, 1, 3)), 0.05, 40, yaw0=0.0)
        np.testing.assert_allclose(s.vel[0, 0], ku[:3] * u[:3] * T, rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(s.pos[0, 0], ku[:3] * u[:3] * T**2 / 2, rtol=1e-8, atol=1e-12)
        assert s.yaw_rate[0, 0] == pytest.approx(ku[3] * u[3] * T, rel=1e-8, abs=1e-12)
        assert s.yaw[0, 0] == pytest.approx(ku[3] * u[3] * T**2 / 2, rel=1e-8, abs=1e-12)


def rk4_reference(params, u, wind, yaw, T, h=1e-3):
    ku, kv = np.asarray(params.ku), np.asarray(params.kv)
    c = params.drag_coefficient / params.mass
    rot = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])

    def deriv(x):
        v = x[3:]
        vb = rot.T @ v
        drag = c * (wind - v) if params.drag == "airspeed" else c * wind
        acc = rot @ (ku[:3] * u[:3] - kv[:3] * vb) + drag
        return np.concatenate([v, acc])

    x = np.zeros(6)
    for _ in range(round(T / h)):
        k1 = deriv(x)
        k2 = deriv(x + h / 2 * k1)
        k3 = deriv(x + h / 2 * k2)
        k4 = deriv(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


@pytest.mark.parametrize("drag", ["wind", "airspeed"])
def test_exact_integration_matches_fine_step_reference(drag):
    params = VehicleParams(drag=drag)
    u = np.array([0.4, -0.7, 0.9, 0.0])
    wind = np.array([1.5, -2.0, 0.7])
    ref = rk4_reference(params, u, wind, yaw=0.3, T=4.0)
    # Two 2 s substeps: the closed form does not care how long a step is.
    s = run(params, u[None, None], wind[None, None], 2.0, 2, yaw0=0.3)
    np.testing.assert_allclose(s.pos[0, 0], ref[:3], atol=1e-9)
    np.testing.assert_allclose(s.vel[0, 0], ref[3:], atol=1e-9)


@pytest.mark.parametrize("wrap_yaw", [False, True])
@pytest.mark.parametrize("drag", ["wind", "airspeed"])
def test_a_single_cluster_steps_as_its_row_of_a_batch(drag, wrap_yaw):
    # B = 1 runs eq 2 on Python floats, a batch on arrays: one definition, the same bits. With
    # wrap_yaw, one cluster wraps its headings on floats and a batch with wrap_angle.
    rng = np.random.default_rng(4)
    model = VehicleModel(VehicleParams(drag=drag), 0.05)
    B, n = 5, 4
    state = DroneState(rng.normal(0, 50, (B, n, 3)), rng.uniform(-np.pi, np.pi, (B, n)),
                       rng.normal(0, 3, (B, n, 3)), rng.normal(0, 0.5, (B, n)))  # fmt: skip
    state.yaw[:, 0] = (np.pi - 1e-4, -np.pi + 1e-4, 3 * np.pi, -7.0, np.pi)  # wrapped or at pi
    state.yaw_rate[:, 0] = (2.0, -2.0, 0.0, 0.0, 0.0)
    u, wind = rng.uniform(-1, 1, (B, n, 4)), rng.normal(0, 4, (B, n, 3))
    batched = model.advance(state, u, wind, 2, wrap_yaw)
    if wrap_yaw:
        assert ((batched.yaw >= -np.pi) & (batched.yaw < np.pi)).all()
    else:
        assert batched.yaw[0, 0] > np.pi and batched.yaw[2, 0] > np.pi
    for b in range(B):
        one = DroneState(state.pos[b : b + 1], state.yaw[b : b + 1], state.vel[b : b + 1],
                         state.yaw_rate[b : b + 1])  # fmt: skip
        single = model.advance(one, u[b : b + 1], wind[b : b + 1], 2, wrap_yaw)
        for name in ("pos", "yaw", "vel", "yaw_rate"):
            got, want = getattr(single, name), getattr(batched, name)[b : b + 1]
            assert got.shape == want.shape
            np.testing.assert_array_equal(got, want)
    assert not np.shares_memory(batched.pos, state.pos)


@pytest.mark.parametrize("k", [3, 4])
def test_body_frame_of_one_cluster_is_its_row_of_a_batch(k):
    # B = 1 rotates on Python floats, a batch on arrays: one definition, the same bits.
    from an_envs.dynamics import body_frame, to_body

    rng = np.random.default_rng(7)
    vec, yaw = rng.normal(0, 3, (6, 9, k)), rng.uniform(-4, 4, (6, 9))
    batched = body_frame(vec, yaw)
    np.testing.assert_array_equal(batched, to_body(vec, yaw))
    for b in range(6):
        one = body_frame(vec[b : b + 1], yaw[b : b + 1])
        assert one.shape == (1, 9, k)
        np.testing.assert_array_equal(one, batched[b : b + 1])
    # F(psi)^T turns a world +x vector by -psi: at psi = 90 degrees it points along body -y.
    np.testing.assert_allclose(body_frame(np.array([[[1.0, 0.0, 0.0]]]), np.array([[np.pi / 2]])),
                               [[[0.0, -1.0, 0.0]]], atol=1e-15)  # fmt: skip


def test_saturation_clips_autopilot_command():
    u = np.array([[[5.0, -3.0, 0.2, 1.5]]])
    np.testing.assert_array_equal(
        VehicleModel(VehicleParams(), 0.1).saturate(u), [[[1, -1, 0.2, 1]]]
    )
    free = VehicleModel(VehicleParams(saturate=False), 0.1)
    np.testing.assert_array_equal(free.saturate(u), u)


def test_bad_vehicle_parameters():
    with pytest.raises(ValueError, match="mass"):
        VehicleParams(mass=-1.0)
    with pytest.raises(ValueError, match="drag"):
        VehicleParams(drag="quadratic")
    with pytest.raises(ValueError, match="ku"):
        VehicleParams(ku=(1.0, 2.0, 3.0))
    # A lone number or None was len()'s TypeError, naming nothing; a ragged list NumPy's
    # "inhomogeneous shape"; a string of four characters is no four gains.
    for bad in (2.0, None, "abcd", [[1.0], [1.0, 2.0]], [[1.0]] * 4):
        for name in ("ku", "kv"):
            with pytest.raises(ValueError, match=rf"^VehicleParams.{name} must be a sequence of "):
                VehicleParams(**{name: bad})
    # A switch is one of the two booleans: "no" was read as True.
    for bad in ("no", None, 0.5, 1):
        with pytest.raises(ValueError, match="^VehicleParams.saturate must be True or False"):
            VehicleParams(saturate=bad)
    with pytest.raises(ValueError, match="substep"):
        VehicleModel(VehicleParams(), 0.0)
    for bad in ("0.45", None, -1.0, np.nan):  # was math.isfinite's TypeError for the first two
        with pytest.raises(ValueError, match="VehicleParams.drag_coefficient must be non-neg"):
            VehicleParams(drag_coefficient=bad)


def test_wrapping_one_float_gives_wrap_angles_bits():
    from an_envs._validation import wrap_angle, wrap_angle_float

    rng = np.random.default_rng(0)
    a = np.concatenate([rng.uniform(-50, 50, 2000), rng.normal(0, 1e6, 200),
                        np.array([np.pi, -np.pi, 0.0, -0.0, 2 * np.pi, -3 * np.pi, 1e300, 5e-324,
                                  np.nextafter(np.pi, 0), np.nextafter(-np.pi, -4)])])  # fmt: skip
    np.testing.assert_array_equal([wrap_angle_float(x) for x in a.tolist()], wrap_angle(a))
    for bad in (np.nan, np.inf, -np.inf):  # NaN, as wrap_angle gives, not an error
        with np.errstate(invalid="ignore"):
            assert np.isnan(wrap_angle_float(bad)) and np.isnan(wrap_angle(bad))
