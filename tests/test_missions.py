"""Mission judges: isosurface-mapping transitions (eqs 17-22) and plume success (eqs 27, 36)."""

import dataclasses

import numpy as np
import pytest
from conftest import assert_judged_alone_as_in_batch

from an_envs.envs.tasks import PlumeFollowing, Truth
from an_envs.fields import LinePlume, paper_field
from an_envs.missions import DONE, LOCATE, MAP, MappingParams, MappingTracker, plume_prominence

PARAMS = MappingParams(s_des=8.0, n_hat=(0, 0, 1), delta_n=-110.0)


def update(tracker, p, s=8.0, gradient=(1.0, 0.0, 0.0)):
    return tracker.update(np.array([p], float), np.array([s]), np.array([gradient]))


def orbit(tracker, z, radius=80.0, steps=400, s=8.0, turns=1.0, gradient=(1.0, 0.0, 0.0),
          start=0.0, drift=0.0):  # fmt: skip
    # ``turns`` of a circle about the z axis at altitude z, in ``steps`` steps from angle
    # ``start``; its centre moves ``drift`` m along x per revolution.
    events = []
    for k in range(steps + 1):
        a = 2 * np.pi * turns * k / steps
        p = (radius * np.cos(start + a) + drift * a / (2 * np.pi), radius * np.sin(start + a), z)
        events.append(update(tracker, p, s, gradient))
    return events


def test_transition_a_sets_n_des_to_the_projection_on_arrival():
    tr = MappingTracker(PARAMS, 1)
    p = np.array([[0.0, 0.0, 650.0]])
    ev = tr.update(p, np.array([7.0]), np.array([[1.0, 0, 0]]))
    assert not ev["surface_reached"][0] and tr.phase[0] == LOCATE  # |8 - 7| > 0.25
    ev = tr.update(p, np.array([7.9]), np.array([[1.0, 0, 0]]))
    assert ev["surface_reached"][0] and tr.phase[0] == MAP and tr.n_des[0] == 650.0


def test_transition_b_needs_a_full_revolution_back_near_the_start():
    tr = MappingTracker(PARAMS, 1)
    half = orbit(tr, 650.0, turns=0.5, steps=200)
    assert not any(e["slice_completed"][0] for e in half)
    rest = orbit(tr, 650.0, turns=0.5, steps=200, start=np.pi)  # the circle's second half
    done = [e["slice_completed"][0] for e in half + rest]
    assert sum(done) == 1
    assert tr.slices[0] == 1 and tr.n_des[0] == pytest.approx(650.0 - 110.0)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_slice_about_any_coordinate_axis_completes_after_one_revolution(axis):
    # iso-map-C slices along Y, and a user's n_hat may be X: each slice plane needs a basis.
    n_hat = np.eye(3)[axis]
    tr = MappingTracker(MappingParams(s_des=8.0, n_hat=tuple(n_hat), delta_n=-110.0), 1)
    u, v = np.eye(3)[(axis + 1) % 3], np.eye(3)[(axis + 2) % 3]
    done = []
    for k in range(401):
        a = 2 * np.pi * k / 400
        p = 300.0 * n_hat + 80.0 * (np.cos(a) * u + np.sin(a) * v)
        done.append(update(tr, p, 8.0, gradient=tuple(u))["slice_completed"][0])
    assert sum(done) == 1 and done.index(True) >= 389
    assert np.isfinite(tr.turned).all() and tr.n_des[0] == pytest.approx(300.0 - 110.0)


