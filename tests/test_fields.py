"""Scalar fields of App. D (eq D1)."""

import math

import numpy as np
import pytest

from an_envs import fields
from an_envs.fields import D1Plume, Profile, as_field, paper_field

# Values of eq D1 worked out from the formula with the math module (not with this package).
HAND_VALUES = [
    ("seek_static", (25.0, 0.0, 0.0), 0.0, 125.0),
    ("seek_static", (30.0, 40.0, 50.0), 0.0, 203.5884190580909),
    ("seek_moving", (0.0, 0.0, 0.0), 100.0, 2.4703438835186655),
    ("iso_symmetric", (8.0, 0.0, 0.0), 0.0, 15.0),
    ("iso_symmetric", (10.0, -20.0, 100.0), 0.0, 23.072237815996694),
    ("iso_symmetric", (3.0, 4.0, -5.0), 0.0, 11.707317073170731),
    ("iso_asymmetric", (0.0, math.exp(3.0), 100.0), 0.0, 245.61922592339454),
    ("iso_asymmetric", (20.0, 10.0, 50.0), 0.0, 267.8921316345188),
    ("iso_overlapping", (0.0, 0.0, 100.0), 0.0, 13.447930469108933),
    ("iso_overlapping", (100.0, 0.0, 0.0), 0.0, 15.037406483790523),
    ("plume_1", (5.0, 5.0, 20.0), 0.0, 277.76875424980574),
    ("plume_2", (5.0, 5.0, 20.0), 0.0, 925.8958474993524),
]


@pytest.mark.parametrize("name, pos, t, expected", HAND_VALUES)
def test_paper_field_values_match_hand_computed_d1(name, pos, t, expected):
    assert paper_field(name).value(np.array(pos), t) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("name", fields.PAPER_FIELD_NAMES)
def test_gradient_matches_central_differences(name):
    rng = np.random.default_rng(0)
    pos = rng.uniform([-300, -300, -8.5], [300, 300, 600], (300, 3))
    assert_gradient_is_central_differences(paper_field(name), pos, rng.uniform(0, 600, 300))


def assert_gradient_is_central_differences(f, pos, t=0.0, h=1e-4) -> np.ndarray:
    """``f.gradient`` at ``pos``, ``t`` against central differences of ``f.value``; returns it."""
    fd = np.stack(
        [(f.value(pos + h * e, t) - f.value(pos - h * e, t)) / (2 * h) for e in np.eye(3)], -1
    )
    g = f.gradient(pos, t)
    np.testing.assert_allclose(g, fd, atol=1e-6 * np.abs(g).max())
    return g


def test_a_bent_clipped_plume_of_every_profile_kind_has_its_gradient_right():
    # The paper's fields use only some of a Profile's terms; a user's plume may use all of them:
    # an axis that snakes (a sine in z) and drifts (a rate), an amplitude that pulses in time,
    # and a z_max, above which the field is constant in z and so its z-gradient is zero.
    f = D1Plume(
        p1=Profile(offset=100.0, amplitude=10.0, period=50.0, phase=0.2),
        p2=Profile(amplitude=20.0, period=300.0, phase=0.3), p3=Profile(rate=0.2),
        p4=12.0, z_max=300.0,
    )  # fmt: skip
    rng = np.random.default_rng(1)
    pos = rng.uniform([-60, -60, -8.5], [60, 140, 500], (400, 3))
    g = assert_gradient_is_central_differences(f, pos, rng.uniform(0, 100, 400))
    assert (pos[:, 2] > 300.0).sum() > 100 and np.all(g[pos[:, 2] > 300.0, 2] == 0.0)
    u, h = np.linspace(0.0, 600.0, 7), 1e-4
    for profile in (f.p1, f.p2):
        fd = (profile(u + h) - profile(u - h)) / (2 * h)
        np.testing.assert_allclose(profile.derivative(u), fd, rtol=1e-6, atol=1e-9)


def test_a_source_is_static_only_if_it_moves_in_neither_x_nor_y():
    # The seeking judge caches a static source's place; a source drifting in y alone moves too.
    moving = Profile(rate=1.0)
    assert D1Plume().source_is_static and paper_field("seek_static").source_is_static
    assert not D1Plume(x_p=moving).source_is_static
    assert not D1Plume(y_p=moving).source_is_static
    assert not paper_field("seek_moving").source_is_static
    # An axis bending with altitude (p2, p3) leaves the source, the axis at z = 0, in place.
    assert paper_field("plume_2").source_is_static


