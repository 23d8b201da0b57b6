"""Gymnasium fronts: registration, API conformance, determinism, vectorisation, strict inputs."""

import copy
import dataclasses
import inspect
import pickle
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from conftest import assert_judged_alone_as_in_batch
from gymnasium.utils.env_checker import check_env

import an_envs  # noqa: F401  (registers the ids)
from an_envs import fields
from an_envs.envs import ENV_IDS, MAX_EPISODE_STEPS

QUIET = dict(wind="off", noise="off")


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env_with_warnings_as_errors(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id, render_mode="rgb_array")  # its render checked too
        check_env(env.unwrapped)
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_stable_baselines3_check_env(env_id):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3_checker.check_env(gym.make(env_id).unwrapped, warn=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("obs_mode", ["flat", "dict"])
def test_every_front_has_the_documented_float32_spaces(env_id, obs_mode):
    # help(env): actions Box(-1, 1, (A,), float32), observations Box(-100, 100, (O,), float32);
    # a float64 action space makes SB3 and torch policies run in float64.
    env = gym.make(env_id, obs_mode=obs_mode)
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point",
                        obs_mode=obs_mode)  # fmt: skip
    for action, obs in ((env.action_space, env.observation_space),
                        (venv.single_action_space, venv.single_observation_space)):  # fmt: skip
        assert action == gym.spaces.Box(-1.0, 1.0, action.shape, np.float32)
        parts = obs.spaces.values() if obs_mode == "dict" else [obs]
        for part in parts:
            assert part == gym.spaces.Box(-100.0, 100.0, part.shape, np.float32)
    assert venv.action_space.dtype == np.float32


def test_registration_has_vector_entry_points_and_time_limits():
    for env_id in ENV_IDS:
        spec = gym.spec(env_id)
        assert spec.vector_entry_point is not None
        assert spec.max_episode_steps == MAX_EPISODE_STEPS[env_id.split("/")[1][:-3]]
        # The spec, with the env's kwargs, round-trips through JSON (a callable entry point
        # made to_json raise), and the rebuilt spec makes the same env.
        env = gym.make(env_id, wind="off")
        again = gym.make(gym.envs.registration.EnvSpec.from_json(env.spec.to_json()))
        assert again.unwrapped.engine.sim.wind_config.model == "off"
        venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
        assert venv.unwrapped.engine.task.name == env_id.split("/")[1][:-3]


def test_a_registered_episode_is_as_long_as_its_tasks_paper_scenarios():
    """``gym.make(id)`` alone gives an episode the time its task's paper scenarios fly (the
    paper's missions end inside it: an_envs/envs/__init__.py); only iso-map-B, documented in
    docs/scenarios.md as flown for 10000 s, asks for more."""
    from an_envs.scenarios import SCENARIO_NAMES, load_scenario

    for name in SCENARIO_NAMES:
        scenario = load_scenario(name)
        registered = gym.spec(scenario.env_id).max_episode_steps
        if name == "iso-map-B":
            assert scenario.max_episode_steps == 2 * registered
        else:
            assert scenario.max_episode_steps == registered, name


def test_registering_again_changes_nothing_and_warns_nothing():
    from an_envs.envs import register_envs

    specs = [gym.spec(env_id) for env_id in ENV_IDS]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # gymnasium warns when an id is registered over
        register_envs()
    assert all(gym.spec(e) is s for e, s in zip(ENV_IDS, specs))  # the same specs, kept


def rollout(env, steps, seed):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    for _ in range(steps):
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, reward, term, trunc, info = env.step(action)
        out.append(np.concatenate([np.ravel(obs), np.ravel(reward), np.ravel(term)]))
        if not isinstance(term, np.ndarray) and (term or trunc):
            obs, _ = env.reset()
    return out


@pytest.mark.parametrize("env_id", ["an_envs/SourceSeeking-v0", "an_envs/PlumeFollowing-v0"])
def test_single_env_1000_steps_bit_identical(env_id):
    a = rollout(gym.make(env_id), 1000, seed=3)
    b = rollout(gym.make(env_id), 1000, seed=3)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    c = rollout(gym.make(env_id), 20, seed=4)
    assert not np.array_equal(a[1], c[1])


def test_vector_env_names_the_env_and_index_of_a_bad_action():
    env = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=3,
                       vectorization_mode="vector_entry_point")  # fmt: skip
    env.reset(seed=0)
    actions = np.zeros((3, 3), np.float32)
    actions[2, 0] = np.inf
    with pytest.raises(ValueError, match=r"at index \(2, 0\)"):
        env.step(actions)


def test_native_vector_env_1000_steps_bit_identical():
    def run():
        env = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=4,
                           vectorization_mode="vector_entry_point")  # fmt: skip
        return rollout(env, 1000, seed=5)

    for x, y in zip(run(), run()):
        np.testing.assert_array_equal(x, y)


def test_native_vector_equals_sync_vector_without_noise_and_wind():
    start = (-150.0, 80.0, 200.0, 0.3)
    kwargs = dict(QUIET, start=start)
    native = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=3,
                          vectorization_mode="vector_entry_point", **kwargs)  # fmt: skip
    sync = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=3, vectorization_mode="sync",
                        **kwargs)  # fmt: skip
    obs_n, _ = native.reset(seed=0)
    obs_s, _ = sync.reset(seed=0)
    np.testing.assert_allclose(obs_n, obs_s, rtol=0, atol=1e-6)
    rng = np.random.default_rng(0)
    for _ in range(300):
        action = rng.uniform(-1, 1, (3, 3)).astype(np.float32)
        on, rn, tn, un, _ = native.step(action)
        os_, rs, ts, us, _ = sync.step(action)
        np.testing.assert_allclose(on, os_, atol=1e-5)
        np.testing.assert_allclose(rn, rs, atol=1e-9)
        np.testing.assert_array_equal(tn, ts)
        np.testing.assert_array_equal(un, us)


def test_vector_env_truncates_by_step_count_as_time_limit_does():
    # A success on the last step: gym.make's TimeLimit reports it terminated and truncated both,
    # and so must the native env's max_episode_steps, as a SyncVectorEnv of single envs does.
    kw = dict(start=(0.0, 0.0, 10.0, 0.0), max_episode_steps=1, **QUIET)
    ends = []
    for mode in ("sync", "vector_entry_point"):
        env = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2, vectorization_mode=mode, **kw)
        env.reset(seed=0)
        _, _, terminated, truncated, _ = env.step(np.zeros((2, 3), np.float32))
        ends.append((terminated.tolist(), truncated.tolist()))
    assert ends[0] == ends[1] == ([True, True], [True, True])


def test_vector_env_autoresets_on_the_next_step():
    env = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2,
                       vectorization_mode="vector_entry_point", max_episode_steps=5)  # fmt: skip
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    env.reset(seed=1)
    for _ in range(5):
        _, _, term, trunc, _ = env.step(np.zeros((2, 3), np.float32))
    assert trunc.all() and not term.any()
    obs, reward, term, trunc, info = env.step(np.zeros((2, 3), np.float32))
    assert not trunc.any() and np.all(reward == 0.0)
    np.testing.assert_array_equal(info["sim_time"], 0.0)


def test_vector_env_reports_a_cluster_that_left_the_workspace_reset_on_the_next_step():
    # Cluster 1 starts 0.1 m inside the workspace's edge and flies out: it terminates, and the
    # next step resets it, with no reward and no end, though its old episode would still be
    # outside (the batch steps every cluster before it resets the ones that ended).
    env = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2,
                       vectorization_mode="vector_entry_point")  # fmt: skip
    env.reset(seed=1, options={"start": np.array([[0.0, 0.0, 300.0], [399.9, 0.0, 300.0]])})
    out = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], np.float32)
    for _ in range(10):
        _, reward, term, trunc, info = env.step(out)
        if term[1]:
            break
    assert term[1] and info["out_of_bounds"][1] and reward[1] < -9.0
    _, reward, term, trunc, info = env.step(out)
    assert not term.any() and not trunc.any() and reward[1] == 0.0
    assert info["sim_time"][1] == 0.0 and not info["out_of_bounds"][1]


def _disabled_pair(num_envs=3, max_episode_steps=4):
    # No randomness but the start, which is fixed: the native env and SyncVectorEnv's envs
    # then fly the same episodes, whatever generators they draw from.
    kwargs = dict(wind="off", noise="off", start=(-150.0, 80.0, 200.0, 0.3),
                  max_episode_steps=max_episode_steps)  # fmt: skip
    native = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=num_envs,
                          vectorization_mode="vector_entry_point",
                          autoreset_mode=gym.vector.AutoresetMode.DISABLED, **kwargs)  # fmt: skip
    sync = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=num_envs, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": gym.vector.AutoresetMode.DISABLED},
                        **kwargs)  # fmt: skip
    return native, sync


def test_vector_env_with_autoreset_disabled_resets_by_mask_as_sync_vector_env_does():
    native, sync = _disabled_pair()
    assert native.metadata["autoreset_mode"] == gym.vector.AutoresetMode.DISABLED
    for env in (native, sync):
        env.reset(seed=0)
    rng = np.random.default_rng(0)
    # Env 1 restarts mid-episode at step 2; envs 0 and 2 end at step 4, env 1 at step 6.
    masks = {2: [False, True, False], 4: [True, False, True], 6: [False, True, False]}
    for k in range(1, 9):
        action = rng.uniform(-1, 1, (3, 3)).astype(np.float32)
        on, rn, tn, un, _ = native.step(action)
        os_, rs, ts, us, _ = sync.step(action)
        np.testing.assert_allclose(on, os_, atol=1e-5)
        np.testing.assert_allclose(rn, rs, atol=1e-9)
        np.testing.assert_array_equal(tn | un, ts | us)
        if k in masks:
            mask = np.array(masks[k])
            assert not (un & ~mask).any()  # nothing ended that is not reset
            before = on.copy()
            on, info = native.reset(options={"reset_mask": mask})
            os_, _ = sync.reset(options={"reset_mask": mask.copy()})  # it pops the option
            np.testing.assert_allclose(on, os_, atol=1e-5)
            np.testing.assert_array_equal(on[~mask], before[~mask])  # the others fly on
            np.testing.assert_array_equal(info["_sim_time"], mask)
            np.testing.assert_array_equal(info["sim_time"][mask], 0.0)


