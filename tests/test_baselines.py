"""Scripted baselines: primitives, state machines, the SB3 predict API."""

import inspect
from functools import partial

import gymnasium as gym
import numpy as np
import pytest

import an_envs  # noqa: F401
import baselines
from an_envs.envs import ENV_IDS
from an_envs.envs.spaces import ObservationLayout
from an_envs.missions import MappingParams
from baselines import primitives as P
from baselines.policies import MappingState, PlumeState


def test_extrema_direction_climbs_or_descends_the_gradient():
    g = np.array([[3.0, 4.0, 0.0]])
    np.testing.assert_allclose(P.extrema_direction(g), [[0.6, 0.8, 0.0]])
    np.testing.assert_allclose(P.extrema_direction(g, -1.0), [[-0.6, -0.8, 0.0]])
    np.testing.assert_array_equal(P.extrema_direction(np.zeros((1, 3))), 0.0)


def test_isosurface_direction_is_tangent_on_the_surface_and_corrective_off_it():
    g = np.array([[0.0, 0.0, 1.0]])  # gradient along +z, n_hat along +x
    on = P.isosurface_direction(g, np.array([7.0]), 7.0, np.array([1.0, 0, 0]))
    np.testing.assert_allclose(on, [[0.0, 1.0, 0.0]])  # (g x n) / |g x n|, d_orbit = +1
    below = P.isosurface_direction(g, np.array([6.0]), 7.0, np.array([1.0, 0, 0]), K_surf=1.0)
    assert below[0, 2] > 0  # s < s_des: move up the gradient


def test_mapping_direction_pulls_toward_the_slice_plane():
    g = np.array([[1.0, 0.0, 0.0]])
    v = P.mapping_direction(g, np.array([8.0]), 8.0, np.array([0, 0, 1.0]), np.array([540.0]),
                            np.array([[0.0, 0.0, 650.0]]), K_n=0.05)  # fmt: skip
    assert v[0, 2] < 0  # n_des below P_B_proj: eq 14's third term points down n_hat


def test_one_clusters_directions_have_the_bits_of_its_row_in_a_batch():
    # A single env's primitives run on Python floats where a batch runs ufuncs (unit, the cross
    # product with n_hat, eq 15's projection); a scripted flight must not depend on which.
    rng = np.random.default_rng(5)
    v = rng.normal(size=(300, 3)) * 10.0 ** rng.uniform(-150, 150, (300, 1))
    v[0], v[1], v[2] = 0.0, (0.0, 0.0, -0.0), (1e-300, 0.0, 0.0)
    g, s = rng.normal(size=(300, 3)), rng.normal(size=300) + 7.0
    n_hat, n_des, p_b = np.array([0.0, 0.6, 0.8]), rng.normal(size=300), rng.normal(size=(300, 3))
    units, directions = P.unit(v), P.isosurface_direction(g, s, 7.0, n_hat)
    slicing = P.mapping_direction(g, s, 7.0, n_hat, n_des, p_b)
    for i in range(len(v)):
        row = slice(i, i + 1)
        assert P.unit(v[row]).tobytes() == units[row].tobytes(), v[i]
        one = P.isosurface_direction(g[row], s[row], 7.0, n_hat)
        assert one.tobytes() == directions[row].tobytes(), g[i]
        one = P.mapping_direction(g[row], s[row], 7.0, n_hat, n_des[row], p_b[row])
        assert one.tobytes() == slicing[row].tobytes(), p_b[i]
    assert np.array_equal(P.unit(np.zeros((1, 3))), np.zeros((1, 3)))


@pytest.mark.parametrize("env_id", ["an_envs/SourceSeeking-v0", "an_envs/PlumeFollowing-v0"])
def test_decode_gives_the_physical_quantities_of_the_named_parts(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=1)
    for _ in range(12):  # past the first 1 Hz sample after the reset
        obs, *_ = env.step(env.action_space.sample() * 0.0)
    engine = env.unwrapped.engine
    layout = ObservationLayout(engine)
    everything = layout.decode(obs)
    assert tuple(everything) == ObservationLayout.DECODED
    # float32 observations: the quantities to their precision
    np.testing.assert_allclose(everything["position"], engine._measured_cluster[0, :3], rtol=1e-5)
    np.testing.assert_allclose(everything["readings"], engine.sim.measurement.reading[0],
                               rtol=1e-5, atol=1e-4)  # fmt: skip
    assert everything["relative_positions"].shape == (engine.kin.n_robots, 3)
    some = layout.decode(obs[None], ("readings", "n_hat"))
    assert list(some) == ["readings", "n_hat"]
    for name, value in some.items():
        assert value.tobytes() == layout.decode(obs[None])[name].tobytes(), name
    with pytest.raises(ValueError, match="'heading'"):
        layout.decode(obs, ("readings", "heading"))
    with pytest.raises(KeyError, match="'gradient' was not decoded.*SENSES"):
        some["gradient"]  # a policy subclass reading a part its SENSES leaves out
    with pytest.raises(
        KeyError, match=r"unknown observation part 'gradients'; known: \['position'"
    ):
        some["gradients"]
    with pytest.raises(ValueError, match=rf"observation must end in size {layout.size}, got shape "
                                         rf"\(1, {layout.size - 1}\)"):  # fmt: skip
        layout.decode(obs[None, :-1])


