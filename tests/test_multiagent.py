"""PettingZoo fronts: API tests, seeding, multi-step determinism, SuperSuit."""

import numpy as np
import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
)
from pettingzoo.utils.conversions import parallel_to_aec

from an_envs.envs.engine import OBS_BOUND
from an_envs.multiagent import (
    isosurface_mapping_v0,
    isosurface_navigation_v0,
    moving_source_seeking_v0,
    plume_following_v0,
    source_seeking_v0,
)

MODULES = [source_seeking_v0, moving_source_seeking_v0, isosurface_navigation_v0,
           isosurface_mapping_v0, plume_following_v0]  # fmt: skip


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__.split(".")[-1])
def test_parallel_api(module):
    parallel_api_test(module.parallel_env(max_cycles=60), num_cycles=100)


@pytest.mark.parametrize("module", MODULES, ids=lambda m: m.__name__.split(".")[-1])
def test_pettingzoos_own_tests_of_the_aec_env_seeding_cycles_and_rendering(module):
    # PettingZoo's test suite on each env as a user builds it: its AEC API test on env() (its
    # wrappers included), the parallel env's seeding, max_cycles as the module's parallel_env
    # and env take it, and every render mode the metadata lists.
    api_test(module.env(max_cycles=50), num_cycles=60)
    parallel_seed_test(lambda: module.parallel_env(max_cycles=30), num_cycles=20)
    max_cycles_test(module)
    render_test(lambda render_mode=None: module.env(render_mode=render_mode, max_cycles=5))


def test_aec_seed_test():
    seed_test(lambda: parallel_to_aec(source_seeking_v0.parallel_env(max_cycles=40)), num_cycles=30)


def test_aec_env_and_raw_env_construct():
    aec = plume_following_v0.env()
    aec.reset(seed=0)
    assert aec.agents == [f"uav_{i}" for i in range(9)]
    raw = source_seeking_v0.raw_env()
    assert raw.possible_agents == ["uav_0", "uav_1", "uav_2", "uav_3"]


def multi_rollout(env, steps, seed):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    trace = []
    for _ in range(steps):
        if not env.agents:
            obs, _ = env.reset()
        actions = {a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents}
        obs, rewards, terms, truncs, _ = env.step(actions)
        trace.append(np.concatenate([np.concatenate(list(obs.values())),
                                     list(rewards.values()), env.state()]))  # fmt: skip
    return trace


def test_parallel_1000_steps_bit_identical():
    a = multi_rollout(source_seeking_v0.parallel_env(max_cycles=400), 1000, seed=9)
    b = multi_rollout(source_seeking_v0.parallel_env(max_cycles=400), 1000, seed=9)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_spaces_are_cached_objects():
    env = plume_following_v0.parallel_env()
    assert env.observation_space("uav_3") is env.observation_space("uav_3")
    assert env.action_space("uav_0") is env.action_space("uav_0")


def test_a_space_of_an_unknown_agent_names_it_and_the_agents():
    from an_envs.multiagent import UnknownAgentError

    env = source_seeking_v0.parallel_env()
    aec = source_seeking_v0.env()
    for space in (env.action_space, env.observation_space, aec.action_space,
                  aec.observation_space):  # fmt: skip
        for bad in ("uav_4", "bogus", 0, ["uav_0"]):
            # Both: a KeyError as PettingZoo's dicts of spaces raise, a ValueError as we do.
            for kind in (KeyError, ValueError):
                with pytest.raises(kind) as caught:
                    space(bad)
                assert isinstance(caught.value, UnknownAgentError)
                assert str(caught.value) == (
                    f"unknown agent {bad!r}; the agents: ['uav_0', 'uav_1', 'uav_2', 'uav_3']"
                )


def test_residual_zero_action_holds_formation_and_direct_zero_drifts_nowhere():
    for control in ("residual", "direct"):
        env = source_seeking_v0.parallel_env(wind="off", noise="off", control=control)
        env.reset(seed=0)
        start = env.engine.sim.state.pos.copy()
        for _ in range(50):
            env.step({a: np.zeros(4, np.float32) for a in env.agents})
        eng = env.engine
        err = eng.kin.difference(eng.truth.cluster, eng.targets)[0, 6:12]
        assert np.abs(err).max() < 1e-6, control
        assert np.abs(eng.sim.state.pos - start).max() < 1e-6, control