def test_vector_env_with_autoreset_disabled_refuses_to_step_an_env_that_ended():
    native, _ = _disabled_pair(max_episode_steps=2)
    native.reset(seed=0)
    zero = np.zeros((3, 3), np.float32)
    for _ in range(2):
        *_, truncated, _ = native.step(zero)
    assert truncated.all()
    engine = native.unwrapped.engine
    steps = engine.steps.copy()
    with pytest.raises(RuntimeError, match=r"env\(s\) \[0, 1, 2\] ended; with autoreset_mode "):
        native.step(zero)
    np.testing.assert_array_equal(engine.steps, steps)  # not stepped
    native.reset(options={"reset_mask": np.array([True, False, True])})
    with pytest.raises(RuntimeError, match=r"env\(s\) \[1\] ended"):
        native.step(zero)
    native.reset(options={"reset_mask": np.array([False, True, False])})
    assert not native.step(zero)[3].any()


def test_reset_mask_clears_a_pending_autoreset_and_is_checked():
    env = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2, max_episode_steps=3,
                       vectorization_mode="vector_entry_point")  # fmt: skip
    zero = np.zeros((2, 3), np.float32)
    with pytest.raises(ValueError, match="the first reset must reset every env"):
        env.reset(seed=0, options={"reset_mask": np.array([True, False])})
    env.reset(seed=0, options={"reset_mask": np.array([True, True])})  # every env: a reset
    for _ in range(3):
        *_, truncated, _ = env.step(zero)
    assert truncated.all()
    env.reset(options={"reset_mask": np.array([True, False])})
    _, reward, _, _, info = env.step(zero)  # env 0 steps; env 1 is reset by the autoreset
    assert reward[0] != 0.0 and reward[1] == 0.0
    np.testing.assert_allclose(info["sim_time"], [0.1, 0.0])
    for bad, match in [(np.zeros(2, bool), "must reset at least one env"),
                       (np.ones(3, bool), r"must have shape \(2,\)"),
                       ("all", "must be booleans")]:  # fmt: skip
        twin = copy.deepcopy(env)
        with pytest.raises(ValueError, match=rf"options\['reset_mask'\] {match}"):
            env.reset(seed=5, options={"reset_mask": bad})
        np.testing.assert_array_equal(env.step(zero)[0], twin.step(zero)[0])


def _source_seeking(front: str):
    """SourceSeeking through one of its fronts: the Gymnasium env, the vector env, PettingZoo."""
    from an_envs.multiagent import source_seeking_v0

    return {
        "gym": lambda: gym.make("an_envs/SourceSeeking-v0"),
        "vector": lambda: gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2,
                                       vectorization_mode="vector_entry_point"),
        "pettingzoo": source_seeking_v0.parallel_env,
    }[front]()  # fmt: skip


@pytest.mark.parametrize("front", ["gym", "vector", "pettingzoo"])
def test_a_rejected_reset_with_a_seed_keeps_the_generator(front):
    # The seed was taken before the start was checked: the rejected reset left a generator
    # seeded with it, and every later draw came from that.
    env = _source_seeking(front)
    env.reset(seed=0)
    twin = copy.deepcopy(env)
    bad_options = [{"start": (0.0, np.nan, 0.0)}, {"start": "here"}, "x"]
    if front != "pettingzoo":  # which takes any other option (parallel_api_test's)
        bad_options.append({"bogus": 1})
    for options in bad_options:
        with pytest.raises(ValueError):
            env.reset(seed=7, options=options)
    first = env.reset()[0], twin.reset()[0]
    if front == "pettingzoo":
        first = first[0]["uav_0"], first[1]["uav_0"]
    np.testing.assert_array_equal(*first)


@pytest.mark.parametrize("front", ["gym", "vector", "pettingzoo"])
def test_reset_options_that_are_not_a_dict_are_named(front):
    # A string was dict()'s "dictionary update sequence element #0 has length 1" (the
    # PettingZoo env's an AttributeError on str.get).
    env = _source_seeking(front)
    for bad in ("x", ["start"], 3, {1: 2}):
        with pytest.raises(ValueError, match=r"^options must be a dict of reset options by name"):
            env.reset(options=bad)
    env.reset(options=None)


def test_pickle_and_deepcopy_round_trip():
    """A pickled or deep-copied env flies on as the original does, from its own state alone
    (not from arrays it shares with the original, which a copy would split apart)."""
    env = gym.make("an_envs/IsosurfaceMapping-v0")
    env.reset(seed=2)
    for _ in range(5):
        env.step(env.action_space.sample())
    clones = (pickle.loads(pickle.dumps(env)), copy.deepcopy(env))
    for a in (np.full(3, 0.3, np.float32), np.array([-0.5, 0.2, 0.1], np.float32)):
        for _ in range(6):  # across a 1 Hz sample, after which the observation shows the state
            obs, _, _, _, info = env.step(a)
            for clone in clones:
                c_obs, _, _, _, c_info = clone.step(a)
                np.testing.assert_array_equal(c_obs, obs)
                np.testing.assert_array_equal(c_info["true_cluster"], info["true_cluster"])


def test_success_terminates_and_reports_is_success():
    env = gym.make("an_envs/SourceSeeking-v0", start=(0.0, 0.0, 10.0, 0.0), **QUIET)
    env.reset(seed=0)
    _, reward, term, _, info = env.step(np.zeros(3, np.float32))
    assert term and info["is_success"] and reward > 5.0


def test_source_seeking_rewards_its_documented_progress():
    # "The decrease of the true distance from B to the source per step, over speed * dt", the
    # source being D1's axis at z = 0, flown straight at it at full command; checked against
    # the true cluster point the info reports, not the task's own distance. Level with the
    # source: eq 2 caps the climb and descent at 0.88 m/s, below the task's 3 m/s.
    env = gym.make("an_envs/SourceSeeking-v0", start=(200.0, -150.0, 0.0, 0.0), **QUIET)
    env.reset(seed=0)
    task = env.unwrapped.engine.task
    source = np.append(env.unwrapped.engine.field.axis(0.0), 0.0)
    step = task.speed * env.unwrapped.engine.dt
    d_prev = np.linalg.norm(np.array((200.0, -150.0, 0.0)) - source)
    for _ in range(150):
        heading = (source - env.unwrapped.engine.truth.point[0]) / d_prev
        _, reward, term, trunc, info = env.step(heading.astype(np.float32))
        d = np.linalg.norm(info["true_cluster"][:3] - source)
        assert info["distance_to_source"] == pytest.approx(d, abs=1e-9)
        assert info["reward_progress"] == pytest.approx((d_prev - d) / step, abs=1e-9)
        assert reward == info["reward_progress"] and not (term or trunc)
        d_prev = d


def test_moving_source_seeking_succeeds_after_hold_time_seconds_near_it():
    # Hovering on a fixed source from the first step, the hold counts sim seconds, and success
    # (terminated, with the bonus) comes on the step that completes hold_time, not before.
    env = gym.make("an_envs/MovingSourceSeeking-v0", source=(0.0, 0.0, 300.0), hold_time=2.0,
                   start=(0.0, 0.0, 300.0, 0.0), **QUIET)  # fmt: skip
    env.reset(seed=0)
    for k in range(1, 21):
        _, reward, term, _, info = env.step(np.zeros(3, np.float32))
        assert info["time_near_source"] == pytest.approx(0.1 * k)
        assert term == info["is_success"] == (k == 20), k
    assert reward > 9.0 and info["phase"] == 2


def test_isosurface_navigation_succeeds_after_hold_time_on_the_surface_without_a_break():
    # On the surface for 2 s, off it, then back: success on the step that completes 5 s of
    # consecutive steps on it, the first 2 s not counted.
    env = gym.make("an_envs/IsosurfaceNavigation-v0", s_threshold=5.3, hold_time=5.0, **QUIET)
    env.reset(seed=0)
    run, runs = 0, []
    for k, x in enumerate([1.0] * 140 + [-1.0] * 60 + [1.0] * 300):
        _, _, term, _, info = env.step(np.array([x, 0.0, 0.0], np.float32))
        run = run + 1 if info["on_surface"] else 0
        if run == 1:
            runs.append(k)
        assert term == info["is_success"] == (run == 50), k
        if term:
            break
    assert term and len(runs) == 2 and runs[1] - runs[0] > 50  # it left the surface between


def test_the_moving_source_crosses_the_workspaces_x_face_when_its_docs_say():
    # docs/paper-notes.md ("seek_moving") and the env's Starting State: at 620 s on the paper's
    # field, 541-697 s on the held-out ones, inside the 800 s episode; after it a cluster that
    # follows the source ends out of bounds.
    from policies.heldout import heldout_episodes

    t = np.arange(0.0, 800.0, 0.1)
    x_max = gym.make("an_envs/MovingSourceSeeking-v0").unwrapped.engine.task.workspace[0, 1]

    def crossing(field):
        x = field.axis(np.zeros_like(t), t)[:, 0]
        assert x.max() > x_max
        return t[np.argmax(x >= x_max)]  # on the face

    assert crossing(fields.paper_field("seek_moving")) == pytest.approx(620.0, abs=0.1)
    held = [crossing(ep.field) for ep in heldout_episodes("MovingSourceSeeking", 100)]
    assert (round(min(held)), round(max(held))) == (541, 697)


def test_moving_source_seeking_hold_restarts_when_the_cluster_leaves_the_radius():
    # "Time (s) to stay within it": flown out of the 40 m radius and back, the hold counts only
    # the steps inside since the cluster came back.
    env = gym.make("an_envs/MovingSourceSeeking-v0", source=(0.0, 0.0, 300.0), hold_time=30.0,
                   start=(0.0, 0.0, 300.0, 0.0), **QUIET)  # fmt: skip
    env.reset(seed=0)
    inside, left = 0, False
    for x in [1.0] * 200 + [-1.0] * 150:
        _, _, term, _, info = env.step(np.array([x, 0.0, 0.0], np.float32))
        inside = inside + 1 if info["distance_to_source"] < 40.0 else 0
        left |= inside == 0
        assert info["time_near_source"] == pytest.approx(0.1 * inside) and not term
    assert left and inside > 20  # out, and back in for a while


