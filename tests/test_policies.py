"""Learned comparators: the SB3 VecEnv adapter, training, evaluation and the held-out set."""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.logger import Logger  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize  # noqa: E402

from an_envs.cli import main  # noqa: E402
from an_envs.envs.spaces import ObservationLayout  # noqa: E402
from policies import ClusterSB3VecEnv  # noqa: E402
from policies.evaluate import evaluate  # noqa: E402
from policies.heldout import HELDOUT_SEED, heldout_episodes  # noqa: E402
from policies.train import train  # noqa: E402

QUIET = {"noise": "off", "wind": "off"}


def test_adapter_shapes_and_types():
    venv = ClusterSB3VecEnv("SourceSeeking", 3, max_episode_steps=50)
    venv.seed(1)
    obs = venv.reset()
    assert obs.shape == (3,) + venv.observation_space.shape and obs.dtype == np.float32
    obs, rewards, dones, infos = venv.step(np.zeros((3,) + venv.action_space.shape))
    assert rewards.shape == (3,) and rewards.dtype == np.float32
    assert dones.shape == (3,) and dones.dtype == bool and not dones.any()
    assert len(infos) == 3 and all("is_success" in i for i in infos)
    assert venv.get_attr("task") == ["SourceSeeking"] * 3
    calls = []
    venv.count_call = lambda: calls.append(1) or "once"
    assert venv.env_method("count_call", indices=[0, 2]) == ["once", "once"] and calls == [1]
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 3


def test_both_adapters_seed_one_reset_and_let_the_next_continue_the_stream():
    # SB3 seeds a VecEnv once (VecEnv.seed, at model construction) and resets it at each
    # learn() and evaluate_policy(): those later resets draw new starts, as Gymnasium's
    # reset() without a seed continues the generator, instead of replaying the seeded episode.
    pytest.importorskip("supersuit")
    from policies.train import make_training_env

    def starts(venv, seed):
        venv.seed(seed)
        return venv.reset().copy(), venv.reset().copy()

    per_drone = make_training_env("SourceSeeking", 2, 0, per_drone=True, max_episode_steps=5)
    for venv in (ClusterSB3VecEnv("SourceSeeking", 2, max_episode_steps=5), per_drone):
        first, second = starts(venv, 3)
        assert not np.allclose(first, second)
        again, then = starts(venv, 3)
        np.testing.assert_array_equal(again, first)
        np.testing.assert_array_equal(then, second)


def test_adapter_marks_time_limit_truncation_only_where_the_env_did_not_terminate():
    # SB3 bootstraps from the terminal observation where "TimeLimit.truncated": not on a success
    # that falls on the last step (terminated and truncated both), only on a time-out.
    for start, truncated_by_time in (
        ((0.0, 0.0, 10.0, 0.0), False),
        ((0.0, 0.0, 300.0, 0.0), True),
    ):
        venv = ClusterSB3VecEnv("SourceSeeking", 2, max_episode_steps=1, start=start, **QUIET)
        venv.reset()
        _, _, dones, infos = venv.step(np.zeros((2,) + venv.action_space.shape))
        assert dones.tolist() == [True, True]
        assert [i["TimeLimit.truncated"] for i in infos] == [truncated_by_time] * 2
        assert [bool(i["is_success"]) for i in infos] == [not truncated_by_time] * 2


def test_adapter_renders_every_cluster_for_sb3s_video_recorder(tmp_path):
    # SB3's VecEnv.render tiles get_images(); its VecVideoRecorder records that.
    pytest.importorskip("moviepy")
    from stable_baselines3.common.vec_env import VecVideoRecorder

    venv = ClusterSB3VecEnv("SourceSeeking", 2, max_episode_steps=5, render_mode="rgb_array")
    venv.reset()
    images = venv.get_images()
    assert len(images) == 2 and all(i.shape == (480, 640, 3) for i in images)
    assert venv.render().shape == (960, 640, 3)  # SB3's tile of two frames
    assert ClusterSB3VecEnv("SourceSeeking", 2).get_images() == [None, None]
    recorder = VecVideoRecorder(venv, str(tmp_path), record_video_trigger=lambda s: s == 0,
                                video_length=4)  # fmt: skip
    recorder.reset()
    for _ in range(6):  # through an autoreset at step 5
        recorder.step(np.zeros((2,) + venv.action_space.shape))
    recorder.close()
    assert list(tmp_path.glob("*.mp4"))


def test_adapter_terminal_observation_and_time_limit():
    # The adapter's terminal observation is the observation the env really ended on: the same as
    # a next-step-autoreset native env with the same seed returns on that step.
    venv = ClusterSB3VecEnv("SourceSeeking", 2, max_episode_steps=4)
    venv.seed(5)
    venv.reset()
    ref = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2, max_episode_steps=4,
                       vectorization_mode="vector_entry_point")  # fmt: skip
    ref.reset(seed=5)
    action = np.full((2,) + venv.action_space.shape, 0.5, np.float32)
    for _ in range(4):
        obs, _, dones, infos = venv.step(action)
        ref_obs, _, _, ref_trunc, _ = ref.step(action)
    assert dones.all() and ref_trunc.all()
    for i in range(2):
        np.testing.assert_array_equal(infos[i]["terminal_observation"], ref_obs[i])
        assert infos[i]["TimeLimit.truncated"] is True
    assert not np.array_equal(obs, ref_obs)  # already reset: a first observation
    assert venv.venv.unwrapped.engine.steps.tolist() == [0, 0]