def test_each_slice_counts_its_own_revolution_from_its_own_start():
    # The next slice (eq 21's plane, 110 m lower) starts afresh: its turn, its first chord and
    # its direction owe nothing to the slice before, so it completes as a tracker that has
    # flown nothing else would, on the same orbit.
    tr = MappingTracker(PARAMS, 1)
    assert sum(e["slice_completed"][0] for e in orbit(tr, 650.0)) == 1
    second = [e["slice_completed"][0] for e in orbit(tr, 540.0, start=np.pi / 2)]
    fresh = MappingTracker(PARAMS, 1)
    alone = [e["slice_completed"][0] for e in orbit(fresh, 540.0, start=np.pi / 2)]
    assert second == alone and sum(second) == 1 and tr.slices[0] == 2
    # Not before the path has turned 2 pi - rho_threshold (350 degrees: step 389 of 400).
    assert second.index(True) >= 389


@pytest.mark.parametrize("s, reached", [(7.76, True), (8.24, True), (7.74, False), (8.26, False)])
def test_transition_a_takes_a_mean_reading_within_s_threshold_of_s_des(s, reached):
    tr = MappingTracker(PARAMS, 1)  # eq 17: |s_des - s_cluster| < 0.25, on either side
    assert update(tr, (0.0, 0.0, 650.0), s)["surface_reached"][0] == reached
    assert tr.phase[0] == (MAP if reached else LOCATE)


def test_a_slice_starts_only_on_the_surface_and_within_n_threshold_of_its_plane():
    # Eqs 17-18. Transition A sets n_des to the arrival's projection, so the first slice starts
    # on arrival; after it, n_des = 540 m and the next waits for the surface and that plane.
    tr = MappingTracker(PARAMS, 1)
    assert update(tr, (80.0, 0.0, 650.0))["slice_started"][0]
    rest = orbit(tr, 650.0, steps=200)
    assert tr.slices[0] == 1 and not tr.started[0] and tr.n_des[0] == pytest.approx(540.0)
    assert not any(e["slice_started"][0] for e in rest)
    off_plane = orbit(tr, 540.0 + 15.0, steps=50, turns=0.25)  # 15 m off: eq 18 fails
    off_surface = orbit(tr, 540.0 + 5.0, steps=50, turns=0.25, s=8.3)  # eq 17 fails
    assert not any(e["slice_started"][0] for e in off_plane + off_surface)
    assert update(tr, (80.0, 0.0, 545.0))["slice_started"][0]  # 5 m off, on the surface


def test_transition_b_needs_the_revolution_to_end_within_delta_threshold_of_its_start():
    # Eq 19: a full revolution 70 m from where the slice started is no slice; 30 m from it is.
    far = MappingTracker(PARAMS, 1)
    events = orbit(far, 650.0, steps=420, turns=1.05, drift=70.0)
    assert not any(e["slice_completed"][0] for e in events)
    assert abs(far.turned[0]) >= 2 * np.pi - PARAMS.rho_threshold  # it did turn a full turn
    near = MappingTracker(PARAMS, 1)
    events = orbit(near, 650.0, steps=420, turns=1.05, drift=30.0)
    assert sum(e["slice_completed"][0] for e in events) == 1


def test_a_u_turn_back_to_the_start_is_no_revolution():
    # Eq 20: out 200 m, a half circle, and back beside the start: the direction turned by pi.
    tr = MappingTracker(PARAMS, 1)
    path = [(x, 0.0, 650.0) for x in np.arange(0.0, 200.0, 2.0)]
    path += [(200.0 + 20.0 * np.sin(a), 20.0 - 20.0 * np.cos(a), 650.0)
             for a in np.linspace(0.0, np.pi, 40)]  # fmt: skip
    path += [(x, 40.0, 650.0) for x in np.arange(200.0, -1.0, -2.0)]
    events = [update(tr, p) for p in path]
    assert abs(tr.turned[0]) == pytest.approx(np.pi, abs=0.2)
    assert not any(e["slice_completed"][0] for e in events)