def test_max_time_truncates_on_the_step_that_reaches_it():
    env = gym.make("an_envs/SourceSeeking-v0", max_time=1.0, **QUIET)
    env.reset(seed=0)
    for k in range(1, 11):
        _, _, term, trunc, info = env.step(np.zeros(3, np.float32))
        assert not term and trunc == (k == 10), k
    assert info["sim_time"] == pytest.approx(1.0)
    # 0.3 / 0.1 is 2.9999999999999996 in floats: the step that reaches 0.3 s is the third.
    env = gym.make("an_envs/SourceSeeking-v0", max_time=0.3, **QUIET)
    env.reset(seed=0)
    ends = [env.step(np.zeros(3, np.float32))[3] for _ in range(3)]
    assert ends == [False, False, True]
    # A success on that step is truncated too, as TimeLimit has it.
    env = gym.make("an_envs/SourceSeeking-v0", max_time=0.1, start=(0.0, 0.0, 10.0, 0.0), **QUIET)
    env.reset(seed=0)
    _, _, term, trunc, info = env.step(np.zeros(3, np.float32))
    assert term and trunc and info["is_success"]


def test_isosurface_navigation_rewards_its_documented_terms():
    # "Decrease of the true surface error |s_des - mean reading| over s_des, +0.05 per step on
    # the surface": from the true readings the info reports.
    env = gym.make("an_envs/IsosurfaceNavigation-v0", s_threshold=5.3, **QUIET)
    env.reset(seed=0)
    s_des = env.unwrapped.engine.task.s_des
    e_prev = abs(s_des - env.unwrapped.engine.truth.readings[0].mean())
    on_seen = set()
    for _ in range(200):  # toward the surface, which the cluster reaches within 10 s
        _, reward, _, _, info = env.step(np.array([1.0, 0.0, 0.0], np.float32))
        e = abs(s_des - info["true_readings"].mean())
        on = e < 5.3
        on_seen.add(on)
        assert info["surface_error"] == pytest.approx(e, abs=1e-12)
        assert info["on_surface"] == on
        assert reward == pytest.approx((e_prev - e) / s_des + 0.05 * on, abs=1e-12)
        e_prev = e
    assert on_seen == {False, True}  # both terms were checked


def test_isosurface_mapping_rewards_its_documented_surface_error_term():
    # "-0.01 x surface error over s_des per step (that ratio capped at 10)": near the plume's
    # core the mean reading is about three times s_des, so the ratio passes 1; no slice or
    # surface event comes on these steps, so the term is the whole reward.
    env = gym.make("an_envs/IsosurfaceMapping-v0", start=(0.0, 0.0, 100.0, 0.0), **QUIET)
    env.reset(seed=0)
    s_des = env.unwrapped.engine.task.s_des
    ratios = []
    for _ in range(30):
        _, reward, _, _, info = env.step(np.zeros(3, np.float32))
        err = abs(s_des - info["true_readings"].mean())
        assert info["surface_error"] == pytest.approx(err, abs=1e-12)
        assert reward == pytest.approx(-0.01 * min(err / s_des, 10.0), abs=1e-15)
        ratios.append(err / s_des)
    assert min(ratios) > 1.5 and info["slices_completed"] == 0


@pytest.mark.parametrize("task, start, action", [
    ("IsosurfaceNavigation", None, (1.0, 0.0, 0.0)),  # to the surface and onto it
    ("IsosurfaceMapping", (0.0, 0.0, 100.0, 0.0), (0.0, 0.0, 0.0)),  # near the core
])  # fmt: skip
def test_an_isosurface_of_negative_value_is_rewarded_as_its_mirror(task, start, action):
    # The surface error over s_des: on the field negated, with s_des negated, the same flight
    # was rewarded with the opposite sign, so a cluster was paid to leave the surface. It is
    # over |s_des| now, the same reward bit for bit.
    rewards = {}
    for sign in (1.0, -1.0):
        s_des = sign * gym.make(f"an_envs/{task}-v0").unwrapped.engine.task.s_des
        kwargs = {} if start is None else {"start": start}
        env = gym.make(f"an_envs/{task}-v0", field=fields.paper_field("iso_symmetric") * sign,
                       s_des=s_des, **kwargs, **QUIET)  # fmt: skip
        env.reset(seed=0)
        rewards[sign] = [env.step(np.array(action, np.float32))[1] for _ in range(150)]
    assert rewards[1.0] == rewards[-1.0]
    assert max(rewards[1.0]) > 0.0 if task == "IsosurfaceNavigation" else min(rewards[1.0]) < 0.0


@pytest.mark.parametrize("task", ["MovingSourceSeeking", "IsosurfaceNavigation"])
def test_a_hold_time_of_zero_succeeds_on_arrival_and_not_before(task):
    # With hold_time 0 the hold of a cluster nowhere near (0 s) was enough: every episode was a
    # success on its first step, from anywhere.
    env = gym.make(f"an_envs/{task}-v0", hold_time=0.0, **QUIET)
    env.reset(seed=0)
    _, reward, term, _, info = env.step(np.zeros(3, np.float32))
    far = info["distance_to_source"] > 40.0 if task == "MovingSourceSeeking" else (
        not info["on_surface"])  # fmt: skip
    assert far and not term and not info["is_success"] and reward < 9.0
    if task == "MovingSourceSeeking":  # started on the source: a success on the first step
        env = gym.make(f"an_envs/{task}-v0", hold_time=0.0, source=(0.0, 0.0, 300.0),
                       start=(0.0, 0.0, 300.0, 0.0), **QUIET)  # fmt: skip
        env.reset(seed=0)
        _, reward, term, _, info = env.step(np.zeros(3, np.float32))
        assert term and info["is_success"] and reward > 9.0


def test_isosurface_mapping_rewards_reaching_the_surface_once():
    # "+0.2 on reaching the surface": on the step its phase leaves 0, and on no other.
    env = gym.make("an_envs/IsosurfaceMapping-v0", start=(-200.0, 0.0, 640.0, 0.0), **QUIET)
    env.reset(seed=0)
    s_des, reached = env.unwrapped.engine.task.s_des, []
    for k in range(300):
        _, reward, _, _, info = env.step(np.array([1.0, 0.0, 0.0], np.float32))
        bonus = reward + 0.01 * min(info["surface_error"] / s_des, 10.0)
        assert bonus == pytest.approx(0.2 if info["phase"] and not reached else 0.0, abs=1e-12)
        if info["phase"]:
            reached.append(k)
    assert reached and info["slices_completed"] == 0


def test_plume_following_rewards_its_documented_terms():
    # Before acquisition, the decrease of robot 1's distance to the axis over speed * dt; +2 on
    # the step that acquires; after it, the outward progress over speed * dt while robot 1
    # straddles the plume and -0.1 while it does not (flown off sideways here), all from the
    # terms the info reports.
    import baselines

    env = gym.make("an_envs/PlumeFollowing-v0", **QUIET)
    obs, _ = env.reset(seed=0)
    policy = baselines.for_env(env)
    task = env.unwrapped.engine.task
    step = task.speed * env.unwrapped.engine.dt
    obs, _, _, _, info = env.step(policy.predict(obs)[0])
    r_prev, progress_prev, kinds = info["distance_to_axis"], 0.0, set()
    for k in range(1500):
        acquired_before = bool(info["acquired"])
        action = (
            np.array([1, 0, 0, 0, 0], np.float32) if acquired_before else policy.predict(obs)[0]
        )
        obs, reward, term, _, info = env.step(action)
        r, progress = info["distance_to_axis"], info["outward_progress"]
        straddling = r < task.centre_tolerance and info["prominence"] > 0
        if not info["acquired"]:
            kinds.add("seeking")
            assert reward == pytest.approx((r_prev - r) / step, abs=1e-9)
        elif not acquired_before:
            kinds.add("acquiring")
            assert straddling and reward == pytest.approx((progress - progress_prev) / step + 2.0)
        elif straddling:
            kinds.add("following")
            assert reward == pytest.approx((progress - progress_prev) / step, abs=1e-9)
        else:
            kinds.add("off the plume")
            assert reward == -0.1 and progress == progress_prev
        assert not term, k
        if "off the plume" in kinds and k > 600:
            break
        r_prev, progress_prev = r, progress
    assert kinds == {"seeking", "acquiring", "following", "off the plume"}


def test_plume_following_counts_progress_only_while_robot_1_straddles_the_plume():
    # Straddling is robot 1 on the axis *and* above every ring robot (prominence > 0, eq 27):
    # centred on plume 1's axis at z = 60 m the ring reads more than robot 1, and a step of 1 m
    # outward there counts nothing and earns -0.1; at z = 150 m it counts 1 m and earns 1 m over
    # speed * dt.
    from an_envs.missions import plume_prominence

    env = gym.make("an_envs/PlumeFollowing-v0", **QUIET)
    engine = env.unwrapped.engine
    task, field = engine.task, engine.field
    for z, straddles in ((60.0, False), (150.0, True)):
        x, y = field.axis(np.array([z]), np.zeros(1))[0]
        env.reset(seed=0, options={"start": (x, y, z, 0.0)})
        prev = engine.truth
        r, tangent, _ = task.axis_offset(prev.point, prev.t)
        assert r[0] < task.centre_tolerance
        assert (plume_prominence(prev.readings)[0] > 0) == straddles
        task.acquired[:] = True
        moved = dataclasses.replace(prev, point=prev.point + tangent, t=prev.t + engine.dt)
        reward, info, _, _ = task.evaluate(moved, prev, engine.dt)
        if straddles:
            assert info["outward_progress"][0] == pytest.approx(1.0)
            assert reward[0] == pytest.approx(1.0 / (task.speed * engine.dt))
        else:
            assert info["outward_progress"][0] == 0.0 and reward[0] == -0.1


def test_mapping_judges_slices_with_twice_the_missions_tolerances():
    # What help(env) says the judge credits: the mission's other thresholds as given.
    env = gym.make("an_envs/IsosurfaceMapping-v0", delta_threshold=40.0, rho_threshold=0.2)
    assert ("with twice the mission's ``delta_threshold`` and ``rho_threshold``"
            in " ".join(type(env.unwrapped).__doc__.split()))  # fmt: skip
    task = env.unwrapped.engine.task
    judged, given = task.tracker.params, task.params
    assert (judged.delta_threshold, judged.rho_threshold) == (80.0, 0.4)
    assert dataclasses.replace(judged, delta_threshold=40.0, rho_threshold=0.2) == given


def test_moving_source_distance_is_to_where_the_source_is_now():
    # The moving source's distance, reward and success are against the source at the step's
    # time, D1's axis at z = 0 then, not where it started.
    env = gym.make("an_envs/MovingSourceSeeking-v0", **QUIET)
    env.reset(seed=0)
    field = env.unwrapped.engine.field
    for _ in range(50):
        *_, info = env.step(np.zeros(3, np.float32))
    now = field.axis(np.zeros(1), np.array([info["sim_time"]]))[0]
    assert np.linalg.norm(now - field.axis(np.zeros(1), np.zeros(1))[0]) > 10.0
    point = info["true_cluster"][:3]
    expected = np.linalg.norm(point - np.array([*now, 0.0]))
    assert info["distance_to_source"] == pytest.approx(expected, rel=1e-12)