def test_adapter_gives_a_dict_envs_terminal_observation_as_its_parts():
    # With obs_mode="dict" the final observations are a dict of (N, k) parts: each env's
    # terminal observation is its own row of every part, the flat env's numbers part by part.
    flat, parts = (ClusterSB3VecEnv("SourceSeeking", 2, max_episode_steps=4, **kw)
                   for kw in ({}, {"obs_mode": "dict"}))  # fmt: skip
    for venv in (flat, parts):
        venv.seed(5)
        venv.reset()
    action = np.full((2,) + flat.action_space.shape, 0.5, np.float32)
    for _ in range(4):
        _, _, flat_dones, flat_infos = flat.step(action)
        obs, _, dones, infos = parts.step(action)
    assert dones.all() and flat_dones.all()
    layout = ObservationLayout(parts.venv.unwrapped.engine)
    for i in range(2):
        last = infos[i]["terminal_observation"]
        assert parts.observation_space.contains(last)
        np.testing.assert_array_equal(layout.flatten(last),
                                      flat_infos[i]["terminal_observation"])  # fmt: skip
        assert infos[i]["TimeLimit.truncated"] is True
    last = {k: np.stack([infos[i]["terminal_observation"][k] for i in range(2)]) for k in obs}
    assert not np.array_equal(layout.flatten(obs), layout.flatten(last))  # already reset


def test_adapter_termination_is_not_a_time_limit():
    # Starting 10 m above the source ends the episode with success on the first step.
    venv = ClusterSB3VecEnv("SourceSeeking", 2, max_episode_steps=100, start=(0.0, 0.0, 10.0))
    venv.reset()
    _, _, dones, infos = venv.step(np.zeros((2,) + venv.action_space.shape))
    assert dones.all()
    assert all(i["is_success"] and i["TimeLimit.truncated"] is False for i in infos)


def test_native_vector_env_same_step_mode():
    env = gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2, max_episode_steps=3,
                       vectorization_mode="vector_entry_point",
                       autoreset_mode=AutoresetMode.SAME_STEP)  # fmt: skip
    env.reset(seed=0)
    for _ in range(3):
        obs, _, _, truncated, info = env.step(np.zeros(env.action_space.shape, np.float32))
    assert truncated.all() and info["_final_obs"].all()
    assert info["final_obs"].shape == obs.shape
    assert np.all(info["final_info"]["sim_time"] == pytest.approx(0.3))
    assert np.all(info["sim_time"] == 0.0)  # the reset info of the new episode
    with pytest.raises(ValueError, match="autoreset_mode"):
        gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2, autoreset_mode="sometimes",
                     vectorization_mode="vector_entry_point")  # fmt: skip


def test_adapter_names_a_bad_action_batch():
    venv = ClusterSB3VecEnv("SourceSeeking", 2, max_episode_steps=10)
    venv.reset()
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 3\), got \(3, 3\)"):
        venv.step(np.zeros((3, 3)))  # was NumPy's reshape error
    with pytest.raises(ValueError, match="actions must be numbers"):
        venv.step("hover")
    with pytest.raises(ValueError, match="actions must be numbers"):
        venv.step(np.full((2, 3), 0.5j))  # not its real part, with a ComplexWarning


def test_adapter_names_what_one_batched_env_cannot_do():
    with pytest.raises(ValueError, match=r"unknown task 'SourceSeek'; known: \['SourceSeeking'"):
        ClusterSB3VecEnv("SourceSeek", 2)
    venv = ClusterSB3VecEnv("SourceSeeking", 2, max_episode_steps=10)
    venv.reset()
    with pytest.raises(RuntimeError, match="step_wait\\(\\) without a pending step_async"):
        venv.step_wait()
    with pytest.raises(AttributeError, match=r"set_attr\('speed'\): the clusters share one"):
        venv.set_attr("speed", 3.0)
    assert venv.get_attr("num_envs") == [2, 2]  # what SB3 asks of every VecEnv still answers
    # Counts are whole: int() took 2.5 clusters as 2 and a time limit of 2.5 steps as 2.
    for bad in (2.5, 0, "2", None):
        with pytest.raises(ValueError, match=r"^num_envs must be a positive integer, got "):
            ClusterSB3VecEnv("SourceSeeking", bad)
    for bad in (2.5, 0, float("nan")):
        with pytest.raises(ValueError, match=r"^max_episode_steps must be a positive integer"):
            ClusterSB3VecEnv("SourceSeeking", 2, max_episode_steps=bad)


def test_ppo_runs_on_the_adapter_with_vecnormalize():
    venv = VecNormalize(VecMonitor(ClusterSB3VecEnv("SourceSeeking", 4, max_episode_steps=20)))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.set_logger(Logger(folder=None, output_formats=[]))  # no SB3-<date> folder in /tmp
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256


def _mean_return(path_or_model, seeds):
    report = evaluate("SourceSeeking", path_or_model, episodes=len(seeds), seed=seeds[0],
                      env_kwargs={**QUIET, "source": (0.0, 0.0, 250.0)},
                      max_episode_steps=300)  # fmt: skip
    return report["return"]["mean"]


def test_bad_training_and_evaluation_arguments_are_named_before_any_work(tmp_path, capsys):
    with pytest.raises(ValueError, match=r"unknown ppo hyper-parameter\(s\) \['lr'\]"):
        train(
            "SourceSeeking", timesteps=10, out=tmp_path / "a", hyper={"lr": 1e-3}
        )  # SB3: TypeError
    with pytest.raises(ValueError, match="max_episode_steps must be a positive integer"):
        train("SourceSeeking", timesteps=10, out=tmp_path / "b", max_episode_steps=0)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    assert main(["evaluate", "SourceSeeking", "--heldout", "--seed", "3"]) == 2
    assert "--seed does not apply with --heldout" in capsys.readouterr().err