def test_turns_either_way_cancel_a_figure_of_eight_is_no_revolution():
    # Eq 20 counts the signed turn about n_hat. From the top of one loop of a figure of eight,
    # half that loop anticlockwise, the other loop clockwise, and the first loop's other half
    # back to the start: the direction turned +pi, -2 pi and +pi, so by zero, though it
    # turned through 4 pi.
    tr = MappingTracker(PARAMS, 1)
    upper = [(80.0 * np.cos(a), 80.0 + 80.0 * np.sin(a), 650.0)
             for a in np.linspace(np.pi / 2, 3 * np.pi / 2, 60)]  # fmt: skip
    lower = [(80.0 * np.cos(b), -80.0 + 80.0 * np.sin(b), 650.0)
             for b in np.linspace(np.pi / 2, -3 * np.pi / 2, 120)]  # fmt: skip
    back = [(80.0 * np.cos(a), 80.0 + 80.0 * np.sin(a), 650.0)
            for a in np.linspace(-np.pi / 2, np.pi / 2, 60)]  # fmt: skip
    events = [update(tr, p) for p in upper + lower + back]
    assert abs(tr.turned[0]) < 0.2
    assert not any(e["slice_completed"][0] for e in events)


def test_reset_forgets_every_slice_and_the_plane():
    tr = MappingTracker(PARAMS, 2)
    for k in range(401):  # both clusters fly one slice of an 80 m circle
        a = 2 * np.pi * k / 400
        p = np.array([[80.0 * np.cos(a), 80.0 * np.sin(a), 650.0]] * 2)
        tr.update(p, np.array([8.0, 8.0]), np.tile([1.0, 0.0, 0.0], (2, 1)))
    assert list(tr.slices) == [1, 1]
    tr.reset(np.array([True, False]))
    assert tr.slices[0] == 0 and tr.phase[0] == LOCATE and tr.n_des[0] == 0.0
    assert not tr.started[0] and tr.turned[0] == 0.0
    assert tr.slices[1] == 1 and tr.phase[1] == MAP  # the other cluster's mission goes on


def test_transition_c_when_gradient_aligns_with_n_hat():
    tr = MappingTracker(PARAMS, 2)
    p = np.array([[0.0, 0.0, 20.0], [0.0, 0.0, 20.0]])
    s = np.array([8.0, 8.0])
    tr.update(p, s, np.array([[1.0, 0, 0], [1.0, 0, 0]]))
    tilt = np.deg2rad([5.0, 30.0])  # within and beyond gamma_threshold = 10 deg
    g = np.stack([np.sin(tilt), np.zeros(2), np.cos(tilt)], axis=-1)
    ev = tr.update(p, s, g)
    np.testing.assert_array_equal(ev["mapping_complete"], [True, False])
    np.testing.assert_array_equal(tr.phase, [DONE, MAP])


def test_transition_c_needs_the_gradient_along_n_hat_not_against_it():
    # Eq 22: the angle between the gradient and n_hat below gamma_threshold; against n_hat the
    # angle is 180 degrees.
    tr = MappingTracker(PARAMS, 1)
    update(tr, (0.0, 0.0, 20.0))
    assert not update(tr, (0.0, 0.0, 20.0), gradient=(0.0, 0.0, -1.0))["mapping_complete"][0]
    assert update(tr, (0.0, 0.0, 20.0), gradient=(0.0, 0.0, 1.0))["mapping_complete"][0]


def test_noisy_positions_do_not_fake_or_spoil_revolutions():
    tr = MappingTracker(PARAMS, 1)
    rng = np.random.default_rng(0)
    done = 0
    for k in range(801):  # two noisy revolutions of an 80 m circle
        a = 2 * np.pi * 2 * k / 800
        p = np.array([[80 * np.cos(a), 80 * np.sin(a), 650.0]]) + rng.normal(0, 2.0, (1, 3))
        done += tr.update(p, np.array([8.0]), np.array([[1.0, 0, 0]]))["slice_completed"][0]
    assert done == 1  # the second revolution happens off the next plane (n_des = 540)