def test_one_clusters_plume_primitives_have_the_bits_of_its_row_in_a_batch():
    # At one cluster the plume primitives (eqs 23-31) and the B20 rotation run on Python floats
    # or NumPy scalars; whole readings make ties, so the signs of eqs 23 and 24 meet zero too.
    rng = np.random.default_rng(8)
    B = 400
    s = rng.integers(0, 4, (B, 9)).astype(float) * rng.choice([1.0, 0.37], (B, 1))
    s[0] = 0.0  # nothing read: eq 24's normalised differences meet 0 / 0
    s[1, 3] = np.nan  # a bad reading propagates as it does in a batch
    s[4, 1:5] = -0.0, 0.0, -0.0, 0.0  # eq 23's first sum is -0.0, whose sign is 0.0
    att = rng.uniform(-3.2, 3.2, (B, 3))
    att[2] = (0.0, -0.0, 0.0)
    ascend = rng.random(B) < 0.5
    v = rng.normal(size=(B, 3))
    att[3], v[3] = 0.0, -0.0  # einsum's sum of -0.0 products is 0.0
    axes = P.cluster_axes(att)
    batch = {
        "differentials": P.plume_differentials(s),
        "translation": P.plume_translation(s, ascend),
        "rotation paper": P.plume_rotation(s, "paper"),
        "rotation normalised": P.plume_rotation(s, "normalised"),
        "axes": axes,
        "to_global": P.to_global(v, att, axes),
    }
    for i in range(B):
        r = slice(i, i + 1)
        one = {
            "differentials": P.plume_differentials(s[r]),
            "translation": P.plume_translation(s[r], ascend[r]),
            "rotation paper": P.plume_rotation(s[r], "paper"),
            "rotation normalised": P.plume_rotation(s[r], "normalised"),
            "axes": P.cluster_axes(att[r]),
            "to_global": P.to_global(v[r], att[r]),
        }
        for name, value in one.items():
            assert value.tobytes() == batch[name][r].tobytes(), (name, i)


def test_plume_differential_signs_follow_eq_23():
    s = np.zeros((1, 9))
    s[0, [1, 3]] = 5.0  # back robots 2, 4 read higher than front 3, 5: descend along +X_C
    np.testing.assert_array_equal(P.plume_translation(s, np.array([False]))[0, 0], 1.0)
    np.testing.assert_array_equal(P.plume_translation(s, np.array([True]))[0, 0], -1.0)
    np.testing.assert_array_equal(P.plume_translation(s, True)[0, 0], -1.0)  # one bool, as np.where
    s = np.zeros((1, 9))
    s[0, [1, 2]] = 5.0  # +Y_C robots 2, 3 higher
    assert P.plume_translation(s, np.array([False]))[0, 1] == 1.0
    s = np.zeros((1, 9))
    s[0, 2] = 5.0  # front-left higher than back-left: yaw toward +Y_C (eq 24)
    assert P.plume_rotation(s)[0, 2] > 0


def test_plume_differentials_are_a_linear_fields_change_across_the_prism():
    # Eq 29 on Table X's nominal prism in a linear field s = g . p: front minus back (35 m
    # apart), +Y_C minus -Y_C and +Z_C minus -Z_C (70 m apart each).
    from an_envs.sim import make_cluster

    kin = make_cluster("prism")
    pos = kin.inverse(kin.nominal()[None]).reshape(9, 4)[:, :3]  # level, at the origin
    for g in ([0.3, 0.0, 0.0], [0.0, -0.2, 0.0], [0.0, 0.0, 0.5], [0.1, 0.2, -0.4]):
        s = (pos @ np.array(g))[None]
        np.testing.assert_allclose(P.plume_differentials(s)[0], np.array(g) * [35.0, 70.0, 70.0],
                                   atol=1e-12)  # fmt: skip
        np.testing.assert_allclose(P.plume_differentials(np.repeat(s, 2, axis=0))[1],
                                   np.array(g) * [35.0, 70.0, 70.0], atol=1e-12)  # fmt: skip


def fly(env, seed, steps, record=None):
    """Run the env's scripted baseline; returns the last info (and records ``record(info)``)."""
    obs, _ = env.reset(seed=seed)
    pol = baselines.for_env(env)
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(pol.predict(obs)[0])
        if record is not None:
            record(info)
        if term or trunc:
            break
    return info, pol


def test_plume_state_machine_transitions_on_crafted_readings():
    env = gym.make("an_envs/PlumeFollowing-v0")
    pol = baselines.for_env(env)
    layout = pol.layout
    obs = np.zeros(layout.size, np.float32)

    def step(readings, yaw=0.0):
        o = obs.copy()
        o[layout.slices["readings"]] = np.asarray(readings) / layout.reading_scale
        o[layout.slices["attitude"]] = np.array([0.0, 0.0, yaw]) / np.pi
        pol.predict(o)
        return PlumeState(pol.machine.state[0])

    ring = np.full(9, 50.0)
    # Robot 1 30 above the ring; back plane reads 4 more than the front: aligned downstream.
    centred = ring.copy()
    centred[0] = 80.0
    centred[[2, 4, 6, 8]] -= 4.0
    upstream = ring.copy()
    upstream[0] = 80.0
    upstream[[2, 4, 6, 8]] += 4.0  # the front reads higher: X_C points at the source
    assert step(ring) == PlumeState.LOCATE_PLUME  # no prominence
    assert step(upstream, yaw=0.7) == PlumeState.LOCATE_PLUME  # eqs 30-31 fail
    assert step(centred) == PlumeState.FOLLOW_OUTWARD  # A1
    lost = ring.copy()
    lost[0] = 40.0
    assert step(lost, yaw=0.2) == PlumeState.REACQUIRE  # C1: s1 <= max(s2, s4, s6, s8)
    task = env.unwrapped.engine.task
    turned = obs.copy()
    turned[layout.slices["readings"]] = lost / layout.reading_scale
    turned[layout.slices["attitude"]] = np.array([0.0, 0.0, 0.3]) / np.pi
    a, _ = pol.predict(turned)  # eq 28: State 3 holds the attitude it had when it lost the plume
    assert a[4] == pytest.approx(0.5 * (0.2 - 0.3) / task.rot_speed, rel=1e-4)
    assert step(centred) == PlumeState.FOLLOW_OUTWARD  # C2
    off_centre = ring.copy()
    off_centre[[1, 2]] = 70.0  # +Y side 20 above -Y: eq 29's differentials exceed 10
    off_centre[0] = 71.0
    assert step(off_centre) == PlumeState.FOLLOW_OUTWARD  # faint only because off the axis
    falling = ring.copy()
    falling[[2, 4, 6, 8]] -= 30.0  # the front plane 30 below the back: the plume's own fall
    falling[0] = 51.0
    assert step(falling) == PlumeState.DONE  # B: 0 < prominence < s_term, centred across
    a, _ = pol.predict(obs)
    np.testing.assert_array_equal(a, 0.0)  # where it was at B, as it was: nothing to correct
    moved = obs.copy()
    moved[layout.slices["position"]] += 10.0 / layout.half
    moved[layout.slices["attitude"]] = np.array([0.0, 0.1, -0.1]) / np.pi
    a, _ = pol.predict(moved)
    # Back to the position and attitude at B: K_pos_hold = 0.2 /s times the error over the
    # task's speed, K_rot_hold = 0.5 /s times it over rot_speed (what the env scales back).
    np.testing.assert_allclose(a, [-0.2 * 10.0 / task.speed] * 3
                               + [0.5 * -0.1 / task.rot_speed, 0.5 * 0.1 / task.rot_speed],
                               rtol=1e-4)  # fmt: skip
    causes = [rec.cause.split(":")[0] for rec in pol.machine.log]
    assert causes == ["A1", "C1", "C2", "B"]