def test_residual_control_holds_the_cluster_still_where_the_drones_took_it():
    # Residual control holds the formation at zero translational velocity, not at its start:
    # pushed 12 m along x by every drone at once, the cluster stays there when the pushes stop
    # (as a position hold, eq 8 would fly it back toward the start).
    env = source_seeking_v0.parallel_env(wind="off", noise="off")
    env.reset(seed=0)
    engine = env.unwrapped.engine
    start = engine.truth.point[0, 0]
    push, rest = np.array([1.0, 0.0, 0.0, 0.0], np.float32), np.zeros(4, np.float32)
    for _ in range(30):
        env.step({a: push for a in env.agents})
    pushed = engine.truth.point[0, 0] - start
    for _ in range(80):
        env.step({a: rest for a in env.agents})
    assert engine.truth.point[0, 0] - start >= pushed > 10.0


def test_direct_control_flies_each_drone_alone_and_residual_keeps_the_formation():
    # uav_0 commands +x, the others nothing, for 10 s without wind or noise. Directly, uav_0
    # flies off and the others stay where they were; as residuals, eq 8 pulls the formation
    # back together, so the others follow and uav_0 gets less far.
    moved = {}
    for control in ("direct", "residual"):
        env = source_seeking_v0.parallel_env(wind="off", noise="off", control=control)
        env.reset(seed=0)
        start = env.engine.sim.state.pos[0].copy()
        act = {a: np.zeros(4, np.float32) for a in env.agents}
        act["uav_0"] = np.array([1.0, 0.0, 0.0, 0.0], np.float32)
        for _ in range(100):
            env.step(act)
        moved[control] = np.linalg.norm(env.engine.sim.state.pos[0] - start, axis=-1)
    assert moved["direct"][0] > 15.0 and moved["direct"][1:].max() < 1e-9
    assert moved["residual"][1:].min() > 1.0 and moved["residual"][0] < 0.8 * moved["direct"][0]


@pytest.mark.parametrize("arg", ["formation_weight", "consensus_weight", "max_cycles"])
def test_the_zoo_envs_own_numbers_are_refused_by_name(arg):
    # formation_weight=nan made every reward NaN, and inf made it -inf; max_cycles=0 or 2.5 and
    # weights given as strings were taken.
    bad = [np.nan, np.inf, -1.0, "2", True, 1j]
    # A weight of 1e308 gave -inf once a drone's lengths were 1.8 times their nominal off.
    bad += [0, 2.5] if arg == "max_cycles" else [None, 1e308, 1.0000001e6]
    for value in bad:
        with pytest.raises(ValueError, match=rf"^{arg} must be"):
            source_seeking_v0.parallel_env(**{arg: value})
    for good in (0, 2.0, 1e6) if arg != "max_cycles" else (1, 3.0):
        env = source_seeking_v0.parallel_env(**{arg: good})
        env.reset(seed=0)
        rewards = env.step({a: np.zeros(4, np.float32) for a in env.agents})[1]
        assert np.isfinite(list(rewards.values())).all()


def test_bad_actions_name_the_agent():
    env = source_seeking_v0.parallel_env()
    env.reset(seed=0)
    actions = {a: np.zeros(4, np.float32) for a in env.agents}
    actions["uav_2"] = np.array([0.0, np.nan, 0.0, 0.0], np.float32)
    with pytest.raises(ValueError, match="uav_2"):
        env.step(actions)
    del actions["uav_1"]
    with pytest.raises(ValueError, match="uav_1"):
        env.step(actions)
    actions = {a: np.zeros(4, np.float32) for a in env.agents}
    with pytest.raises(ValueError, match="action for uav_3 must be 4 numbers"):
        env.step({**actions, "uav_3": "hover"})
    for not_real in (np.array([0.5j, 0, 0, 0]), ["0.5", "0", "0", "0"]):  # not converted
        with pytest.raises(ValueError, match="action for uav_2 must be 4 numbers"):
            env.step({**actions, "uav_2": not_real})
    # All agents' actions are checked at once; a ragged or mis-shaped one is still named.
    with pytest.raises(ValueError, match=r"action for uav_1 must have shape \(4,\)"):
        env.step({**actions, "uav_1": np.zeros(3)})
    with pytest.raises(ValueError, match=r"action for uav_0 must have shape \(4,\)"):
        env.step({**actions, "uav_0": np.zeros((4, 1))})
    with pytest.raises(ValueError, match="actions must be a dict"):
        env.step(list(actions.values()))
    with pytest.raises(ValueError, match=r"actions for unknown agent\(s\) \['uav-3'\]"):
        env.step({**actions, "uav-3": np.zeros(4, np.float32)})  # a misspelt agent


