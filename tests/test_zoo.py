"""The shipped checkpoints (policies/zoo): small, complete, loadable, and the seekers succeed."""

from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from policies.evaluate import evaluate  # noqa: E402

ZOO = Path(__file__).resolve().parents[1] / "policies" / "zoo"
ENTRIES = sorted(p for p in ZOO.iterdir() if p.is_dir()) if ZOO.is_dir() else []
#: What the [rl] issue asks the zoo to hold.
EXPECTED = {"SourceSeeking-ppo", "MovingSourceSeeking-ppo", "IsosurfaceNavigation-ppo",
            "PlumeFollowing-ppo", "SourceSeeking-per-drone-ppo"}  # fmt: skip


def test_the_zoo_holds_every_promised_checkpoint():
    assert {p.name for p in ENTRIES} == EXPECTED


@pytest.mark.parametrize("entry", ENTRIES, ids=lambda p: p.name)
def test_checkpoint_is_complete_and_under_5_mb(entry):
    files = {p.name for p in entry.iterdir()}
    assert {"model.zip", "vecnormalize.pkl", "config.json"} <= files
    assert sum(p.stat().st_size for p in entry.rglob("*") if p.is_file()) < 5 * 1024 * 1024


@pytest.mark.parametrize("entry", ENTRIES, ids=lambda p: p.name)
def test_checkpoint_loads_and_runs_three_episodes(entry):
    task = entry.name.split("-")[0]
    seeker = task == "SourceSeeking"
    # The source seekers fly whole episodes and must succeed; the others run a capped episode.
    report = evaluate(task, str(entry), episodes=3, max_episode_steps=None if seeker else 300)
    assert report["episodes"] == 3
    if seeker:
        assert report["success_rate"] == 1.0, report["per_episode"]


def test_a_shipped_policy_takes_sb3s_evaluate_policy_on_the_raw_env():
    # LearnedPolicy.predict applies the training normalisation itself: evaluate_policy takes the
    # env as it is (SB3's Monitor only counts episodes), as it does a scripted baseline.
    import gymnasium as gym
    import numpy as np
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    from policies import LearnedPolicy

    policy = LearnedPolicy(ZOO / "SourceSeeking-ppo")
    env = Monitor(gym.make("an_envs/SourceSeeking-v0"))
    rewards, lengths = evaluate_policy(policy, env, n_eval_episodes=2, return_episode_rewards=True)
    assert all(r > 100.0 for r in rewards)  # reached the source: progress plus the bonus
    obs, _ = env.reset(seed=1)
    batch, _ = policy.predict(np.stack([obs, obs]))
    np.testing.assert_allclose(batch, np.stack([policy.act(obs)] * 2), atol=1e-6)
    for bad in (obs[:5], "obs", np.stack([obs] * 2)[None]):
        with pytest.raises(ValueError, match=r"observation must be one \(38,\) or a batch"):
            policy.predict(bad)