def test_plume_transition_b_as_printed_ends_on_a_deep_loss_and_reacquires_a_shallow_one():
    env = gym.make("an_envs/PlumeFollowing-v0")
    pol = baselines.for_env(env, policy_kwargs={"transition_b": "printed"})
    layout = pol.layout
    obs = np.zeros(layout.size, np.float32)

    def step(s1):
        s = np.full(9, 50.0)
        s[0] = s1
        s[[2, 4, 6, 8]] -= 4.0  # the front reads lower: aligned downstream
        o = obs.copy()
        o[layout.slices["readings"]] = s / layout.reading_scale
        pol.predict(o)
        return PlumeState(pol.machine.state[0])

    assert step(80.0) == PlumeState.FOLLOW_OUTWARD  # A1
    assert step(51.0) == PlumeState.FOLLOW_OUTWARD  # faint is not the end as printed
    assert step(49.0) == PlumeState.REACQUIRE  # 1 below the ring: C1 (eq 34)
    assert step(80.0) == PlumeState.FOLLOW_OUTWARD  # C2
    assert step(47.0) == PlumeState.DONE  # 3 below the ring >= s_term = 2: eq 36 as printed
    with pytest.raises(ValueError, match="transition_b"):
        baselines.for_env(env, policy_kwargs={"transition_b": "backwards"})


def test_trend_descent_follows_robot_1_down_the_plume_where_the_ring_reads_more_ahead():
    env = gym.make("an_envs/PlumeFollowing-v0")
    ring = baselines.for_env(env)
    trend = baselines.for_env(env, policy_kwargs={"descent": "trend"})
    batched = baselines.for_env(env, policy_kwargs={"descent": "trend"})  # a VecEnv of two
    layout = ring.layout
    obs = np.zeros(layout.size, np.float32)

    def along_x(pol, s1, front):
        """The commanded velocity along X_C (global x: the attitude is zero)."""
        s = np.full(9, 50.0)
        s[0] = s1
        s[[2, 4, 6, 8]] += front  # robots 3, 5, 7, 9: the front plane
        o = obs.copy()
        o[layout.slices["readings"]] = s / layout.reading_scale
        a, _ = pol.predict(o)
        assert PlumeState(pol.machine.state[0]) == PlumeState.FOLLOW_OUTWARD
        if pol is trend:  # each env of a batch keeps its own memory, as one env does
            b, _ = batched.predict(np.stack([o, o]))
            np.testing.assert_array_equal(b, [a, a])
        return float(a[0])

    for pol in (ring, trend):
        along_x(pol, 80.0, -4.0)  # A1: the front reads lower, X_C points downstream
    # Then the front reads more than the back, as below the ring's peak on a widening plume.
    assert along_x(ring, 80.0, 4.0) < 0  # eq 23 heads for the lower readings, the back: -X_C
    window = round(trend.trend_window / trend.dt)  # steps between robot 1's checks
    for s1, sign in [(80.0, 1), (79.0, 1), (81.0, -1), (81.5, -1), (80.0, -1), (82.0, 1)]:
        # Each block of one window: robot 1's reading against the last block's decides the next.
        xs = [along_x(trend, s1, 4.0) for _ in range(window)]
        assert np.all(np.sign(xs[:-1]) == np.sign(xs[0])), xs
        assert np.sign(xs[-1]) == sign, (s1, xs[-1])
    # 79 -> 81 rose more than trend_margin (1 %): reversed; 81 -> 81.5 is within it, and
    # 81.5 -> 80 fell: kept; 80 -> 82 rose: reversed again. A new episode starts along +X_C.
    trend.reset()
    batched.reset()
    along_x(trend, 80.0, -4.0)
    assert along_x(trend, 80.0, 4.0) > 0
    for bad, match in [({"descent": "sideways"}, "descent"),
                       ({"trend_window": 0.0}, "trend_window"),
                       ({"trend_margin": -0.1}, "trend_margin"),
                       ({"pitch_limit": 1.6}, r"pitch_limit must lie in \(0, pi/2\) rad"),
                       ({"pitch_limit": 0.0}, r"pitch_limit must lie in \(0, pi/2\) rad"),
                       ({"pitch_limit": "steep"}, r"pitch_limit .* got 'steep'"),
                       ({"pitch_limit": float("nan")}, r"pitch_limit .* got nan")]:  # fmt: skip
        with pytest.raises(ValueError, match=match):
            baselines.for_env(env, policy_kwargs=bad)


