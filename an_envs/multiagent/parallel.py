"""PettingZoo Parallel environments: every drone of the cluster is an agent.

One class serves all five tasks; the ``<task>_v0`` modules bind it to a task. Agents are
``uav_0 ... uav_{n-1}``. Each drone observes its own noisy GPS position and reading, plus what the
cluster shares on its synchronised sensor clock: the other drones' measured positions relative to
its own and their readings, the mission parameters and, with ``shared_gradient=True``
(default), the cluster's eq 9 gradient estimate, which every drone can compute from the shared
positions and readings (the same normalised vector the cluster-level observation carries).
Actions are a drone's ``(vx, vy, vz, yaw rate)`` in ``[-1, 1]^4`` scaled by the task's
``speed`` and ``rot_speed``: ``control="residual"`` (default) adds them to the cluster
controller's command for that drone while eq 8 holds the formation, ``control="direct"`` uses
them alone. The team reward is the
task's reward, shared; ``formation_weight`` adds a per-agent term, minus the weight times the
mean normalised true error of the formation lengths that drone belongs to, and
``consensus_weight`` another, minus the weight times the mean squared difference between the
drone's action and the team's mean action (each weight at most ``MAX_WEIGHT``, 1e6). An
episode truncates after ``max_cycles`` steps (default: the task's
``an_envs.envs.MAX_EPISODE_STEPS``, set for ``dt = 0.1 s``; with another ``dt`` give
``max_cycles`` for the same sim time). Other keyword arguments are the single-cluster env's
(``help(an_envs.envs.SourceSeekingEnv)``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from .._validation import as_numbers, at_most, choice, count, flag, non_negative, real_numbers
from .._validation import options as options_dict  # reset() takes an argument named options
from ..envs import MAX_EPISODE_STEPS
from ..envs.engine import OBS_BOUND, TaskEngine
from ..envs.viewer import Renderer

#: Robots (0-based) that each formation length involves, per cluster size.
LENGTH_MEMBERS = {
    4: ((0, 1), (0, 2), (0, 1, 2, 3)),  # L12, L13, LB4 (B is the centroid of 1-3)
    9: ((0, 1), (1, 2), (0, 3), (3, 4), (0, 5), (5, 6), (0, 7), (7, 8)),
}


class UnknownAgentError(KeyError, ValueError):
    """A space asked for an agent the env does not have.

    A ``KeyError``, as PettingZoo's own envs raise from their dicts of spaces, and a
    ``ValueError``, as every other bad argument here is; its message names the agent and the
    env's agents, where a bare ``KeyError`` printed the name alone.
    """

    def __init__(self, agent: Any, agents: list[str]) -> None:
        super().__init__(agent)
        self.message = f"unknown agent {agent!r}; the agents: {agents}"

    def __str__(self) -> str:  # KeyError's own would print the message in quotes
        return self.message


#: Largest ``formation_weight`` or ``consensus_weight``: a million times the task's reward, far
#: past any weight that leaves that reward a say. At 1e308 a drone whose lengths were 1.8 times
#: their nominal off had a reward of -inf.
MAX_WEIGHT = 1e6


class ClusterParallelEnv(ParallelEnv):
    """A cluster task with one agent per drone (PettingZoo Parallel API)."""

    metadata = {
        "render_modes": ["rgb_array", "human"],
        "name": "an_envs_cluster",
        "is_parallelizable": True,
    }

    def __init__(
        self,
        task: str = "SourceSeeking",
        control: str = "residual",
        formation_weight: float = 0.0,
        shared_gradient: bool = True,
        consensus_weight: float = 0.0,
        max_cycles: int | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be 'rgb_array', 'human' or None, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.control = choice("control", control, ("residual", "direct"))
        self.formation_weight = non_negative("formation_weight", formation_weight)
        self.shared_gradient = flag("shared_gradient", shared_gradient)
        self.consensus_weight = non_negative("consensus_weight", consensus_weight)
        at_most("formation_weight", self.formation_weight, MAX_WEIGHT)
        at_most("consensus_weight", self.consensus_weight, MAX_WEIGHT)
        if "action_mode" in kwargs:
            raise TypeError(
                "the PettingZoo envs take per-drone actions; action_mode does not apply"
            )
        if "obs_mode" in kwargs:
            raise TypeError(
                "the PettingZoo envs give each drone its own flat observation; obs_mode does "
                "not apply"
            )
        self.engine = TaskEngine(task, 1, action_mode="robot", **kwargs)
        self.engine.check_control_period(self.control == "residual")
        self.max_cycles = (
            MAX_EPISODE_STEPS[task] if max_cycles is None else count("max_cycles", max_cycles)
        )
        n = self.engine.kin.n_robots
        self.n = n
        self.possible_agents = [f"uav_{i}" for i in range(n)]
        self.agents: list[str] = []
        before_action = 3 + 1 + 3 * (n - 1) + (n - 1) + 4  # own, others', mission (see below)
        self._prev_columns = slice(before_action, before_action + 4)  # each row's previous action
        size = before_action + 4 + (3 if shared_gradient else 0)
        self._obs_space = {a: spaces.Box(-OBS_BOUND, OBS_BOUND, (size,), np.float32)
                           for a in self.possible_agents}  # fmt: skip
        self._act_space = {a: spaces.Box(-1.0, 1.0, (4,), np.float32) for a in self.possible_agents}
        self.state_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (5 * n + 1,), np.float32)
        self._np_random = None
        # Index arrays, built once: each length's members, and each drone's others in order.
        self._members = tuple(np.array(m) for m in LENGTH_MEMBERS[n])
        self._others = np.array([[j for j in range(n) if j != i] for i in range(n)])
        self._observed: np.ndarray | None = None  # the agents' rows at the last sample ...
        self._observed_key: tuple | None = None  # ... and the sample and mission they are of
        self._renderer = Renderer(self.engine, render_mode)

    def observation_space(self, agent: str) -> spaces.Box:
        try:
            return self._obs_space[agent]
        except (KeyError, TypeError):  # TypeError: an unhashable name, a list say
            raise UnknownAgentError(agent, self.possible_agents) from None

    def action_space(self, agent: str) -> spaces.Box:
        try:
            return self._act_space[agent]
        except (KeyError, TypeError):
            raise UnknownAgentError(agent, self.possible_agents) from None

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        # Other options are ignored, not refused: PettingZoo's parallel_api_test resets with
        # options={"options": 1} to check that any options dict is taken.
        given = options_dict("options", options, "reset options")
        start = self.engine.parse_start(given.get("start"))  # before the reseed
        if seed is not None or self._np_random is None:
            self._np_random, _ = seeding.np_random(seed)
        self.engine.reset(self._np_random, start=start, start_checked=True)
        self.agents = list(self.possible_agents)
        self.cycles = 0
        self._renderer.on_reset(self.engine)
        info = {k: np.asarray(v)[0] for k, v in self.engine.reset_info().items()}
        return self._observations(), {a: dict(info) for a in self.agents}

    def check_action(self, agent: str, action) -> np.ndarray:
        """``agent``'s action as a finite ``(4,)`` float array; else ``ValueError`` naming it."""
        a = as_numbers(f"action for {agent}", action, what="4 numbers")
        if a.shape != (4,):
            raise ValueError(f"action for {agent} must have shape (4,), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action for {agent} has a non-finite entry: {a.tolist()}")
        return a

    def step(self, actions: dict[str, np.ndarray]) -> tuple[
        dict[str, np.ndarray], dict[str, float], dict[str, bool], dict[str, bool],
        dict[str, dict[str, Any]],
    ]:  # fmt: skip
        if not self.agents:
            raise RuntimeError("step() called before reset() or after the episode ended")
        if not isinstance(actions, dict):
            raise ValueError(
                f"actions must be a dict of one action per agent, keyed by {self.agents}; "
                f"got a {type(actions).__name__}"
            )
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"missing actions for agent(s) {missing}")
        unknown = [a for a in actions if a not in self.agents]
        if unknown:  # a misspelt agent's action would otherwise be dropped without a word
            raise ValueError(f"actions for unknown agent(s) {unknown}; the agents: {self.agents}")
        stacked = self._checked_actions(actions)
        reward, terminated, truncated, info = self.engine.step_robots_one(
            stacked, residual=self.control == "residual"
        )
        self.cycles += 1
        self._renderer.on_step(self.engine)
        per_agent = self._formation_terms() + self._consensus_terms(stacked)
        # max_cycles truncates as gym.make's TimeLimit does, terminated or not, so that every
        # front ends a task alike (PettingZoo's butterfly envs do the same; MPE2 lets a success
        # on the last cycle terminate only).
        timeout = truncated or self.cycles >= self.max_cycles
        obs = self._observations()
        rewards = {a: reward + per_agent[i] for i, a in enumerate(self.agents)}
        terms = {a: terminated for a in self.agents}
        truncs = {a: timeout for a in self.agents}
        infos = {a: dict(info) for a in self.agents}
        if terminated or timeout:
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def _checked_actions(self, actions: dict) -> np.ndarray:
        """The agents' actions as a finite ``(n, 4)`` array, in agent order.

        Checked all at once; only if that fails are they checked one by one, so that the error
        names the agent (``check_action``).
        """
        try:
            stacked = real_numbers([actions[agent] for agent in self.agents])
        except (TypeError, ValueError):
            stacked = None
        if stacked is None or stacked.shape != (self.n, 4) or not np.isfinite(stacked).all():
            return np.stack([self.check_action(agent, actions[agent]) for agent in self.agents])
        return stacked

    def _formation_terms(self) -> np.ndarray:
        if not self.formation_weight:
            return np.zeros(self.n)
        eng = self.engine
        idx = eng.kin.length_index
        err = np.abs(eng.truth.cluster[0, idx] - eng.targets[0, idx]) / eng.nominal[idx]
        total, count = np.zeros(self.n), np.zeros(self.n)
        for e, members in zip(err, self._members):
            total[members] += e
            count[members] += 1
        return -self.formation_weight * total / np.maximum(count, 1)

    def _consensus_terms(self, actions: np.ndarray) -> np.ndarray:
        # Identical velocity residuals translate the formation without distorting it, so the
        # per-agent term penalises each drone's departure from the team's mean action.
        if not self.consensus_weight:
            return np.zeros(self.n)
        spread = actions - actions.mean(axis=0)
        return -self.consensus_weight * np.mean(spread * spread, axis=-1)

    def _observations(self) -> dict[str, np.ndarray]:
        eng = self.engine
        n = self.n
        prev = eng.prev_action[0].reshape(n, 4)
        # Every part of a row but the previous action derives from the sensor samples (1 Hz by
        # default) and the mission, so the rows are built again only when the engine's
        # observed_key changes, as its own observation is; a step writes the previous actions,
        # in [-1, 1] and so never clipped, into a copy.
        key = eng.observed_key()
        if self._observed_key != key:
            meas = eng.sim.measurement
            centre, half = eng.task.centre, eng.task.half_size
            pos, readings = meas.pos[0], meas.reading[0] / eng.reading_scale
            mission = np.array([eng.task.s_des / eng.reading_scale, *eng.task.n_hat])
            others = self._others
            shared = eng.measured_gradient[0] if self.shared_gradient else np.zeros(0)
            # Every agent's row at once (row i is drone i's view; the same arithmetic, element
            # by element, as one agent at a time, in a tenth of the NumPy calls).
            rows = np.concatenate([
                (pos - centre) / half, readings[:, None],
                ((pos[others] - pos[:, None]) / eng.length_scale).reshape(n, -1),
                readings[others], np.broadcast_to(mission, (n, mission.size)), prev,
                np.broadcast_to(shared, (n, shared.size)),
            ], axis=1)  # fmt: skip
            self._observed = np.clip(rows, -OBS_BOUND, OBS_BOUND).astype(np.float32)
            self._observed_key = key
        rows = self._observed.copy()
        rows[:, self._prev_columns] = prev
        return {agent: rows[i] for i, agent in enumerate(self.possible_agents)}

    def state(self) -> np.ndarray:
        """Global state: true positions, headings, readings and the sim time.

        Positions normalised to the workspace, headings over pi, readings over the reading
        scale, the time over 1000 s.
        """
        eng = self.engine
        if eng.truth is None:
            raise RuntimeError("state() called before reset()")
        centre, half = eng.task.centre, eng.task.half_size
        st = eng.sim.state
        vec = np.concatenate([
            ((st.pos[0] - centre) / half).ravel(), st.yaw[0] / np.pi,
            eng.truth.readings[0] / eng.reading_scale, [eng.sim.t[0] / 1000.0],
        ])  # fmt: skip
        return np.clip(vec, -OBS_BOUND, OBS_BOUND).astype(np.float32)

    def render(self) -> np.ndarray | None:
        return self._renderer.render()

    def close(self) -> None:
        self._renderer.close()