@pytest.mark.parametrize("bad", [0, 2.5, float("nan"), None, "3", True])
def test_every_count_of_training_and_evaluation_is_refused_by_name(tmp_path, bad):
    # int() once took 2.5 as 2 and named nothing for NaN ("cannot convert float NaN to
    # integer") or None (a TypeError).
    from baselines.reproduce import reproduce

    calls = {
        "timesteps": lambda: train("SourceSeeking", timesteps=bad, out=tmp_path / "t"),
        "n_envs": lambda: train("SourceSeeking", timesteps=10, n_envs=bad, out=tmp_path / "n"),
        "episodes": lambda: evaluate("SourceSeeking", "random", episodes=bad),
        "workers": lambda: evaluate("SourceSeeking", "random", episodes=1, workers=bad),
        "max_episode_steps": lambda: evaluate(
            "SourceSeeking", "random", episodes=1, max_episode_steps=bad
        ),  # fmt: skip
        "count": lambda: heldout_episodes("SourceSeeking", bad),
        "seeds": lambda: reproduce(tmp_path / "r", seeds=bad, quick=True, progress=False),
    }
    if bad is None:
        del calls["max_episode_steps"]  # None is its default: the registered length
    for name, call in calls.items():
        with pytest.raises(ValueError, match=rf"^{name} must be a positive integer, got "):
            call()
    assert not any(tmp_path.iterdir())  # refused before any work


@pytest.mark.parametrize("bad", ["no", 1, None, 0.5])
def test_every_switch_of_training_evaluation_and_reproduction_is_refused_by_name(tmp_path, bad):
    # A switch was read as truthy or falsy: heldout="no" flew the held-out set. Each call
    # carries a count of 0 too: the switch is checked first, so a switch let through would be
    # named as the count, and nothing flies or trains.
    from baselines.reproduce import reproduce

    calls = {
        "heldout": lambda: evaluate("SourceSeeking", "random", episodes=0, heldout=bad),
        "per_drone": lambda: train("SourceSeeking", timesteps=0, per_drone=bad, out=tmp_path),
        "progress_bar": lambda: train("SourceSeeking", timesteps=0, progress_bar=bad, out=tmp_path),
        "randomize_fields": lambda: train(
            "SourceSeeking", timesteps=0, randomize_fields=bad, out=tmp_path
        ),
        "quick": lambda: reproduce(tmp_path / "r", seeds=0, quick=bad, progress=False),
        "progress": lambda: reproduce(tmp_path / "r", seeds=0, quick=True, progress=bad),
    }
    for name, call in calls.items():
        with pytest.raises(ValueError, match=rf"^{name} must be True or False, got "):
            call()
    assert not any(tmp_path.iterdir())


def test_a_seed_is_a_whole_number_in_its_range_or_refused_by_name(tmp_path):
    # evaluate(seed=1.5) flew seed 1, and train(seed=1.5) trained with seed 1.
    for bad in (1.5, -1, float("nan"), "3", True):
        with pytest.raises(ValueError, match=r"^seed must be an integer >= 0, got "):
            evaluate("SourceSeeking", "random", episodes=1, seed=bad)
    for bad in (1.5, -1, HELDOUT_SEED, "a"):
        with pytest.raises(ValueError, match=rf"^seed must be an integer in \[0, {HELDOUT_SEED}\)"):
            train("SourceSeeking", timesteps=10, seed=bad, out=tmp_path / "t")
    assert not (tmp_path / "t").exists()
    # A whole float or a NumPy integer is the seed it names, every digit of a big one kept.
    runs = [evaluate("SourceSeeking", "random", episodes=1, seed=s, max_episode_steps=2)
            for s in (3, 3.0, np.int64(3), 2**60 + 1)]  # fmt: skip
    assert [r["per_episode"][0]["seed"] for r in runs] == [3, 3, 3, 2**60 + 1]
    assert runs[0]["per_episode"] == runs[1]["per_episode"] == runs[2]["per_episode"]


def test_short_training_raises_the_return(tmp_path):
    # A simplified SourceSeeking (no noise or wind, the source mid-air, 30 s episodes): 20k steps
    # of PPO must beat the untrained policy's return on the same evaluation episodes.
    env_kwargs = {**QUIET, "source": (0.0, 0.0, 250.0)}
    hyper = {"n_steps": 128, "batch_size": 256, "n_epochs": 5}
    common = dict(algo="ppo", n_envs=8, seed=3, max_episode_steps=300, env_kwargs=env_kwargs,
                  progress_bar=False, hyper=hyper)  # fmt: skip
    train("SourceSeeking", timesteps=1, out=tmp_path / "untrained", **common)
    train("SourceSeeking", timesteps=20_000, out=tmp_path / "trained", **common)
    config = json.loads((tmp_path / "trained" / "config.json").read_text())
    assert config["timesteps"] == 20_000 and config["wall_time_s"] > 0
    assert (tmp_path / "trained" / "vecnormalize.pkl").is_file()
    seeds = [11, 12, 13]
    before = _mean_return(str(tmp_path / "untrained"), seeds)
    after = _mean_return(str(tmp_path / "trained"), seeds)
    assert after > before + 5.0, (before, after)