def test_mapping_state_machine_runs_transition_a_then_c():
    env = gym.make("an_envs/IsosurfaceMapping-v0")
    pol = baselines.for_env(env)
    lay = pol.layout
    obs = np.zeros(lay.size, np.float32)
    obs[lay.slices["readings"]] = 8.0 / lay.reading_scale  # on the s = 8 surface
    g = np.array([1.0, 0.0, 0.0]) * lay.length_scale / lay.reading_scale
    obs[lay.slices["gradient"]] = g
    pol.predict(obs)
    assert pol.machine.state[0] == MappingState.MAP_SLICES
    obs[lay.slices["gradient"]] = np.array([0.0, 0.0, 1.0]) * lay.length_scale / lay.reading_scale
    a, _ = pol.predict(obs)
    assert pol.machine.state[0] == MappingState.DONE
    np.testing.assert_array_equal(a, 0.0)


def test_batched_predict_keeps_per_env_memory_and_episode_start_clears_it():
    env = gym.make("an_envs/IsosurfaceMapping-v0")
    pol = baselines.for_env(env)
    lay = pol.layout
    obs = np.zeros((3, lay.size), np.float32)
    obs[:, lay.slices["gradient"]] = 0.1
    obs[:2, lay.slices["readings"]] = 8.0 / lay.reading_scale  # envs 0 and 1 are on the surface
    actions, _ = pol.predict(obs)
    assert actions.shape == (3, 3) and actions.dtype == np.float32
    np.testing.assert_array_equal(pol.machine.state, [2, 2, 1])
    obs[1, lay.slices["readings"]] = 0.0  # env 1 leaves it, and maps on
    pol.predict(obs, episode_start=np.array([True, False, False]))
    assert pol.machine.state[0] == MappingState.MAP_SLICES  # cleared, then on the surface again
    obs[0, lay.slices["readings"]] = 0.0
    pol.predict(obs, episode_start=np.array([True, False, False]))
    assert pol.machine.state[0] == MappingState.LOCATE_SURFACE
    # A new episode of env 0 leaves the others' missions where they were.
    np.testing.assert_array_equal(
        pol.machine.state[1:], [MappingState.MAP_SLICES, MappingState.LOCATE_SURFACE]
    )


@pytest.mark.parametrize("env_id, kwargs", [
    ("an_envs/SourceSeeking-v0", {}),
    ("an_envs/IsosurfaceNavigation-v0", {"n_hat": (0.6, 0.0, 0.8)}),
    ("an_envs/IsosurfaceMapping-v0", {"n_hat": (0.3, -0.5, 0.8)}),
    ("an_envs/PlumeFollowing-v0", {}),
])  # fmt: skip
def test_a_batch_of_envs_gets_the_actions_each_env_gets_alone(env_id, kwargs):
    # evaluate_policy on a VecEnv of N envs must fly each as N single runs would: the same
    # actions and memory, to the bit, from the same observations. The mapping tracker's n_des on
    # a tilted n_hat caught eq 15's projection through BLAS, which gave rows of a batch other
    # bits (the float32 actions hid them for a while).
    env = gym.make(env_id, **kwargs)
    mission = env.reset(seed=0)[0][None]  # s_des and n_hat, normalised as the env gives them
    layout = ObservationLayout(env.unwrapped.engine)
    joint = baselines.for_env(env)
    alone = [baselines.for_env(env) for _ in range(6)]
    rng = np.random.default_rng(11)
    s_des = env.unwrapped.engine.task.s_des
    for _ in range(120):
        obs = rng.uniform(-0.5, 0.5, (6, layout.size)).astype(np.float32)
        obs[:, layout.slices["mission"]] = mission[:, layout.slices["mission"]]
        # Readings that make the missions change state: about the surface, or a plume
        # straddled (robot 1 above the ring) with small differentials.
        if s_des:
            readings = s_des + rng.normal(0.0, 0.2, (6, 1))
        else:
            readings = 10.0 + rng.normal(0.0, 0.5, (6, layout.n_robots))
            readings[:, 0] += rng.choice([0.0, 30.0], 6)
        obs[:, layout.slices["readings"]] = readings / layout.reading_scale
        actions, _ = joint.predict(obs)
        for i, policy in enumerate(alone):
            action, _ = policy.predict(obs[i])
            assert action.tobytes() == actions[i].tobytes(), i
            if hasattr(policy, "tracker"):  # float64 memory: bits the float32 actions can hide
                assert policy.tracker.n_des.tobytes() == joint.tracker.n_des[i : i + 1].tobytes()
    machine = getattr(joint, "machine", None)
    if machine is not None:  # the missions changed state on the way
        assert np.count_nonzero(machine.state != int(machine.initial))


def test_policies_act_only_on_observations():
    env = gym.make("an_envs/SourceSeeking-v0")
    pol = baselines.for_env(env)
    assert isinstance(pol.layout, ObservationLayout)
    assert not hasattr(pol, "engine") and not hasattr(pol, "env")


def test_source_seeking_baseline_with_sb3_evaluate_policy():
    evaluation = pytest.importorskip("stable_baselines3.common.evaluation")
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(gym.make("an_envs/SourceSeeking-v0"))  # SB3's episode statistics
    pol = baselines.for_env(env)
    rewards, lengths = evaluation.evaluate_policy(pol, env, n_eval_episodes=2,
                                                  return_episode_rewards=True)  # fmt: skip
    assert all(r > 100.0 for r in rewards)  # reached the source: progress + bonus
    assert all(n < 6000 for n in lengths)


@pytest.mark.parametrize("env_id", ["an_envs/SourceSeeking-v0", "an_envs/MovingSourceSeeking-v0",
                                    "an_envs/IsosurfaceNavigation-v0"])  # fmt: skip