def test_seven_sets_have_the_app_d_parameters():
    assert len(fields.PAPER_FIELD_NAMES) == 7
    p = paper_field("plume_2")
    # p2 = e^(0.035 z): the axis at z = 40 m is offset by e^1.4 in x.
    axis = np.array([math.exp(1.4), 0.0, 40.0])
    assert p.value(axis) == pytest.approx(1000.0 * math.exp(-0.08))
    moving = paper_field("seek_moving")
    assert moving.value(np.zeros(3), 0.0) == pytest.approx(250.0 / ((375.0 / 25.0) ** 2 + 1.0))


def test_overlapping_isosurface_is_connected_between_plumes():
    f = paper_field("iso_overlapping")
    # Along the line joining the plume axes, s >= 7 holds at z = 100 m all the way across.
    x = np.linspace(-100.0, 100.0, 201)
    line = np.stack([x, np.zeros_like(x), np.full_like(x, 100.0)], -1)
    assert f.value(line).min() > 7.0


def test_moving_source_speed_is_about_75_percent_of_3_m_s():
    t = np.linspace(0.0, 600.0, 60001)
    speed = np.hypot(
        fields.MOVING_SOURCE["x_p"].derivative(t), fields.MOVING_SOURCE["y_p"].derivative(t)
    )
    assert 0.70 < speed.mean() / 3.0 < 0.78
    assert speed.max() < 3.0


def test_never_nan_near_singularity_or_far_away():
    f = paper_field("iso_asymmetric") + paper_field("seek_static")
    pos = np.array([[0.0, 0.0, -10.0], [0.0, 0.0, -1e6], [1e12, -1e12, 1e9], [0, 0, -9.999]])
    assert np.all(np.isfinite(f.value(pos)))
    assert np.all(np.isfinite(f.gradient(pos)))


def test_composition_and_scaling():
    a, b = paper_field("iso_symmetric"), paper_field("seek_static")
    pos = np.array([[10.0, 5.0, 30.0], [-4.0, 2.0, 200.0]])
    np.testing.assert_allclose((a + 2.0 * b).value(pos), a.value(pos) + 2 * b.value(pos))
    np.testing.assert_allclose((a + 2.0 * b).gradient(pos), a.gradient(pos) + 2 * b.gradient(pos))


def test_callable_field_gets_a_finite_difference_gradient():
    f = as_field(lambda p, t: 3.0 * p[..., 0] - p[..., 2] ** 2)
    g = f.gradient(np.array([[1.0, 2.0, 3.0]]))
    np.testing.assert_allclose(g, [[3.0, 0.0, -6.0]], atol=1e-6)