def test_leaving_the_workspace_terminates_with_penalty():
    env = gym.make("an_envs/SourceSeeking-v0", start=(399.0, 0.0, 300.0, 0.0), **QUIET)
    env.reset(seed=0)
    for _ in range(100):
        _, reward, term, trunc, info = env.step(np.array([1.0, 0.0, 0.0], np.float32))
        if term:
            break
    assert term and info["out_of_bounds"] and not info["is_success"] and reward < -5.0


WORKSPACE = r"\[\[-400.0, 400.0\], \[-400.0, 400.0\], \[-100.0, 700.0\]\] m"


def test_a_start_outside_the_workspace_is_refused_by_name_and_changes_nothing():
    # It was taken, and its episode ended out of bounds on its first step, with the penalty.
    outside = r" lies outside the workspace " + WORKSPACE
    with pytest.raises(ValueError, match=r"^start: the cluster point \[0.0, 0.0, 10000000.0\] m"
                       + outside):  # fmt: skip
        gym.make("an_envs/SourceSeeking-v0", start=(0.0, 0.0, 1e7))
    env = gym.make("an_envs/SourceSeeking-v0")
    env.reset(seed=0)
    env.step(np.zeros(3, np.float32))
    twin = copy.deepcopy(env)
    with pytest.raises(ValueError, match=r"^start: the cluster point \[401.0, 0.0, 300.0\] m"):
        env.reset(seed=5, options={"start": (401.0, 0.0, 300.0, 0.0)})
    a = np.full(3, 0.5, np.float32)
    np.testing.assert_array_equal(env.step(a)[0], twin.step(a)[0])
    np.testing.assert_array_equal(env.reset()[0], twin.reset()[0])  # the same stream after it
    env.reset(options={"start": (400.0, -400.0, 700.0)})  # the faces are inside, as judged
    assert env.unwrapped.engine.truth.inside.all()
    vec = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=3,
                       vectorization_mode="vector_entry_point")  # fmt: skip
    with pytest.raises(ValueError, match=r"^start\[2\]: the cluster point \[0.0, 0.0, -100.5\] m"
                       + outside):  # fmt: skip
        vec.reset(seed=0, options={"start": [[0.0, 0.0, 100.0], [0.0, 0.0, 200.0],
                                             [0.0, 0.0, -100.5]]})  # fmt: skip
    from an_envs.multiagent import source_seeking_v0

    with pytest.raises(ValueError, match=r"^start: the cluster point \[0.0, 500.0, 100.0\] m"):
        source_seeking_v0.parallel_env(start=(0.0, 500.0, 100.0))


def test_random_starts_come_from_the_part_of_the_start_box_inside_the_workspace():
    # A workspace that cut SourceSeeking's start box (x, y in [-300, 300], z in [150, 450] m)
    # had starts drawn outside it, each such episode over on its first step; one that missed
    # the box made every episode so.
    ws = ((0.0, 350.0), (-400.0, 0.0), (-100.0, 200.0))  # the source, (0, 0, 0), on its faces
    env = gym.make("an_envs/SourceSeeking-v0", workspace=ws, **QUIET)
    points = []
    for seed in range(200):
        env.reset(seed=seed)
        points.append(env.unwrapped.engine.truth.point[0])
    points = np.array(points)
    lo, hi = np.array([0.0, -300.0, 150.0]), np.array([300.0, 0.0, 200.0])
    assert (points >= lo - 1e-9).all() and (points <= hi + 1e-9).all()
    assert (points.min(axis=0) < lo + 0.05 * (hi - lo)).all()
    assert (points.max(axis=0) > hi - 0.05 * (hi - lo)).all()
    missing = ((-400.0, 400.0), (-400.0, 400.0), (-100.0, 100.0))
    with pytest.raises(ValueError, match=(
        r"^workspace \[\[-400.0, 400.0\], \[-400.0, 400.0\], \[-100.0, 100.0\]\] m does not "
        r"meet SourceSeeking's start box \[\[-300.0, 300.0\], \[-300.0, 300.0\], "
        r"\[150.0, 450.0\]\] m, so no random start lies inside it: give a start")):  # fmt: skip
        gym.make("an_envs/SourceSeeking-v0", workspace=missing)
    env = gym.make("an_envs/SourceSeeking-v0", workspace=missing, start=(0.0, 200.0, 50.0),
                   **QUIET)  # fmt: skip
    env.reset(seed=0)
    assert not env.step(np.zeros(3, np.float32))[2]


def test_a_static_source_out_of_the_workspaces_reach_is_named_when_the_env_is_built():
    # A workspace whose floor is 100 m above the source (at z = 0), or a source 30 m above its
    # roof, had every episode run to its time limit: no point inside was within 25 m of it.
    with pytest.raises(ValueError, match=(
        r"^SourceSeeking's source \[0.0, 0.0, 0.0\] m lies 100 m outside the workspace "
        r"\[\[-400.0, 400.0\], \[-400.0, 400.0\], \[100.0, 700.0\]\] m, beyond arrival_radius "
        r"25 m: no episode could succeed")):  # fmt: skip
        gym.make("an_envs/SourceSeeking-v0", workspace=((-400, 400), (-400, 400), (100, 700)))
    with pytest.raises(ValueError, match=r"^MovingSourceSeeking's source \[0.0, 0.0, 740.0\] m "
                       r"lies 40 m outside the workspace"):  # fmt: skip
        gym.make("an_envs/MovingSourceSeeking-v0", source=(0.0, 0.0, 740.0))
    from an_envs.multiagent import source_seeking_v0

    with pytest.raises(ValueError, match="beyond arrival_radius 25 m"):
        source_seeking_v0.parallel_env(source=(0.0, 0.0, 730.0))
    # Within reach, outside: a floor 20 m above the source, and a moving source, are flown.
    env = gym.make("an_envs/SourceSeeking-v0", workspace=((-400, 400), (-400, 400), (20, 700)))
    env.reset(seed=0)
    gym.make("an_envs/MovingSourceSeeking-v0", workspace=((-400, 400), (-400, 400), (100, 700)))


def test_an_s_des_the_field_never_comes_near_is_named_when_the_env_is_built():
    # iso_symmetric's values lie in [0, 30]: s_des = 40 (or -3) was flown, every episode to its
    # time limit, never on the surface.
    with pytest.raises(ValueError, match=(
        r"^IsosurfaceNavigation's s_des 40 is more than its s_threshold 0.5 from every value the "
        r"field takes, which lie in \[0, 30\] \(its D1 plumes' amplitudes p1\): no episode "
        r"could succeed")):  # fmt: skip
        gym.make("an_envs/IsosurfaceNavigation-v0", s_des=40.0)
    with pytest.raises(ValueError, match="s_des -3 is more than its s_threshold 0.5"):
        gym.make("an_envs/IsosurfaceNavigation-v0", s_des=-3.0)
    with pytest.raises(ValueError, match="IsosurfaceMapping's s_des 40 is more than its "
                       "s_threshold 0.25"):  # fmt: skip
        gym.make("an_envs/IsosurfaceMapping-v0", s_des=40.0)
    from an_envs.multiagent import isosurface_navigation_v0

    with pytest.raises(ValueError, match="no episode could succeed"):
        isosurface_navigation_v0.parallel_env(s_des=40.0)
    # Within the threshold of the range is flown: near 0 far from the plume, near 30 on its axis.
    gym.make("an_envs/IsosurfaceNavigation-v0", s_des=-0.4)
    gym.make("an_envs/IsosurfaceNavigation-v0", s_des=29.6)
    # A field with no known bounds is not checked.
    gym.make("an_envs/IsosurfaceNavigation-v0", field=lambda p, t: p[..., 2], s_des=1e4)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_default_workspace_holds_its_tasks_start_box(env_id):
    # So the random starts are drawn from the start box itself, as before the workspace cut it.
    task = gym.make(env_id).unwrapped.engine.task
    np.testing.assert_array_equal(task.start_region(), task.start_box())


def test_one_cluster_is_inside_the_workspace_as_a_batch_row_is():
    # A single env tests its point on floats, a batch with ufuncs: the same answer on and just
    # beyond every face, and a NaN point is outside.
    from an_envs.envs.tasks import SourceSeeking

    task = SourceSeeking()
    lo, hi = task.workspace[:, 0], task.workspace[:, 1]
    points = [task.centre.copy()]
    for axis in range(3):
        for bound, step in ((lo, -1.0), (hi, 1.0)):
            for offset in (0.0, abs(np.spacing(bound[axis])) * step):
                p = task.centre.copy()
                p[axis] = bound[axis] + offset
                points.append(p)
    points.append(np.full(3, np.nan))
    points = np.array(points)
    batch = task.inside(points)
    alone = np.array([task.inside(p[None])[0] for p in points])
    np.testing.assert_array_equal(alone, batch)
    assert batch.tolist() == [True] + [True, False] * 6 + [False]


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_coplanar_cluster_goes_without_a_gradient_alone(backend):
    # One cluster whose measured robots were (nearly) coplanar made the batch's eq 9 fit
    # raise, and every cluster of the batch then observed a zero gradient for that sample.
    kin = an_envs.Tetrahedron()
    starts = [kin.nominal(position=(50.0, 0.0, 100.0)),
              kin.nominal(position=(0.0, 0.0, 100.0), shape={"LB4": 1e-4}),  # 0.1 mm high
              kin.nominal(position=(-50.0, 20.0, 150.0))]  # fmt: skip
    quiet = {"wind": "off", "noise": "off", "obs_mode": "dict", "backend": backend}
    vec = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=3,
                       vectorization_mode="vector_entry_point", **quiet)  # fmt: skip
    obs = vec.reset(seed=0, options={"start": np.stack(starts)})[0]
    np.testing.assert_array_equal(obs["gradient"][1], 0.0)
    for i in (0, 2):
        alone = gym.make("an_envs/SourceSeeking-v0", **quiet)
        flown_alone = alone.reset(seed=0, options={"start": starts[i]})[0]
        assert np.abs(flown_alone["gradient"]).max() > 0.0
        np.testing.assert_array_equal(obs["gradient"][i], flown_alone["gradient"])


