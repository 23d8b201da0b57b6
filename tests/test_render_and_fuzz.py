"""Rendering, video recording, and fuzzed action sequences."""

import copy

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import an_envs  # noqa: F401
from an_envs.envs import ENV_IDS


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rgb_array_frame(env_id):
    pytest.importorskip("matplotlib")
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0  # something was drawn
    env.close()


def test_record_video_writes_a_file(tmp_path):
    pytest.importorskip("moviepy")
    env = gym.make("an_envs/SourceSeeking-v0", render_mode="rgb_array", max_episode_steps=20)
    env = gym.wrappers.RecordVideo(env, str(tmp_path), episode_trigger=lambda e: True,
                                   disable_logger=True)  # fmt: skip
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    env.close()
    assert list(tmp_path.glob("*.mp4"))


def test_render_mode_is_checked_at_construction():
    with pytest.raises(ValueError, match="render_mode"):
        gym.make("an_envs/SourceSeeking-v0", render_mode="ascii")


finite = st.floats(-1e6, 1e6, width=32)
special = st.sampled_from([np.nan, np.inf, -np.inf, 1e30, -1e30, 0.0, 1.0, -1.0])
entry = st.one_of(finite, special)


@settings(
    max_examples=8,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.large_base_example],
)
@given(st.lists(st.tuples(st.lists(entry, min_size=5, max_size=5), st.integers(1, 120)),
                min_size=8, max_size=40),
       st.sampled_from(["an_envs/SourceSeeking-v0", "an_envs/PlumeFollowing-v0",
                        "an_envs/IsosurfaceMapping-v0"]))  # fmt: skip
def test_fuzzed_actions_never_produce_nan_and_bad_ones_are_rejected(rows, env_id):
    """Each fuzzed action is held for a fuzzed number of steps: thousands of steps per example."""
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    size = env.action_space.shape[0]
    for row, repeat in rows:
        action = np.array(row[:size], np.float32)
        if not np.all(np.isfinite(action)):
            twin = copy.deepcopy(env)
            with pytest.raises(ValueError, match="index"):
                env.step(action)
            probe = np.zeros(size, np.float32)
            np.testing.assert_array_equal(env.step(probe)[0], twin.step(probe)[0])
            continue
        for _ in range(repeat):
            obs, reward, term, trunc, _ = env.step(action)
            assert np.all(np.isfinite(obs)) and np.isfinite(reward)
            assert env.observation_space.contains(obs)
            if term or trunc:
                obs, _ = env.reset()


def test_missing_matplotlib_raises_dependency_not_installed(monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_matplotlib(name, *args, **kwargs):
        if name.startswith("matplotlib"):
            raise ImportError("no matplotlib here")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_matplotlib)
    with pytest.raises(gym.error.DependencyNotInstalled, match="plot"):
        gym.make("an_envs/SourceSeeking-v0", render_mode="rgb_array")
    gym.make("an_envs/SourceSeeking-v0").reset(seed=0)  # no render mode: no matplotlib needed