def test_per_drone_training_writes_a_run_that_evaluates(tmp_path):
    out = tmp_path / "pd"
    train("SourceSeeking", timesteps=512, n_envs=2, seed=0, out=out, per_drone=True,
          max_episode_steps=64, env_kwargs=QUIET, progress_bar=False,
          hyper={"n_steps": 32, "batch_size": 64, "n_epochs": 1})  # fmt: skip
    assert json.loads((out / "config.json").read_text())["per_drone"] is True
    report = evaluate("SourceSeeking", str(out), episodes=1, max_episode_steps=20)
    assert report["per_drone"] is True  # its return is not a cluster-level one: the report says so
    row = report["per_episode"][0]
    assert row["steps"] == 20
    # The policy acts on raw observations as SB3's model on VecNormalize's, and the episode's
    # return is the mean over the drones of each step's rewards, summed over the steps.
    from an_envs.multiagent.parallel import ClusterParallelEnv
    from policies.evaluate import LearnedPolicy

    policy = LearnedPolicy(out)
    env = ClusterParallelEnv(task="SourceSeeking", max_cycles=20, **policy.config["env_kwargs"])
    obs, _ = env.reset(seed=row["seed"])
    ret = 0.0
    while env.agents:
        raw = np.stack([obs[a] for a in env.agents])
        actions = policy.act(raw)
        sb3, _ = policy.model.predict(policy._norm.normalize_obs(raw).astype(np.float32),
                                      deterministic=True)  # fmt: skip
        np.testing.assert_array_equal(actions, sb3)
        obs, rewards, _, _, _ = env.step(dict(zip(env.agents, actions)))
        ret += np.mean(list(rewards.values()))
    assert row["return"] == pytest.approx(ret, rel=1e-12)
    assert ret != 0.0  # so that a sum over the drones would differ from their mean
    # A run flies only the task it was trained on, and acts only on its observations' size.
    with pytest.raises(ValueError, match=f"{out} was trained on SourceSeeking, not PlumeFollowing"):
        evaluate("PlumeFollowing", str(out), episodes=1)
    size = raw.shape[-1]
    for bad in (raw[:, :-1], [raw[0], raw[1][:-1]], np.full(size, "x")):
        with pytest.raises(ValueError, match=rf"observation must be one \({size},\) or a batch"):
            policy.act(bad)


def test_evaluate_says_a_per_drone_policy_is_one(tmp_path, capsys, monkeypatch):
    out = tmp_path / "pd"
    train("SourceSeeking", timesteps=64, n_envs=1, seed=0, out=out, per_drone=True,
          max_episode_steps=16, env_kwargs=QUIET, progress_bar=False,
          hyper={"n_steps": 16, "batch_size": 64, "n_epochs": 1})  # fmt: skip
    import policies.evaluate

    # The command's own arguments, flown 20 steps (a whole episode of a per-drone policy that
    # has not learnt to finish takes seconds): what it prints is of the report evaluate gives.
    whole = policies.evaluate.evaluate
    monkeypatch.setattr(policies.evaluate, "evaluate",
                        lambda *a, **kw: whole(*a, **kw, max_episode_steps=20))  # fmt: skip
    for policy, said in ((str(out), f"{out} (per drone)"), ("random", "random")):
        assert main(["evaluate", "SourceSeeking", "--policy", policy, "--episodes", "1",
                     "--workers", "1"]) == 0  # fmt: skip
        assert f"SourceSeeking / {said} / training distribution: " in capsys.readouterr().out


def test_training_leaves_nothing_in_the_temp_dir(tmp_path, monkeypatch):
    # Without tensorboard SB3 would make an empty SB3-<date> folder there on every learn().
    import importlib.util
    import tempfile

    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    real_find_spec = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name == "tensorboard" else real_find_spec(name, *a),
    )
    train("SourceSeeking", timesteps=64, n_envs=2, seed=0, out=tmp_path / "run",
          max_episode_steps=32, env_kwargs=QUIET, progress_bar=False,
          hyper={"n_steps": 32, "batch_size": 64, "n_epochs": 1})  # fmt: skip
    assert list(temp.glob("SB3-*")) == []
    assert (tmp_path / "run" / "model.zip").is_file()


def test_the_train_command_passes_each_option_to_train(monkeypatch, capsys):
    import policies.train

    calls = []

    def recorded(task, **kwargs):
        calls.append((task, kwargs))
        return {"timesteps": kwargs["timesteps"], "wall_time_s": 0.0}

    monkeypatch.setattr(policies.train, "train", recorded)
    assert main(["train", "an_envs/IsosurfaceNavigation-v0", "--algo", "sac",
                 "--timesteps", "1000", "--n-envs", "3", "--seed", "7",
                 "--max-episode-steps", "90", "--checkpoint-every", "500",
                 "--randomize-fields", "--env-kwargs", '{"speed": 2.0}',
                 "--hyper", '{"learning_starts": 10}', "--init-from", "runs/a",
                 "--no-progress"]) == 0  # fmt: skip
    assert main(["train", "SourceSeeking", "--per-drone"]) == 0
    (task, given), (_, default) = calls
    assert task == "IsosurfaceNavigation"
    assert given == {
        "algo": "sac", "timesteps": 1000, "n_envs": 3, "seed": 7,
        "out": Path("runs/train/IsosurfaceNavigation-sac-randomized-s7"), "per_drone": False,
        "max_episode_steps": 90, "progress_bar": False, "checkpoint_every": 500,
        "randomize_fields": True, "env_kwargs": {"speed": 2.0},
        "hyper": {"learning_starts": 10}, "init_from": "runs/a",
    }  # fmt: skip
    assert default["out"] == Path("runs/train/SourceSeeking-per-drone-ppo-s0")
    defaults = {"timesteps": 200_000, "n_envs": 16, "checkpoint_every": 100_000}
    assert {k: default[k] for k in defaults} == defaults
    assert not default["randomize_fields"] and default["init_from"] is None
    assert "IsosurfaceNavigation: trained sac-randomized for 1,000 steps" in capsys.readouterr().out