@pytest.mark.parametrize("name", ["SourceSeeking", "MovingSourceSeeking"])
def test_one_cluster_is_judged_with_the_bits_of_its_row_in_a_batch(name):
    # A single env judges its distance to the source on floats, a batch on arrays: the same
    # reward, success, phase, info and hold time alone as in a batch, at and about the arrival
    # radius, step after step.
    from an_envs.envs.tasks import TASKS, Truth
    from an_envs.fields import paper_field

    rng = np.random.default_rng(11)
    B, dt = 16, 0.1
    field = paper_field("seek_static" if name == "SourceSeeking" else "seek_moving")
    kwargs = {} if name == "SourceSeeking" else {"hold_time": 0.3}  # three steps within
    batch, alone = TASKS[name](**kwargs), [TASKS[name](**kwargs) for _ in range(B)]
    batch.bind(field, B)
    for task in alone:
        task.bind(field, 1)
    rim = batch.arrival_radius
    radii = np.array([0.0, rim, np.nextafter(rim, 0.0), np.nextafter(rim, 99.0), 2.0 * rim])

    def truths(k):
        t = np.full(B, k * dt)
        radius = np.where(rng.random(B) < 0.7, rng.choice(radii, B), rng.uniform(0.0, 80.0, B))
        way = rng.normal(size=(B, 3))
        point = batch.source(t) + radius[:, None] * way / np.linalg.norm(way, axis=-1)[:, None]
        return Truth(t=t, cluster=np.zeros((B, 16)), point=point, readings=np.zeros((B, 4)),
                     gradient=np.zeros((B, 3)), inside=np.ones(B, bool))  # fmt: skip

    seen = assert_judged_alone_as_in_batch(batch, alone, truths, 60, dt, state=("hold",))
    assert seen == ({0, 1} if name == "SourceSeeking" else {0, 1, 2})


@pytest.mark.parametrize("bad, match", [(np.nan, "index"), (np.inf, "index")])
def test_non_finite_action_is_rejected_and_env_unchanged(bad, match):
    env = gym.make("an_envs/SourceSeeking-v0")
    env.reset(seed=0)
    env.step(np.zeros(3, np.float32))
    twin = copy.deepcopy(env)
    action = np.array([0.2, bad, 0.0], np.float32)
    with pytest.raises(ValueError, match=r"non-finite entry .* at index 1$"):
        env.step(action)
    a = np.full(3, 0.5, np.float32)
    np.testing.assert_array_equal(env.step(a)[0], twin.step(a)[0])


#: Values NumPy's float conversion takes but that are no real numbers: complex numbers (the
#: imaginary part dropped with a warning), strings of digits (parsed), datetimes and timedeltas
#: (counts of their unit).
NOT_REAL = {
    "complex": np.array([0.5j, 0.0, 0.0]),
    "complex, zero imaginary part": np.array([0.5 + 0j, 0.0, 0.0]),
    "digits": ["0.5", "0", "0"],
    "digits array": np.array(["0.5", "0", "0"]),
    "bytes": [b"0.5", b"0", b"0"],
    "timedelta": np.array([1, 0, 0], "timedelta64[s]"),
    "datetime": np.array(["2026-12-24"] * 3, "datetime64[D]"),
}


@pytest.mark.parametrize("label", list(NOT_REAL))
def test_an_action_or_start_that_is_not_real_numbers_is_refused_not_converted(label):
    bad = NOT_REAL[label]
    env = gym.make("an_envs/SourceSeeking-v0")
    env.reset(seed=0)
    twin = copy.deepcopy(env)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # refused, not converted with a ComplexWarning
        with pytest.raises(ValueError, match="action must be numbers"):
            env.step(bad)
        with pytest.raises(ValueError, match="start must be numbers"):
            env.reset(options={"start": bad})
        vec = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2,
                           vectorization_mode="vector_entry_point")  # fmt: skip
        vec.reset(seed=0)
        with pytest.raises(ValueError, match="action must be numbers"):
            vec.step([bad, bad])
    a = np.full(3, 0.5, np.float32)
    np.testing.assert_array_equal(env.step(a)[0], twin.step(a)[0])  # nothing changed


def test_an_integer_past_floats_range_is_a_value_error_not_an_overflow():
    env = gym.make("an_envs/SourceSeeking-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be numbers"):
        env.step([10**400, 0, 0])
    with pytest.raises(ValueError, match="start must be numbers"):
        env.reset(options={"start": [10**400, 0, 0]})
    with pytest.raises(ValueError, match="speed must be"):
        gym.make("an_envs/SourceSeeking-v0", speed=10**400)


def test_real_numbers_held_as_objects_or_booleans_are_actions():
    # What gymnasium's Box.contains takes: NumPy casts booleans and objects holding numbers to
    # float32 (the objects unsafely, but each is a real number).
    env, twin = gym.make("an_envs/SourceSeeking-v0"), gym.make("an_envs/SourceSeeking-v0")
    env.reset(seed=0)
    twin.reset(seed=0)
    for action, same in ((np.array([0.5, 0, 1], object), [0.5, 0.0, 1.0]),
                         (np.array([True, False, True]), [1.0, 0.0, 1.0])):  # fmt: skip
        np.testing.assert_array_equal(env.step(action)[0], twin.step(np.array(same))[0])


def test_rejected_reset_start_changes_nothing_not_even_the_field():
    from policies.heldout import FieldSampler

    env = gym.make("an_envs/SourceSeeking-v0", field_sampler=FieldSampler("SourceSeeking"))
    env.reset(seed=0)
    env.step(np.zeros(3, np.float32))
    twin = copy.deepcopy(env)
    field = env.unwrapped.engine.field
    with pytest.raises(ValueError, match="start has a non-finite entry"):
        env.reset(options={"start": (0.0, 0.0, np.nan)})
    assert env.unwrapped.engine.field is field  # the sampler drew no new field
    a = np.full(3, 0.5, np.float32)
    np.testing.assert_array_equal(env.step(a)[0], twin.step(a)[0])
    np.testing.assert_array_equal(env.reset()[0], twin.reset()[0])  # the same stream after it


def test_out_of_range_action_is_clipped():
    kwargs = dict(QUIET, start=(-200.0, 0.0, 300.0, 0.0))
    big = gym.make("an_envs/SourceSeeking-v0", **kwargs)
    one = gym.make("an_envs/SourceSeeking-v0", **kwargs)
    big.reset(seed=0)
    one.reset(seed=0)
    np.testing.assert_array_equal(
        big.step(np.array([1e9, -5.0, 2.0], np.float32))[0][:-3],
        one.step(np.array([1.0, -1.0, 1.0], np.float32))[0][:-3],
    )


def test_wrong_action_shape_and_step_before_reset():
    env = gym.make("an_envs/SourceSeeking-v0")
    with pytest.raises(gym.error.ResetNeeded):
        env.unwrapped.step(np.zeros(3))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must have shape"):
        env.step(np.zeros(4, np.float32))
    # The right number of entries in the wrong shape is refused too, before anything moves.
    t = env.unwrapped.engine.sim.t.copy()
    for wrong in (np.zeros((1, 3), np.float32), np.zeros((3, 1), np.float32)):
        with pytest.raises(ValueError, match=r"action must have shape \(3,\), got \(\d, \d\)"):
            env.step(wrong)
    np.testing.assert_array_equal(env.unwrapped.engine.sim.t, t)
    with pytest.raises(ValueError, match="action must be numbers, got 'up'"):
        env.step("up")


def test_unknown_kwargs_are_named():
    with pytest.raises(TypeError, match="arival_radius"):
        gym.make("an_envs/SourceSeeking-v0", arival_radius=3.0)
    with pytest.raises(ValueError, match="unknown field name"):
        gym.make("an_envs/SourceSeeking-v0", field="nope")
    with pytest.raises(ValueError, match="action_mode"):
        gym.make("an_envs/SourceSeeking-v0", action_mode="joystick")


def test_a_task_engine_flies_a_task_given_as_an_instance_or_by_its_name():
    from an_envs.envs.engine import TaskEngine
    from an_envs.envs.tasks import SourceSeeking

    task = SourceSeeking(arrival_radius=7.0, speed=2.0)
    engine = TaskEngine(task, 2, **QUIET)
    assert engine.task is task
    by_name = TaskEngine("SourceSeeking", 2, arrival_radius=7.0, speed=2.0, **QUIET)
    a, b = (e.reset(np.random.default_rng(4)) for e in (engine, by_name))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(engine.step(np.ones((2, 3)))[0], by_name.step(np.ones((2, 3)))[0])
    # An instance carries its own arguments: one more is named, not dropped.
    with pytest.raises(TypeError, match=r"unknown argument\(s\) \['arrival_radius'\] for a Task"):
        TaskEngine(task, 1, arrival_radius=3.0)
    with pytest.raises(ValueError, match=r"unknown task 'Seeking'; known: \['SourceSeeking'"):
        TaskEngine("Seeking", 1)
    # Each way an engine steps refuses to before its first reset.
    fresh = TaskEngine(task, 1, **QUIET)
    for step in (lambda: fresh.step(np.zeros((1, 3))), lambda: fresh.step_one(np.zeros(3))):
        with pytest.raises(RuntimeError, match=r"step\(\) called before reset\(\)"):
            step()
    robots = TaskEngine("SourceSeeking", 1, action_mode="robot", **QUIET)
    with pytest.raises(RuntimeError, match=r"step\(\) called before reset\(\)"):
        robots.step_robots_one(np.zeros(16), residual=False)
    robots.reset(np.random.default_rng(0))
    with pytest.raises(RuntimeError, match="needs an engine of one cluster built with action_mode"):
        engine.step_robots_one(np.zeros(16), residual=False)


def test_a_sum_of_one_plume_is_that_plume_to_the_tasks_that_need_one():
    # A sum of fields with one term (what summing a list of one plume gives) has that plume's
    # source and axis, and is judged as the plume itself is.
    plume = fields.D1Plume(250.0, p4=25.0, x_p=40.0, y_p=-30.0)
    seek = gym.make("an_envs/SourceSeeking-v0", field=fields.SumField((plume,))).unwrapped
    seek.reset(seed=0)
    np.testing.assert_array_equal(seek.engine.task.source(np.zeros(1))[0], [40.0, -30.0, 0.0])
    plume_1 = fields.paper_field("plume_1")
    summed = gym.make("an_envs/PlumeFollowing-v0", field=fields.SumField((plume_1,)))
    assert summed.unwrapped.engine.task.plume is plume_1