def test_baseline_succeeds_on_its_task(env_id):
    info, _ = fly(gym.make(env_id), seed=0, steps=10_000)
    assert info["is_success"]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_numeric_option_of_a_scripted_policy_is_checked_by_name(env_id):
    # policy_kwargs override what the env gives (and --policy-kwargs' JSON reads NaN): NaN,
    # strings, lists and None once built a policy, which then steered by NaN or failed in
    # float() without a name. Each option is checked as the task checks its own.
    env = gym.make(env_id)
    cls = type(baselines.for_env(env))
    params = inspect.signature(cls.__init__).parameters.values()
    numeric = [p.name for p in params if type(p.default) is float]
    assert numeric, cls
    for name in numeric:
        bad = [float("nan"), float("inf"), "abc", [1.0, 2.0], True, np.complex128(1.0)]
        for value in bad + ([] if name == "pitch_limit" else [None]):  # None: eq 24 as printed
            with pytest.raises(ValueError, match=rf"\b{name}\b"):
                baselines.for_env(env, policy_kwargs={name: value})
    for name in ("lane_length", "lane_spacing", "significance", "waypoint_radius"):
        with pytest.raises(ValueError, match=rf"^{name} must be"):
            baselines.for_env(env, search=True, **{name: float("nan")})


def test_for_env_needs_cluster_actions_and_a_known_task():
    with pytest.raises(ValueError, match="action_mode"):
        baselines.for_env(gym.make("an_envs/SourceSeeking-v0", action_mode="robot"))
    from an_envs.multiagent import plume_following_v0

    with pytest.raises(ValueError, match=r"fly gymnasium.make\('an_envs/PlumeFollowing-v0'\)"):
        baselines.for_env(plume_following_v0.parallel_env())


def test_for_env_finds_the_task_behind_vector_envs_and_sb3_wrappers():
    # evaluate_policy takes SB3 VecEnvs: the policy must be buildable from the one evaluated,
    # configured as for a single env of the task, and refuse what would feed it other numbers.
    vec_env = pytest.importorskip("stable_baselines3.common.vec_env")
    from policies import ClusterSB3VecEnv

    make = partial(gym.make, "an_envs:an_envs/PlumeFollowing-v0", s_prom=25.0)
    alone = baselines.for_env(make())
    envs = [
        vec_env.DummyVecEnv([make] * 2),
        vec_env.VecMonitor(vec_env.DummyVecEnv([make])),
        vec_env.VecMonitor(ClusterSB3VecEnv("PlumeFollowing", 2, s_prom=25.0)),
        gym.vector.SyncVectorEnv([make] * 2),
        gym.vector.AsyncVectorEnv([make] * 2),  # its get_attr takes no indices
        gym.make_vec(
            "an_envs/PlumeFollowing-v0", 2, vectorization_mode="vector_entry_point", s_prom=25.0
        ),  # fmt: skip
        vec_env.SubprocVecEnv([make]),  # the engine comes over from the worker process
    ]
    for env in envs:
        policy = baselines.for_env(env)
        assert type(policy) is type(alone) and policy.s_prom == alone.s_prom == 25.0, env
        assert policy.layout.size == alone.layout.size
        env.close()
    evaluation = pytest.importorskip("stable_baselines3.common.evaluation")
    short = vec_env.VecMonitor(vec_env.DummyVecEnv([partial(make, max_episode_steps=30)] * 2))
    policy = baselines.for_env(short)
    rewards, lengths = evaluation.evaluate_policy(
        policy, short, n_eval_episodes=2, return_episode_rewards=True
    )
    assert lengths == [30, 30] and all(np.isfinite(rewards))
    with pytest.raises(ValueError, match="act on raw observations"):
        baselines.for_env(vec_env.VecNormalize(short))
    with pytest.raises(ValueError, match="for_env needs an an_envs env"):
        baselines.for_env(vec_env.DummyVecEnv([lambda: gym.make("CartPole-v1")]))


def test_mapping_params_come_from_the_env():
    env = gym.make("an_envs/IsosurfaceMapping-v0", s_des=7.0, n_hat=(1, 0, 0), delta_n=-100.0)
    pol = baselines.for_env(env)
    assert pol.params == MappingParams(s_des=7.0, n_hat=(1, 0, 0), delta_n=-100.0)


@pytest.mark.parametrize("env_id, kwargs", [
    ("an_envs/IsosurfaceNavigation-v0", {"d_orbit": -1.0, "K_surf": 12.0}),
    ("an_envs/IsosurfaceMapping-v0", {"d_orbit": -1.0, "K_surf": 12.0, "K_n": 0.2,
                                      "speed": 5.0}),
    ("an_envs/PlumeFollowing-v0", {"s_prom": 25.0, "s_term": 3.0, "delta_threshold": 15.0,
                                   "psi_threshold": 0.3, "K_rot_hold": 0.7, "speed": 4.0,
                                   "rot_speed": 0.1}),
])  # fmt: skip
def test_the_scripted_policy_takes_every_option_the_env_was_given(env_id, kwargs):
    # Eqs 12, 14 (d_orbit, K_surf, K_n), Tables XI-XIII (the plume's thresholds), the speeds the
    # holds divide by: set on the env, they reach the policy that for_env builds for it.
    pol = baselines.for_env(gym.make(env_id, **kwargs))
    for key, value in kwargs.items():
        assert getattr(pol, key) == pytest.approx(value), key


def gaussian(centre, peak=100.0, width=120.0):
    c = np.asarray(centre, float)

    def f(pos, t):
        return peak * np.exp(-np.sum((pos - c) ** 2, axis=-1) / (2 * width**2))

    return f


@pytest.mark.parametrize("start", [(-250.0, 200.0, 300.0, 0.0), (200.0, -250.0, 150.0, 2.0),
                                   (250.0, 250.0, 60.0, -1.0)])  # fmt: skip
def test_extrema_seeking_reaches_a_gaussian_maximum_from_several_starts(start):
    centre = (20.0, -30.0, 80.0)
    env = gym.make("an_envs/SourceSeeking-v0", field=gaussian(centre), source=centre,
                   start=start, reading_scale=100.0, noise={"scalar_sigma": 0.2})  # fmt: skip
    info, _ = fly(env, seed=0, steps=6000)
    assert info["is_success"] and info["distance_to_source"] < 25.0