def test_the_train_command_trains_and_writes_its_run_folder(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "SourceSeeking", "--timesteps", "64", "--n-envs", "2",
                 "--max-episode-steps", "32", "--checkpoint-every", "0", "--out", str(out),
                 "--hyper", '{"n_steps": 32, "batch_size": 64, "n_epochs": 1}',
                 "--no-progress"]) == 0  # fmt: skip
    assert {p.name for p in out.iterdir()} >= {"model.zip", "vecnormalize.pkl", "config.json"}
    assert json.loads((out / "config.json").read_text())["timesteps"] == 64
    assert f"wrote {out}" in capsys.readouterr().out


def test_checkpoints_come_every_checkpoint_every_env_steps_whatever_the_env_count(tmp_path):
    # SB3's CheckpointCallback counts its calls, one per step of all n_envs clusters; the
    # argument counts env steps, as timesteps does.
    train("SourceSeeking", timesteps=256, n_envs=4, seed=0, out=tmp_path / "run",
          max_episode_steps=32, env_kwargs=QUIET, progress_bar=False, checkpoint_every=128,
          hyper={"n_steps": 32, "batch_size": 128, "n_epochs": 1})  # fmt: skip
    saved = sorted(p.name for p in (tmp_path / "run" / "checkpoints").glob("ppo_*_steps.zip"))
    assert saved == ["ppo_128_steps.zip", "ppo_256_steps.zip"]


def test_a_curriculum_stage_continues_the_earlier_run(tmp_path):
    hyper = {"n_steps": 32, "batch_size": 64, "n_epochs": 1}
    tiny = dict(n_envs=2, seed=0, per_drone=True, max_episode_steps=64, progress_bar=False,
                checkpoint_every=0, hyper=hyper)  # fmt: skip
    first = train("SourceSeeking", timesteps=512, out=tmp_path / "a", env_kwargs=QUIET, **tiny)
    second = train("SourceSeeking", timesteps=512, out=tmp_path / "b", init_from=tmp_path / "a",
                   env_kwargs={**QUIET, "consensus_weight": 4.0}, **tiny)  # fmt: skip
    assert second["parent"] == first and second["init_from"] == str(tmp_path / "a")
    assert second["env_kwargs"]["consensus_weight"] == 4.0
    # The normalisation statistics carry on from the first stage's instead of restarting.
    before = VecNormalize.load(str(tmp_path / "a" / "vecnormalize.pkl"), _dummy_venv())
    after = VecNormalize.load(str(tmp_path / "b" / "vecnormalize.pkl"), _dummy_venv())
    assert after.obs_rms.count > before.obs_rms.count + 500
    a = PPO.load(tmp_path / "a" / "model.zip").policy.state_dict()
    b = PPO.load(tmp_path / "b" / "model.zip").policy.state_dict()
    assert any(not np.array_equal(a[k].numpy(), b[k].numpy()) for k in a)  # trained further
    with pytest.raises(ValueError, match="per_drone"):
        train("SourceSeeking", timesteps=64, out=tmp_path / "c", init_from=tmp_path / "a",
              n_envs=2, progress_bar=False)  # fmt: skip
    with pytest.raises(ValueError, match="not a run folder"):
        train("SourceSeeking", timesteps=64, out=tmp_path / "d", init_from=tmp_path / "nothing")


def _dummy_venv():
    import supersuit as ss

    from an_envs.multiagent.parallel import ClusterParallelEnv

    vec = ss.pettingzoo_env_to_vec_env_v1(ClusterParallelEnv(**QUIET))
    return ss.concat_vec_envs_v1(vec, 1, num_cpus=0, base_class="stable_baselines3")


def test_training_rejects_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="algo"):
        train("SourceSeeking", algo="dqn", out=tmp_path)
    with pytest.raises(ValueError, match="per-drone"):
        train("SourceSeeking", algo="sac", per_drone=True, out=tmp_path)
    with pytest.raises(ValueError, match="held-out"):
        train("SourceSeeking", seed=HELDOUT_SEED, out=tmp_path)
    with pytest.raises(ValueError, match="obs_mode='dict'"):
        train("SourceSeeking", env_kwargs={"obs_mode": "dict"}, out=tmp_path / "dict")
    assert not (tmp_path / "dict").exists()
    # A negative or fractional cadence had written a checkpoint every step.
    for bad in (-1, 2.5):
        with pytest.raises(ValueError, match=r"^checkpoint_every must be a positive integer"):
            train("SourceSeeking", timesteps=10, checkpoint_every=bad, out=tmp_path / "c")
    # Keyword arguments come as dicts, which a string was once iterated as (or crashed on).
    for arg in ("env_kwargs", "hyper"):
        with pytest.raises(ValueError, match=rf"^{arg} must be a dict of .* by name, got 'x'"):
            train("SourceSeeking", timesteps=10, out=tmp_path / "k", **{arg: "x"})
    assert not (tmp_path / "c").exists() and not (tmp_path / "k").exists()