@pytest.mark.parametrize("task, kwargs, match", [
    ("SourceSeeking", {"speed": "fast"}, "speed must be positive"),
    ("PlumeFollowing", {"rot_speed": 1e308}, "rot_speed must be at most 100"),  # overflowed
    ("SourceSeeking", {"dt": True}, "dt must be positive"),
    ("SourceSeeking", {"dt": 1e6}, "dt must be at most"),
    ("SourceSeeking", {"substeps": 1e12}, "substeps must be a positive integer at most"),
    ("SourceSeeking", {"substeps": float("nan")}, "substeps must be a positive integer"),
    ("SourceSeeking", {"max_time": -5.0}, "max_time must be positive"),
    ("SourceSeeking", {"max_time": float("inf")}, "max_time must be positive"),
    ("SourceSeeking", {"max_time": 1e300}, "max_time must be at most"),
    ("SourceSeeking", {"reading_scale": 0.0}, "reading_scale must be positive"),
    ("SourceSeeking", {"reading_scale": float("nan")}, "reading_scale must be positive"),
    ("SourceSeeking", {"start": "here"}, "start must be numbers"),
    ("SourceSeeking", {"start": (0.0, 0.0)}, r"start must be \(x, y, z\)"),
    ("SourceSeeking", {"start": (0.0, 0.0, float("nan"))}, "start has a non-finite entry nan"),
    ("SourceSeeking", {"start": [0.0] * 16}, "start: .*L12 must be positive"),
    ("SourceSeeking", {"shape": 3.0}, "shape must be a dict"),
    ("SourceSeeking", {"shape": {"L12": "long"}}, r"shape\['L12'\] must be a real number"),
    ("SourceSeeking", {"controller": 3}, "controller must be a ControllerConfig"),
    ("SourceSeeking", {"controller": {"position_gains": "ab"}},
     "controller: ControllerConfig.position_gains must be a sequence"),
    ("SourceSeeking", {"vehicle": 0.0}, "vehicle must be a VehicleParams"),
    ("SourceSeeking", {"wind": 0.0}, "wind must be a WindConfig"),
    ("SourceSeeking", {"wind": {"w20": "x"}}, "wind: WindConfig.w20"),
    ("SourceSeeking", {"noise": float("nan")}, "noise must be a SensorConfig"),
    ("SourceSeeking", {"backend": 0}, "backend must be one of"),
    ("SourceSeeking", {"workspace": "everywhere"}, "workspace must be"),
    # Taken, and a start near 1e299 m gave "a degenerate formation" for float64's lost digits.
    ("SourceSeeking", {"workspace": ((-1e300, 1e3), (-1e3, 1e3), (0, 1e3))},
     r"workspace's bounds must lie within \+-1e\+12 m"),
    # Each flew, and overflowed the first step into NaN (mean) or eq 9's fit (the sigmas).
    ("SourceSeeking", {"wind": {"mean": (1e300, 0.0, 0.0)}}, "WindConfig.mean must be at most"),
    ("SourceSeeking", {"noise": {"gps_sigma": 1e100}}, "SensorConfig.gps_sigma must be at most"),
    ("PlumeFollowing", {"noise": {"scalar_sigma": 1e300}},
     "SensorConfig.scalar_sigma must be at most"),
    ("SourceSeeking", {"source": "there"}, "source must be a finite"),
    ("SourceSeeking", {"arrival_radius": "near"}, "arrival_radius must be positive"),
    ("IsosurfaceNavigation", {"s_des": 0.0}, "s_des must be non-zero"),
    ("IsosurfaceNavigation", {"s_des": float("nan")}, "s_des must be finite"),
    # The rewards measure the surface error in units of |s_des|: 30 in units of 5e-324 was inf.
    ("IsosurfaceNavigation", {"s_des": 5e-324}, "s_des must be at least 1e-100 in magnitude"),
    ("IsosurfaceMapping", {"s_des": -1e-101}, "s_des must be at least 1e-100 in magnitude"),
    # Each raised from deep inside: a ZeroDivisionError in the reward (speed * dt underflowed
    # to 0), an OverflowError in the sensor clock (1 / (rate_hz dt) is inf).
    ("SourceSeeking", {"speed": 5e-324}, "speed must be at least 1e-06 m/s"),
    ("PlumeFollowing", {"dt": 5e-324}, "dt=5e-324"),
    ("IsosurfaceNavigation", {"d_orbit": True}, "d_orbit must be"),
    ("IsosurfaceNavigation", {"n_hat": "up"}, "n_hat must be a non-zero 3-vector"),
    ("IsosurfaceMapping", {"delta_n": [1.0, 2.0]}, "delta_n must be a real number"),
    ("IsosurfaceMapping", {"s_des": float("inf")}, "s_des must be finite"),
    ("PlumeFollowing", {"s_prom": "high"}, "s_prom must be positive"),
    ("PlumeFollowing", {"progress": "arc"}, r"progress must be one of \['tangent', 'potential'\]"),
    # A field the task cannot judge: the hint names what the task would take instead.
    ("SourceSeeking", {"field": lambda pos, t: pos[..., 2]}, r"or pass source=\(x, y, z\)"),
    ("PlumeFollowing", {"field": "iso_overlapping"}, "or an_envs.fields.LinePlume"),
    # A sampler that is no callable (its message had also asked a single env for one cluster).
    ("SourceSeeking", {"field_sampler": 3},
     "^field_sampler must be a callable rng -> field, got 3$"),
    # Accepted, and every step's observation divided by it with NumPy's overflow warning.
    ("PlumeFollowing", {"reading_scale": 5e-324},
     "^reading_scale must be at least 1e-100, got 5e-324$"),
])  # fmt: skip
def test_bad_constructor_arguments_raise_value_error_naming_them(task, kwargs, match):
    # Each of these once crashed deep inside (AttributeError, OverflowError, ZeroDivisionError,
    # a hang), was silently accepted, or gave NaN observations.
    with pytest.raises(ValueError, match=match):
        gym.make(f"an_envs/{task}-v0", **kwargs)


def test_every_spelling_of_the_wind_and_the_noise_flies_its_config():
    # A config comes as an instance, a dict of its fields, a keyword, True/None (the paper's)
    # or False (none at all); each spelling is the same config, an instance itself.
    from an_envs.sensors import SensorConfig
    from an_envs.wind import WindConfig

    def sim(**kwargs):
        return gym.make("an_envs/SourceSeeking-v0", **kwargs).unwrapped.engine.sim

    dryden = WindConfig(model="dryden", w20=3.0)
    assert sim(wind=dryden).wind_config is dryden
    assert sim(wind={"model": "dryden", "w20": 3.0}).wind_config == dryden
    assert sim(wind="dryden").wind_config == WindConfig(model="dryden")
    for paper in (True, None, "von_karman", {}):
        assert sim(wind=paper).wind_config == WindConfig()
    for off in (False, "off"):
        assert sim(wind=off).wind_config == WindConfig.off()
    # The sims' own scalar sigma is the field's default resolved (sensor_config_for).
    paper_sensors = sim().sensor_config
    assert paper_sensors.gps_sigma == 1.8 and paper_sensors.scalar_sigma > 0.0
    for paper in (True, None, "paper", {}):
        assert sim(noise=paper).sensor_config == paper_sensors
    for off in (False, "off"):
        assert sim(noise=off).sensor_config == SensorConfig.noiseless()
    mine = SensorConfig(gps_sigma=0.5, scalar_sigma=0.25)
    assert sim(noise=mine).sensor_config is mine
    # A keyword neither knows is named with the ones it does.
    for arg, known in (("wind", "['von_karman', 'dryden', 'off']"), ("noise", "['paper', 'off']")):
        with pytest.raises(ValueError, match=rf"^{arg}: unknown \w+ keyword 'gusty'; known: "
                                             rf"{re.escape(known)}$"):  # fmt: skip
            sim(**{arg: "gusty"})


def _numeric_arguments():
    from an_envs.envs.tasks import TASKS

    engine = {"dt": 0.1, "substeps": 2, "max_time": 60.0, "reading_scale": 100.0}
    for name, cls in TASKS.items():
        params = inspect.signature(cls.__init__).parameters.values()
        numeric = [p.name for p in params if type(p.default) in (int, float)]
        for arg in [*numeric, *engine]:
            yield name, arg


@pytest.mark.parametrize("task, arg", list(_numeric_arguments()))
def test_every_numeric_argument_rejects_nan_strings_lists_bools_and_complex_by_name(task, arg):
    not_floats = (np.complex128(3.0), np.timedelta64(3, "s"), 10**400)
    for bad in (float("nan"), "3", [1.0, 2.0], True, *not_floats):
        with pytest.raises(ValueError, match=rf"\b{arg}\b"):
            gym.make(f"an_envs/{task}-v0", **{arg: bad})


@pytest.mark.parametrize("num_envs", [0, 2.5, "2", True, None])
def test_bad_num_envs_is_rejected(num_envs):
    with pytest.raises(ValueError, match="num_envs must be a positive integer"):
        gym.make_vec("an_envs/SourceSeeking-v0", num_envs=num_envs,
                     vectorization_mode="vector_entry_point")  # fmt: skip


def test_flat_observation_is_its_documented_layout_of_the_latest_sample():
    # The Observation Space table of the tetrahedron, slot by slot, computed here from the
    # sensors' latest sample (GPS, compass, readings) with the core's own maps.
    from an_envs.gradient import estimate_gradient

    env = gym.make("an_envs/SourceSeeking-v0")
    env.reset(seed=4)
    eng = env.unwrapped.engine
    kin, task = eng.kin, eng.task
    for k in range(25):  # two samples after the reset's, and the steps between them
        action = np.array([0.5, -0.3, 0.2], np.float32) * (1 if k % 2 else -1)
        obs, _, _, _, _ = env.step(action)
        meas = eng.sim.measurement
        C = kin.forward_of_drones(meas.pos, meas.yaw)[0]
        point, L, S = C[:3], max(eng.nominal[kin.length_index]), eng.reading_scale
        shape = kin.difference(C[None], eng.targets)[0, 6:12]
        scale = np.where(kin.angle_mask[6:12], np.pi, eng.nominal[6:12])
        gradient = estimate_gradient(meas.pos, meas.reading)[0] * L / S
        want = np.concatenate([
            (point - task.centre) / task.half_size, C[3:6] / np.pi,
            ((meas.pos[0] - point) / L).ravel(), meas.reading[0] / S, gradient, shape / scale,
            [task.s_des / S, *task.n_hat], action,
        ])  # fmt: skip
        np.testing.assert_allclose(obs, want.astype(np.float32), rtol=1e-6, atol=1e-6)
    assert np.abs(obs[3:6]).max() > 0.01 and np.abs(obs[25:31]).max() > 1e-4  # not all zero