def test_aec_env_rejects_a_bad_action_at_its_own_step_and_carries_on():
    # parallel_to_aec buffers actions: a NaN was reported on the cycle's last agent, naming
    # another, and stayed buffered, so every later step raised until a reset.
    env = source_seeking_v0.env()
    env.reset(seed=0)
    good = np.zeros(4, np.float32)
    env.step(good)  # uav_0
    assert env.agent_selection == "uav_1"
    with pytest.raises(ValueError, match="action for uav_1 has a non-finite entry"):
        env.step(np.full(4, np.nan, np.float32))
    assert env.agent_selection == "uav_1"  # still its turn
    for _ in range(7):  # uav_1 .. uav_3, then a whole cycle more
        env.step(good)
    assert env.agent_selection == "uav_0"


def test_formation_term_is_per_agent():
    env = source_seeking_v0.parallel_env(formation_weight=1.0)
    env.reset(seed=0)
    _, rewards, _, _, _ = env.step({a: np.ones(4, np.float32) for a in env.agents})
    assert len(set(np.round(list(rewards.values()), 12))) > 1


def test_formation_term_is_minus_the_mean_error_of_each_drones_lengths():
    # "Minus the weight times the mean normalised true error of the formation lengths that drone
    # belongs to": L12 joins drones 1 and 2, L13 drones 1 and 3, and LB4 (drone 4 over the
    # centroid of 1-3) all four. The team's reward is the same env's without the term.
    weighted = source_seeking_v0.parallel_env(formation_weight=2.0)
    plain = source_seeking_v0.parallel_env()
    weighted.reset(seed=3)
    plain.reset(seed=3)
    eng = weighted.unwrapped.engine
    idx = eng.kin.length_index
    rng = np.random.default_rng(0)
    for _ in range(30):
        actions = {a: rng.uniform(-1, 1, 4).astype(np.float32) for a in weighted.agents}
        _, rewards, _, _, infos = weighted.step(actions)
        _, team, _, _, _ = plain.step(actions)
        C = infos["uav_0"]["true_cluster"]
        e12, e13, eb4 = np.abs(C[idx] - eng.targets[0, idx]) / eng.nominal[idx]
        want = [(e12 + e13 + eb4) / 3, (e12 + eb4) / 2, (e13 + eb4) / 2, eb4]
        got = [rewards[a] - team[a] for a in weighted.possible_agents]
        np.testing.assert_allclose(got, -2.0 * np.array(want), rtol=1e-9, atol=1e-12)
    assert min(e12, e13, eb4) > 0  # every length was off, so every mean was tested


@pytest.mark.parametrize("cluster", ["tetrahedron", "prism"])
def test_each_formation_length_belongs_to_the_drones_whose_positions_set_it(cluster):
    # The formation term's members, read off eq 7's J: the drones whose x, y, z move the length.
    from an_envs.multiagent.parallel import LENGTH_MEMBERS
    from an_envs.sim import make_cluster

    kin = make_cluster(cluster)
    J = kin.jacobian(kin.inverse(kin.nominal(attitude=(0.1, -0.2, 0.3))))
    members = []
    for i in kin.length_index:
        moves = np.abs(J[i].reshape(kin.n_robots, 4)[:, :3]).max(axis=1) > 1e-9
        members.append(tuple(np.flatnonzero(moves).tolist()))
    assert tuple(members) == LENGTH_MEMBERS[kin.n_robots]


def test_state_is_the_true_positions_headings_readings_and_time():
    env = plume_following_v0.parallel_env()
    env.reset(seed=2)
    for _ in range(7):
        env.step({a: np.full(4, 0.3, np.float32) for a in env.agents})
    eng = env.engine
    st, task = eng.sim.state, eng.task
    want = np.concatenate([((st.pos[0] - task.centre) / task.half_size).ravel(),
                           st.yaw[0] / np.pi, eng.truth.readings[0] / eng.reading_scale,
                           [0.7 / 1000.0]])  # fmt: skip
    np.testing.assert_allclose(env.state(), want.astype(np.float32), rtol=1e-6)
    assert env.state_space.contains(env.state())