def test_isosurface_navigation_holds_a_spherical_surface():
    centre = np.array([0.0, 0.0, 300.0])

    def sphere(pos, t):  # s = 10 - 0.01 d: the s = 7 surface is a 300 m sphere
        return 10.0 - 0.01 * np.linalg.norm(pos - centre, axis=-1)

    env = gym.make("an_envs/IsosurfaceNavigation-v0", field=sphere, start=(-450.0, 0.0, 300.0),
                   reading_scale=10.0, s_threshold=0.05, noise={"scalar_sigma": 0.01})  # fmt: skip
    radii = []

    def radius(info):
        radii.append(np.linalg.norm(info["true_cluster"][:3] - centre))

    info, _ = fly(env, seed=0, steps=6000, record=radius)
    assert info["is_success"]
    assert np.all(np.abs(np.array(radii[-600:]) - 300.0) < 10.0)  # the last 60 s on the sphere


def test_mapping_slices_a_field_of_vertical_cylinders_where_they_should_be():
    def cylinders(pos, t):  # s = 100 - horizontal distance: isosurfaces are vertical cylinders
        return 100.0 - np.hypot(pos[..., 0], pos[..., 1])

    env = gym.make("an_envs/IsosurfaceMapping-v0", field=cylinders, reading_scale=100.0,
                   start=(-150.0, 0.0, 500.0, 0.0), s_des=20.0, delta_n=-100.0, s_threshold=0.5,
                   K_surf=1.0, noise={"scalar_sigma": 0.1}, max_episode_steps=9000)  # fmt: skip
    info, pol = fly(env, seed=0, steps=9000)
    planes = [n for _, _, n in pol.slice_log]
    assert len(planes) >= 2  # the gradient never aligns with Z: no Transition C, slices go on
    first = pol.tracker.n_des[0] - len(planes) * -100.0  # the plane set at Transition A
    np.testing.assert_allclose(planes, first - 100.0 * np.arange(1, len(planes) + 1))
    assert info["slices_completed"] >= 2
    assert not info["is_success"]


def test_slice_segments_start_at_the_envs_own_transition_a():
    from baselines.runner import slice_segments

    t = np.arange(10.0)
    phase = np.array([0, 0, 1, 1, 1, 1, 1, 1, 1, 1])  # the env reaches the surface at t = 2
    n_des = np.array([0, 0, 600, 600, 600, 490, 490, 490, 380, 380], float)
    done = np.array([0, 0, 0, 0, 0, 1, 1, 1, 2, 2], float)
    error = np.full(10, 0.1)
    segs = slice_segments(t, phase, n_des, done, error)
    assert [s["n_des"] for s in segs] == [600.0, 490.0, 380.0]
    assert [s["completed"] for s in segs] == [True, True, False]
    assert [s["duration_s"] for s in segs] == [2.0, 2.0, 1.0]
    assert slice_segments(t, np.zeros(10), n_des, done, error) == []


def test_lawnmower_pattern_corners():
    env = gym.make("an_envs/SourceSeeking-v0")
    search = baselines.for_env(env, search=True, lane_length=500.0, lane_spacing=150.0)
    corners = search.waypoints(np.arange(7))
    np.testing.assert_array_equal(corners, [[500, 0], [500, 150], [0, 150], [0, 300],
                                            [500, 300], [500, 450], [0, 450]])  # fmt: skip


def test_lawnmower_search_finds_a_source_the_primitive_alone_cannot():
    centre = (250.0, 250.0, 100.0)
    kwargs = dict(field=gaussian(centre, width=60.0), source=centre, reading_scale=100.0,
                  start=(-200.0, -200.0, 100.0, 0.0), noise={"scalar_sigma": 0.05},
                  max_episode_steps=12000)  # fmt: skip
    env = gym.make("an_envs/SourceSeeking-v0", **kwargs)
    obs, _ = env.reset(seed=0)
    search = baselines.for_env(env, search=True)
    for _ in range(12000):
        obs, _, term, trunc, info = env.step(search.predict(obs)[0])
        if term or trunc:
            break
    assert info["is_success"]
    assert [r.cause for r in search.machine.log] == ["signal significant"]
    plain, _ = fly(gym.make("an_envs/SourceSeeking-v0", **kwargs), seed=0, steps=2000)
    assert not plain["is_success"]  # flat here: eq 11 alone has nothing to follow


def test_normalised_rotation_law_ignores_the_plumes_fall_in_strength():
    # The axis runs parallel to X_C, below the cluster (robot 6 at -Z reads more than 8 at +Z)
    # in both planes; the front plane reads half as much as the back, as along a plume that fades
    # outward.
    back = {2: 50.0, 4: 50.0, 6: 60.0, 8: 40.0}
    s = np.zeros((1, 9))
    for k, v in back.items():
        s[0, k - 1] = v
        s[0, k] = v / 2  # robots 3, 5, 7, 9 are one link ahead of 2, 4, 6, 8
    paper = P.plume_rotation(s, "paper")[0]
    assert paper[1] < 0  # eq 24 as printed pitches X_C up (toward +Z_C), away from the axis
    np.testing.assert_array_equal(P.plume_rotation(s, "normalised")[0], 0.0)
    with pytest.raises(ValueError, match="sideways"):
        P.plume_rotation(s, "sideways")


def test_plume_following_flies_a_straight_plume_outward_and_stops_at_its_end():
    from an_envs.fields import LinePlume

    plume = LinePlume(source=(0.0, 0.0, 60.0), direction=(1.0, 0.0, 0.0), length=400.0,
                      p1=150.0, width=30.0)  # fmt: skip
    # min_follow beyond reach: the env never ends the episode, so the policy's own B is tested.
    env = gym.make("an_envs/PlumeFollowing-v0", field=plume, min_follow=1e6,
                   max_episode_steps=4000)  # fmt: skip
    obs, _ = env.reset(seed=2, options={"start": [20.0, 5.0, 60.0, 0.2]})
    pol = baselines.for_env(env)
    engine = env.unwrapped.engine
    path, states = [], []
    for _ in range(4000):
        obs, *_ = env.step(pol.predict(obs)[0])
        path.append(engine.truth.cluster[0, :3].copy())
        states.append(pol.machine.state[0])
    path, states = np.array(path), np.array(states)
    following = states == PlumeState.FOLLOW_OUTWARD
    done = states == PlumeState.DONE
    assert following.any() and done.any()
    off_axis = np.hypot(path[:, 1], path[:, 2] - 60.0)
    assert off_axis[following].max() < 35.0  # straddling: within one arm of the axis
    end = np.argmax(done)
    assert path[end, 0] > 0.75 * plume.length  # followed outward, to near the end
    assert np.all(done[end:])  # and stayed done
    assert np.linalg.norm(path[end:] - path[end], axis=-1).max() < 10.0  # holding its position