def test_a_batch_tracks_each_cluster_as_a_tracker_of_its_own_would():
    # Clusters in different states on the same step: one still locating, one reaching the
    # surface late, one circling slices, one aligned for Transition C, one resetting halfway.
    # update() skips blocks no cluster takes part in; each cluster's events and state must be
    # those of a tracker of its own, to the bit.
    B, steps = 5, 900
    batch = MappingTracker(PARAMS, B)
    alone = [MappingTracker(PARAMS, 1) for _ in range(B)]
    rng = np.random.default_rng(4)
    radius = np.array([80.0, 60.0, 90.0, 70.0, 50.0])
    for k in range(steps):
        a = 2 * np.pi * k / 300 + np.arange(B)
        z = np.array([650.0, 650.0, 650.0 - 110.0 * (k > 320), 650.0, 650.0])
        p = np.stack([radius * np.cos(a), radius * np.sin(a), z], axis=-1)
        p += rng.normal(0.0, 1.0, p.shape)
        s = np.array([7.0, 7.0 if k < 200 else 8.0, 8.0, 8.0, 8.0]) + rng.normal(0, 0.05, B)
        g = np.tile([1.0, 0.0, 0.0], (B, 1))
        if k > 600:
            g[3] = (0.05, 0.0, 1.0)  # within gamma_threshold of n_hat: Transition C
        if k == 450:
            batch.reset(np.arange(B) == 4)
            alone[4].reset(np.array([True]))
        events = batch.update(p, s, g)
        for i, one in enumerate(alone):
            mine = one.update(p[i : i + 1], s[i : i + 1], g[i : i + 1])
            for name, value in mine.items():
                assert events[name][i] == value[0], (k, i, name)
    for name in ("phase", "n_des", "started", "start_pos", "turned", "prev_dir", "has_dir",
                 "anchor", "slices"):  # fmt: skip
        joined = np.concatenate([getattr(one, name) for one in alone])
        assert getattr(batch, name).tobytes() == joined.tobytes(), name
    assert list(batch.phase) == [LOCATE, MAP, MAP, DONE, MAP]
    assert batch.slices[2] >= 2 and batch.slices[1] >= 1


def test_a_tilted_slice_plane_gives_a_cluster_in_a_batch_its_own_coordinates():
    # Eq 15's P_B_proj on a tilted n_hat, for 64 clusters: a matmul of many rows goes through
    # BLAS, which gave some rows other bits than one row alone, and so another n_des.
    params = dataclasses.replace(PARAMS, n_hat=(0.3, -0.5, 0.8))
    B = 64
    batch = MappingTracker(params, B)
    alone = [MappingTracker(params, 1) for _ in range(B)]
    rng = np.random.default_rng(9)
    base = rng.normal(0.0, 300.0, (B, 3))
    for _ in range(40):
        p = base + rng.normal(0.0, 2.0, (B, 3))  # near the slice plane of its arrival
        s = params.s_des + rng.normal(0.0, 0.01, B)
        g = rng.normal(size=(B, 3))
        batch.update(p, s, g)
        for i, one in enumerate(alone):
            one.update(p[i : i + 1], s[i : i + 1], g[i : i + 1])
    for name in ("phase", "n_des", "started", "anchor"):
        joined = np.concatenate([getattr(one, name) for one in alone])
        assert getattr(batch, name).tobytes() == joined.tobytes(), name
    assert np.all(batch.phase != LOCATE) and np.count_nonzero(batch.started)


def test_bad_mapping_params():
    with pytest.raises(ValueError, match="n_hat"):
        MappingParams(n_hat=(0, 0, 0))
    with pytest.raises(ValueError, match="delta_n"):
        MappingParams(delta_n=0.0)


def test_plume_prominence_is_robot_1_over_the_back_ring():
    s = np.array([[50.0, 10.0, 99.0, 30.0, 99.0, 20.0, 99.0, 40.0, 99.0]])
    assert plume_prominence(s)[0] == 10.0  # 50 - max(10, 30, 20, 40); front robots ignored
    assert plume_prominence(s[0].tolist()) == 10.0  # one cluster's, on floats
    for k in (1, 3, 7):  # a NaN anywhere in the ring: NaN, alone as in a batch
        r = s.copy()
        r[0, k] = np.nan
        assert np.isnan(plume_prominence(r)[0]) and np.isnan(plume_prominence(r[0].tolist()))