def test_max_cycles_truncates_a_success_on_its_last_cycle_too():
    # As gym.make's TimeLimit does the single env's last step (tests/test_envs.py).
    env = source_seeking_v0.parallel_env(max_cycles=1, start=(0.0, 0.0, 10.0, 0.0), noise="off",
                                         wind="off")  # fmt: skip
    env.reset(seed=0)
    _, _, terms, truncs, infos = env.step({a: np.zeros(4, np.float32) for a in env.agents})
    assert all(terms.values()) and all(truncs.values()) and infos["uav_0"]["is_success"]
    assert env.agents == []


def test_the_aec_loop_steps_each_agent_that_has_left_with_none():
    # PettingZoo's loop: an agent terminated or truncated is stepped with None to remove it.
    env = source_seeking_v0.env(max_cycles=2)
    env.reset(seed=0)
    left = []
    for agent in env.agent_iter():
        _, _, terminated, truncated, _ = env.last()
        if terminated or truncated:
            left.append((agent, terminated, truncated))
        env.step(None if terminated or truncated else np.zeros(4, np.float32))
    assert env.agents == []
    assert [a for a, _, _ in left] == ["uav_0", "uav_1", "uav_2", "uav_3"]
    assert all(truncated and not terminated for _, terminated, truncated in left)


def test_supersuit_to_sb3_vec_env():
    ss = pytest.importorskip("supersuit")
    venv = ss.pettingzoo_env_to_vec_env_v1(source_seeking_v0.parallel_env(max_cycles=30))
    venv = ss.concat_vec_envs_v1(venv, 2, num_cpus=0, base_class="stable_baselines3")
    obs = venv.reset()
    assert obs.shape == (8, 27)
    dones = 0
    for _ in range(65):
        obs, rew, done, _ = venv.step(np.stack([venv.action_space.sample() for _ in range(8)]))
        dones += int(done.sum())
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rew))
    assert dones == 16  # every agent of both copies ended at cycles 30 and 60