@pytest.mark.parametrize("name", fields.PAPER_FIELD_NAMES)
def test_readings_are_observed_over_the_named_fields_amplitude(name):
    # help(env): a paper field's reading_scale is its plumes' amplitudes p1 at t = 0, summed,
    # whichever task flies it; another field takes the task's own.
    from an_envs.envs.spaces import ObservationLayout
    from an_envs.fields import Profile, SumField, paper_field

    field = paper_field(name)
    plumes = field.terms if isinstance(field, SumField) else (field,)
    amplitude = sum(float(Profile.of(plume.p1)(0.0)) for plume in plumes)
    env = gym.make("an_envs/SourceSeeking-v0", field=name, source=(0.0, 0.0, 0.0), **QUIET)
    obs, _ = env.reset(seed=1)
    eng = env.unwrapped.engine
    assert eng.reading_scale == amplitude
    readings = ObservationLayout(eng).decode(obs, ("readings",))["readings"]
    np.testing.assert_allclose(readings, eng.sim.measurement.reading[0], rtol=1e-6, atol=1e-6)
    other = gym.make("an_envs/SourceSeeking-v0", field=paper_field(name), source=(0, 0, 0))
    assert other.unwrapped.engine.reading_scale == other.unwrapped.engine.task.reading_scale


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_the_docstrings_observation_table_gives_each_parts_slots(env_id):
    # help(env)'s table, which a user indexes the flat vector by: contiguous slots from 0 to
    # O - 1, each part as long as its obs_mode="dict" entry.
    import re

    env = gym.make(env_id).unwrapped
    parts = gym.make(env_id, obs_mode="dict").observation_space
    rows = re.findall(r"^\s*\| (\d+)-(\d+) \| `(\w+)` \|", type(env).__doc__, re.M)
    assert sorted(name for *_, name in rows) == sorted(parts)
    end = 0
    for first, last, name in rows:
        assert int(first) == end, name
        end = int(last) + 1
        assert end - int(first) == parts[name].shape[0], name
    assert end == env.observation_space.shape[0]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_random_starts_cover_the_documented_box_and_every_heading(env_id):
    # Each task's "Starting State" (help(env)), e.g. "B uniform in x, y in [-300, 300], z in
    # [150, 450] m; cluster yaw uniform": the cluster point (B, or robot 1 for the prism).
    import re

    env = gym.make(env_id, **QUIET)
    doc = type(env.unwrapped).__doc__
    text = doc[doc.rindex("Starting State:") :].split("Workspace")[0]
    box = {}
    for names, lo, hi in re.findall(r"\b(x, y|x|y|z) in \[(-?\d+), (-?\d+)\]", text):
        box.update(dict.fromkeys(names.split(", "), (float(lo), float(hi))))
    assert sorted(box) == ["x", "y", "z"], text
    starts = []
    for seed in range(300):
        env.reset(seed=seed)
        truth = env.unwrapped.engine.truth
        starts.append([*truth.point[0], truth.cluster[0, 5]])
    x, y, z, yaw = np.array(starts).T
    for v, (lo, hi) in ((x, box["x"]), (y, box["y"]), (z, box["z"]), (yaw, (-np.pi, np.pi))):
        assert lo <= v.min() < lo + 0.05 * (hi - lo) and hi - 0.05 * (hi - lo) < v.max() <= hi
        assert abs(v.mean() - (lo + hi) / 2) < 0.1 * (hi - lo)


def test_observation_carries_no_ground_truth():
    env = gym.make("an_envs/SourceSeeking-v0", start=(0.0, 0.0, 200.0, 0.0))
    obs, info = env.reset(seed=0)
    engine = env.unwrapped.engine
    true_readings = info["true_readings"] / engine.reading_scale
    parts = engine.observation_parts()
    assert not np.allclose(parts["readings"][0], true_readings)  # noisy
    np.testing.assert_allclose(
        parts["readings"][0], engine.sim.measurement.reading[0] / engine.reading_scale
    )


@pytest.mark.parametrize("task", ["SourceSeeking", "PlumeFollowing"])
def test_an_out_of_phase_batch_observes_what_a_whole_rebuild_would(task):
    # A batch rebuilds the observation rows of the clusters that sampled or reset alone; every
    # step's observation must have the bits of the joined parts of every cluster.
    from an_envs.envs.engine import OBS_BOUND, TaskEngine

    engine = TaskEngine(task, 8)
    rng = np.random.default_rng(3)
    engine.reset(rng)
    partial = 0
    for k in range(40):
        if k in (3, 8, 14):  # restart a few clusters, so they sample on other steps
            engine.reset(rng, mask=np.arange(8) % (k % 5 + 2) == 0)
        if k == 20:  # a reset of none changes no row
            engine.reset(rng, mask=np.zeros(8, bool))
        action = rng.uniform(-1, 1, (8, engine.action_dim))
        obs = engine.step(action)[0]
        partial += 0 < np.count_nonzero(engine.sim.sampled) < 8
        parts = engine.observation_parts()
        whole = np.concatenate(list(parts.values()), axis=-1, dtype=np.float32)
        np.testing.assert_array_equal(obs, np.clip(whole, -OBS_BOUND, OBS_BOUND))
    assert partial >= 5  # steps on which some clusters sampled and others did not


@pytest.mark.parametrize("obs_mode", ["flat", "dict"])
def test_readings_past_float32s_range_are_clipped_before_their_cast(obs_mode):
    # A field whose amplitude grows without bound (a Profile's rate is not bounded) reads past
    # float32's range within a second. The observation is clipped to its box in float64 and
    # then cast, so no overflow warning (an exception under -W error) comes from the cast.
    from an_envs.envs.engine import OBS_BOUND
    from an_envs.fields import D1Plume, Profile

    field = D1Plume(p1=Profile(offset=1.0, rate=1e300))
    env = gym.make("an_envs/SourceSeeking-v0", field=field, source=(0.0, 0.0, 0.0),
                   obs_mode=obs_mode)  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset(seed=0)
        for _ in range(12):  # past the first 1 Hz sample after t = 0
            obs = env.step(np.zeros(3, np.float32))[0]
    readings = obs["readings"] if obs_mode == "dict" else obs
    assert env.observation_space.contains(obs)
    assert (readings == np.float32(OBS_BOUND)).any()  # the readings, past 3.4e38, at the bound


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("task", [env_id.split("/")[1][:-3] for env_id in ENV_IDS])
def test_a_partial_reset_draws_and_computes_the_reset_clusters_alone(task, backend):
    # Autoreset restarts a few clusters of a batch at a time. Their draws (start, gust filters,
    # rate and sample noise) must be theirs alone, in row order, so the rows reset are those a
    # batch of just them would get from the same generator; the others must not change at all.
    from an_envs.envs.engine import TaskEngine

    if backend == "numba":
        pytest.importorskip("numba")
    engine, alone = TaskEngine(task, 9, backend=backend), TaskEngine(task, 3, backend=backend)
    rng = np.random.default_rng(11)
    engine.reset(rng)
    for _ in range(4):
        engine.step(rng.uniform(-1, 1, (9, engine.action_dim)))
    rows = np.array([1, 4, 8])
    mask = np.isin(np.arange(9), rows)
    before = copy.deepcopy((engine.sim.state, engine.sim.wind_state, engine.sim.measurement,
                            engine.truth, engine.observe()))  # fmt: skip
    twin = copy.deepcopy(rng)
    obs = engine.reset(rng, mask)
    obs_alone = alone.reset(twin)
    assert rng.bit_generator.state == twin.bit_generator.state  # the same draws, no more
    sim, ref = engine.sim, alone.sim
    for name in ("pos", "yaw", "vel", "yaw_rate"):
        np.testing.assert_array_equal(getattr(sim.state, name)[rows], getattr(ref.state, name))
        np.testing.assert_array_equal(getattr(sim.state, name)[~mask],
                                      getattr(before[0], name)[~mask])  # fmt: skip
    np.testing.assert_array_equal(sim.wind_state[rows], ref.wind_state)
    np.testing.assert_array_equal(sim.wind_state[~mask], before[1][~mask])
    for name in ("pos", "yaw", "reading", "vel", "yaw_rate", "sample_time"):
        np.testing.assert_array_equal(getattr(sim.measurement, name)[rows],
                                      getattr(ref.measurement, name))  # fmt: skip
        np.testing.assert_array_equal(getattr(sim.measurement, name)[~mask],
                                      getattr(before[2], name)[~mask])  # fmt: skip
    for name in ("cluster", "readings", "inside", "gradient"):
        np.testing.assert_array_equal(getattr(engine.truth, name)[rows],
                                      getattr(alone.truth, name))  # fmt: skip
        np.testing.assert_array_equal(getattr(engine.truth, name)[~mask],
                                      getattr(before[3], name)[~mask])  # fmt: skip
    np.testing.assert_array_equal(obs[rows], obs_alone)
    np.testing.assert_array_equal(obs[~mask], before[4][~mask])
    # A reset of none draws nothing and changes no cluster.
    state = rng.bit_generator.state
    engine.reset(rng, np.zeros(9, bool))
    assert rng.bit_generator.state == state
    np.testing.assert_array_equal(engine.sim.state.pos, sim.state.pos)


@pytest.mark.parametrize("mode, size", [("cluster", 3), ("cluster_full", 16), ("robot", 16)])
def test_action_modes(mode, size):
    env = gym.make("an_envs/SourceSeeking-v0", action_mode=mode)
    assert env.action_space.shape == (size,)
    env.reset(seed=0)
    env.step(env.action_space.sample())


@pytest.mark.parametrize("task", ["SourceSeeking", "PlumeFollowing"])
def test_each_action_mode_scales_a_full_action_as_documented(task):
    # help(env): "Scaled by speed (translation), rot_speed (rotation) and 2 m/s (shape
    # lengths)"; in "robot" mode each drone's (vx, vy, vz) by speed and its yaw rate by rot_speed.
    for mode in ("cluster", "cluster_full", "robot"):
        env = gym.make(f"an_envs/{task}-v0", action_mode=mode, speed=4.0, rot_speed=0.05)
        eng = env.unwrapped.engine
        setpoint, robot = eng.setpoint(np.ones((1, eng.action_dim)))
        kin = eng.kin
        if mode == "robot":
            np.testing.assert_array_equal(
                robot[0], np.tile([4.0, 4.0, 4.0, 0.05], (kin.n_robots, 1))
            )
            continue
        want = np.where(np.arange(kin.dim) < 3, 4.0, 0.05)
        want[kin.length_index] = 2.0
        got = setpoint.velocity[0]
        np.testing.assert_array_equal(got[eng.action_vars], want[eng.action_vars])
        assert np.count_nonzero(got) == eng.action_dim