def test_bad_field_inputs():
    with pytest.raises(ValueError, match="unknown field name 'plume_3'"):
        paper_field("plume_3")
    with pytest.raises(ValueError, match="z_min"):
        D1Plume(1.0, z_min=-10.0)
    with pytest.raises(ValueError, match="p4"):
        D1Plume(1.0, p4=-2.0)
    with pytest.raises(ValueError, match="pos must have shape"):
        paper_field("seek_static").value(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="period"):
        Profile(amplitude=1.0, period=0.0)
    # Strings once reached math.isfinite (a TypeError naming nothing).
    with pytest.raises(ValueError, match="D1Plume.p4"):
        D1Plume(1.0, p4="wide")
    with pytest.raises(ValueError, match="D1Plume.p2 must be a real number"):
        D1Plume(1.0, p2="east")
    with pytest.raises(ValueError, match="Profile.offset must be a real number"):
        Profile(offset="1")
    with pytest.raises(ValueError, match="Profile.period must be positive"):
        Profile(amplitude=1.0, period=float("nan"))
    for period in (None, [3.0], "10"):  # float() refuses the first two, and a string is refused
        with pytest.raises(ValueError, match=r"Profile.period must be positive \(or inf\)"):
            Profile(amplitude=1.0, period=period)
    with pytest.raises(ValueError, match="field must be a paper field name, a field object or a "
                                         "callable, got 3"):  # fmt: skip
        as_field(3)
    # A callable must give one value per position; a vector per position is named.
    wrong = as_field(lambda p, t: p)
    with pytest.raises(
        ValueError, match=r"field callable returned shape \(2, 3\), expected \(2,\)"
    ):
        wrong.value(np.zeros((2, 3)))
    # Fields add to fields and scale by finite real numbers, NumPy's among them; anything
    # else is Python's TypeError (an array times a field was an object array of fields), and
    # a NaN or infinite scale (a field of NaN everywhere) is named.
    f = paper_field("seek_static")
    for bad in (lambda: f + 3.0, lambda: f * "2", lambda: f * np.ones(3), lambda: np.ones(3) * f,
                lambda: True * f):  # fmt: skip
        with pytest.raises(TypeError):
            bad()
    for k in (np.float32(2.0), np.int64(2), 2, 2.0):
        assert (k * f).value(np.zeros(3)) == (f * k).value(np.zeros(3)) == 2 * f.value(np.zeros(3))
    for k in (float("nan"), np.inf):
        with pytest.raises(ValueError, match="a field's scale factor must be finite"):
            f * k
    plume = paper_field("plume_1")
    with pytest.raises(ValueError, match="z has a non-finite entry"):
        plume.axis(np.nan)  # was a silent NaN
    with pytest.raises(ValueError, match=r"point must have shape \(B, 3\)"):
        plume.axis_offset(np.zeros(3))  # was an IndexError


def test_composed_fields_check_their_parts_and_sum_adds_fields():
    # sum() starts from 0, which no field added to; and the composed fields took anything
    # (a number as a field, a NaN scale, a step of 0), to fail or give NaN only in flight.
    a, b = D1Plume(1.0), D1Plume(2.0, p2=5.0)
    pos = np.array([[1.0, 2.0, 3.0], [-4.0, 0.5, 20.0]])
    np.testing.assert_array_equal(sum([a, b]).value(pos), (a + b).value(pos))
    assert sum([a]) is a
    for bad in (lambda: 1 + a, lambda: False + a, lambda: 0.0 + a):
        with pytest.raises(TypeError):
            bad()
    assert fields.SumField([a, b]).terms == (a, b)
    refused = [
        (lambda: fields.SumField(()), "SumField.terms must hold at least one field, got none"),
        (lambda: fields.SumField(a), "SumField.terms must be a tuple or list of fields, got D1"),
        (lambda: fields.SumField((a, 3)), r"SumField.terms\[1\] must be a field, with value"),
        (lambda: fields.SumField((a, D1Plume)), r"SumField.terms\[1\] must be a field, with "),
        (lambda: fields.ScaledField(3, 2.0), "ScaledField.base must be a field, with value"),
        (lambda: fields.ScaledField(a, np.nan), "ScaledField.k must be finite"),
        (lambda: fields.ScaledField(a, "2"), "ScaledField.k must be a real number"),
        (lambda: fields.CallableField(3), r"CallableField.fn must be a callable f\(pos, t\)"),
        (lambda: fields.CallableField(lambda p, t: p[..., 0], step=0.0),
         "CallableField.step must be positive"),
        (lambda: as_field(D1Plume), "field must be a field object, not the class D1Plume"),
    ]  # fmt: skip
    for call, match in refused:
        with pytest.raises(ValueError, match=f"^{match}"):
            call()


def test_a_bad_time_is_named_never_a_silent_nan():
    # The moving source's field depends on t: a NaN time once gave NaN values and gradients.
    field = paper_field("seek_moving")
    pos = np.zeros((2, 3)) + 10.0
    bad = [
        (np.nan, "t has a non-finite entry nan"),
        (np.inf, "t has a non-finite"),
        ("now", "t must be numeric"),
        (np.zeros(3), r"t must broadcast with the positions'"),
    ]
    for t, match in bad:
        for method in (field.value, field.gradient):
            with pytest.raises(ValueError, match=match):
                method(pos, t)
    assert field.value(pos, np.array([[0.0], [60.0]])).shape == (2, 2)  # every point, each t
    # One point at five times: five values, a field constant in time included.
    static, times = paper_field("seek_static"), np.arange(5.0)
    np.testing.assert_array_equal(static.value(pos[0], times), np.full(5, static.value(pos[0])))
    assert static.gradient(pos[0], times).shape == (5, 3)
    assert field.value(pos[0], times).shape == (5,)


