"""Fig. 23's mission on straight synthetic plumes: eq 23's descent against robot 1's trend.

    python examples/line_plume_descent.py [--seeds 0 1 2 3 4 5]

Flies three ``an_envs.fields.LinePlume`` s from ``(20, 5, 60)`` m, yaw 0.2 rad: the one
``tests/test_baselines.py`` flies (400 m, falling linearly from its source to its end), a
steeper one (600 m, twice the strength), and one of constant strength for 300 m that then falls
to zero over its last 100 m (``taper=100``). Each with ``descent="ring"`` (eq 23, the default)
and ``descent="trend"`` (robot 1's readings), the env's judge out of reach, for up to 400 s.
Each run prints where the cluster point ended along the axis (x in m; the source is at 0, the
end at the length), then ``B`` if the policy's Transition B ended it (``-`` if not), and when.
docs/paper-notes.md quotes it.
"""

from __future__ import annotations

import argparse

import gymnasium as gym

import an_envs  # noqa: F401  (registers the envs)
from an_envs.fields import LinePlume
from baselines import PlumeState, for_env

PLUMES = {
    "test plume (400 m)": LinePlume(source=(0.0, 0.0, 60.0), length=400.0, p1=150.0, width=30.0),
    "steeper (600 m)": LinePlume(source=(0.0, 0.0, 60.0), length=600.0, p1=300.0, width=30.0),
    "flat, then 100 m of fall": LinePlume(
        source=(0.0, 0.0, 60.0), length=400.0, p1=150.0, width=30.0, taper=100.0
    ),
}
STEPS = 4000  # 400 s


def fly(plume: LinePlume, descent: str, seed: int) -> tuple[float, bool, float]:
    """``(x at the end, ended by the policy's B, time)`` of one run."""
    env = gym.make("an_envs/PlumeFollowing-v0", field=plume, min_follow=1e9,
                   max_episode_steps=STEPS)  # fmt: skip
    obs, _ = env.reset(seed=seed, options={"start": [20.0, 5.0, 60.0, 0.2]})
    policy = for_env(env, policy_kwargs={"descent": descent})
    engine = env.unwrapped.engine
    steps, ended = 0, False
    while steps < STEPS and not ended:
        obs, *_ = env.step(policy.predict(obs)[0])
        steps += 1
        ended = policy.machine.state[0] == PlumeState.DONE
    return float(engine.truth.point[0, 0]), bool(ended), steps * engine.dt


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5])
    args = parser.parse_args(argv)
    for name, plume in PLUMES.items():
        for descent in ("ring", "trend"):
            runs = [fly(plume, descent, seed) for seed in args.seeds]
            cells = " ".join(f"{x:.0f}{'B' if b else '-'}@{t:.0f}s" for x, b, t in runs)
            print(f"{name:26s} {descent:6s} {cells}")


if __name__ == "__main__":
    main()