def test_predict_rejects_bad_observations_and_keeps_its_memory():
    env = gym.make("an_envs/PlumeFollowing-v0")
    obs, _ = env.reset(seed=0)
    pol = baselines.for_env(env)
    batch = np.stack([obs, obs])
    pol.predict(batch)
    before = (pol.batch, pol.steps.copy(), pol.machine.state.copy())
    for bad, match in [
        ("obs", "observation must be numbers"),
        (batch[None], r"observation must be one \(O,\) or a batch \(N, O\)"),
        (batch[:, :5], "observation must end in size"),
        (np.where(np.arange(obs.size) == 4, np.nan, batch), r"entry nan at index \(0, 4\)"),
        (np.where(np.arange(obs.size) == 2, np.inf, batch), r"entry inf at index \(0, 2\)"),
        (np.where(np.arange(obs.size) == 7, -1e6, batch), r"-1000000\.0 at index \(0, 7\), out"),
    ]:
        with pytest.raises(ValueError, match=match):
            pol.predict(bad)
    with pytest.raises(
        ValueError, match=r"episode_start must have one entry per observation \(3\)"
    ):
        pol.predict(np.stack([obs] * 3), episode_start=[True, False])
    for bad in ([0.5, 0.0], ["yes", ""]):  # each was read as True, or False, and flown
        with pytest.raises(ValueError, match="^episode_start must be booleans"):
            pol.predict(batch, episode_start=bad)
    assert pol.batch == before[0]  # the rejected 3-env call did not resize the memory
    np.testing.assert_array_equal(pol.steps, before[1])
    np.testing.assert_array_equal(pol.machine.state, before[2])
    search = baselines.for_env(env, search=True)  # the search and the primitive it wraps
    search.predict(batch)
    search.predict(batch)
    for bad in ({"observation": np.stack([obs] * 3), "episode_start": [True, False]},
                {"observation": np.stack([obs] * 3)[:, :5]}):  # fmt: skip
        with pytest.raises(ValueError):
            search.predict(**bad)
        assert search.batch == search.inner.batch == 2
        np.testing.assert_array_equal(search.inner.steps, [2, 2])
        np.testing.assert_array_equal(search.steps, [2, 2])
    # A new episode clears both memories once, before they act: the primitive counts the step
    # it then takes, as the search does (it was cleared a second time after acting).
    search.predict(batch, episode_start=[True, False])
    np.testing.assert_array_equal(search.steps, [1, 3])
    np.testing.assert_array_equal(search.inner.steps, [1, 3])


@pytest.mark.parametrize("env_id, search", [
    ("an_envs/SourceSeeking-v0", True),
    ("an_envs/IsosurfaceNavigation-v0", False),
    ("an_envs/IsosurfaceMapping-v0", False),
    ("an_envs/PlumeFollowing-v0", False),
])  # fmt: skip
def test_a_dict_observation_env_is_flown_as_the_flat_one(env_id, search):
    # obs_mode="dict" gives the flat vector's numbers part by part: a scripted baseline must
    # fly that env as it flies the flat one, to the bit, alone and in a vector env.
    flat, parts = gym.make(env_id), gym.make(env_id, obs_mode="dict")
    pilots = [baselines.for_env(flat, search=search), baselines.for_env(parts, search=search)]
    obs = [flat.reset(seed=4)[0], parts.reset(seed=4)[0]]
    layout = pilots[1].layout
    for _ in range(250):
        assert layout.flatten(obs[1]).tobytes() == obs[0].astype(float).tobytes()
        a, b = (pilot.predict(o)[0] for pilot, o in zip(pilots, obs))
        assert a.tobytes() == b.tobytes()
        obs = [flat.step(a)[0], parts.step(b)[0]]
    np.testing.assert_array_equal(flat.unwrapped.engine.truth.cluster,
                                  parts.unwrapped.engine.truth.cluster)  # fmt: skip
    vectors = [gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", **kw)
               for kw in ({}, {"obs_mode": "dict"})]  # fmt: skip
    obs = [v.reset(seed=2)[0] for v in vectors]
    pilots = [baselines.for_env(v, search=search) for v in vectors]
    for _ in range(50):
        a, b = (pilot.predict(o)[0] for pilot, o in zip(pilots, obs))
        assert a.shape == (3, flat.action_space.shape[0]) and a.tobytes() == b.tobytes()
        obs = [v.step(act)[0] for v, act in zip(vectors, (a, b))]


def test_a_dict_observation_with_a_bad_part_is_rejected_by_name():
    env = gym.make("an_envs/SourceSeeking-v0", obs_mode="dict")
    obs, _ = env.reset(seed=0)
    pol = baselines.for_env(env)
    pol.predict(obs)
    steps = pol.steps.copy()
    missing = {k: v for k, v in obs.items() if k != "gradient"}
    for bad, match in [
        (missing, r"missing \['gradient'\], unknown \[\]"),
        ({**obs, "wind": np.zeros(3)}, r"missing \[\], unknown \['wind'\]"),
        ({**obs, "readings": obs["readings"][:3]}, "part 'readings' must end in size 4"),
        ({**obs, "mission": np.zeros((2, 4))}, "part 'mission' has shape \\(2, 4\\)"),
        ({**obs, "position": "up"}, "part 'position' must be numbers"),
    ]:
        with pytest.raises(ValueError, match=match):
            pol.predict(bad)
    np.testing.assert_array_equal(pol.steps, steps)
    layout = ObservationLayout(env.unwrapped.engine)
    np.testing.assert_array_equal(layout.decode(obs)["gradient"],
                                  obs["gradient"].astype(float) * layout.reading_scale
                                  / layout.length_scale)  # fmt: skip