def test_line_plume_is_straight_peaks_at_its_source_and_ends():
    plume = fields.LinePlume(source=(10.0, 0.0, 50.0), direction=(3.0, 4.0, 0.0), length=500.0,
                             p1=200.0, width=20.0)  # fmt: skip
    u = np.array([0.6, 0.8, 0.0])
    src = np.array([10.0, 0.0, 50.0])
    along = src + np.outer([0.0, 100.0, 250.0, 500.0, 600.0], u)
    np.testing.assert_allclose(plume.value(along), [200.0, 160.0, 100.0, 0.0, 0.0])
    side = along[1] + 20.0 * np.array([0.0, 0.0, 1.0])  # one width off the axis: half strength
    assert plume.value(side) == pytest.approx(80.0)
    assert plume.value(src - 20.0 * u) == pytest.approx(100.0)  # rounded cap upstream
    dist, tangent = plume.axis_offset(np.stack([side, along[2]]))
    np.testing.assert_allclose(dist, [20.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(tangent, [u, u])


# seek_moving: an axis that moves with time, so that one row's path must take its own t too.
@pytest.mark.parametrize("name", ["plume_1", "plume_2", "seek_moving"])
def test_d1_axis_offset_measures_from_the_axis_and_one_row_has_the_batch_bits(name):
    plume = paper_field(name)
    rng = np.random.default_rng(2)
    z = rng.uniform(-20.0, 1200.0, 50)
    z[:4] = (-12.0, plume.z_min, plume.z_max, 6000.0)  # each side of both clips, and on them
    t = rng.uniform(0.0, 600.0, 50)
    on_axis = np.column_stack([plume.axis(z, t), z])
    dist, tangent = plume.axis_offset(on_axis, t)
    np.testing.assert_allclose(dist, 0.0, atol=1e-9)
    np.testing.assert_allclose(tangent, plume.axis_tangent(z), rtol=1e-15)
    # Off the axis by 7 m along a direction perpendicular to the tangent: 7 m, to first order.
    side = np.cross(tangent, [0.0, 0.0, 1.0]) + np.cross(tangent, [1.0, 0.0, 0.0]) * 1e-3
    side /= np.linalg.norm(side, axis=-1, keepdims=True)
    off, _ = plume.axis_offset(on_axis + 7.0 * side, t)
    np.testing.assert_allclose(off, 7.0, rtol=1e-3)
    # One cluster (the single env's judge) takes a scalar path; it must give the batch's bits.
    points = on_axis + rng.normal(0.0, 30.0, on_axis.shape)
    dist, tangent = plume.axis_offset(points, t)
    for i in range(len(z)):
        for ti in (t[i : i + 1], float(t[i])):
            d1, t1 = plume.axis_offset(points[i : i + 1], ti)
            assert d1.shape == (1,) and t1.shape == (1, 3)
            assert d1.tobytes() == dist[i : i + 1].tobytes()
            assert t1.tobytes() == tangent[i : i + 1].tobytes()


def test_line_plume_gives_one_point_the_bits_of_its_row_in_a_batch():
    # Its projection on the axis was a BLAS matrix-vector product, whose kernels gave 9 rows of
    # these 200 other offsets than alone: the plume judge of a single env and of a vector env
    # disagreed in the last bit.
    plume = fields.LinePlume(source=(0.0, 0.0, 10.0), direction=(0.3, 1.0, 0.2), length=400.0)
    points = np.random.default_rng(0).uniform(-300.0, 300.0, (200, 3))
    dist, tangent = plume.axis_offset(points)
    values = plume.value(points[:, None, :])
    for i in range(len(points)):
        d1, t1 = plume.axis_offset(points[i : i + 1])
        assert d1.tobytes() == dist[i : i + 1].tobytes()
        assert t1.tobytes() == tangent[i : i + 1].tobytes()
        assert plume.value(points[i : i + 1, None, :]).tobytes() == values[i : i + 1].tobytes()


@pytest.mark.parametrize("name", fields.PAPER_FIELD_NAMES)
def test_gradient_at_one_point_has_the_bits_of_its_row_in_a_batch(name):
    # One point (the mapping judge's true gradient, every step) takes a scalar path. Points
    # below the plume's z_min, above the ground's decay kink and beyond z_max exercise each
    # branch; the moving and bent plumes, the time and altitude profiles.
    field = paper_field(name)
    rng = np.random.default_rng(3)
    pos = rng.uniform([-500.0, -500.0, -30.0], [500.0, 500.0, 1500.0], (60, 3))
    pos[:3, 2] = (-12.0, 0.0, 6000.0)
    t = rng.uniform(0.0, 600.0, 60)
    batch = field.gradient(pos, t)
    for i in range(len(pos)):
        for ti in (t[i : i + 1], float(t[i])):
            one = field.gradient(pos[i : i + 1], ti)
            assert one.shape == (1, 3) and one.dtype == np.float64
            assert one.tobytes() == batch[i : i + 1].tobytes(), (i, one, batch[i])


@pytest.mark.parametrize("name", fields.PAPER_FIELD_NAMES)
def test_one_clusters_values_have_the_bits_of_its_row_in_a_batch(name):
    # One cluster's drones at one time (a single env's truth and samples) take a float path;
    # it must read the field as the cluster's row of a batch does, for every time and altitude
    # profile, and at drones below z_min, at the decay's kink and beyond z_max.
    field = paper_field(name)
    rng = np.random.default_rng(5)
    for n in (4, 9):
        pos = rng.uniform([-500.0, -500.0, -30.0], [500.0, 500.0, 1500.0], (12, n, 3))
        pos[0, :3, 2] = (-12.0, 0.0, 6000.0)
        t = rng.uniform(0.0, 600.0, 12)
        batch = fields.raw_value(field, pos, t[:, None])
        for b in range(len(pos)):
            one = fields.raw_value(field, pos[b : b + 1], t[b : b + 1, None])
            assert one.shape == (1, n) and one.dtype == np.float64
            assert one.tobytes() == batch[b : b + 1].tobytes(), (b, one, batch[b])
            assert one.tobytes() == field.value(pos[b : b + 1], t[b]).tobytes()


def test_line_plume_gradient_matches_central_differences():
    plume = fields.LinePlume(source=(0.0, 0.0, 60.0), direction=(1.0, 0.5, 0.2), length=400.0,
                             taper=150.0)  # fmt: skip
    rng = np.random.default_rng(1)
    pos = rng.uniform([-60, -80, 0], [420, 280, 160], (300, 3))
    assert_gradient_is_central_differences(plume, pos, h=1e-5)


def test_line_plume_rejects_bad_shapes():
    with pytest.raises(ValueError, match="direction"):
        fields.LinePlume(direction=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="width"):
        fields.LinePlume(width=-1.0)
    with pytest.raises(ValueError, match="taper"):
        fields.LinePlume(length=100.0, taper=200.0)


def test_a_plumes_lengths_are_bounded_and_the_bounds_evaluate_finite():
    # Each of these was taken and gave NaN or an error from deep inside: a D1 width of 1e-300 m
    # (a ZeroDivisionError), a D1 axis 1e300 m off (a NaN gradient everywhere), a line plume
    # 1e300 m wide (an OverflowError), and one along (1e300, 1e300, 0) (a direction of 0).
    from an_envs._validation import MAX_LENGTH
    from an_envs.fields import MIN_PLUME_WIDTH, D1Plume, LinePlume, Profile

    for kwargs, match in [
        ({"p4": 1e-300}, r"D1Plume.p4 \(plume width\) must be from 1e-12 to 1e\+12 m"),
        ({"p4": 2e12}, r"D1Plume.p4 \(plume width\) must be from"),
        ({"p2": 1e300}, r"D1Plume.p2 must lie within \+-1e\+12 m"),
        ({"y_p": -2e12}, r"D1Plume.y_p must lie within"),
        ({"x_p": Profile(offset=1.0, amplitude=-2e12, period=10.0)}, "D1Plume.x_p's amplitude"),
        ({"p3": Profile(exp_scale=1e300, exp_rate=0.035)}, "D1Plume.p3's exp_scale"),
    ]:  # fmt: skip
        with pytest.raises(ValueError, match=match):
            D1Plume(**kwargs)
    for kwargs, match in [
        ({"width": 1e300}, "LinePlume.width must be at most 1e\\+12 m"),
        ({"width": 1e-13}, "LinePlume.width must be at least 1e-12 m"),
        ({"length": 1e300}, "LinePlume.length must be at most"),
        ({"source": (0.0, -1e300, 0.0)}, r"LinePlume.source has an entry"),
    ]:
        with pytest.raises(ValueError, match=match):
            LinePlume(**kwargs)
    assert LinePlume(direction=(1e300, 1e300, 0.0)).direction == pytest.approx(
        (0.5**0.5, 0.5**0.5, 0.0))  # fmt: skip
    assert LinePlume(direction=(5e-324, 0.0, 0.0)).direction == (1.0, 0.0, 0.0)
    pos = np.random.default_rng(0).uniform(-500.0, 800.0, (2000, 3))
    pos[0] = (0.0, 0.0, 50.0)  # on the axes
    for f in (
        D1Plume(p4=MIN_PLUME_WIDTH),
        D1Plume(p4=MAX_LENGTH),
        D1Plume(p2=MAX_LENGTH),
        D1Plume(x_p=-MAX_LENGTH, y_p=MAX_LENGTH),
        LinePlume(width=MIN_PLUME_WIDTH),
        LinePlume(width=MAX_LENGTH, length=MAX_LENGTH),
        LinePlume(source=(MAX_LENGTH,) * 3),
    ):
        assert np.isfinite(f.value(pos, 0.0)).all() and np.isfinite(f.gradient(pos, 0.0)).all()


def test_the_prisms_ring_sees_d1_plumes_rise_outward_below_a_peak():
    """docs/paper-notes.md: one arm off the axis, D1's value rises with altitude up to z = 93 m
    (plume_1, 35 m) or 73 m (plume_2, 25 m), so eq 23's ring-only descent leads inward below it.
    """
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "plume_ring_profile.py"
    spec = importlib.util.spec_from_file_location("plume_ring_profile", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    z = np.linspace(0.0, 400.0, 401)
    for name, arm, peak in (("plume_1", 35.0, 93.0), ("plume_2", 25.0, 73.0)):
        on, off = example.ring_profile(name, arm, z)
        assert abs(z[np.argmax(off)] - peak) <= 1.0
        assert np.all(np.diff(on) < 0)  # the axis itself falls outward all the way
        below, above = z < peak - 1.0, z > peak + 1.0
        assert np.all(np.diff(off[below]) > 0) and np.all(np.diff(off[above]) < 0)


def test_value_bounds_hold_every_value_a_field_takes_and_a_plume_reaches_its_amplitude():
    # What the isosurface tasks check s_des against (tests/test_envs.py): D1 lies in [0, p1],
    # a sum within its terms' bounds summed, a scaled field within its base's times k.
    from an_envs.fields import D1Plume, LinePlume, value_bounds

    rng = np.random.default_rng(0)
    points = rng.uniform([-600, -600, -9], [600, 600, 900], size=(20000, 3))
    a, b = D1Plume(p1=10.0, p4=20.0), D1Plume(p1=20.0, p4=5.0)
    cases = [paper_field(n) for n in fields.PAPER_FIELD_NAMES if n != "seek_moving"]
    cases += [a + b, -2.0 * (a + b), a + (-1.0) * b]
    for f in cases:
        lo, hi = value_bounds(f)
        values = f.value(np.vstack([points, [[0.0, 0.0, 0.0], [0.0, 0.0, -5.0]]]))
        assert lo <= values.min() and values.max() <= hi, (f, lo, hi)
    # A plume reaches its amplitude on its axis at z = 0; two on one axis reach their sum.
    assert value_bounds(b) == (0.0, 20.0) and b.value(np.zeros(3)) == pytest.approx(20.0)
    assert value_bounds(a + b) == (0.0, 30.0) and (a + b).value(np.zeros(3)) == pytest.approx(30)
    assert value_bounds(-2.0 * (a + b)) == (-60.0, 0.0)
    # No bound is known for a growing amplitude, a line plume or a callable.
    assert value_bounds(paper_field("seek_moving")) is None
    assert value_bounds(LinePlume(source=(0, 0, 0), direction=(1, 0, 0), length=100.0)) is None
    assert value_bounds(as_field(lambda p, t: p[..., 0])) is None