def test_train_and_evaluate_take_a_task_by_name_or_id_and_name_an_unknown_one(tmp_path):
    # An unknown name was Gymnasium's NameNotFound for evaluate (the command line named it).
    for call in (lambda t: evaluate(t, "random", episodes=1),
                 lambda t: train(t, timesteps=10, out=tmp_path / "t")):  # fmt: skip
        with pytest.raises(ValueError, match=r"^unknown task 'Seek'; known: \['SourceSeeking'"):
            call("Seek")
    by_id = evaluate("an_envs/SourceSeeking-v0", "random", episodes=1, max_episode_steps=3)
    by_name = evaluate("SourceSeeking", "random", episodes=1, max_episode_steps=3)
    assert by_id["task"] == "SourceSeeking" and by_id["per_episode"] == by_name["per_episode"]
    with pytest.raises(ValueError, match=r"^env_kwargs must be a dict of the env's keyword"):
        evaluate("SourceSeeking", "random", episodes=1, env_kwargs="noise=off")


def test_heldout_set_is_fixed_and_disjoint_from_training():
    a, b = heldout_episodes("SourceSeeking", 5), heldout_episodes("SourceSeeking", 5)
    assert [e.start for e in a] == [e.start for e in b]
    assert [repr(e.field) for e in a] == [repr(e.field) for e in b]
    assert len({e.field.p4 for e in a}) == 5  # each episode its own field
    assert all(e.seed >= HELDOUT_SEED for e in a)
    for task in ("MovingSourceSeeking", "IsosurfaceNavigation", "PlumeFollowing"):
        for ep in heldout_episodes(task, 3):
            env = gym.make(f"an_envs/{task}-v0", field=ep.field)
            obs, _ = env.reset(seed=ep.seed, options={"start": ep.start})
            assert np.all(np.isfinite(obs))


def test_the_heldout_set_takes_a_task_by_name_or_id_and_names_an_unknown_one():
    # FieldSampler("Seek") was built, to fail at its env's first reset; an id was refused.
    from policies.heldout import FieldSampler

    by_id = heldout_episodes("an_envs/SourceSeeking-v0", 2)
    assert [repr(e) for e in by_id] == [repr(e) for e in heldout_episodes("SourceSeeking", 2)]
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    drawn = FieldSampler("an_envs/PlumeFollowing-v0")(rng_a)
    assert repr(drawn) == repr(FieldSampler("PlumeFollowing")(rng_b))
    for make in (FieldSampler, lambda task: heldout_episodes(task, 1)):
        for bad in ("Seek", 3, None):
            with pytest.raises(ValueError, match=r"^unknown task .*; known: \['SourceSeeking'"):
                make(bad)


def test_no_heldout_episode_has_a_field_a_training_env_draws():
    # Training with randomize_fields draws from the held-out distribution, with the env's
    # seeded generator: the held-out set stays unseen only if its seeds are its own.
    from policies.heldout import FieldSampler

    for task in ("SourceSeeking", "PlumeFollowing"):
        env = gym.make(f"an_envs/{task}-v0", field_sampler=FieldSampler(task))
        trained = set()
        for seed in range(20):
            env.reset(seed=seed)
            trained.add(repr(env.unwrapped.engine.field))
        heldout = {repr(e.field) for e in heldout_episodes(task, 20)}
        assert len(trained) == len(heldout) == 20
        assert not trained & heldout


def test_evaluate_json_schema(capsys):
    assert main(["evaluate", "SourceSeeking", "--policy", "random", "--episodes", "2",
                 "--heldout", "--json"]) == 0  # fmt: skip
    report = json.loads(capsys.readouterr().out)
    assert set(report) == {"task", "policy", "policy_kwargs", "per_drone", "heldout", "episodes",
                           "success_rate", "return", "time_to_goal_s", "formation_rms_m",
                           "per_episode"}  # fmt: skip
    assert report["heldout"] is True and report["episodes"] == 2 and report["per_drone"] is False
    assert set(report["time_to_goal_s"]) == {"mean", "sd", "n"}
    assert set(report["per_episode"][0]) == {"seed", "success", "time_to_goal_s", "return",
                                             "formation_rms_m", "steps"}  # fmt: skip
    assert report["per_episode"][0]["seed"] == HELDOUT_SEED


def _replayed(task, seed, steps, env_kwargs):
    """The random policy's episode as a user's own loop flies it: its metrics from its infos."""
    env = gym.make(f"an_envs/{task}-v0", max_episode_steps=steps, **env_kwargs)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    engine = env.unwrapped.engine
    lengths = engine.kin.length_index
    targets = engine.targets[0, lengths].copy()
    ret, errors, n = 0.0, [], 0
    while True:
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        ret, n = ret + reward, n + 1
        errors.extend(info["true_cluster"][lengths] - targets)
        if terminated or truncated:
            return {"seed": seed, "success": bool(info["is_success"]),
                    "time_to_goal_s": float(info["sim_time"]) if info["is_success"] else None,
                    "return": ret, "formation_rms_m": float(np.sqrt(np.mean(np.square(errors)))),
                    "steps": n}  # fmt: skip


def test_evaluate_reports_what_each_episodes_own_steps_give():
    # Four episodes from seed 4, one of which starts within a 300 m arrival radius: every
    # per-episode figure is the replayed episode's, and the summary is over them (the sd the
    # sample one, over n - 1).
    kwargs = {"arrival_radius": 300.0}
    report = evaluate("SourceSeeking", "random", episodes=4, seed=4, max_episode_steps=20,
                      env_kwargs=kwargs)  # fmt: skip
    rows = report["per_episode"]
    assert [r["seed"] for r in rows] == [4, 5, 6, 7]
    for row in rows:
        want = _replayed("SourceSeeking", row["seed"], 20, kwargs)
        assert row.keys() == want.keys()
        for key, value in want.items():
            if isinstance(value, float):
                assert row[key] == pytest.approx(value, rel=1e-12), (row["seed"], key)
            else:  # the seed, the success, the step count, a None time to goal
                assert row[key] == value, (row["seed"], key)
    successes = [r["success"] for r in rows]
    assert 0 < sum(successes) < len(rows)
    assert report["success_rate"] == sum(successes) / len(rows)
    times = [r["time_to_goal_s"] for r in rows if r["success"]]
    assert report["time_to_goal_s"] == {"mean": pytest.approx(np.mean(times)),
                                        "sd": pytest.approx(np.std(times, ddof=1)) if len(times) > 1
                                        else 0.0, "n": len(times)}  # fmt: skip
    returns = [r["return"] for r in rows]
    assert report["return"]["mean"] == pytest.approx(np.mean(returns))
    assert report["return"]["sd"] == pytest.approx(np.std(returns, ddof=1))
    rms = [r["formation_rms_m"] for r in rows]
    assert report["formation_rms_m"]["sd"] == pytest.approx(np.std(rms, ddof=1))