def test_for_env_rejects_an_unknown_policy_option():
    with pytest.raises(ValueError, match="for_env needs an an_envs env"):
        baselines.for_env(gym.make("CartPole-v1"))  # was an AttributeError on .engine
    env = gym.make("an_envs/PlumeFollowing-v0")
    with pytest.raises(ValueError, match="policy_kwargs must be a dict"):
        baselines.for_env(env, policy_kwargs=["normalised"])
    with pytest.raises(ValueError, match=r"policy_kwargs must be a dict of policy options by name"):
        baselines.for_env(env, policy_kwargs={1: "normalised"})  # was the constructor's TypeError
    with pytest.raises(ValueError, match="rotation_lw"):
        baselines.for_env(env, policy_kwargs={"rotation_lw": "normalised"})
    with pytest.raises(ValueError, match="sideways"):
        baselines.for_env(env, policy_kwargs={"rotation_law": "sideways"})
    for bad in ("no", None, 1):  # "no" wrapped the policy in the lawnmower search
        with pytest.raises(ValueError, match="^search must be True or False, got "):
            baselines.for_env(env, search=bad)
    assert isinstance(baselines.for_env(env, search=np.True_), baselines.LawnmowerSearch)


def test_plume_policy_stops_pitching_at_its_pitch_limit():
    env = gym.make("an_envs/PlumeFollowing-v0")
    pol = baselines.for_env(env)
    lay = pol.layout
    obs = np.zeros(lay.size, np.float32)
    s = np.full(9, 50.0)
    s[5], s[7] = 60.0, 40.0  # robot 6 (-Z) above robot 8 (+Z) in the back plane: eq 24 pitches -
    obs[lay.slices["readings"]] = s / lay.reading_scale

    def pitch_rate(pitch_deg):
        pol.reset()
        o = obs.copy()
        o[lay.slices["attitude"]] = np.array([0.0, np.deg2rad(pitch_deg), 0.0]) / np.pi
        return pol.predict(o)[0][3]

    assert pitch_rate(-30.0) < 0
    assert pitch_rate(-65.0) == 0.0  # beyond the 60 degree limit: no further
    assert pitch_rate(65.0) < 0  # ... but back toward level
    s[5], s[7] = 40.0, 60.0  # the other way round: eq 24 pitches +
    obs[lay.slices["readings"]] = s / lay.reading_scale
    assert pitch_rate(30.0) > 0 and pitch_rate(65.0) == 0.0 and pitch_rate(-65.0) > 0
    s[5], s[7] = 60.0, 40.0
    obs[lay.slices["readings"]] = s / lay.reading_scale
    unlimited = baselines.for_env(env, policy_kwargs={"pitch_limit": None})
    o = obs.copy()
    o[lay.slices["attitude"]] = np.array([0.0, np.deg2rad(-65.0), 0.0]) / np.pi
    assert unlimited.predict(o)[0][3] < 0


def _map_to_transition_c(env, obs):
    """The env's mapping policy, brought to Transition C at ``obs``'s position by crafted
    readings and gradients (A, then C); returns it and the last crafted observation."""
    pol = baselines.for_env(env)
    lay = pol.layout
    crafted = obs.copy()
    crafted[lay.slices["readings"]] = 8.0 / lay.reading_scale
    per_metre = lay.length_scale / lay.reading_scale
    crafted[lay.slices["gradient"]] = np.array([1.0, 0.0, 0.0]) * per_metre
    pol.predict(crafted)
    crafted[lay.slices["gradient"]] = np.array([0.0, 0.0, 1.0]) * per_metre
    pol.predict(crafted)
    assert pol.machine.state[0] == MappingState.DONE
    return pol, crafted


def test_mapping_holds_by_k_pos_hold_times_the_error_over_the_speed_after_c():
    env = gym.make("an_envs/IsosurfaceMapping-v0")
    pol, crafted = _map_to_transition_c(env, np.zeros(env.observation_space.shape, np.float32))
    lay = pol.layout
    moved = crafted.copy()
    off = np.array([10.0, -5.0, 2.0])
    moved[lay.slices["position"]] += off / lay.half
    a, _ = pol.predict(moved)  # K_pos_hold = 0.2 /s; the env multiplies by its speed
    np.testing.assert_allclose(a, -0.2 * off / env.unwrapped.engine.task.speed, rtol=1e-3)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_mapping_holds_its_position_after_transition_c(seed):
    """Mapping complete: the cluster stays where it was, in the paper's wind, while a twin
    flown with a zero command beside it drifts off (``pytest -s -k holds_its`` prints both)."""
    env = gym.make("an_envs/IsosurfaceMapping-v0", max_episode_steps=10_000)
    twin = gym.make("an_envs/IsosurfaceMapping-v0", max_episode_steps=10_000)
    obs, _ = env.reset(seed=seed)
    twin.reset(seed=seed)
    pol, _ = _map_to_transition_c(env, obs)  # at the real position
    engine, twin_engine = env.unwrapped.engine, twin.unwrapped.engine
    start = engine.truth.point[0].copy()
    held = drifted = 0.0
    for _ in range(3000):
        obs, *_ = env.step(pol.predict(obs)[0])
        twin.step(np.zeros(3, np.float32))
        held = max(held, np.linalg.norm(engine.truth.point[0] - start))
        drifted = max(drifted, np.linalg.norm(twin_engine.truth.point[0] - start))
    print(f"seed {seed}: held within {held:.1f} m, zero command drifted {drifted:.1f} m")
    assert held < 6.0 < drifted
    assert pol.machine.state[0] == MappingState.DONE