def test_dict_observations():
    env = gym.make("an_envs/PlumeFollowing-v0", obs_mode="dict")
    obs, _ = env.reset(seed=0)
    assert set(obs) == set(env.observation_space.spaces)
    assert obs["readings"].shape == (9,)
    assert env.observation_space.contains(obs)


def _doc_value(text: str):
    """A default as the env docstrings print it: ``10 deg``, ``50 m``, ``(0, 0, 1)``, ``None``,
    a word as ````"tangent"````."""
    text = text.strip()
    if text == "None":
        return None
    if text.startswith('``"') and text.endswith('"``'):
        return text[3:-3]
    if text.startswith("("):
        return tuple(float(v) for v in text.strip("()").split(","))
    if text.endswith(" deg"):
        return np.deg2rad(float(text[: -len(" deg")]))
    return float(text.removesuffix(" m"))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_docstring_task_defaults_are_the_task_defaults(env_id):
    """What ``help(env)`` tells a user the defaults are is what the task uses."""
    import re

    from an_envs.envs.tasks import TASKS

    env = gym.make(env_id).unwrapped
    params = inspect.signature(TASKS[env.task_name].__init__).parameters
    shared = ("self", "speed", "rot_speed", "workspace")  # the common table, filled from the task
    checked = 0
    for names, values in re.findall(r"^\s*\| (``.+?``) \| (.+?) \|", type(env).__doc__, re.M):
        names = re.findall(r"``(\w+)``", names)
        if not all(name in params and name not in shared for name in names):
            continue
        # Top-level commas only: "(0, 0, 1)" is one value.
        texts = re.findall(r"\s*(\([^)]*\)|[^,]+)", values)
        assert len(texts) == len(names), (names, values)
        for name, text in zip(names, texts):
            default = params[name].default
            documented = _doc_value(text)
            if default is None or documented is None:
                assert default is documented, (name, text, default)
            elif isinstance(default, str) or isinstance(documented, str):
                assert documented == default, (name, text, default)
            else:
                np.testing.assert_allclose(documented, default, err_msg=name)
            checked += 1
    assert checked == len(params) - len(shared)  # and every task argument is documented


def test_the_native_vector_env_starts_each_cluster_where_told():
    # One start row per cluster: each cluster flies as a single env started there would (to
    # rounding: one cluster's kinematics run on Python floats, whose sin may differ from NumPy's
    # in the last bit on some CPUs), and every autoreset brings it back to its own start.
    starts = np.array([[0.0, 0.0, 300.0, 0.0], [-150.0, 80.0, 250.0, 1.0],
                       [90.0, -60.0, 400.0, -2.5]])  # fmt: skip
    vec = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=3, max_episode_steps=30,
                       vectorization_mode="vector_entry_point", **QUIET)  # fmt: skip
    vec.reset(seed=0, options={"start": starts})
    engine = vec.unwrapped.engine
    np.testing.assert_allclose(engine.truth.cluster[:, [0, 1, 2, 5]], starts, atol=1e-9)
    alone = [gym.make("an_envs/SourceSeeking-v0", start=row, **QUIET) for row in starts]
    for env in alone:
        env.reset(seed=0)
    actions = np.random.default_rng(3).uniform(-1, 1, (29, 3, 3)).astype(np.float32)
    for a in actions:
        vec.step(a)
        for i, env in enumerate(alone):
            env.step(a[i])
    for i, env in enumerate(alone):
        own = env.unwrapped.engine.truth.cluster[0]
        np.testing.assert_allclose(engine.truth.cluster[i], own, rtol=0, atol=1e-9)
    fixed = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=3, max_episode_steps=2,
                         start=starts[:, :3], vectorization_mode="vector_entry_point",
                         **QUIET)  # fmt: skip
    fixed.reset(seed=1)
    for _ in range(3):  # the third step resets every cluster (next-step autoreset)
        fixed.step(np.full((3, 3), 0.8, np.float32))
    np.testing.assert_allclose(fixed.unwrapped.engine.truth.cluster[:, :3], starts[:, :3],
                               atol=1e-9)  # fmt: skip
    with pytest.raises(ValueError, match=r"one such row per cluster \(3, k\), got shape \(2, 3\)"):
        vec.reset(options={"start": starts[:2, :3]})
    degenerate = np.tile(engine.nominal, (3, 1))
    degenerate[1, 6:] = 0.0
    with pytest.raises(ValueError, match=r"start\[1\]: .*must be positive"):
        vec.reset(options={"start": degenerate})
    # A tiny length passes the inverse map's checks but collapses the formation: refused by
    # name before any reset, which then trusts its starts (ClusterSim.reset's checked=True).
    collapsed = np.tile(engine.nominal, (3, 1))
    collapsed[2, engine.kin.names.index("LB4")] = 1e-300
    with pytest.raises(ValueError, match=r"start\[2\]: KIN\(R\): .*a flat tetrahedron"):
        vec.reset(options={"start": collapsed})
    with pytest.raises(ValueError, match=r"start: KIN\(R\): .*a flat tetrahedron"):
        gym.make("an_envs/SourceSeeking-v0", start=collapsed[2])
    # So is a shape whose formation collapses, which the random starts would take.
    with pytest.raises(ValueError, match=r"shape \{'LB4': 1e-300\}: KIN\(R\): .*flat tetrahedron"):
        gym.make("an_envs/SourceSeeking-v0", shape={"LB4": 1e-300})
    # A length so long that eq 9's sums of sixth powers overflow: refused by name, where a
    # single env raised OverflowError at its first sample and a batch's gradient read zero.
    for task, key in (("SourceSeeking", "LB4"), ("PlumeFollowing", "L_C2")):
        with pytest.raises(ValueError, match=rf"length {key} must be at most 1e\+12 m"):
            gym.make(f"an_envs/{task}-v0", shape={key: 1e150})


def _single_and_batch_of_one(env_id, **kwargs):
    """The unwrapped single env and a native vector env of one cluster, built and seeded alike."""
    single = gym.make(env_id, **kwargs).unwrapped
    batch = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point",
                         autoreset_mode=gym.vector.AutoresetMode.DISABLED, **kwargs)  # fmt: skip
    return single, batch


def _assert_same_step(one, row):
    """A single env's step equals a batch of one's row of it: values, bits and types."""
    obs, reward, terminated, truncated, info = one
    b_obs, b_reward, b_terminated, b_truncated, b_info = row
    if isinstance(obs, dict):
        assert obs.keys() == b_obs.keys()
        for k in obs:
            np.testing.assert_array_equal(obs[k], b_obs[k][0])
    else:
        np.testing.assert_array_equal(obs, b_obs[0])
    assert type(reward) is float and np.float64(reward).tobytes() == b_reward[:1].tobytes()
    assert (type(terminated), type(truncated)) == (bool, bool)
    assert (terminated, truncated) == (bool(b_terminated[0]), bool(b_truncated[0]))
    assert set(info) == {k for k in b_info if not k.startswith("_")}
    for k, v in info.items():
        expected = b_info[k][0]
        assert type(v) is type(expected), k
        np.testing.assert_array_equal(v, expected)


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("obs_mode", ["flat", "dict"])
def test_a_single_env_steps_as_its_row_of_a_batch_of_one(env_id, obs_mode):
    # The single env takes its step's end, reward and info on numbers (TaskEngine.step_one);
    # the batch on arrays. Random actions over each task, seeded alike: the same steps.
    single, batch = _single_and_batch_of_one(env_id, obs_mode=obs_mode)
    single.reset(seed=3)
    batch.reset(seed=3)
    rng = np.random.default_rng(3)
    for _ in range(60):
        action = rng.uniform(-1.2, 1.2, single.action_space.shape)  # some entries clipped
        _assert_same_step(single.step(action.astype(np.float32)),
                          batch.step(action[None].astype(np.float32)))  # fmt: skip


@pytest.mark.parametrize("case", ["success", "out_of_bounds", "max_time"])
def test_a_single_env_ends_its_episode_as_its_row_of_a_batch_of_one(case):
    # Each way an episode ends, on the step it ends: the success bonus, the out-of-bounds
    # penalty and the max_time truncation, each in the reward and flags as the batch has them.
    kwargs = {
        "success": dict(arrival_radius=400.0),  # within it from the first step
        "out_of_bounds": dict(start=(395.0, 0.0, 300.0)),  # 5 m from the workspace's +x wall
        "max_time": dict(max_time=1.0),  # 10 steps
    }[case]
    single, batch = _single_and_batch_of_one("an_envs/SourceSeeking-v0", **QUIET, **kwargs)
    single.reset(seed=0)
    batch.reset(seed=0)
    action = np.array([1.0, 0.0, 0.0], np.float32)
    for _ in range(100):
        one = single.step(action)
        _assert_same_step(one, batch.step(action[None]))
        if one[2] or one[3]:
            break
    _, reward, terminated, truncated, info = one
    if case == "success":
        assert terminated and info["is_success"] and reward > 9.0  # the bonus of 10
    elif case == "out_of_bounds":
        assert terminated and info["out_of_bounds"] and not info["is_success"] and reward < -9.0
    else:
        assert truncated and not terminated and info["sim_time"] == pytest.approx(1.0)


def test_the_plume_progress_rule_reaches_the_judge_on_every_front():
    # tests/test_missions.py checks what each rule credits; here, that the argument is the
    # judge's on a single env, a native vector env and the PettingZoo env.
    from an_envs.multiagent import plume_following_v0

    fronts = [gym.make("an_envs/PlumeFollowing-v0", progress="tangent"),
              gym.make_vec("an_envs/PlumeFollowing-v0", num_envs=2, progress="tangent",
                           vectorization_mode="vector_entry_point"),
              plume_following_v0.parallel_env(progress="tangent")]  # fmt: skip
    for env in fronts:
        assert env.unwrapped.engine.task.progress_rule == "tangent"
    assert gym.make("an_envs/PlumeFollowing-v0").unwrapped.engine.task.progress_rule == "potential"