@pytest.mark.parametrize("task", ["SourceSeeking", "MovingSourceSeeking", "IsosurfaceNavigation",
                                  "IsosurfaceMapping", "PlumeFollowing"])  # fmt: skip
def test_heldout_set_spans_the_documented_ranges(task):
    # policies/heldout.py's table: each perturbation over its whole range (the amplitude and
    # width scales, the source's offsets from the paper field's), starts in the task's start box
    # with every heading.
    from an_envs.envs.engine import split_task_kwargs
    from an_envs.fields import Profile, paper_field

    ranges = {"SourceSeeking": ("seek_static", (0.5, 2.0), (0.6, 1.6), 150.0, 150.0),
              "MovingSourceSeeking": ("seek_moving", (0.5, 2.0), (0.6, 1.6), 100.0, 0.0),
              "IsosurfaceNavigation": ("iso_symmetric", (0.8, 1.25), (0.8, 1.25), 30.0, 30.0),
              "IsosurfaceMapping": ("iso_symmetric", (0.8, 1.25), (0.8, 1.25), 30.0, 30.0),
              "PlumeFollowing": ("plume_1", (0.7, 1.4), (0.8, 1.25), 20.0, 20.0)}  # fmt: skip
    name, amp, width, x_half, y_half = ranges[task]
    base = paper_field(name)
    episodes = heldout_episodes(task, 300)
    a = np.array([Profile.of(e.field.p1).offset / Profile.of(base.p1).offset for e in episodes])
    w = np.array([e.field.p4 / base.p4 for e in episodes])

    def offsets(source):
        centre = Profile.of(getattr(base, source)).offset
        return np.array([Profile.of(getattr(e.field, source)).offset - centre for e in episodes])

    x, y = offsets("x_p"), offsets("y_p")
    spans = [(a, amp), (w, width), (x, (-x_half, x_half))]
    if y_half:
        spans.append((y, (-y_half, y_half)))
    else:  # the moving source is offset in x alone
        assert np.all(y == 0.0)
    for values, (lo, hi) in spans:
        span = hi - lo
        assert lo <= values.min() < lo + 0.05 * span and hi - 0.05 * span < values.max() <= hi
    start = np.array([e.start for e in episodes])
    box = split_task_kwargs(task, {})[0].start_box()
    assert np.all((start[:, :3] >= box[:, 0]) & (start[:, :3] <= box[:, 1]))
    yaw = start[:, 3]
    assert -np.pi <= yaw.min() < -0.9 * np.pi and 0.9 * np.pi < yaw.max() < np.pi


def test_evaluate_flies_the_scripted_policy_with_its_options(capsys):
    short = {"episodes": 2, "max_episode_steps": 20}
    report = evaluate("PlumeFollowing", "scripted", policy_kwargs={"descent": "trend"}, **short)
    assert report["policy_kwargs"] == {"descent": "trend"}
    assert evaluate("PlumeFollowing", "scripted", **short)["policy_kwargs"] == {}
    # A bad or unknown option is named before any episode is flown; a learned or random policy
    # has no scripted options.
    args = ["evaluate", "PlumeFollowing", "--episodes", "2", "--workers", "1", "--policy-kwargs"]
    for bad, match in [('{"descent": "up"}', "descent must be one of"),
                       ('{"decsent": "trend"}', "decsent"),
                       ("[1]", "--policy-kwargs must be a JSON object"),
                       ("{bad", "must be a JSON object, got '{bad' (")]:  # fmt: skip
        assert main(args + [bad]) == 2
        assert match in capsys.readouterr().err
    assert main(["evaluate", "Plume", "--episodes", "1"]) == 2  # before any episode
    assert "unknown task 'Plume'; known: ['SourceSeeking'," in capsys.readouterr().err
    with pytest.raises(ValueError, match="scripted policy's options"):
        evaluate("PlumeFollowing", "random", episodes=1, policy_kwargs={"descent": "trend"})


def test_evaluate_rejects_a_folder_that_is_not_a_run(tmp_path, capsys):
    assert main(["evaluate", "SourceSeeking", "--policy", str(tmp_path)]) == 2
    assert "not a run folder" in capsys.readouterr().err
    for bad in (3, None):  # from Python: Path()'s TypeError
        with pytest.raises(ValueError, match=r"^policy must be 'scripted', 'random' or a run "):
            evaluate("SourceSeeking", bad)