def truth_with(readings, point):
    return Truth(
        t=np.zeros(1), cluster=np.zeros((1, 36)), point=np.array([point]),
        readings=np.array([readings]), gradient=np.zeros((1, 3)),
        inside=np.ones(1, bool),
    )  # fmt: skip


def test_plume_success_needs_straddled_acquisition_then_following_to_a_faint_prominence():
    task = PlumeFollowing()
    task.bind(paper_field("plume_1"), 1)
    ring = [10.0] * 9
    faint = [11.0] + ring[1:]  # prominence 1 < s_term = 2
    strong = [40.0] + ring[1:]  # prominence 30 > s_prom = 20
    lost = [9.0] + ring[1:]  # prominence -1: off the plume, not the end

    def on_axis(z):  # the plume_1 axis is (0, e^(0.035 z), z)
        return (0.0, float(np.exp(0.035 * z)), z)

    prev = truth_with(ring, on_axis(40.0))
    far = (60.0, 0.0, 40.0)  # 60 m off the axis
    assert not task.evaluate(truth_with(strong, far), prev, 0.1)[2][0]
    assert not task.acquired[0]  # a strong reading while not straddling is no acquisition
    assert not task.evaluate(truth_with(strong, on_axis(40.0)), prev, 0.1)[2][0]
    assert task.acquired[0]
    assert not task.evaluate(truth_with(faint, on_axis(50.0)), prev, 0.1)[2][0]  # too soon
    assert not task.evaluate(truth_with(lost, on_axis(100.0)), prev, 0.1)[2][0]
    assert not task.evaluate(truth_with(faint, (60.0, 28.0, 95.0)), prev, 0.1)[2][0]  # off axis
    assert task.evaluate(truth_with(faint, on_axis(100.0)), prev, 0.1)[2][0]


def test_plume_success_counts_only_progress_outward_along_the_axis():
    # The old judge counted distance from the acquisition point, so a cluster that followed the
    # plume back toward its source "succeeded" (plume-1-3 did, 60 m inward of where it acquired).
    task = PlumeFollowing()
    task.bind(paper_field("plume_1"), 1)
    ring = [10.0] * 9
    strong, faint = [40.0] + ring[1:], [11.0] + ring[1:]

    def on_axis(z):
        return (0.0, float(np.exp(0.035 * z)), z)

    prev = truth_with(strong, on_axis(100.0))
    task.evaluate(prev, prev, 0.1)
    assert task.acquired[0]
    for z in np.arange(95.0, 39.0, -5.0):  # 60 m back down the axis, straddling all the way
        now = truth_with(faint, on_axis(z))
        assert not task.evaluate(now, prev, 0.1)[2][0]
        prev = now
    assert task.progress[0] < -50.0
    for z in np.arange(45.0, 161.0, 5.0):  # out again, past the acquisition point by 50 m
        now = truth_with(faint, on_axis(z))
        success = task.evaluate(now, prev, 0.1)[2][0]
        prev = now
        if success:
            break
    assert success and z > 100.0 + 20.0  # beyond the acquisition point (the axis bends in y)
    _, info, _, _ = task.evaluate(now, prev, 0.1)
    assert info["outward_progress"][0] == task.progress[0]