def test_parallel_env_renders_its_trajectory():
    pytest.importorskip("matplotlib")
    env = source_seeking_v0.parallel_env(render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(4):
        env.step({a: env.action_space(a).sample() for a in env.agents})
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape[2] == 3
    assert len(env._renderer.viewer.trail) == 5


def test_every_drone_sees_the_clusters_eq9_gradient_unless_told_not_to():
    env = source_seeking_v0.parallel_env()
    obs, _ = env.reset(seed=4)
    grad = np.clip(env.engine.measured_gradient[0], -OBS_BOUND, OBS_BOUND).astype(np.float32)
    assert np.any(grad != 0)
    for agent in env.agents:
        np.testing.assert_array_equal(obs[agent][-3:], grad)  # the same shared estimate
    plain = source_seeking_v0.parallel_env(shared_gradient=False)
    assert plain.observation_space("uav_0").shape[0] == env.observation_space("uav_0").shape[0] - 3
    with pytest.raises(ValueError, match="shared_gradient"):
        source_seeking_v0.parallel_env(shared_gradient="yes")


def test_consensus_term_penalises_only_the_drones_that_act_differently():
    env = source_seeking_v0.parallel_env(consensus_weight=2.0)
    env.reset(seed=1)
    same = {a: np.array([0.5, 0.0, 0.0, 0.0], np.float32) for a in env.agents}
    _, r_same, *_ = env.step(same)
    assert len(set(r_same.values())) == 1  # all agree: the shared team reward only
    odd = dict(same)
    odd["uav_0"] = np.array([-0.5, 0.0, 0.0, 0.0], np.float32)
    _, r_odd, *_ = env.step(odd)
    assert r_odd["uav_0"] < r_odd["uav_1"] == r_odd["uav_2"] == r_odd["uav_3"]
    # Minus the weight times the mean over the four components of (a - team mean)^2: the team's
    # mean x is 0.25, so uav_0 is 0.75 off in x and the others 0.25.
    team_penalty = r_odd["uav_1"] - (-2.0 * 0.25**2 / 4)
    assert r_odd["uav_0"] == pytest.approx(team_penalty - 2.0 * 0.75**2 / 4, abs=1e-12)
    with pytest.raises(ValueError, match="consensus_weight"):
        source_seeking_v0.parallel_env(consensus_weight=-1.0)


@pytest.mark.parametrize("shared_gradient", [True, False])
def test_each_drone_observes_itself_then_the_others_in_order(shared_gradient):
    # The layout the module docstring gives, drone by drone: own position in the workspace and
    # reading, the others' positions relative to it and their readings (others in index order),
    # the mission, its own previous action, then the shared eq 9 gradient. All agents' rows are
    # built at once; each must be what this drone's own formula gives, to the bit.
    # The rows are rebuilt only at a sample, a reset or a change of mission, and each step writes
    # its previous actions into a copy: checked on every step across two 1 Hz samples, a reset
    # and a new s_des, and after a caller scribbled over the observations it was given.
    env = plume_following_v0.parallel_env(shared_gradient=shared_gradient)
    rng = np.random.default_rng(8)
    eng = env.engine

    def check(obs):
        meas, task = eng.sim.measurement, eng.task
        pos, readings = meas.pos[0], meas.reading[0] / eng.reading_scale
        prev = eng.prev_action[0].reshape(env.n, 4)
        for i, agent in enumerate(env.possible_agents):
            others = [j for j in range(env.n) if j != i]
            want = np.concatenate([
                (pos[i] - task.centre) / task.half_size, [readings[i]],
                ((pos[others] - pos[i]) / eng.length_scale).ravel(), readings[others],
                [task.s_des / eng.reading_scale, *task.n_hat], prev[i],
                eng.measured_gradient[0] if shared_gradient else [],
            ])  # fmt: skip
            want = np.clip(want, -OBS_BOUND, OBS_BOUND).astype(np.float32)
            np.testing.assert_array_equal(obs[agent], want)
            assert env.observation_space(agent).contains(obs[agent])

    def step():
        obs, *_ = env.step({a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents})
        return obs

    check(env.reset(seed=5)[0])
    for k in range(25):
        obs = step()
        check(obs)
        if k == 13:
            eng.task.s_des = eng.task.s_des + 1.0  # a new mission, between two samples
        if k == 16:
            for row in obs.values():
                row[:] = 7.0
    check(env.reset(seed=6)[0])
    check(step())


@pytest.mark.parametrize("option, value", [("action_mode", "cluster"), ("obs_mode", "dict")])
def test_the_cluster_envs_observation_and_action_modes_are_refused_by_name(option, value):
    # Each drone acts and observes on its own here: a cluster-level mode would be ignored.
    with pytest.raises(TypeError, match=f"{option} does not apply"):
        source_seeking_v0.parallel_env(**{option: value})


def test_each_agent_is_paid_the_tasks_reward_and_every_agent_leaves_when_it_ends():
    # With no per-agent terms, each drone's reward is SourceSeeking's own: the progress toward
    # the source over speed * dt (its docstring), plus the success bonus or the out-of-bounds
    # penalty on the step that ends the episode, which ends it for every agent.
    quiet = dict(wind="off", noise="off")
    speed_dt = 3.0 * 0.1
    env = source_seeking_v0.parallel_env(**quiet)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(30):
        d_prev = env.engine.task.distance(env.engine.truth)[0]  # the true distance now
        actions = {a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents}
        _, rewards, _, _, infos = env.step(actions)
        progress = (d_prev - infos["uav_0"]["distance_to_source"]) / speed_dt
        assert progress != 0.0
        for r in rewards.values():
            assert r == pytest.approx(progress, rel=1e-12)
    for kwargs, action, ended in (
        (dict(arrival_radius=400.0), np.zeros(4), "is_success"),  # within it at once
        (dict(start=(395.0, 0.0, 300.0), control="direct"), np.array([1.0, 0, 0, 0]),
         "out_of_bounds"),  # 5 m from the +x wall, flown into it
    ):  # fmt: skip
        env = source_seeking_v0.parallel_env(**quiet, **kwargs)
        env.reset(seed=0)
        for _ in range(100):
            d_prev = env.engine.task.distance(env.engine.truth)[0]
            _, rewards, terms, truncs, infos = env.step({a: action for a in env.agents})
            if any(terms.values()):
                break
        assert all(terms.values()) and not any(truncs.values()) and env.agents == []
        assert all(info[ended] for info in infos.values())
        d = infos["uav_0"]["distance_to_source"]
        term = 10.0 if ended == "is_success" else -10.0
        for r in rewards.values():
            assert r == pytest.approx((d_prev - d) / speed_dt + term, rel=1e-12)
        with pytest.raises(RuntimeError, match="after the episode ended"):
            env.step({a: action for a in env.possible_agents})