def test_field_sampler_draws_a_field_per_episode_from_the_env_generator():
    from policies.heldout import FieldSampler

    env = gym.make("an_envs/SourceSeeking-v0", field_sampler=FieldSampler("SourceSeeking"))
    widths = []
    for seed in (1, 2, 1):
        env.reset(seed=seed)
        widths.append(env.unwrapped.engine.field.p4)
    assert widths[0] == widths[2] != widths[1]  # same seed, same field
    # The judge reads each episode's own field: the progress toward its source.
    eng = env.unwrapped.engine
    for seed in (3, 4):
        env.reset(seed=seed)
        source = np.append(eng.field.axis(0.0), 0.0)
        assert np.linalg.norm(source) > 1.0  # held out from the default's source at the origin
        before = np.linalg.norm(eng.truth.point[0] - source)
        _, reward, _, _, _ = env.step(np.full(3, 0.5, np.float32))
        after = np.linalg.norm(eng.truth.point[0] - source)
        assert reward == pytest.approx((before - after) / (eng.task.speed * eng.dt), abs=1e-9)
    with pytest.raises(ValueError, match="field_sampler"):
        gym.make_vec("an_envs/SourceSeeking-v0", num_envs=2,
                     field_sampler=FieldSampler("SourceSeeking"),
                     vectorization_mode="vector_entry_point")  # fmt: skip


def test_randomized_training_env_gives_each_cluster_its_own_field():
    from policies.train import make_training_env

    venv = make_training_env("SourceSeeking", 3, 7, randomize_fields=True, max_episode_steps=5)
    venv.reset()
    widths = {e.unwrapped.engine.field.p4 for e in venv.venv.envs}
    assert len(widths) == 3


def test_evaluation_workers_give_the_same_report():
    one = evaluate("SourceSeeking", "scripted", episodes=2, max_episode_steps=50)
    two = evaluate("SourceSeeking", "scripted", episodes=2, max_episode_steps=50, workers=2)
    assert one == two


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_off_policy_algorithms_train_and_evaluate(tmp_path, algo):
    out = tmp_path / algo
    train("SourceSeeking", algo=algo, timesteps=300, n_envs=2, seed=1, out=out,
          max_episode_steps=50, env_kwargs=QUIET, progress_bar=False, checkpoint_every=0,
          hyper={"learning_starts": 100, "buffer_size": 1000})  # fmt: skip
    assert {p.name for p in out.iterdir()} == {"model.zip", "vecnormalize.pkl", "config.json"}
    report = evaluate("SourceSeeking", str(out), episodes=1, max_episode_steps=20)
    assert report["per_episode"][0]["steps"] == 20


def test_randomized_per_drone_training_env_draws_a_field_per_cluster():
    pytest.importorskip("supersuit")
    from policies.train import make_training_env

    venv = make_training_env("SourceSeeking", 3, 7, per_drone=True, randomize_fields=True,
                             max_episode_steps=5)  # fmt: skip
    venv.reset()
    pz_envs = [v.par_env for v in venv.venv.venv.venv.vec_envs]
    widths = {e.engine.field.p4 for e in pz_envs}
    assert len(widths) == 3


def test_per_drone_training_env_answers_sb3s_attribute_calls_per_drone():
    # SuperSuit's SB3 wrapper asks its ConcatVecEnv for get_attr, which it lacks: SB3's own
    # get_attr("render_mode") at construction warned, and every later call raised.
    pytest.importorskip("supersuit")
    import warnings

    from policies.train import make_training_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        venv = make_training_env("SourceSeeking", 2, 0, per_drone=True, max_episode_steps=5)
    assert venv.num_envs == 8 and venv.render_mode is None
    assert venv.get_attr("max_cycles") == [5] * 8
    copies = [v.par_env for v in venv.venv.venv.venv.vec_envs]
    assert venv.get_attr("engine", indices=[3, 4]) == [copies[0].engine, copies[1].engine]
    assert venv.get_attr("possible_agents", indices=7) == [copies[1].possible_agents]
    # A method runs once per cluster, its result given to each of that cluster's drones asked.
    calls = []
    copies[0].count_call = lambda: calls.append(0) or "c0"
    copies[1].count_call = lambda: calls.append(1) or "c1"
    assert venv.env_method("count_call", indices=[2, 3, 5]) == ["c0", "c0", "c1"]
    assert calls == [0, 1]
    with pytest.raises(AttributeError, match="share one env"):
        venv.set_attr("max_cycles", 9)
    assert venv.get_attr("max_cycles") == [5] * 8


def test_adapter_takes_sb3s_per_env_starts_as_one_row_per_cluster():
    venv = ClusterSB3VecEnv("SourceSeeking", 3, max_episode_steps=5, **QUIET)
    starts = [(0.0, 0.0, 300.0), (50.0, 0.0, 300.0), (100.0, -20.0, 250.0)]
    venv.set_options([{"start": s} for s in starts])
    venv.reset()
    np.testing.assert_allclose(venv.venv.unwrapped.engine.truth.cluster[:, :3], starts, atol=1e-9)
    venv.set_options({"start": starts[2]})  # one dict: the same start for every env
    venv.reset()
    np.testing.assert_allclose(venv.venv.unwrapped.engine.truth.cluster[:, :3],
                               [starts[2]] * 3, atol=1e-9)  # fmt: skip
    for bad, match in [([{"start": starts[0]}, {}, {}], "give every env a 'start', or none"),
                       ([{"start": s, "x": i} for i, s in enumerate(starts)],
                        r"unknown reset option\(s\) \['x'\]"),
                       ([{"start": (0.0, 0.0)}] + [{"start": s} for s in starts[1:]],
                        "rows of one length"),
                       ([{"start": s} for s in starts[:2]],
                        r"set_options needs one dict per env \(3\), got 2")]:  # fmt: skip
        venv.set_options(bad)
        with pytest.raises(ValueError, match=match):
            venv.reset()