def test_the_plume_judge_credits_a_loop_round_a_bend_as_its_docs_say():
    # docs/paper-notes.md ("The env's plume judge counts only outward progress"): under
    # progress="tangent" the tangent is the axis's at the point's own altitude, so a closed loop
    # inside the straddling tube round the bend of plume_1 near z = 85 m is credited 7.45 m though
    # it goes nowhere. This flies the loop examples/plume_judge_loops.py finds through the judge
    # itself; the default, progress="potential", credits it nothing.
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "plume_judge_loops.py"
    spec = importlib.util.spec_from_file_location("plume_judge_loops", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    field = paper_field("plume_1")
    gain, length, z = module.best_loop(field, PlumeFollowing().centre_tolerance)
    assert (round(gain, 2), length, round(z, 1)) == (7.45, 96.0, 85.1)
    task = PlumeFollowing(progress="tangent")
    task.bind(field, 1)
    strong = [40.0] + [10.0] * 8  # prominence 30: acquired, and straddling while centred
    z_axis = np.array([z - 0.1, z, z + 0.1])
    axis = np.stack([*np.broadcast_arrays(*field._axis_xy(z_axis, 0.0)), z_axis], axis=-1)
    _, tangents = field.axis_offset(axis, np.zeros(3))
    bend = tangents[2] - tangents[0]
    bend = bend - bend.dot(tangents[1]) * tangents[1]
    corners = [axis[1] + 12.0 * (a * tangents[1] + b * bend / np.linalg.norm(bend))
               for a, b in ((1, 1), (-1, 1), (-1, -1), (1, -1), (1, 1))]  # fmt: skip

    def fly(task, way):  # the loop through the corners, 200 steps a side: the progress it got
        task.reset(np.ones(1, bool), None)
        prev = truth_with(strong, way[0])
        task.evaluate(prev, prev, 0.1)
        for k in range(4):
            for p in np.linspace(way[k], way[k + 1], 201)[1:]:
                now = truth_with(strong, p)
                task.evaluate(now, prev, 0.1)
                prev = now
        assert task.acquired[0]
        return task.progress[0]

    both_ways = [fly(task, way) for way in (corners, corners[::-1])]
    assert max(both_ways) == pytest.approx(gain, abs=1e-9) and min(both_ways) < -7.0
    # progress="potential" (the default) credits the same loops nothing, and the axis itself its
    # arc length, as the tangent rule does to 1e-5 of it.
    task = PlumeFollowing()
    task.bind(field, 1)
    for way in (corners, corners[::-1]):
        assert abs(fly(task, way)) < 1e-9
    # The per-state distances an-envs run reports count each step as the judge does.
    from baselines import PlumeState
    from baselines.runner import outward_by_state

    loop = np.concatenate([np.linspace(corners[k], corners[k + 1], 201)[:-1] for k in range(4)]
                          + [corners[-1][None]])  # fmt: skip
    traj = {"point": loop, "t": np.zeros(len(loop)),
            "state": np.full(len(loop), PlumeState.FOLLOW_OUTWARD)}  # fmt: skip
    tangent_task = PlumeFollowing(progress="tangent")
    tangent_task.bind(field, 1)
    reported = {rule: outward_by_state(t, traj)[PlumeState.FOLLOW_OUTWARD]
                for rule, t in (("tangent", tangent_task), ("potential", task))}  # fmt: skip
    assert reported["tangent"] == pytest.approx(gain, abs=1e-9)
    assert abs(reported["potential"]) < 1e-9
    z_up = np.linspace(20.0, 200.0, 1801)
    up = np.stack([*np.broadcast_arrays(*field._axis_xy(z_up, 0.0)), z_up], axis=-1)
    credited = {}
    for rule in ("tangent", "potential"):
        task = PlumeFollowing(progress=rule)
        task.bind(field, 1)
        prev = truth_with(strong, up[0])
        task.evaluate(prev, prev, 0.1)
        for p in up[1:]:
            now = truth_with(strong, p)
            task.evaluate(now, prev, 0.1)
            prev = now
        credited[rule] = task.progress[0]
    arc = np.linalg.norm(np.diff(up, axis=0), axis=1).sum()
    assert credited["potential"] == pytest.approx(arc, rel=1e-6)
    assert credited["tangent"] == pytest.approx(arc, rel=1e-5)


@pytest.mark.parametrize("field", [paper_field("plume_1"),
                                   LinePlume(source=(0.0, 0.0, 10.0), direction=(0.3, 1.0, 0.2),
                                             length=400.0)])  # fmt: skip
def test_the_potential_progress_agrees_with_the_tangent_where_the_tangent_holds(field):
    # Along a straight axis the two rules are one. On a D1 axis a step's credits part by about
    # the offset from the axis times how far the tangent turns over the step (dphi = t . dr +
    # h . dt): on the axis they agree to second order. Below z_min (where D1 is constant in z)
    # a vertical step is credited along the tangent there, by both.
    rng = np.random.default_rng(3)
    potential = PlumeFollowing()  # the default rule
    potential.bind(field, 200)
    z = rng.uniform(20.0, 300.0, 200)
    for spread in (0.0, 5.0):
        before = _near_axis(field, z, np.zeros(200), rng.normal(0.0, spread, (200, 3)))
        after = before + rng.normal(0.0, 0.3, (200, 3))
        offset_before = field._axis_offset(before, np.zeros(200))
        r, tangent, _ = offset_after = field._axis_offset(after, np.zeros(200))
        t_before = offset_before[1]
        by_tangent = np.sum((after - before) * tangent, axis=-1)
        by_potential = potential.outward_moves(before, after, offset_before, offset_after)
        if isinstance(field, LinePlume):
            np.testing.assert_allclose(by_potential, by_tangent, atol=1e-12)
        elif spread == 0.0:
            np.testing.assert_allclose(by_potential, by_tangent, atol=1e-4)
        else:
            turn = np.linalg.norm(tangent - t_before, axis=-1)
            assert (np.abs(by_potential - by_tangent) <= 2.0 * turn * (r + 0.3)).all()
    if isinstance(field, LinePlume):
        return
    low = np.array([[0.0, 1.0, -9.5], [0.0, 1.0, -9.8]])  # both below z_min = -9 m
    offsets = [field._axis_offset(p[None], np.zeros(1)) for p in low]
    credit = potential.outward_moves(low[:1], low[1:], *offsets)[0]
    assert credit == pytest.approx(-0.3 * offsets[1][1][0, 2], rel=1e-12) and credit < 0.0


def _near_axis(field, z, t, off):
    # Points ``off`` from the plume's axis at altitude (for a line, distance along it) ``z``.
    if isinstance(field, LinePlume):
        u = np.asarray(field.direction)
        return np.asarray(field.source) + z[:, None] * u + off
    return np.column_stack([field.axis(z, t), z]) + off


@pytest.mark.parametrize("progress", ["tangent", "potential"])
@pytest.mark.parametrize("field", [paper_field("plume_1"), paper_field("plume_2"),
                                   LinePlume(source=(0.0, 0.0, 10.0), direction=(0.3, 1.0, 0.2),
                                             length=400.0)])  # fmt: skip
def test_one_cluster_is_judged_with_the_bits_of_its_row_in_a_batch(field, progress):
    # A single env's judge runs on floats, a batch's on arrays. Clusters wandering along and
    # across the axis, with prominences on and about s_prom, s_term and 0, get the same reward,
    # success, phase, info and task state alone as in a batch, bit for bit, step after step.
    rng = np.random.default_rng(7)
    B, steps, dt = 24, 80, 0.1
    batch = PlumeFollowing(min_follow=20.0, progress=progress)
    batch.bind(field, B)
    alone = [PlumeFollowing(min_follow=20.0, progress=progress) for _ in range(B)]
    for task in alone:
        task.bind(field, 1)
    z = rng.uniform(20.0, 300.0, B)
    proms = np.array([20.0, np.nextafter(20.0, 99.0), 2.0, np.nextafter(2.0, 0.0), 0.0, -0.0,
                      -1.0, 1.0, 10.0, 30.0])  # fmt: skip

    def truths(k):
        if k:
            z[:] += rng.uniform(-2.0, 6.0, B)
        t = np.full(B, k * dt)
        off = rng.normal(0.0, 12.0, (B, 3)) * rng.choice([0.0, 1.0, 3.0], (B, 1))
        point = _near_axis(field, z, t, off)
        prom = np.where(rng.random(B) < 0.5, rng.choice(proms, B), rng.uniform(-5.0, 40.0, B))
        ring = rng.uniform(0.0, 50.0, (B, 1)) + rng.uniform(-3.0, 0.0, (B, 9))
        readings = ring.copy()
        readings[:, 0] = readings[:, 1:9:2].max(axis=-1) + prom
        return Truth(t=t, cluster=np.zeros((B, 36)), point=point, readings=readings,
                     gradient=np.zeros((B, 3)), inside=np.ones(B, bool))  # fmt: skip

    seen = assert_judged_alone_as_in_batch(batch, alone, truths, steps, dt,
                                           state=("progress", "acquired"))  # fmt: skip
    assert seen == {0, 1, 2}  # locating, following and success all judged


def test_a_task_of_one_cluster_judges_alike_by_evaluate_and_evaluate_one_in_turn():
    # A single env judges through evaluate_one (floats), a native env of one through evaluate
    # (arrays); each keeps the step's axis offset for the next. One task object asked both ways
    # in turn, as a user's own loop may, judges every step as a twin asked one way only.
    field = paper_field("plume_1")
    mixed, twin = PlumeFollowing(min_follow=5.0), PlumeFollowing(min_follow=5.0)
    mixed.bind(field, 1)
    twin.bind(field, 1)
    rng = np.random.default_rng(3)
    z = np.array([60.0])

    def truth(k):
        z[:] += rng.uniform(-1.0, 4.0)
        t = np.array([k * 0.1])
        point = _near_axis(field, z, t, rng.normal(0.0, 3.0, (1, 3)))
        readings = np.concatenate([[30.0], np.full(8, 5.0)])[None]
        return Truth(t=t, cluster=np.zeros((1, 36)), point=point, readings=readings,
                     gradient=np.zeros((1, 3)), inside=np.ones(1, bool))  # fmt: skip

    prev = truth(0)
    for k in range(1, 40):
        now = truth(k)
        judge = mixed.evaluate if k % 2 else mixed.evaluate_one
        reward, info, success, phase = judge(now, prev, 0.1)
        want = twin.evaluate(now, prev, 0.1)
        assert np.float64(reward).tobytes() == want[0].tobytes(), k
        assert bool(np.squeeze(success)) == bool(want[2][0]) and np.squeeze(phase) == want[3][0]
        for key, value in info.items():
            assert np.asarray(value).reshape(1).tobytes() == want[1][key].tobytes(), (k, key)
        prev = now
    assert twin.acquired[0] and twin.progress[0] > 5.0  # followed, and counted


def test_a_fire_moves_each_env_once_from_the_state_it_was_in_and_says_who_moved():
    # fire(cause, mask, t): every env in mask whose current state has an entry for cause moves
    # along it, once, and is logged at its own time; what fire returns is every env that moved.
    from enum import IntEnum

    from baselines.state_machine import StateMachine, TransitionRecord

    class S(IntEnum):
        A = 0
        B = 1
        C = 2
        D = 3

    table = {(S.A, "go"): S.B, (S.B, "go"): S.C, (S.C, "stop"): S.D}
    machine = StateMachine(S, table, S.A, 4)
    machine.state[:] = [S.A, S.B, S.C, S.A]
    moved = machine.fire("go", np.array([True, True, True, False]), np.array([1.0, 2.0, 3.0, 4.0]))
    np.testing.assert_array_equal(moved, [True, True, False, False])
    np.testing.assert_array_equal(machine.state, [S.B, S.C, S.C, S.A])
    assert machine.log == [TransitionRecord(0, 1.0, "A", "B", "go"),
                           TransitionRecord(1, 2.0, "B", "C", "go")]  # fmt: skip
