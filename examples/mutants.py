"""Hand-made mutants of what users rely on: does some test fail for each?

    python examples/mutants.py [--only 0,3,7-9] [--list] [--killers examples/mutant_killers.json]

A test suite that passes says nothing about the behaviour no test looks at. Each entry of
:data:`MUTANTS` changes one line of the package (or of a shipped scenario file) the way a
plausible slip would (a reward term dropped or rescaled, ``>=`` for ``>``, a count that is not
reset, a check of every run made a check of any, a sign flipped, a table's number changed), and
names the test files that should notice. For each, this writes the change into the working
tree, runs ``pytest -x`` on those files, puts the file back (also on Ctrl-C or SIGTERM) and prints
``KILLED`` (a test failed) or ``SURVIVED`` (none did: a gap in the tests, or a change that
computes the same thing). The last line counts both.

With ``--killers FILE``, the run records in ``FILE`` (JSON) the first test that failed under
each mutant, and on a later run with the same file runs that one test first: if it still
fails, the mutant is killed without running the rest of its files, which is most of a run's
time; if it passes, its files run in full, as without the option, and the new killer is
recorded. Before any mutant, the recorded tests run once on the code as it is, and the run
stops if one fails there: a test that fails anyway would kill every mutant it is first for.
An entry counts only for the mutant it was recorded for (its file and both texts), so the
list can change under a file. ``examples/mutant_killers.json`` holds the killers of the last
full run (``docs/testing.md`` says when it ran).

It edits tracked files in place, so it refuses to start if any file it would mutate has
uncommitted changes: ``git checkout`` then always restores it. ``tests/test_bench.py`` checks
that every mutant still applies to the code as it is (its text occurs exactly once), so the
list cannot drift silently, and that no two leave a file the same. That check skips itself
while a mutant is in place (this sets :data:`MUTATED` in the tests' environment): it would
fail there whatever the mutant did, and so "kill" every mutant run with that file.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: Set in the tests' environment while a mutant is in place.
MUTATED = "AN_ENVS_MUTANT_IN_PLACE"

ENVS = "tests/test_envs.py"
ZOO = "tests/test_multiagent.py"
MISSIONS = "tests/test_missions.py tests/test_baselines.py"
BASELINES = "tests/test_baselines.py"
POLICIES = "tests/test_policies.py"
SCENARIOS = "tests/test_scenarios_cli.py"
FIELDS = "tests/test_fields.py"
DATA = "an_envs/scenarios/data"  # the shipped scenarios
BENCH = "tests/test_bench.py"
BACKENDS = "tests/test_backends.py"
DRAWS = "tests/test_draw_ahead.py"
KINEMATICS = "tests/test_kinematics.py"
CONTROLLER = "tests/test_controller.py"
GRADIENT = "tests/test_gradient.py"
SIM = "tests/test_sim.py"
SENSORS = "tests/test_sensors.py"
WIND = "tests/test_wind.py"
DYNAMICS = "tests/test_dynamics.py"
RENDER = "tests/test_render_and_fuzz.py"
CHECKS = f"tests/test_validation.py {ENVS} {SIM} {RENDER} {FIELDS} {ZOO} tests/test_dynamics.py"

#: ``(file, the text it has, the text the mutant puts there, the tests that should notice)``.
MUTANTS: tuple[tuple[str, str, str, str], ...] = (
    # The envs' ends and bookkeeping.
    ("an_envs/envs/engine.py", "terminated = success | out", "terminated = success",
     f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", "reward = reward + self._penalty * out", "reward = reward",
     f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", "else self.steps >= self.max_steps",
     "else self.steps > self.max_steps", f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", "        self.prev_action[mask] = 0.0\n", "", f"{ENVS} {ZOO}"),
    ("an_envs/envs/vector_env.py", "            reward = np.where(done_before, 0.0, reward)\n",
     "", ENVS),
    ("an_envs/envs/vector_env.py",
     "truncated = truncated | (self.engine.steps >= self.max_episode_steps)",
     "truncated = truncated | ((self.engine.steps >= self.max_episode_steps) & ~terminated)",
     ENVS),
    ("an_envs/envs/vector_env.py",
     '            info["final_obs"], info["_final_obs"] = final_obs, done',
     '            info["final_obs"], info["_final_obs"] = obs, done',
     f"{ENVS} tests/test_policies.py"),
    ("policies/sb3_vec_env.py",
     'infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])',
     'infos[i]["TimeLimit.truncated"] = bool(truncated[i])', "tests/test_policies.py"),
    ("an_envs/multiagent/parallel.py",
     "        timeout = truncated or self.cycles >= self.max_cycles\n",
     "        timeout = truncated or (self.cycles >= self.max_cycles and not terminated)\n", ZOO),
    # The rewards and successes each task documents.
    ("an_envs/envs/tasks.py", "self.hold = hold = np.where(arrived, self.hold + dt, 0.0)",
     "self.hold = hold = np.where(arrived, self.hold + 2 * dt, 0.0)", ENVS),
    ("an_envs/envs/tasks.py", "self.hold = hold = np.where(arrived, self.hold + dt, 0.0)",
     "self.hold = hold = np.where(arrived, self.hold + dt, self.hold)", ENVS),
    ("an_envs/envs/tasks.py", "progress = (d_prev - d) / (self.speed * dt)",
     "progress = (d_prev - d) / (self.speed)", ENVS),
    ("an_envs/envs/tasks.py", "        self.hold = np.where(on, self.hold + dt, 0.0)",
     "        self.hold = np.where(on, self.hold + dt, self.hold)", ENVS),
    ("an_envs/envs/tasks.py",
     "        success = on & (self.hold >= self.hold_time - 1e-9)  # on, too, for hold_time 0",
     "        success = on & (self.hold > self.hold_time + 1.0)  # on, too, for hold_time 0", ENVS),
    ("an_envs/envs/tasks.py",
     '            1.0 * events["slice_completed"] + 0.2 * events["surface_reached"]',
     '            1.0 * events["slice_completed"] + 0.5 * events["surface_reached"]', ENVS),
    ("an_envs/envs/tasks.py", "np.minimum(err / self._error_unit, 10.0)",
     "np.minimum(err / self._error_unit, 1.0)", ENVS),
    ("an_envs/envs/tasks.py", "        follow = _where(straddling, moved / step, -0.1)",
     "        follow = _where(straddling, moved / step, 0.0)", ENVS),
    ("an_envs/envs/tasks.py", "(r_prev - r) / step) + 2.0 * newly",
     "(r_prev - r) / step) + 2.0 * acquired", ENVS),
    ("an_envs/envs/tasks.py",
     "        success = counted & (prom < self.s_term) & (progress >= self.min_follow)",
     "        success = counted & (prom < self.s_term)", f"{ENVS} tests/test_missions.py"),
    ("an_envs/envs/tasks.py", "        yaw = rng.uniform(-np.pi, np.pi, size=count)",
     "        yaw = rng.uniform(0.0, np.pi, size=count)", ENVS),
    ("an_envs/multiagent/parallel.py",
     "        return -self.formation_weight * total / np.maximum(count, 1)",
     "        return -self.formation_weight * total", ZOO),
    ("an_envs/multiagent/parallel.py", "        spread = actions - actions.mean(axis=0)",
     "        spread = actions", ZOO),
    # What the agents observe.
    ("an_envs/envs/engine.py", '            "attitude": C[:, 3:6] / np.pi,',
     '            "attitude": C[:, 3:6],', ENVS),
    ("an_envs/envs/engine.py", '            "readings": meas.reading[rows] / S,',
     '            "readings": meas.reading[rows],', ENVS),
    ("an_envs/envs/engine.py", '            "shape_error": shape_err / self._shape_scale,',
     '            "shape_error": shape_err,', ENVS),
    ("an_envs/envs/engine.py", '"true_readings": truth.readings,\n        }\n        info',
     '"true_readings": truth.readings * 1.0001,\n        }\n        info', f"{ENVS} {ZOO}"),
    ("an_envs/multiagent/parallel.py", "        rows[:, self._prev_columns] = prev", "", ZOO),
    ("an_envs/multiagent/parallel.py", "(pos - centre) / half, readings[:, None],",
     "(pos - centre) / half, readings[:, None] * 0.5,", ZOO),
    ("an_envs/multiagent/parallel.py", "readings[others], np.broadcast_to(mission",
     "readings[:, None].repeat(n - 1, axis=1), np.broadcast_to(mission", ZOO),
    # The physics (eqs 2, 3, 8, the gusts and the sensors).
    ("an_envs/dynamics.py", "math.sqrt(thrust / (2.0 * rho * area))",
     "math.sqrt(thrust / (rho * area))", "tests/test_dynamics.py"),
    ("an_envs/dynamics.py", "    fz = ku2 * uz + kd * wz", "    fz = ku2 * uz",
     "tests/test_dynamics.py tests/test_sim.py"),
    ("an_envs/controller.py", "np.where(velocity_mask, velocity_gains * vel_err,",
     "np.where(velocity_mask, position_gains * vel_err,", "tests/test_controller.py"),
    ("an_envs/wind.py", "            self._to_gusts[j + 1, :, j] = own",
     "            self._to_gusts[j + 1, :, j] = 0.5 * own", "tests/test_wind.py tests/test_sim.py"),
    ("an_envs/wind.py", "    return gusts.reshape((B, to_gusts.shape[1] // 3, 3)) + mean",
     "    return gusts.reshape((B, to_gusts.shape[1] // 3, 3))",
     "tests/test_wind.py tests/test_sim.py"),
    ("an_envs/sensors.py", "    return vel + noise[..., :3], yaw_rate + noise[..., 3]",
     "    return vel + noise[..., :3], yaw_rate", "tests/test_sensors.py tests/test_sim.py"),
    ("an_envs/sensors.py", "[c.gps_sigma] * 3 + [c.yaw_sigma, self.scalar_sigma]",
     "[c.gps_sigma] * 3 + [c.yaw_sigma, 2 * self.scalar_sigma]",
     "tests/test_sensors.py tests/test_sim.py"),
    ("an_envs/sensors.py", "[c.gps_sigma] * 3 + [c.yaw_sigma, self.scalar_sigma]",
     "[c.gps_sigma] * 2 + [0.0, c.yaw_sigma, self.scalar_sigma]",
     "tests/test_sensors.py tests/test_sim.py"),
    # The mission logic the envs judge by and the baselines steer by (eqs 15, 17-22, 27).
    ("an_envs/missions.py", "on_surface = np.abs(p.s_des - s_cluster) < p.s_threshold",
     "on_surface = np.abs(p.s_des - s_cluster) < 2 * p.s_threshold", MISSIONS),
    ("an_envs/missions.py", "self.n_des = np.where(reached, proj, self.n_des)",
     "self.n_des = np.where(reached, proj + p.delta_n, self.n_des)", MISSIONS),
    ("an_envs/missions.py", "on_plane = np.abs(self.n_des - proj) < p.n_threshold",
     "on_plane = np.abs(self.n_des - proj) < 10 * p.n_threshold", MISSIONS),
    ("an_envs/missions.py", "start = waiting & on_surface & on_plane",
     "start = waiting & on_plane", MISSIONS),
    ("an_envs/missions.py", "done_slice = closing & (delta < p.delta_threshold)",
     "done_slice = closing", MISSIONS),
    ("an_envs/missions.py", "self.n_des + p.delta_n, self.n_des)",
     "self.n_des - p.delta_n, self.n_des)", MISSIONS),
    ("an_envs/missions.py", "                self.started &= ~done_slice\n", "", MISSIONS),
    ("an_envs/missions.py", "(cos_gamma > self._cos_gamma)",
     "(np.abs(cos_gamma) > self._cos_gamma)", MISSIONS),
    ("an_envs/missions.py", "            complete = mapping & aligned\n",
     "            complete = aligned\n", MISSIONS),
    ("an_envs/missions.py", "self._full_turn = 2.0 * np.pi - params.rho_threshold",
     "self._full_turn = np.pi - params.rho_threshold", MISSIONS),
    ("an_envs/missions.py", "moving = self.started & (length >= self.params.min_chord)",
     "moving = self.started & (length > 0.0)", MISSIONS),
    ("an_envs/missions.py", "self.turned = self.turned + turn",
     "self.turned = self.turned + np.abs(turn)", MISSIONS),
    ("an_envs/missions.py", '"anchor", "slices"):  # fmt: skip',
     '"anchor"):  # fmt: skip', MISSIONS),
    ("an_envs/missions.py", "return readings[..., 0] - readings[..., 1:9:2].max(axis=-1)",
     "return readings[..., 0] - readings[..., 1:9].max(axis=-1)", MISSIONS),
    ("an_envs/missions.py", "return s1 - max(s2, s4, s6, s8)", "return s1 - max(s2, s4, s6)",
     MISSIONS),
    # The primitives (eqs 11-16, 23-24, 29) and the scripted missions (Figs. 15, 23).
    ("baselines/primitives.py",
     "    v = d_orbit * tangent + K_surf * (s_des - s_cluster)[..., None] * gradient",
     "    v = d_orbit * tangent + K_surf * (s_cluster - s_des)[..., None] * gradient",
     BASELINES),
    ("baselines/primitives.py", "         + K_n * (n_des - proj)[..., None] * n)",
     "         + K_n * (proj - n_des)[..., None] * n)", BASELINES),
    ("baselines/primitives.py", "    tangent = unit(cross(gradient, n_hat))",
     "    tangent = unit(cross(n_hat, gradient))", BASELINES),
    ("baselines/primitives.py", "(s8 + s9) / 2 - (s6 + s7) / 2)",
     "(s6 + s7) / 2 - (s8 + s9) / 2)", BASELINES),
    ("baselines/primitives.py", "_sign((s8 - s6) + (s9 - s7))]",
     "_sign((s6 - s8) + (s7 - s9))]", BASELINES),
    ("baselines/primitives.py", "    d[..., 0] = np.where(ascend, -d[..., 0], d[..., 0])\n",
     "", BASELINES),
    ("baselines/primitives.py", "pitch, yaw = (s7 - s9) - (s6 - s8), (s3 - s5) - (s2 - s4)",
     "pitch, yaw = (s7 - s9) + (s6 - s8), (s3 - s5) - (s2 - s4)", BASELINES),
    ("baselines/primitives.py", "    return gain * (hold - position) / speed",
     "    return gain * (hold - position)", BASELINES),
    ("baselines/primitives.py", 'return np.einsum("...i,...ij->...j", v_cluster, axes)',
     'return np.einsum("...i,...ji->...j", v_cluster, axes)', BASELINES),
    ("baselines/state_machine.py", "            self.state[hit] = int(target)",
     "            self.state[mask] = int(target)", BASELINES),
    ("baselines/policies.py", "            self.hold_position[ended] = p_b[ended]\n", "",
     BASELINES),
    ("baselines/policies.py",
     "            (diff < self.delta_threshold) & (prom > self.s_prom) & aligned,",
     "            (diff < self.delta_threshold) & (prom > self.s_prom),", BASELINES),
    ("baselines/policies.py", "(prom > 0) & (prom < self.s_term) & centred, t)",
     "(prom > 0) & (prom < self.s_term), t)", BASELINES),
    ("baselines/policies.py", "        self.hold[lost | ended] = att[lost | ended]",
     "        self.hold[ended] = att[ended]", BASELINES),
    ("baselines/policies.py", "        return np.arctan2(-d[..., 1], -d[..., 0])",
     "        return np.arctan2(d[..., 1], d[..., 0])", BASELINES),
    ("baselines/policies.py", "        self.along[rose] = -self.along[rose]", "", BASELINES),
    ("baselines/policies.py", "(pitch >= self.pitch_limit) & (rates[:, 1] > 0)",
     "(pitch >= self.pitch_limit) & (rates[:, 1] < 0)", BASELINES),
    ("baselines/policies.py", "        self.waypoint = self.waypoint + reached",
     "        self.waypoint = self.waypoint + 0 * reached", BASELINES),
    ("baselines/policies.py", "x = np.where((k // 2) % 2 == 0, self.lane_length, 0.0)",
     "x = np.where(k % 2 == 0, self.lane_length, 0.0)", BASELINES),
    ("baselines/policies.py", "        self.steps[mask] = 0\n", "", BASELINES),
    # The learned agents' evaluation: its metrics, its episodes and its held-out set.
    ("policies/evaluate.py", "    return float(np.sqrt(np.mean(e**2)))",
     "    return float(np.mean(np.abs(e)))", POLICIES),
    ("policies/evaluate.py", "        ret += float(reward)\n", "        ret = float(reward)\n",
     POLICIES),
    ("policies/evaluate.py", "ret += float(np.mean(list(rewards.values())))",
     "ret += float(np.sum(list(rewards.values())))", POLICIES),
    ("policies/evaluate.py", "float(a.std(ddof=1)) if a.size > 1", "float(a.std()) if a.size > 1",
     POLICIES),
    ("policies/evaluate.py", "o = np.clip((obs - mean) / np.sqrt(self._norm.obs_rms.var + 1e-8),",
     "o = np.clip((obs - mean) / (self._norm.obs_rms.var + 1e-8),", POLICIES),
    ("policies/evaluate.py", "return [(seed + k, {}, None) for k in range(episodes)]",
     "return [(seed, {}, None) for k in range(episodes)]", POLICIES),
    ("policies/evaluate.py", 'float(np.mean([r["success"] for r in rows])),',
     'float(np.mean([r["success"] for r in rows[:1]])),', POLICIES),
    ("policies/heldout.py", "p1=_scaled(base.p1, rng.uniform(0.5, 2.0)),\n                       "
     "p4=base.p4 * rng.uniform(0.6, 1.6), p2",
     "p1=_scaled(base.p1, rng.uniform(0.5, 1.0)),\n                       "
     "p4=base.p4 * rng.uniform(0.6, 1.6), p2", POLICIES),
    ("policies/heldout.py", "        yaw = rng.uniform(-np.pi, np.pi)\n",
     "        yaw = 0.0 * rng.uniform(-np.pi, np.pi)\n", POLICIES),
    # The metrics reproduce puts beside the paper's figures (baselines/runner.py).
    ("baselines/runner.py", "        arrived = len(t) if success_t is None else len(t) - 1\n",
     "        arrived = len(t)\n", SCENARIOS),
    ("baselines/runner.py",
     'out["heading_error_rms_rad"] = float(np.sqrt(np.nanmean(err**2))) if arrived',
     'out["heading_error_rms_rad"] = float(np.nanmean(np.abs(err))) if arrived', SCENARIOS),
    ("baselines/runner.py", "float(np.sqrt(np.mean(error[on[0] :] ** 2))) if on.size",
     "float(np.sqrt(np.mean(error ** 2))) if on.size", SCENARIOS),
    ("baselines/runner.py", 'out["time_to_surface_s"] = float(t[on[0]]) if on.size',
     'out["time_to_surface_s"] = float(t[on[-1]]) if on.size', SCENARIOS),
    ("baselines/runner.py",
     "    steps = state != MISSION_END[task] if task in MISSION_END else np.ones(len(state), bool)",
     "    steps = np.ones(len(state), bool)", SCENARIOS),
    ("baselines/runner.py", '"completed": bool(k < len(t)),', '"completed": True,', SCENARIOS),
    ("baselines/runner.py", '"duration_s": float(t[k - 1] - t[start]),',
     '"duration_s": float(t[k - 1]),', SCENARIOS),
    ("baselines/runner.py", "out[k] = float(np.sum(moved[state[1:] == k]))",
     "out[k] = float(np.sum(moved[state[:-1] == k]))", SCENARIOS),
    ("baselines/runner.py",
     'out["reacquisitions"] = sum(1 for r in log if r.target == "REACQUIRE")',
     'out["reacquisitions"] = sum(1 for r in log if r.source == "REACQUIRE")', SCENARIOS),
    ("baselines/runner.py", '            PlumeState(k).name: float(_rms(err[state == k]).mean())',
     '            PlumeState(k).name: float(_rms(err).mean())', SCENARIOS),
    # The simulator's clocks.
    ("an_envs/sim.py", "        due = since >= period\n", "        due = since > period\n",
     "tests/test_sim.py tests/test_sensors.py"),
    # The fronts' bookkeeping: the PettingZoo env's state and rows, autoreset, SB3's infos.
    ("an_envs/multiagent/parallel.py", "((st.pos[0] - centre) / half).ravel(), st.yaw[0] / np.pi,",
     "((st.pos[0] - centre) / half).ravel(), st.yaw[0],", ZOO),
    ("an_envs/multiagent/parallel.py", "[eng.sim.t[0] / 1000.0],", "[eng.sim.t[0]],", ZOO),
    ("an_envs/multiagent/parallel.py",
     "((pos[others] - pos[:, None]) / eng.length_scale).reshape(n, -1),",
     "(pos[others] - pos[:, None]).reshape(n, -1),", ZOO),
    ("an_envs/multiagent/parallel.py", 'residual=self.control == "residual"', "residual=True", ZOO),
    ("an_envs/multiagent/parallel.py", "np.mean(spread * spread, axis=-1)",
     "np.sum(spread * spread, axis=-1)", ZOO),
    ("an_envs/envs/vector_env.py", "            terminated = terminated & ~done_before\n", "",
     ENVS),
    ("an_envs/envs/vector_env.py", "        self._autoreset = terminated | truncated\n",
     "        self._autoreset = terminated\n", ENVS),
    ("an_envs/envs/vector_env.py",
     '            info["final_info"], info["_final_info"] = final_info, done',
     '            info["final_info"], info["_final_info"] = info, done', f"{ENVS} {POLICIES}"),
    ("an_envs/envs/vector_env.py", "np.where(_col(mask, v), fresh[k], v) if k in fresh",
     "np.where(_col(mask, v), v, fresh[k]) if k in fresh", ENVS),
    ("an_envs/envs/vector_env.py", "        else:\n            self._autoreset[mask] = False\n",
     "", ENVS),
    ("policies/sb3_vec_env.py",
     '        infos = self._split(info.get("final_info", info) if dones.any() else info)',
     "        infos = self._split(info)", POLICIES),
    # The rest of the physics: eq D1, the gust spectra and coherence, App. A, App. B.
    ("an_envs/fields.py", "    return np.exp(-0.002 * np.maximum(z, 0.0))",
     "    return np.exp(-0.002 * np.abs(z))", FIELDS),
    ("an_envs/fields.py", "    width = p4 * (0.1 * z + 1.0)", "    width = p4 * (0.01 * z + 1.0)",
     FIELDS),
    ("an_envs/fields.py", "    return amp * decay / (q + 1.0)",
     "    return amp * decay / (q + 2.0)", FIELDS),
    ("an_envs/fields.py", "return _at(xp, t) + _at(p2, z), _at(yp, t) + _at(p3, z)",
     "return _at(xp, t) + _at(p2, z), _at(yp, t)", FIELDS),
    ("an_envs/fields.py", "            return min(max(z, self.z_min), self.z_max)",
     "            return max(z, self.z_min)", FIELDS),
    ("an_envs/wind.py", "[0.1987 * T**2, 1.357 * T, 1.0]", "[0.1987 * T**2, 2.357 * T, 1.0]",
     "tests/test_wind.py"),
    ("an_envs/wind.py", "[0.3398 * T**2, 2.7478 * T, 1.0]", "[0.3398 * T**2, 1.7478 * T, 1.0]",
     "tests/test_wind.py"),
    ("an_envs/wind.py", "    return [math.sqrt(3.0) * T, 1.0], [T**2, 2.0 * T, 1.0]",
     "    return [math.sqrt(2.0) * T, 1.0], [T**2, 2.0 * T, 1.0]", "tests/test_wind.py"),
    ("an_envs/wind.py", "coherence = np.exp(-config.spacing / self.scale_length)",
     "coherence = np.exp(-config.spacing / (2.0 * self.scale_length))", "tests/test_wind.py"),
    ("an_envs/dynamics.py", "    kv: tuple[float, float, float, float] = (1.43, 0.84, 7.56, 0.54)",
     "    kv: tuple[float, float, float, float] = (1.43, 0.84, 3.78, 0.54)",
     "tests/test_dynamics.py tests/test_sim.py"),
    ("an_envs/dynamics.py", "    mass: float = 0.42\n", "    mass: float = 0.84\n",
     "tests/test_dynamics.py tests/test_sim.py"),
    ("an_envs/cluster/tetrahedron.py", '    "LB4": 24.5,', '    "LB4": 25.4,',
     "tests/test_kinematics.py"),
    ("an_envs/cluster/tetrahedron.py", "        x_axis = d.normalize(d.sub(p[0], b))",
     "        x_axis = d.normalize(d.sub(p[1], b))", "tests/test_kinematics.py"),
    # The paper's scenarios as shipped: their tables' numbers (Tables V-VII, X-XIII, Sec. II).
    (f"{DATA}/iso-map-B.toml", "s_threshold = 0.5\n", "s_threshold = 0.25\n", SCENARIOS),
    (f"{DATA}/iso-map-B.toml", "delta_n = -100.0\n", "delta_n = -110.0\n", SCENARIOS),
    (f"{DATA}/iso-map-A.toml", "gamma_threshold_deg = 10.0\n", "gamma_threshold_deg = 15.0\n",
     SCENARIOS),
    (f"{DATA}/plume-1-3.toml", "L_C6 = 35.0\n", "L_C6 = 25.0\n", SCENARIOS),
    (f"{DATA}/plume-1-2.toml", "delta_threshold = 10.0\n", "delta_threshold = 15.0\n", SCENARIOS),
    (f"{DATA}/plume-1-4.toml", "rot_speed_deg = 5.0\n", "rot_speed_deg = 10.0\n", SCENARIOS),
    (f"{DATA}/plume-2.toml", "s_term = 3.0\n", "s_term = 2.0\n", SCENARIOS),
    (f"{DATA}/seek-static-3.toml", "gps_sigma = 1.8\n", "gps_sigma = 1.0\n", SCENARIOS),
    # How the observation is built and read back, and how a scripted policy is configured.
    ("an_envs/envs/spaces.py", 'return o[..., self.slices["gradient"]] * S / L',
     'return o[..., self.slices["gradient"]] * L / S', BASELINES),
    ("an_envs/envs/spaces.py", 'return o[..., self.slices["position"]] * self.half + self.centre',
     'return o[..., self.slices["position"]] * self.half', BASELINES),
    ("an_envs/envs/engine.py", "grad = self._fit_gradient(pos, reading) * (self.length_scale / "
     "self.reading_scale)", "grad = self._fit_gradient(pos, reading) * (1.0 / "
     "self.reading_scale)", f"{ENVS} {BASELINES}"),
    ("an_envs/envs/engine.py", '"position": (point - centre) / half,',
     '"position": (point - centre) / (2 * half),', f"{ENVS} {BASELINES}"),
    ("an_envs/envs/engine.py", "self._mission = np.tile([task.s_des / S, *task.n_hat],",
     "self._mission = np.tile([task.s_des, *task.n_hat],", f"{ENVS} {BASELINES}"),
    ("baselines/__init__.py",
     'options = {"d_orbit": task.d_orbit, "K_surf": task.K_surf, "K_n": task.K_n}',
     'options = {"d_orbit": task.d_orbit, "K_surf": task.K_surf}', BASELINES),
    ("baselines/__init__.py", '"K_rot_hold": task.K_rot_hold, "speed": task.speed}',
     '"K_rot_hold": task.K_rot_hold}', BASELINES),
    ("baselines/__init__.py",
     '        options = {"d_orbit": task.d_orbit, "K_surf": task.K_surf}\n',
     '        options = {"K_surf": task.K_surf}\n', BASELINES),
    ("an_envs/sim.py", "return self.kin.forward_of_drones(meas.pos[rows], meas.yaw[rows])",
     "return self.kin.forward_of_drones(meas.pos[rows], 0.0 * meas.yaw[rows])",
     "tests/test_sim.py tests/test_envs.py"),
    # The numbers the project reports about itself.
    ("an_envs/bench.py", "value <= threshold if key in _AT_MOST else value >= threshold",
     "value >= threshold", "tests/test_bench.py"),
    ("an_envs/bench.py",
     '"mission_wall_s": (report["mission"]["wall_s"] * 600.0 / report["mission"]["sim_seconds"])',
     '"mission_wall_s": (report["mission"]["wall_s"])', "tests/test_bench.py"),
    ("an_envs/bench.py", "        value = ratio * issue_figure",
     "        value = ratio / issue_figure", "tests/test_bench.py"),
    ("an_envs/bench.py", '"machine_speed": peer_here / issue_figure,',
     '"machine_speed": issue_figure / peer_here,', "tests/test_bench.py"),
    ("baselines/reproduce.py",
     "    return all(x is not None and abs(x - target) <= tol for x in values)",
     "    return any(x is not None and abs(x - target) <= tol for x in values)",
     SCENARIOS),
    ("baselines/reproduce.py", "            ok = min(done) >= 2 and all(",
     "            ok = all(", SCENARIOS),
    ("baselines/reproduce.py", "all(BAND[0] <= v <= BAND[1] for v in vals),",
     "all(v <= BAND[1] for v in vals),", SCENARIOS),
    ("baselines/reproduce.py", 'all(r["terminated_by"] == "C" for r in runs),',
     'any(r["terminated_by"] == "C" for r in runs),', SCENARIOS),
    # What a report says of who flew, and an unknown agent's space (appended, so that the
    # indices above keep naming the mutants they named).
    ("policies/evaluate.py", "        per_drone = learned.per_drone\n", "", POLICIES),
    ("an_envs/cli.py", 'who += " (per drone)" if report["per_drone"] else ""',
     'who += " (per drone)" if report["per_drone"] is not None else ""', POLICIES),
    ("an_envs/multiagent/parallel.py",
     "            return self._obs_space[agent]\n        except (KeyError, TypeError):",
     "            return self._obs_space[agent]\n        except KeyError:", ZOO),
    ("an_envs/multiagent/parallel.py",
     '        self.message = f"unknown agent {agent!r}; the agents',
     '        self.message = f"unknown agent; the agents', ZOO),
    # The bench's arithmetic: what it times, and how it turns times into the issue's figures.
    ("an_envs/bench.py", '{"per_s": statistics.median(r), "runs": r}',
     '{"per_s": max(r), "runs": r}', BENCH),
    ("an_envs/bench.py", "runs[name].append(units * calls[name] / (time.perf_counter() - tic))",
     "runs[name].append(calls[name] / (time.perf_counter() - tic))", BENCH),
    ("an_envs/bench.py", "            if prepare is not None:\n                prepare()\n"
     "            tic = time.perf_counter()", "            tic = time.perf_counter()", BENCH),
    ("an_envs/bench.py", 'f"{other}_steps_per_s": b, "ratio": b / a}',
     'f"{other}_steps_per_s": b, "ratio": a / b}', BENCH),
    ("an_envs/bench.py", '"ratio": rates["native"]["per_s"] / rates["vmas"]["per_s"],',
     '"ratio": rates["vmas"]["per_s"] / rates["native"]["per_s"],', BENCH),
    ("an_envs/bench.py", '"vmas_agent_steps_per_s": rates["vmas"]["per_s"] * agents,',
     '"vmas_agent_steps_per_s": rates["vmas"]["per_s"],', BENCH),
    ("an_envs/bench.py", '"gym_make_steps_per_s": ours, "ratio": ours / peer,',
     '"gym_make_steps_per_s": ours, "ratio": peer / ours,', BENCH),
    ("an_envs/bench.py", '"drone_steps_per_s": r["per_s"] * N_DRONES[cluster]',
     '"drone_steps_per_s": r["per_s"]', BENCH),
    ("an_envs/bench.py", 'report["memory"]["growth_mb"] * 1e6 / report["memory"]["cluster_steps"]',
     'report["memory"]["growth_mb"]', BENCH),
    ("an_envs/bench.py", '"sync_ratio_1024": get(vec, (4, 1024), "ratio"),',
     '"sync_ratio_1024": get(vec, (9, 1024), "ratio"),', BENCH),
    ("an_envs/bench.py", "        value = ratio * issue_figure\n",
     "        value = ratio * peer_here\n", BENCH),
    ("an_envs/bench.py", "        if r[\"batch\"] == 1024:  # 4 agents",
     "        if r[\"batch\"] == 64:  # 4 agents", BENCH),
    ("an_envs/bench.py", '"rss_after_mb": after, "growth_mb": after - before}',
     '"rss_after_mb": after, "growth_mb": before - after}', BENCH),
    ("an_envs/bench.py", "    steps = round(sim_seconds / scenario.dt)\n",
     "    steps = round(sim_seconds)\n", BENCH),
    ("an_envs/bench.py", '"wall_s": statistics.median(walls), "runs": walls}',
     '"wall_s": min(walls), "runs": walls}', BENCH),
    ("an_envs/bench.py", "                    return int(line.split()[1]) / 1024.0",
     "                    return int(line.split()[1]) / 1000.0", BENCH),
    ("an_envs/bench.py", "    return max(2, int(seconds / per_call))",
     "    return max(2, int(seconds / per_call / 4))", BENCH),
    ("an_envs/bench.py", "    a[..., 0] = 0.3\n", "", BENCH),
    ("an_envs/bench.py", '(r["ratio"], r["mpe2_steps_per_s"])',
     '(r["ratio"], r["gym_make_steps_per_s"])', BENCH),
    # One cluster's step on numbers (TaskEngine._advance_one: the single env and PettingZoo).
    ("an_envs/envs/engine.py", "reward = reward + OUT_OF_BOUNDS_PENALTY * out",
     "reward = reward", f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", "return obs, reward, bool(success) or out, truncated, info",
     "return obs, reward, bool(success), truncated, info", f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", "and bool(self.steps[0] >= self.max_steps)",
     "and bool(self.steps[0] > self.max_steps)", f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", "        self.prev_action = action\n        info = self.info_row(",
     "        info = self.info_row(", f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", '"out_of_bounds": np.bool_(out), "sim_time"',
     '"out_of_bounds": np.bool_(False), "sim_time"', f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", '"true_readings": truth.readings[0],',
     '"true_readings": truth.readings[0] * 0.0,', f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py",
     "}  # fmt: skip\n        info.update(reward_info)\n", "}  # fmt: skip\n",
     f"{ENVS} {ZOO}"),
    ("an_envs/multiagent/parallel.py", "rewards = {a: reward + per_agent[i] for i, a in",
     "rewards = {a: per_agent[i] for i, a in", ZOO),
    ("an_envs/multiagent/parallel.py", "terms = {a: terminated for a in self.agents}",
     "terms = {a: False for a in self.agents}", ZOO),
    ("an_envs/multiagent/parallel.py",
     "        if terminated or timeout:\n            self.agents = []",
     "        if timeout:\n            self.agents = []", ZOO),
    # The [perf] issue's equalities: the numba backend computes what NumPy does, a batch in
    # chunks on numba's threads what one thread does, and the draws ahead keep the stream.
    ("an_envs/flight.py", "vel_err[b, j] = c_dot_des[b, j] - CJ[b, dim + j]",
     "vel_err[b, j] = c_dot_des[b, j]", BACKENDS),
    ("an_envs/flight.py", "command[b, i, j] = extra[b, i, j] + command[b, i, j]",
     "command[b, i, j] = command[b, i, j]", BACKENDS),
    ("an_envs/flight.py", "                wind[b, i] = wind_mean\n",
     "                wind[b, i] = 0.0 * wind_mean\n", BACKENDS),
    ("an_envs/flight.py", "new_yaw[b, i] = wrap_angle(new_yaw[b, i])",
     "new_yaw[b, i] = new_yaw[b, i]", BACKENDS),
    ("an_envs/flight.py", "clip_unit(ux), clip_unit(uy), clip_unit(uz), clip_unit(ur)",
     "clip_unit(ux), clip_unit(uy), clip_unit(uz), ur", BACKENDS),
    ("an_envs/flight.py", "            rate_out[b, i] = rate[b, i] + noise\n",
     "            rate_out[b, i] = rate[b, i]\n", BACKENDS),
    ("an_envs/flight.py", "period_draws(normals, gust_start + lo * n1 * m,",
     "period_draws(normals, gust_start + lo * m,", BACKENDS),
    ("an_envs/field_kernel.py", "z = min(max(pos[b, i, 2], c[Z_MIN]), c[Z_MAX])",
     "z = pos[b, i, 2]", BACKENDS),
    ("an_envs/field_kernel.py", "total = total + c[SCALE] * d1_value(amp, decay, q)",
     "total = total + d1_value(amp, decay, q)", BACKENDS),
    ("an_envs/field_kernel.py", "d1_sum(pos[lo:hi], t[lo:hi], plumes, out[lo:hi])",
     "d1_sum(pos[lo:hi], t, plumes, out[lo:hi])", BACKENDS),
    ("an_envs/gradient_kernel.py", "out[b, 0], out[b, 1], out[b, 2] = g0 / det, g1 / det, g2 / det",
     "out[b, 0], out[b, 1], out[b, 2] = g0 / det, g2 / det, g1 / det", BACKENDS),
    ("an_envs/gradient_kernel.py", "            return b\n", "            continue\n",
     BACKENDS),
    ("an_envs/draw_ahead.py", "        self._rng.bit_generator.state = self._state\n", "",
     DRAWS),
    ("an_envs/draw_ahead.py", "        if self._taken != self._flat.size:",
     "        if self._taken > self._flat.size:", DRAWS),
    ("an_envs/draw_ahead.py", "MIN_BATCH = 512", "MIN_BATCH = 10**9", DRAWS),
    ("an_envs/_blas.py", "                c.set_num_threads(before)\n",
     "                pass\n", DRAWS),
    ("an_envs/cluster/_trace.py", "            if len(self._registers) >= 8:\n"
     "                self._registers.clear()\n", "", KINEMATICS),
    ("an_envs/sim.py", "if cached is not None and cached[0] is self.state and cached[1] is self.t:",
     "if cached is not None:", ENVS),
    ("an_envs/_vec.py", "return np.array([length_of(x - u, y - v, z - w)])",
     "return np.array([length_of(x - u, y - v, 0.0)])", ENVS),
    ("an_envs/envs/tasks.py", "x0 <= x <= x1 and y0 <= y <= y1 and z0 <= z <= z1",
     "x0 <= x <= x1 and y0 <= y <= y1", ENVS),
    # The physics core: eq 8's gains and commands, eq 9's fit, the frames of B20-B21, the
    # nominal shape of Table X, the gusts, the sensors and their 1 Hz clock.
    ("an_envs/controller.py", "np.array([table.get(name, table[k]) for name, k in",
     "np.array([table[k] for name, k in", f"{CONTROLLER} {KINEMATICS}"),
    ("an_envs/controller.py", "self._kc * (v_ref - v_est)", "self._kc * (v_est - v_ref)",
     CONTROLLER),
    ("an_envs/controller.py", "np.where(velocity_mask, C_dot_des, self.position_gains * pos_err)",
     "np.where(velocity_mask, C_dot_des, pos_err)", CONTROLLER),
    ("an_envs/controller.py", "yaw_to_body(c[:, None], s[:, None], rows[:, 0], rows[:, 1])",
     "yaw_to_body(c[:, None], -s[:, None], rows[:, 0], rows[:, 1])",
     f"{CONTROLLER} {SIM} {ENVS}"),
    ("an_envs/gradient.py", "_SINGULAR_TOL = 1e-9", "_SINGULAR_TOL = 1e-2", f"{GRADIENT} {ENVS}"),
    ("an_envs/gradient.py", "det = (m00 * c0[0] + m02 * c0[2]) + m01 * c0[1]",
     "det = (m00 * c0[0] + m01 * c0[2]) + m02 * c0[1]", GRADIENT),
    ("an_envs/cluster/frames.py", "phi = d.atan2(y_axis[2], z_axis[2])",
     "phi = d.atan2(-y_axis[2], z_axis[2])", KINEMATICS),
    ("an_envs/cluster/frames.py", "k = u[2] / z_axis[2]", "k = u[2] * z_axis[2]", KINEMATICS),
    ("an_envs/cluster/prism.py", "TABLE_X = _shape_table(35.0)", "TABLE_X = _shape_table(30.0)",
     KINEMATICS),
    ("an_envs/wind.py", "sigma_w = 0.1 * w20", "sigma_w = 0.15 * w20", WIND),
    ("an_envs/wind.py", "0.1987 * T**2, 1.357 * T, 1.0]", "0.1987 * T**2, 1.375 * T, 1.0]",
     WIND),
    ("an_envs/sensors.py", "velocity_sigma: float = 0.1", "velocity_sigma: float = 0.2",
     SENSORS),
    ("an_envs/sim.py", "            self._pose_stale |= due\n", "            pass\n",
     f"{SIM} {CONTROLLER}"),
    ("an_envs/envs/cluster_env.py", "if a.shape != shape:",
     "if a.size != shape[0]:", f"{ENVS} tests/test_render_and_fuzz.py"),
    # The observation's decoder, which the scripted baselines read their observations through.
    ("an_envs/envs/spaces.py", "return o[..., mission.start + 1 : mission.start + 4]",
     "return o[..., mission.start : mission.start + 3]", f"{BASELINES} {ENVS}"),
    # Training's guards and the native vector env's autoreset, which training steps through.
    ("policies/train.py", 'seed_number("seed", seed, below=HELDOUT_SEED,',
     'seed_number("seed", seed, below=None,', POLICIES),
    ("policies/train.py", "venv.training, venv.norm_reward = True, True",
     "venv.training, venv.norm_reward = False, True", POLICIES),
    ("policies/train.py", "        if parent.get(key) != value:", "        if False:", POLICIES),
    ("policies/train.py", "save_freq=max(1, checkpoint_every // venv.num_envs)",
     "save_freq=max(1, checkpoint_every)", POLICIES),
    ("an_envs/envs/vector_env.py", "            self._autoreset[mask] = False\n",
     "            self._autoreset[:] = False\n", ENVS),
    ("baselines/state_machine.py", "self.state[mask] = int(self.initial)",
     "self.state[:] = int(self.initial)", MISSIONS),
    # The held-out set: drawn from its own seeds, from the distribution its docstring gives.
    ("policies/heldout.py", "rng = np.random.default_rng(HELDOUT_SEED + k)",
     "rng = np.random.default_rng(k)", POLICIES),
    ("policies/heldout.py", "x_p=rng.uniform(-150, 150), y_p=rng.uniform(-150, 150))",
     "x_p=rng.uniform(-150, 150), y_p=rng.uniform(-15, 15))", POLICIES),
    ("policies/heldout.py", "p4=base.p4 * rng.uniform(0.8, 1.25),\n"
     "                       x_p=rng.uniform(-30, 30)",
     "p4=base.p4 * rng.uniform(0.8, 1.5),\n                       x_p=rng.uniform(-30, 30)",
     POLICIES),
    # The AEC env's own check of each action, and the command line's arguments reaching train.
    ("an_envs/multiagent/_make.py",
     "        if not (self.terminations.get(agent) or self.truncations.get(agent)):\n",
     "        if True:\n", ZOO),
    ("an_envs/multiagent/_make.py", "            self._parallel.check_action(agent, action)\n",
     "            pass\n", ZOO),
    ("an_envs/cli.py",
     'unknown = sum(not c["passed"] and not c["cause"] for c in report["checks"])',
     "unknown = 0", SCENARIOS),
    ("an_envs/cli.py", '    kind += "-randomized" if args.randomize_fields else ""\n', "",
     POLICIES),
    ("an_envs/cli.py", "randomize_fields=args.randomize_fields,", "randomize_fields=False,",
     POLICIES),
    ("an_envs/cli.py", "checkpoint_every=args.checkpoint_every,", "checkpoint_every=0,",
     POLICIES),
    ("an_envs/cli.py", "init_from=args.init_from)", "init_from=None)", POLICIES),
    # What a user's bad input meets: the shared checks, and a scenario file's schema.
    ("an_envs/_validation.py", "    if kind not in _REAL_KINDS:\n",
     '    if kind not in _REAL_KINDS + "c":\n', CHECKS),
    ("an_envs/_validation.py", "return tuple(int(i) for i in np.argwhere(mask)[0])",
     "return tuple(int(i) for i in np.argwhere(mask)[-1])", CHECKS),
    ("an_envs/_validation.py", "if not (math.isfinite(v) and v == int(v) and v >= 1)",
     "if not (math.isfinite(v) and v >= 1)", CHECKS),
    ("an_envs/_validation.py", "or (at_most is not None and v > at_most):",
     "or (at_most is not None and v > at_most + 1):", CHECKS),
    ("an_envs/_validation.py", "and not isinstance(value, bool) and value >= 0\n",
     "and not isinstance(value, bool)\n", CHECKS),
    ("an_envs/_validation.py", "np.ndim(value) != 0 or value not in (1, -1):",
     "np.ndim(value) != 0 or value == 0:", CHECKS),
    ("an_envs/_validation.py", 'm.dtype.kind in "iuf" and np.isin(m, (0, 1)).all()',
     'm.dtype.kind in "iuf"', CHECKS),
    ("an_envs/_validation.py", 'lambda v: v > 0.0, "positive and finite"',
     'lambda v: v >= 0.0, "positive and finite"', CHECKS),
    ("an_envs/_validation.py",
     '    if _not_a_number(value):\n        raise ValueError(f"{name} must be a real number',
     '    if False:\n        raise ValueError(f"{name} must be a real number', CHECKS),
    ("an_envs/scenarios/__init__.py", "    if positive and value <= 0:",
     "    if positive and value < 0:", SCENARIOS),
    ("an_envs/scenarios/__init__.py",
     "        ok = isinstance(value, int) and not isinstance(value, bool)\n",
     "        pass\n", SCENARIOS),
    ("an_envs/scenarios/__init__.py", "    if not isinstance(value, list) or len(value) != size:",
     "    if not isinstance(value, list):", SCENARIOS),
    ("an_envs/scenarios/__init__.py",
     "out[plain] = math.radians(_number(v, f\"{where}.{k}\", src)) if plain != k else v",
     "out[plain] = _number(v, f\"{where}.{k}\", src) if plain != k else v", SCENARIOS),
    ("an_envs/scenarios/__init__.py",
     "yaw = math.radians(float(_number(start.get(\"yaw_deg\", 0.0), \"start.yaw_deg\", src)))",
     "yaw = float(_number(start.get(\"yaw_deg\", 0.0), \"start.yaw_deg\", src))", SCENARIOS),
    ("an_envs/scenarios/__init__.py", 'p4 = _number(plume.get("p4", D1Plume.p4)',
     'p4 = _number(plume.get("p4", 2.0)', f"{SCENARIOS} {FIELDS}"),
    ("an_envs/scenarios/__init__.py", "return max(1, round(self.duration / self.dt))",
     "return max(1, int(self.duration / self.dt))", f"{SCENARIOS} {BASELINES}"),
    ("an_envs/scenarios/__init__.py", '    _unknown(data, TOP_KEYS, "the top level", src)\n', "",
     SCENARIOS),
    ("an_envs/scenarios/__init__.py", 'where = f" (key {keys[0]})" if keys else ""',
     'where = ""', SCENARIOS),
    ("an_envs/scenarios/__init__.py",
     "        if str(spec) not in SCENARIO_NAMES:\n", "        if False:\n", SCENARIOS),
    ("an_envs/scenarios/__init__.py", '_unknown(speeds, {"speed", "rot_speed_deg"}, "[',
     '_unknown(speeds, {"speed", "rot_speed_deg", "rot_speed"}, "[', SCENARIOS),
    # The report's checks: every run inside, a cause only where it works the failure out, the
    # departures apart; and the env's frames: the trail, each cluster's own.
    ("baselines/reproduce.py", "return cause if any(v is None or v > limit for v in values)",
     "return cause if any(v is not None and v > limit for v in values)", SCENARIOS),
    ("baselines/reproduce.py", "cause=_if_above(TETRAHEDRON_RMS, vals, BAND[1]),",
     "cause=TETRAHEDRON_RMS,", SCENARIOS),
    ("baselines/reproduce.py", "                            all(reached),\n",
     "                            any(reached),\n", SCENARIOS),
    ("baselines/reproduce.py", "all(v >= MIN_FOLLOW for v in vals),",
     "any(v >= MIN_FOLLOW for v in vals),", SCENARIOS),
    ("baselines/reproduce.py", "checks += [replace(c, departure=variant) for c in flown]",
     "checks += flown", SCENARIOS),
    ("baselines/reproduce.py", "all(v is not None for v in vals),",
     "any(v is not None for v in vals),", SCENARIOS),
    ("baselines/reproduce.py", "cause=_if_above(PLUME_END, vals, end),", "cause=PLUME_END,",
     SCENARIOS),
    ("an_envs/envs/viewer.py", "            self.viewer.record(engine)\n            if self.mode",
     "            if self.mode", RENDER),
    ("an_envs/envs/viewer.py", "self._start[mask] = self._first + len(self._points) - 1",
     "self._start[mask] = self._first + len(self._points)", RENDER),
    ("an_envs/envs/viewer.py", "        points = np.stack(self._points)\n",
     "        points = np.stack(self._points)[:1]\n", RENDER),
    ("an_envs/envs/field_context.py", "z = np.linspace(max(lo[2], plume.z_min), min(",
     "z = np.linspace(lo[2], min(", f"{RENDER} {SCENARIOS}"),
    ("an_envs/envs/field_context.py", "            if S.min() < task.s_des < S.max():\n",
     "            if True:\n", f"{RENDER} {SCENARIOS}"),
    # What SB3 sees through the adapters (seeds, infos, indices), the command line's arguments to
    # run, evaluate and reproduce, and the observation's layout as documented and flattened.
    ("policies/sb3_vec_env.py",
     "seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None",
     "seed = None", POLICIES),
    ("policies/sb3_vec_env.py", "        self._reset_seeds()\n", "", POLICIES),
    ("policies/sb3_vec_env.py", 'INFO_KEYS = ("is_success", "out_of_bounds",',
     'INFO_KEYS = ("out_of_bounds",', POLICIES),
    ("policies/sb3_vec_env.py", "return [indices] if isinstance(indices, int) else",
     "return list(range(indices)) if isinstance(indices, int) else", POLICIES),
    ("policies/sb3_vec_env.py", "        self._pending_seed = None\n        return obs",
     "        return obs", POLICIES),
    ("an_envs/cli.py", "seed=args.seed, policy_kwargs=policy_kwargs)",
     "seed=None, policy_kwargs=policy_kwargs)", SCENARIOS),
    ("an_envs/cli.py", "episodes=args.episodes, heldout=args.heldout, seed=seed,",
     "episodes=args.episodes, heldout=False, seed=seed,", POLICIES),
    ("an_envs/cli.py", "report = evaluate(task, args.policy, episodes=args.episodes,",
     "report = evaluate(task, args.policy, episodes=10,", POLICIES),
    ("an_envs/cli.py", "report = reproduce(out, seeds=args.seeds, quick=args.quick,",
     "report = reproduce(out, seeds=1, quick=args.quick,", SCENARIOS),
    ("an_envs/envs/spaces.py", "        for name in names:\n            part = as_numbers(",
     "        for name in sorted(names):\n            part = as_numbers(", f"{ENVS} {BASELINES}"),
    ("an_envs/envs/spaces.py", 'rows.append(f"| {start}-{start + size - 1} |',
     'rows.append(f"| {start}-{start + size} |', ENVS),
    ("baselines/__init__.py", '        if getattr(env, "norm_obs", False):  # SB3\'s VecNormalize',
     "        if False:", f"{BASELINES} {POLICIES}"),
    # The wind (MIL-F-8785C's intensities and scales, the exact discretisation, the stationary
    # start, the heading), eq 2's terms and options, and the sensor clock's whole periods.
    ("an_envs/wind.py", "sigma_uv = sigma_w / base**0.4", "sigma_uv = sigma_w / base**0.5",
     f"{WIND} {SIM}"),
    ("an_envs/wind.py", "l_uv = h / base**1.2 * FT", "l_uv = h / base * FT", f"{WIND} {SIM}"),
    ("an_envs/wind.py", "np.array([l_uv, l_uv, h * FT])", "np.array([l_uv, l_uv, l_uv])",
     f"{WIND} {SIM}"),
    ("an_envs/wind.py", "h = min(max(altitude_m / FT, 10.0), 1000.0)",
     "h = max(altitude_m / FT, 10.0)", f"{WIND} {SIM}"),
    ("an_envs/wind.py", "        return z @ self._stationary.T", "        return 0.0 * z",
     f"{WIND} {SIM}"),
    ("an_envs/wind.py", "    Qd = Ad @ E[:m, m:]", "    Qd = E[:m, m:]", f"{WIND} {SIM}"),
    ("an_envs/wind.py", "blocks_C.append(C * (self.sigma[axis] / math.sqrt(var)))",
     "blocks_C.append(C * (self.sigma[axis] / var))", f"{WIND} {SIM}"),
    ("an_envs/wind.py", "np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])",
     "np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])", f"{WIND} {SIM}"),
    ("an_envs/dynamics.py", "fy = ku1 * uy + kd * (c * wy - s * wx)",
     "fy = ku1 * uy + kd * (c * wy + s * wx)", f"tests/test_dynamics.py {SIM}"),
    ("an_envs/dynamics.py", "            k[:3] += self.drag_coefficient / self.mass",
     "            k[:2] += self.drag_coefficient / self.mass", f"tests/test_dynamics.py {SIM}"),
    ("an_envs/dynamics.py", "        if not self.params.saturate:", "        if False:",
     f"tests/test_dynamics.py {SIM}"),
    ("an_envs/dynamics.py", "py + (s * ex + c * ey)", "py + (s * ex - c * ey)",
     f"tests/test_dynamics.py {SIM}"),
    ("an_envs/dynamics.py", "yaw + (g3 * r + h3 * fr)", "yaw + g3 * r",
     f"tests/test_dynamics.py {SIM}"),
    ("an_envs/sensors.py", "abs(k - steps) > 1e-9 * max(1.0, k)", "abs(k - steps) > 0.5",
     f"{SENSORS} {SIM}"),
    # The judges: a moving source located afresh, the plume's acquisition and what counts as
    # following it, the documented start boxes and phases, the JUDGE_TOLERANCE of mapping.
    ("an_envs/envs/tasks.py",
     "static = self.fixed_source is not None or _single_plume(field).source_is_static",
     "static = True", ENVS),
    ("an_envs/envs/tasks.py", "acquired = was_acquired | ((prom > self.s_prom) & centred)",
     "acquired = was_acquired | (prom > self.s_prom)", f"{ENVS} {ZOO}"),
    ("an_envs/envs/tasks.py", "straddling = centred & (prom > 0)", "straddling = centred",
     f"{ENVS} {ZOO}"),
    ("an_envs/envs/tasks.py", "        counted = acquired & straddling",
     "        counted = acquired", f"{ENVS} {ZOO}"),
    ("an_envs/envs/tasks.py", "phase = np.where(success, 2, np.where(self.hold > 0, 1, 0))",
     "phase = np.where(success, 2, np.where(self.hold > 0, 0, 0))", f"{ENVS} {ZOO}"),
    ("an_envs/envs/tasks.py", "return np.array([[100.0, 300.0], [-200.0, 200.0], [100.0, 300.0]])",
     "return np.array([[100.0, 300.0], [-200.0, 200.0], [100.0, 400.0]])", ENVS),
    ("an_envs/envs/tasks.py", "np.array([[-450.0, -350.0], [-100.0, 100.0], [100.0, 300.0]])",
     "np.array([[-450.0, -350.0], [-100.0, 100.0], [100.0, 200.0]])", ENVS),
    ("an_envs/envs/tasks.py", "return np.array([[-150.0, 150.0], [-150.0, 150.0], [30.0, 90.0]])",
     "return np.array([[-150.0, 150.0], [-150.0, 150.0], [30.0, 60.0]])", ENVS),
    ("an_envs/envs/tasks.py", "    JUDGE_TOLERANCE = 2.0", "    JUDGE_TOLERANCE = 1.0",
     f"{ENVS} {BASELINES}"),
    ("an_envs/envs/tasks.py", "reward = progress + 0.05 * on + SUCCESS_BONUS * success",
     "reward = progress + 0.5 * on + SUCCESS_BONUS * success", ENVS),
    # A caller's setpoint bounded, so that eq 8 cannot overflow on it (the method fuzz's last
    # known case).
    ("an_envs/sim.py", "            check_bounded(name, value, MAX_SETPOINT)\n",
     "            pass\n", f"tests/test_validation.py {SIM}"),
    # The cluster definitions' checks and helpers, and the derivatives of the dual numbers
    # (the public J and J^-1) and of the generated code.
    ("an_envs/cluster/base.py", "if ((lengths > 0.0) & (lengths <= MAX_LENGTH)).all()",
     "if ((lengths >= 0.0) & (lengths <= MAX_LENGTH)).all()", f"{KINEMATICS} {SIM}"),
    ("an_envs/cluster/base.py", "degenerate = self._rule_values(C) < DEGENERATE_TOL",
     "degenerate = self._rule_values(C) < DEGENERATE_TOL * 1e-6", f"{KINEMATICS} {SIM}"),
    ("an_envs/cluster/base.py", "turns = np.floor((diff + np.pi) / _TWO_PI)",
     "turns = np.round(diff / _TWO_PI)", f"{KINEMATICS} {CONTROLLER}"),
    ("an_envs/cluster/base.py", "            np.asarray(yaws, float),\n        ])",
     "            np.zeros(self.n_robots),\n        ])", f"{KINEMATICS} {SIM}"),
    ("an_envs/cluster/base.py", "        self.forward(R)  # validates the formation\n", "",
     KINEMATICS),
    ("an_envs/cluster/base.py", '        self._check_cluster(C, "C")\n        R = self._generated',
     "        R = self._generated", f"{KINEMATICS} {SIM}"),
    ("an_envs/cluster/base.py", "if shape is not None and not isinstance(shape, dict):",
     "if False:", f"{KINEMATICS} {SIM}"),
    ("an_envs/cluster/_dual.py", "return Dual(np.cos(x.val), -x.tan * np.sin(x.val)[..., None])",
     "return Dual(np.cos(x.val), x.tan * np.sin(x.val)[..., None])", KINEMATICS),
    ("an_envs/cluster/_dual.py", "tan = tan - x.tan * (yv * inv)[..., None]",
     "tan = tan + x.tan * (yv * inv)[..., None]", KINEMATICS),
    ("an_envs/cluster/_dual.py", "return Dual(q, -self.tan * (q * inv)[..., None])",
     "return Dual(q, self.tan * (q * inv)[..., None])", KINEMATICS),
    ("an_envs/cluster/_dual.py", "return Dual(other - self.val, -self.tan)",
     "return Dual(other - self.val, self.tan)", KINEMATICS),
    ("an_envs/cluster/_trace.py", "                return 0.0\n", "                return y\n",
     f"{KINEMATICS} {SIM}"),
    ("an_envs/cluster/_trace.py", 't = g("div", g("mul", 0.5, dx), val[i])',
     't = g("div", g("mul", 0.5, dx), x)', f"{KINEMATICS} {SIM}"),
    # The single env's front: a rejected reset, its options and warnings; the observation's
    # layout and the spaces.
    ("an_envs/envs/cluster_env.py",
     "        start = self.engine.parse_start(reset_options(options, (\"start\",))[\"start\"])\n"
     "        super().reset(seed=seed)\n",
     "        super().reset(seed=seed)\n"
     "        start = self.engine.parse_start(reset_options(options, (\"start\",))[\"start\"])\n",
     f"tests/test_validation.py {ENVS}"),
    ("an_envs/_validation.py",
     "    if unknown:\n        raise ValueError(f\"unknown reset",
     "    if False:\n        raise ValueError(f\"unknown reset",
     f"tests/test_validation.py {ENVS}"),
    ("an_envs/envs/viewer.py",
     '        if self.viewer is None:\n            return _no_render_mode()',
     '        if self.viewer is None:\n            return None', f"{RENDER} {ENVS}"),
    ("an_envs/envs/cluster_env.py", "{a[bad[0]].item()!r} at index {bad[0]}\"",
     "{a[bad[0]].item()!r} at index 0\"", f"tests/test_validation.py {ENVS} {RENDER}"),
    ("an_envs/envs/spaces.py",
     "        unknown = [name for name in obs if name not in self.slices]",
     "        unknown = []", f"{ENVS} {BASELINES}"),
    ("an_envs/envs/spaces.py", 'return o[..., self.slices["gradient"]] * S / L',
     'return o[..., self.slices["gradient"]] * S * L', f"{ENVS} {BASELINES}"),
    ("an_envs/envs/spaces.py", "if parts and part.shape[:-1] != parts[0].shape[:-1]:",
     "if False:", f"{ENVS} {BASELINES}"),
    ("an_envs/envs/spaces.py", "        if name in ObservationLayout.DECODED:", "        if False:",
     f"{ENVS} {BASELINES}"),
    ("an_envs/envs/spaces.py", "spaces.Box(-1.0, 1.0, (engine.action_dim,), np.float32)",
     "spaces.Box(-1.0, 1.0, (engine.action_dim,), np.float64)", f"{ENVS} {ZOO}"),
    # The viewer: each episode's trail, the vector env's trails, the view's size and the
    # field's cut at the cluster's height.
    ("an_envs/envs/viewer.py", "            self.viewer.clear()\n", "", RENDER),
    ("an_envs/envs/viewer.py", "        if drop > 0:\n", "        if False:\n", RENDER),
    ("an_envs/envs/viewer.py",
     "viewer.trail = points[self._start[viewer.row] - self._first :, viewer.row]",
     "viewer.trail = points[:, viewer.row]", RENDER),
    ("an_envs/envs/viewer.py",
     "span = max(4 * eng.length_scale, 0.25 * float(np.min(ws[:, 1] - ws[:, 0])))",
     "span = 4 * eng.length_scale", RENDER),
    ("an_envs/envs/viewer.py", "plane_z=float(point[2]))", "plane_z=0.0)", RENDER),
    # What a report says it was measured on.
    ("an_envs/_machine.py",
     "return [name for name in __cpu_dispatch__ if __cpu_features__.get(name)]",
     "return list(__cpu_dispatch__)", f"{BENCH} {SCENARIOS}"),
    ("an_envs/_machine.py", 'if line.startswith("model name"):', 'if line.startswith("model"):',
     f"{BENCH} {SCENARIOS}"),
    # App. D's fields: D1's gradient terms, the one-point and one-cluster paths at a time t,
    # the axis and its distance, the profiles, the line plume's strength, composed fields,
    # the seek_moving source.
    ("an_envs/fields.py", 'd_decay = np.where(z > 0.0, -0.002 * decay, 0.0)',
     'd_decay = np.where(z > 0.0, -0.001 * decay, 0.0)', FIELDS),
    ("an_envs/fields.py", 'dq_dz = (-2.0 * dx * sx - 2.0 * dy * sy) / w2 - 2.0 * q',
     'dq_dz = -2.0 * q', FIELDS),
    ("an_envs/fields.py", 'inside = (z_raw > self.z_min) & (z_raw < self.z_max)',
     'inside = z_raw > self.z_min', FIELDS),
    ("an_envs/fields.py", 'amp, p4 = float(_at(self._c[0], t)), self.p4',
     'amp, p4 = float(_at(self._c[0], 0.0)), self.p4', f"{FIELDS} {ENVS}"),
    ("an_envs/fields.py", 'gx, gy, gz = self._gradient_terms(x, y, z, np.asarray(t).item())',
     'gx, gy, gz = self._gradient_terms(x, y, z, 0.0)', f"{FIELDS} {ENVS}"),
    ("an_envs/fields.py", 'return tangent / norm(tangent)[..., None]',
     'return tangent', f"{FIELDS} {ENVS}"),
    ("an_envs/fields.py", 'px, py, pz = hx - along * tx, hy - along * ty, -along * tz',
     'px, py, pz = hx, hy, 0.0', f"{FIELDS} {ENVS}"),
    ("an_envs/fields.py", 'out = out + self.amplitude * w * np.cos(w * u + self.phase)',
     'out = out + self.amplitude * w * np.sin(w * u + self.phase)', FIELDS),
    ("an_envs/fields.py", 'return self._p[3].is_constant and self._p[4].is_constant',
     'return self._p[3].is_constant', f"{FIELDS} {ENVS}"),
    ("an_envs/fields.py", 'if not (z_min > -10.0 and z_max > z_min):',
     'if not (z_min >= -10.0 and z_max > z_min):', FIELDS),
    ("an_envs/fields.py", 'slope = np.where(tapering, -self.p1 / self.taper, 0.0)',
     'slope = np.where(tapering, 0.0, 0.0)', FIELDS),
    ("an_envs/fields.py", 'amp = np.where(d < 0.0, self.p1 * up, amp)',
     'amp = np.where(d < 0.0, 0.0, amp)', FIELDS),
    ("an_envs/fields.py", "self._value(pos - e, t)) / (2 * self.step))",
     "self._value(pos - e, t)) / self.step)", FIELDS),
    ("an_envs/fields.py", '        return self.k * raw_gradient(self.base, pos, t)',
     '        return raw_gradient(self.base, pos, t)', FIELDS),
    ("an_envs/fields.py",
     "return out if out.shape == shape else np.broadcast_to(out, shape).copy()", "return out",
     FIELDS),
    ("an_envs/fields.py", 'ok = not isinstance(period, bool | str) and float(period) > 0.0',
     'ok = not isinstance(period, bool | str) and float(period) >= 0.0', FIELDS),
    ("an_envs/fields.py", '"y_p": Profile(amplitude=160.0, period=380.0),',
     '"y_p": Profile(amplitude=160.0, period=360.0),', f"{FIELDS} {ENVS}"),
    ("an_envs/fields.py", "np.reshape(t, -1)[0].item())  # fmt: skip", "0.0)  # fmt: skip",
     f"{FIELDS} {ENVS}"),
    # The simulator: its bounds, a first and a partial reset (the others' clocks, samples,
    # inputs and rows), a non-paper field's sensor sigma, the sample clock, a command for every
    # cluster, the fast setpoint path's check, one cluster's held input matrix, the backend.
    ("an_envs/sim.py", '        if self.dt > MAX_DT:',
     '        if self.dt > 10 * MAX_DT:', f"tests/test_validation.py {SIM}"),
    ("an_envs/sim.py", '        if self.state is None and k < B:',
     '        if False:', f"tests/test_validation.py {SIM}"),
    ("an_envs/sim.py", '            t = np.where(mask, 0.0, self.t)',
     '            t = np.zeros(B)', f"{SIM} {SENSORS}"),
    ("an_envs/sim.py", 'self._since_sample = np.where(mask, 0, self._since_sample)',
     'self._since_sample = np.zeros(B, int)', f"{SIM} {SENSORS}"),
    ("an_envs/sim.py", '            self.last_input[mask] = 0.0\n',
     '', SIM),
    ("an_envs/sim.py", '            R0 = R0[mask]\n',
     '            R0 = R0[:k]\n', SIM),
    ("an_envs/sim.py", "default_sensor_sigma(field) if isinstance(field, str) else 0.0",
     "default_sensor_sigma(field) if isinstance(field, str) else 1.0", f"{SIM} {SENSORS}"),
    ("an_envs/sim.py", '        self.sampled = mask\n',
     '        self.sampled = np.ones(B, bool)\n', f"{SIM} {SENSORS}"),
    ("an_envs/sim.py", '            sample_time = np.where(sample, t, sample_time)',
     '            sample_time = t', f"{SIM} {SENSORS}"),
    ("an_envs/sim.py", 'arr.shape[0] not in (1, want[0])',
     'arr.shape[0] not in (want[0],)', f"tests/test_validation.py {SIM}"),
    ("an_envs/sim.py", '            check_finite(name, value)  # already',
     '            pass  # already', f"tests/test_validation.py {SIM}"),
    ("an_envs/sim.py", 'if self._held_input is None or self._held_input[0] is not pose:',
     'if self._held_input is None:', f"{SIM} {CONTROLLER}"),
    ("an_envs/sim.py", 'if setpoint is not None and not isinstance(setpoint, ClusterSetpoint):',
     'if False:', f"tests/test_validation.py {SIM}"),
    ("an_envs/sim.py", '        return type(spec)(backend=backend)\n',
     '        return spec\n', f"{SIM} {BACKENDS}"),
    # The task engine's construction and episodes: max_time's steps and bound, a start's yaw
    # and the cluster a bad one names, the reading and length scales, the action scales of
    # every mode, residual control's hold, a sampled field bound to the judge.
    ("an_envs/envs/engine.py", '            self.max_steps = max(1, round(steps))',
     '            self.max_steps = max(1, int(steps))', ENVS),
    ("an_envs/envs/engine.py", '            if steps > 2.0**53:',
     '            if False:', ENVS),
    ("an_envs/envs/engine.py", '            C[..., 5] = a[..., 3] if row == (4,) else 0.0',
     '            C[..., 5] = 0.0', ENVS),
    ("an_envs/envs/engine.py", 'for i in range(len(C)) if C.ndim == 2 else ():',
     'for i in ():', f"{ENVS} tests/test_validation.py"),
    ("an_envs/envs/engine.py", "READING_SCALES[field_spec] if field_spec in PAPER_FIELD_NAMES\n",
     "READING_SCALES[field_spec] if False\n", f"{ENVS} {BASELINES}"),
    ("an_envs/envs/engine.py", "self.length_scale = float(max(self.nominal[self.kin.length_index",
     "self.length_scale = float(min(self.nominal[self.kin.length_index", f"{ENVS} {BASELINES}"),
    ("an_envs/envs/engine.py", "self.kin.angle_mask[self._shape_slice], np.pi, self.nominal",
     "self.kin.angle_mask[self._shape_slice], 1.0, self.nominal", ENVS),
    ("an_envs/envs/engine.py", '                    scale.append(LENGTH_RATE)\n',
     '                    scale.append(task.speed)\n', ENVS),
    ("an_envs/envs/engine.py", 'np.tile([task.speed] * 3 + [task.rot_speed], kin.n_robots)',
     'np.tile([task.speed] * 4, kin.n_robots)', f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", '            mask[list(task.velocity_variables)] = True\n',
     '', f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", '            self.task.bind(self.field, B)\n',
     '', f"{ENVS} {POLICIES}"),
    # The native vector env's reset mask and its checks, the info masks of a partial reset,
    # DISABLED's guard, the autoreset mode in the metadata; PettingZoo's formation members and
    # its argument and action-dict checks.
    ("an_envs/envs/vector_env.py", '            if not mask.any():\n',
     '            if False:\n', ENVS),
    ("an_envs/envs/vector_env.py", '            elif not self._ready:\n',
     '            elif False:\n', ENVS),
    ("an_envs/envs/vector_env.py", 'bool) if mask is None else mask.copy()',
     'bool) if True else mask.copy()', f"{ENVS} {POLICIES}"),
    ("an_envs/envs/vector_env.py",
     "if self.autoreset_mode == AutoresetMode.DISABLED and self._autoreset.any():", "if False:",
     ENVS),
    ("an_envs/envs/vector_env.py",
     'self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}',
     "self.metadata = dict(self.metadata)", f"{ENVS} {POLICIES}"),
    ("an_envs/multiagent/parallel.py", '    4: ((0, 1), (0, 2), (0, 1, 2, 3)),',
     '    4: ((0, 1), (0, 2), (0, 3)),', ZOO),
    ("an_envs/multiagent/parallel.py", '(0, 7), (7, 8)),',
     '(0, 7), (0, 8)),', ZOO),
    ("an_envs/multiagent/parallel.py",
     '        self.shared_gradient = flag("shared_gradient", shared_gradient)',
     "        self.shared_gradient = shared_gradient", ZOO),
    ("an_envs/multiagent/parallel.py",
     "        missing = [a for a in self.agents if a not in actions]", "        missing = []", ZOO),
    ("an_envs/multiagent/parallel.py",
     "        unknown = [a for a in actions if a not in self.agents]", "        unknown = []", ZOO),
    # The mapping tracker's slice start (its turn, direction and anchor), eq 27 on NaN, the
    # parameters' non-zero checks, the slice plane for an n_hat along x; the state machine's
    # transition by source state, who moved, the log's times.
    ("an_envs/missions.py", '                self.turned[start] = 0.0\n',
     '', MISSIONS),
    ("an_envs/missions.py", '                self.has_dir[start] = False\n',
     '', MISSIONS),
    ("an_envs/missions.py", '                self.anchor[start] = planar_pos[start]\n',
     '', MISSIONS),
    ("an_envs/missions.py",
     "        if s2 != s2 or s4 != s4 or s6 != s6 or s8 != s8:\n            return math.nan\n", "",
     f"{MISSIONS} {ENVS}"),
    ("an_envs/missions.py", '            if value == 0.0:\n',
     '            if False:\n', MISSIONS),
    ("an_envs/missions.py", "helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else",
     "helper = np.array([1.0, 0.0, 0.0]) if True else", MISSIONS),
    ("baselines/state_machine.py", '            hit = mask & (current == int(source))',
     '            hit = mask', MISSIONS),
    ("baselines/state_machine.py", '            moved |= hit',
     '            moved = hit', MISSIONS),
    ("baselines/state_machine.py", 'TransitionRecord(int(env), float(t[env]), source.name',
     'TransitionRecord(int(env), float(t[0]), source.name', MISSIONS),
    # One pair's cross product's shape; the draws ahead of a noiseless sample; eq 9's
    # robot count, one cluster's singular check and the fit's overflow check.
    ("an_envs/_vec.py", '        shape = a.shape if a.ndim >= b.ndim else b.shape',
     '        shape = a.shape', f"{GRADIENT} {FIELDS} {MISSIONS}"),
    ("an_envs/sensors.py", 'return shape[0] * shape[1] * 5 if self._sample_noisy else 0',
     'return shape[0] * shape[1] * 5 if True else 0', f"{DRAWS} {SENSORS} {SIM}"),
    ("an_envs/gradient.py", '    if pos.shape[-2] < 4:',
     '    if pos.shape[-2] < 3:', GRADIENT),
    ("an_envs/gradient.py", '    if not abs(det) > _SINGULAR_TOL * scale:',
     '    if False:', GRADIENT),
    ("an_envs/gradient.py", '    if not all_finite(g):',
     '    if False:', GRADIENT),
    # What the frames and the run's figures show: the cluster each frame is of, its drones,
    # its frame's axes and their length, its time; the figures' series.
    ("an_envs/envs/viewer.py", '        pos = eng.sim.state.pos[row]',
     '        pos = eng.sim.state.pos[0]', RENDER),
    ("an_envs/envs/viewer.py", '        C = eng.truth.cluster[row]',
     '        C = eng.truth.cluster[0]', RENDER),
    ("an_envs/envs/viewer.py", '        axes = frame_from_euler(*C[3:6])',
     '        axes = frame_from_euler(*C[3:6][::-1])', RENDER),
    ("an_envs/envs/viewer.py", '            v = np.array(vec) * eng.length_scale',
     '            v = np.array(vec)', RENDER),
    ("an_envs/envs/viewer.py", '        t = float(eng.sim.t[row])',
     '        t = float(eng.sim.t[0])', RENDER),
    ("baselines/runner.py", '[(f"s{i + 1}", traj["readings"][:, i]) for i in (0, 1, 3, 5, 7)]',
     '[(f"s{i + 1}", traj["readings"][:, i]) for i in (0, 1, 2, 3, 4)]', SCENARIOS),
    ("baselines/runner.py", '[("mean measured reading", traj["readings"].mean(axis=1))]',
     '[("mean measured reading", traj["readings"][:, 0])]', SCENARIOS),
    ("baselines/runner.py", '[("", _angle(traj["velocity"], traj["gradient"]))]',
     '[("", _angle(traj["velocity"], traj["velocity"]))]', SCENARIOS),
    ("baselines/runner.py", '    for i in range(traj["true_pos"].shape[1]):',
     '    for i in range(1, traj["true_pos"].shape[1]):', SCENARIOS),
    ("baselines/runner.py", '    ax.scatter(*c[-1], marker="s"',
     '    ax.scatter(*c[0], marker="s"', SCENARIOS),
    ("baselines/runner.py", '    ax1.plot(t, traj["point"] @ n_hat, label="P_B . n_hat")',
     '    ax1.plot(t, traj["point"][:, 2], label="P_B . n_hat")', SCENARIOS),
    ("baselines/runner.py", '"MovingSourceSeeking", "IsosurfaceNavigation"):',
     '"MovingSourceSeeking"):', SCENARIOS),
    # The registered episode lengths and their registration; numba's threads' threshold; the
    # view's margin and a moving source's mark; a PettingZoo agent that has left; the report's
    # tables.
    ("an_envs/envs/__init__.py", '    "IsosurfaceMapping": 50000,',
     '    "IsosurfaceMapping": 5000,', ENVS),
    ("an_envs/envs/__init__.py", '    "SourceSeeking": 8000,',
     '    "SourceSeeking": 6000,', ENVS),
    ("an_envs/envs/__init__.py", '            continue',
     '            pass', ENVS),
    ("an_envs/cluster/_numba.py", 'if batch >= PARALLEL_MIN else serial',
     'if batch > PARALLEL_MIN else serial', BACKENDS),
    ("an_envs/envs/field_context.py", '        end = path[-1]',
     '        end = path[0]', f"{RENDER} {SCENARIOS}"),
    ("an_envs/envs/field_context.py", '    half = max(1.1 * float(',
     '    half = max(1.0 * float(', f"{RENDER} {SCENARIOS}"),
    ("an_envs/multiagent/_make.py",
     '        if not (self.terminations.get(agent) or self.truncations.get(agent)):',
     '        if not self.terminations.get(agent):', ZOO),
    ("baselines/reproduce.py", '{sum(c.passed for c in departures)} of {len(departures)} checks',
     '{sum(c.passed for c in departures)} of {len(checks)} checks', SCENARIOS),
    ("baselines/reproduce.py", '        verdict = "pass" if c.passed else "**fail**"',
     '        verdict = "pass"', SCENARIOS),
    # What coverage showed no test ran (411-445): the spellings of a config, a scenario file
    # that is missing or not TOML, the moving source's report checks, counts and seeds, a
    # field's operators, rendering without a mode, a task given as an instance, the adapters'
    # and the command line's refusals.
    ("an_envs/envs/engine.py", '    if value is False:\n        return off()',
     '    if value is False:\n        return kind()', ENVS),
    ("an_envs/envs/engine.py", '    if isinstance(value, kind):\n        return value\n',
     '    if isinstance(value, kind):\n        return kind()\n', ENVS),
    ("an_envs/envs/engine.py", '        if value not in names:',
     '        if False:', ENVS),
    ("an_envs/scenarios/__init__.py", '        if not path.is_file():',
     '        if False:', SCENARIOS),
    ("an_envs/scenarios/__init__.py", '    except tomllib.TOMLDecodeError as exc:',
     '    except KeyError as exc:', SCENARIOS),
    ("an_envs/scenarios/__init__.py", '    if not isinstance(name, str):',
     '    if False:', SCENARIOS),
    ("an_envs/scenarios/__init__.py", 'if not isinstance(plumes, list) or not plumes:',
     'if not isinstance(plumes, list):', SCENARIOS),
    ("an_envs/scenarios/__init__.py", '    if not isinstance(description, str):',
     '    if False:', SCENARIOS),
    ("baselines/reproduce.py", '"+- 0.15 rad", _near(vals, 0.22, 0.15),',
     '"+- 0.15 rad", _near(vals, 0.22, 0.5),', SCENARIOS),
    ("baselines/reproduce.py", 'cause=_if_above(VERTICAL_CAP, vals, 0.22),',
     'cause=_if_above(VERTICAL_CAP, vals, 0.5),', SCENARIOS),
    ("baselines/reproduce.py",
     '_band_checks("IV.D.2", runs, {"L12": 3.5, "L13": 3.5, "LB4": 0.9})',
     '_band_checks("IV.D.2", runs, {"L12": 3.5, "LB4": 0.9})', SCENARIOS),
    ("baselines/reproduce.py", '"every run succeeds", all(r["success"] for r in runs),',
     '"every run succeeds", any(r["success"] for r in runs),', SCENARIOS),
    ("an_envs/_validation.py", '        if f != int(f):\n            raise bad\n',
     '        if False:\n            raise bad\n', POLICIES),
    ("an_envs/_validation.py", '(below is not None and v >= below)',
     '(below is not None and v > below)', POLICIES),
    ("policies/evaluate.py", '    seed = seed_number("seed", seed)',
     '    seed = int(seed)', POLICIES),
    ("policies/train.py", '    seed = seed_number("seed", seed, below=HELDOUT_SEED, why=',
     '    seed = int(seed) or seed_number("seed", 0, why=', POLICIES),
    ("policies/heldout.py", 'task_name(task), positive_count("count", count)',
     'task_name(task), int(count)', POLICIES),
    ("baselines/reproduce.py",
     '    seeds, workers = count("seeds", seeds), count("workers", workers)',
     '    seeds, workers = int(seeds), int(workers)', f"{POLICIES} {SCENARIOS}"),
    ("an_envs/fields.py", '    __array_ufunc__ = None',
     '    _array_ufunc = None', FIELDS),
    ("an_envs/fields.py", "        return ScaledField(self, real(\"a field's scale factor\", k))",
     '        return ScaledField(self, float(k))', FIELDS),
    ("an_envs/fields.py",
     '        if isinstance(k, bool) or not isinstance(k, numbers.Real):',
     '        if not isinstance(k, int | float):', FIELDS),
    ("an_envs/fields.py", '        if out.shape != pos.shape[:-1]:',
     '        if False:', FIELDS),
    ("an_envs/envs/viewer.py",
     '        if self.viewers is None:\n            return _no_render_mode()',
     '        if self.viewers is None:\n            return None', RENDER),
    ("baselines/policies.py", 'in_range = 0.0 < real("pitch_limit", pitch_limit) < np.pi / 2',
     'in_range = 0.0 < real("pitch_limit", pitch_limit) < np.pi', BASELINES),
    ("policies/sb3_vec_env.py", '        if len(per_env) != self.num_envs:',
     '        if False:', POLICIES),
    ("policies/sb3_vec_env.py", '        if self._actions is None:\n            raise RuntimeError',
     '        if False:\n            raise RuntimeError', POLICIES),
    ("an_envs/envs/engine.py", '            if task_kwargs:\n',
     '            if False:\n', ENVS),
    ("an_envs/envs/tasks.py", '    if isinstance(field, SumField) and len(field.terms) == 1:',
     '    if isinstance(field, SumField) and len(field.terms) == 0:', ENVS),
    ("an_envs/cli.py", '    except ValueError:\n        value = -1',
     '    except ValueError:\n        value = 0', SCENARIOS),
    ("an_envs/envs/spaces.py", '        if o.shape[-1] != self.size:',
     '        if False:', BASELINES),
    ("an_envs/controller.py", '("compensator_gain", 4)):',
     '("compensator_gain", None)):', CONTROLLER),
    ("an_envs/cluster/base.py", '            if np.ndim(value) != 1:',
     '            if np.ndim(value) > 2:', KINEMATICS),
    ("baselines/__init__.py",
     "                except TypeError:  # Gymnasium's AsyncVectorEnv: get_attr takes no indices",
     "                except KeyError:  # Gymnasium's AsyncVectorEnv: get_attr takes no indices",
     BASELINES),
    ("an_envs/multiagent/parallel.py",
     '        if render_mode is not None and render_mode not in self.metadata["render_modes"]:',
     '        if False:', RENDER),
    ("an_envs/cli.py", '    except json.JSONDecodeError as exc:',
     '    except KeyError as exc:', POLICIES),
    # The second coverage run (446-449): the wind's airspeed, a learned run's task and input.
    ("an_envs/wind.py", '            positive("WindConfig.airspeed", self.airspeed)',
     '            non_negative("WindConfig.airspeed", self.airspeed)', WIND),
    ("an_envs/wind.py", '        return self.w20 if self.airspeed is None else self.airspeed',
     '        return self.w20', WIND),
    ("policies/evaluate.py", '        if learned.task != task:',
     '        if False:', POLICIES),
    ("policies/evaluate.py",
     '            shaped = obs.ndim in (1, 2) and obs.shape[-1] == mean.shape[-1]',
     '            shaped = obs.ndim in (1, 2)', POLICIES),
    # A scripted policy's options given as policy_kwargs (450-453), checked as the task's.
    ("baselines/policies.py",
     'self.d_orbit, self.K_surf = sign("d_orbit", d_orbit), non_negative("K_surf", K_surf)',
     'self.d_orbit, self.K_surf = float(d_orbit), float(K_surf)', BASELINES),
    ("baselines/policies.py", '        self.d_orbit = sign("d_orbit", d_orbit)\n',
     '        self.d_orbit = float(d_orbit)\n', BASELINES),
    ("baselines/policies.py",
     'self.s_prom, self.s_term = positive("s_prom", s_prom), positive("s_term", s_term)',
     'self.s_prom, self.s_term = float(s_prom), float(s_term)', BASELINES),
    ("baselines/policies.py", '        self.lane_length = positive("lane_length", lane_length)',
     '        self.lane_length = float(lane_length)', BASELINES),
    # The SB3 adapter's counts (454-455).
    ("policies/sb3_vec_env.py", '        num_envs = count("num_envs", num_envs)\n',
     '        num_envs = int(num_envs)\n', POLICIES),
    ("policies/sb3_vec_env.py", 'else count("max_episode_steps", max_episode_steps))',
     'else int(max_episode_steps))', POLICIES),
    # A scenario's flight's seed and hold (456-457).
    ("baselines/runner.py", 'else seed_number("seed", seed)', 'else int(seed)', SCENARIOS),
    ("baselines/runner.py",
     '        hold_after_end = non_negative("hold_after_end", hold_after_end)',
     '        hold_after_end = float(hold_after_end)', SCENARIOS),
    # The Python API's task names, keyword dicts, checkpoint cadence and report folder
    # (458-463).
    ("baselines/reproduce.py", '    out = Path(out)  # a str too', '    out = out  # a str too',
     SCENARIOS),
    ("policies/train.py", '    if checkpoint_every not in (0, None):', '    if False:', POLICIES),
    ("policies/train.py", '    hyper = options("hyper", hyper, "hyper-parameters")',
     '    hyper = hyper or {}', POLICIES),
    ("policies/evaluate.py", '    task = task_name(task)\n    env_kwargs = options(',
     '    task = str(task)\n    env_kwargs = options(', POLICIES),
    ("an_envs/_validation.py",
     '    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):',
     '    if not isinstance(value, dict):', BASELINES),
    ("an_envs/envs/__init__.py", '    if name not in MAX_EPISODE_STEPS:', '    if name is None:',
     POLICIES),
    # A run's outputs written to a folder given as a str (464).
    ("baselines/runner.py", '    out_dir = Path(out_dir)\n    out_dir.mkdir(', '    out_dir.mkdir(',
     SCENARIOS),
    # Checks at construction (465-491): the vehicle's gains and switch, the controller's
    # compensator, the composed fields, the sim before its reset, reset options that are no
    # dict, and the switches of the Python API.
    ("an_envs/dynamics.py", '        flag("VehicleParams.saturate", self.saturate)\n', '',
     "tests/test_dynamics.py"),
    ("an_envs/dynamics.py", 'sequence(f"VehicleParams.{name}", getattr(self, name), 4)',
     'getattr(self, name)', "tests/test_dynamics.py"),
    ("an_envs/_validation.py", '    if not isinstance(value, bool | np.bool_):',
     '    if value is None:', f"tests/test_dynamics.py {ZOO}"),
    ("an_envs/_validation.py", '    if length is not None and len(vals) != length:',
     '    if False:', f"tests/test_dynamics.py {CONTROLLER}"),
    ("an_envs/_validation.py", '        flat = np.ndim(value) == 1',
     '        flat = np.ndim(value) >= 1', f"tests/test_dynamics.py {CONTROLLER}"),
    ("an_envs/_validation.py", '    except ValueError:  # a ragged nesting',
     '    except TypeError:  # a ragged nesting', f"tests/test_dynamics.py {CONTROLLER}"),
    ("an_envs/controller.py", '            if vals is None and length is None:',
     '            if vals is None:', CONTROLLER),
    ("an_envs/fields.py", 'not isinstance(other, bool) and other == 0:',
     'not isinstance(other, bool) and other == 1:', FIELDS),
    ("an_envs/fields.py", '        if not terms:\n', '        if False:\n', FIELDS),
    ("an_envs/fields.py", '            field_object(f"SumField.terms[{i}]", f)',
     '            f', FIELDS),
    ("an_envs/fields.py", '        if not isinstance(self.terms, tuple | list):',
     '        if False:', FIELDS),
    ("an_envs/fields.py", '        field_object("ScaledField.base", self.base)',
     '        self.base', FIELDS),
    ("an_envs/fields.py", 'real("ScaledField.k", self.k)', 'self.k', FIELDS),
    ("an_envs/fields.py", '        if not callable(self.fn):', '        if False:', FIELDS),
    ("an_envs/fields.py", 'positive("CallableField.step", self.step)', 'self.step', FIELDS),
    ("an_envs/fields.py", '    if isinstance(value, type) or not isinstance(value, ScalarField):',
     '    if not isinstance(value, ScalarField):', FIELDS),
    ("an_envs/fields.py", '    if isinstance(spec, type):  # D1Plume', '    if False:  # D1Plume',
     FIELDS),
    ("an_envs/sim.py",
     '        if self.state is None:\n            raise RuntimeError(f"ClusterSim.',
     '        if False:\n            raise RuntimeError(f"ClusterSim.', SIM),
    ("an_envs/_validation.py", '    given = options("options", value, "reset options")',
     '    given = dict(value or {})', f"tests/test_validation.py {ENVS}"),
    ("an_envs/multiagent/parallel.py",
     '        given = options_dict("options", options, "reset options")',
     '        given = options or {}', ENVS),
    ("policies/evaluate.py", '    heldout = flag("heldout", heldout)\n', '', POLICIES),
    ("policies/train.py", 'flag("per_drone", per_drone)', 'bool(per_drone)', POLICIES),
    ("policies/train.py", 'flag("progress_bar", progress_bar)', 'bool(progress_bar)', POLICIES),
    ("policies/train.py", 'flag("randomize_fields", randomize_fields)', 'bool(randomize_fields)',
     POLICIES),
    ("baselines/reproduce.py", 'flag("quick", quick)', 'bool(quick)', POLICIES),
    ("baselines/reproduce.py", 'flag("progress", progress)', 'bool(progress)', POLICIES),
    ("baselines/__init__.py", '    search = flag("search", search)\n', '', BASELINES),
    # A batch's coplanar cluster, on which no other cluster's gradient may depend (492-495).
    ("an_envs/envs/engine.py", '        fits = ~coplanar(pos)',
     '        fits = np.ones(len(pos), bool)', ENVS),
    ("an_envs/envs/engine.py",
     'reading[fits]) * (\n                self.length_scale / self.reading_scale\n            )',
     'reading[fits])', ENVS),
    ("an_envs/envs/engine.py", '            grad = self._fit_apart(pos, reading)',
     '            grad = np.zeros((pos.shape[0], 3))', ENVS),
    ("an_envs/gradient.py", '    return ~(np.abs(det) > _SINGULAR_TOL * scale)  # robots',
     '    return np.abs(det) > _SINGULAR_TOL * scale  # robots', ENVS),
    # A scenario by name or path wherever one is flown, what is neither, and a policy that is
    # no run folder (496-501).
    ("an_envs/scenarios/__init__.py", '    if not isinstance(spec, str | Path):',
     '    if False:', SCENARIOS),
    ("an_envs/scenarios/__init__.py",
     '    return spec if isinstance(spec, Scenario) else load_scenario(spec)',
     '    return spec', SCENARIOS),
    ("baselines/runner.py", '    given = options("policy_kwargs", policy_kwargs, "policy options")',
     '    given = policy_kwargs or {}', SCENARIOS),
    ("baselines/runner.py", '    scenario = as_scenario(scenario)\n    seed = ', '    seed = ',
     SCENARIOS),
    ("baselines/runner.py", '    scenario = as_scenario(scenario)\n    return gym.make(',
     '    return gym.make(', SCENARIOS),
    ("policies/evaluate.py", '        if not isinstance(path, str | os.PathLike):',
     '        if False:', POLICIES),
    # The held-out set's task, by name or id, named when unknown (502-503).
    ("policies/heldout.py", '        object.__setattr__(self, "task", task_name(self.task))',
     '        pass', POLICIES),
    ("policies/heldout.py", '    task, count = task_name(task), positive_count(',
     '    task, count = task, positive_count(', POLICIES),
    # A field sampler that is no callable (504).
    ("an_envs/envs/engine.py",
     '        if field_sampler is not None and not callable(field_sampler):',
     '        if False:', ENVS),
    # render() before reset(), on every front (505-507).
    ("an_envs/envs/viewer.py",
     '        _require_reset(self.engine)\n        if self.viewer is None:',
     '        if self.viewer is None:', RENDER),
    ("an_envs/envs/viewer.py",
     '        _require_reset(self.engine)\n        if self.viewers is None:',
     '        if self.viewers is None:', RENDER),
    ("an_envs/envs/viewer.py", '    if engine.truth is None:\n        raise RuntimeError("render()',
     '    if False:\n        raise RuntimeError("render()', RENDER),
    # A scripted policy's episode starts (508).
    ("baselines/policies.py",
     '        return bool_mask("episode_start", given, (given.shape,)).reshape(batch)',
     '        return given.astype(bool).reshape(batch)', BASELINES),
    # Starts inside the workspace (509-512).
    ("an_envs/envs/tasks.py", "        box = self.start_region()", "        box = self.start_box()",
     f"{ENVS} {ZOO}"),
    ("an_envs/envs/tasks.py", "        if np.any(lo > hi):", "        if False:", f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", "        if outside.any():", "        if False:", f"{ENVS} {ZOO}"),
    ("an_envs/envs/engine.py", "            self.task.start_region()  # a workspace",
     "            pass  # a workspace", f"{ENVS} {ZOO}"),
    # A static source out of the workspace's reach (513).
    ("an_envs/envs/tasks.py", "            if reach >= self.arrival_radius:",
     "            if False:", f"{ENVS} {ZOO}"),
    # A control period at which the velocity loop is unstable (514-519).
    ("an_envs/controller.py", "            if pole <= -1.0:", "            if False:", CONTROLLER),
    ("an_envs/envs/engine.py", "        self.check_control_period(residual=False)\n", "",
     f"{ENVS} {CONTROLLER}"),
    ("an_envs/multiagent/parallel.py",
     '        self.engine.check_control_period(self.control == "residual")\n', "",
     f"{ZOO} {CONTROLLER}"),
    ("an_envs/controller.py", "            kp = float(np.max(self.velocity_gains[",
     "            kp = float(np.min(self.velocity_gains[", CONTROLLER),
    ("an_envs/controller.py",
     '        if self.config.mode == "paper":\n            if velocity_mask',
     '        if True:\n            if velocity_mask', CONTROLLER),
    ("an_envs/controller.py", "        self._damping = vehicle.damping",
     "        self._damping = np.asarray(vehicle.kv, float)", CONTROLLER),
    # An s_des the field never comes near (520-523).
    ("an_envs/envs/tasks.py",
     "        if not (self.s_des - s_threshold < hi and self.s_des + s_threshold > lo):",
     "        if not (self.s_des - s_threshold < hi):", f"{ENVS} {FIELDS}"),
    ("an_envs/envs/tasks.py", "        self._check_surface_reachable(p.s_threshold)\n", "",
     f"{ENVS} {FIELDS}"),
    ("an_envs/fields.py", "        return sum(lo for lo, _ in parts), sum(hi for _, hi in parts)",
     "        return sum(lo for lo, _ in parts), max(hi for _, hi in parts)", f"{ENVS} {FIELDS}"),
    ("an_envs/fields.py",
     "        return None if base is None else tuple(sorted((f.k * base[0], f.k * base[1])))",
     "        return None if base is None else (f.k * base[0], f.k * base[1])", f"{ENVS} {FIELDS}"),
    # Eq 2's held-command constants at light damping (524-528).
    ("an_envs/dynamics.py", "    small = x < SERIES_BELOW\n", "    small = x < 0.0\n",
     f"{DYNAMICS} {CONTROLLER}"),
    ("an_envs/dynamics.py", "        phi2 = 1.0 / math.factorial(n + 2) - x * phi2",
     "        phi2 = 1.0 / math.factorial(n + 2) + x * phi2", DYNAMICS),
    ("an_envs/dynamics.py", "    for n in range(6, -1, -1):  # Horner, from the smallest term",
     "    for n in range(1, -1, -1):  # Horner, from the smallest term", DYNAMICS),
    ("an_envs/dynamics.py", "    pos = np.where(small, h * h * phi2, (h - gain) / k_closed)",
     "    pos = (h - gain) / k", DYNAMICS),
    ("an_envs/controller.py", "    return math.log1p(2.0 / (r - 1.0)) / k if r > 1.0 else math.inf",
     "    return math.log((r + 1.0) / (r - 1.0)) / k if r > 1.0 else math.inf", CONTROLLER),
    # No finite input overflows into NaN (529-537).
    ("an_envs/dynamics.py", "    if not all_within(state.pos, MAX_POSITION):",
     "    if not all_finite(state.pos):", BACKENDS),
    ("an_envs/flight.py",
     "    if not np.isfinite(new_pos.sum()) or max(new_pos.max(), -new_pos.min()) > MAX_POSITION:",
     "    if not np.isfinite(new_pos.sum()):", BACKENDS),
    ("an_envs/_validation.py",
     "        return math.isfinite(sum(values)) and -bound <= min(values) and max(values) <= bound",
     "        return math.isfinite(sum(values)) and max(values) <= bound", BACKENDS),
    ("an_envs/_validation.py", "    return bool(-bound <= arr.min() and arr.max() <= bound)",
     "    return bool(arr.max() <= bound)", BACKENDS),
    ("an_envs/sim.py", '            check_bounded("R0", R0, MAX_POSITION)', "            pass",
     SIM),
    ("an_envs/sensors.py", "                at_most(label, non_negative(label, sigma), MAX_SIGMA)",
     "                non_negative(label, sigma)", f"{SENSORS} {ENVS}"),
    ("an_envs/sensors.py",
     '        for name in ("gps_sigma", "scalar_sigma", "velocity_sigma",',
     '        for name in ("gps_sigma", "velocity_sigma",',
     f"{SENSORS} {ENVS}"),
    ("an_envs/wind.py", "        if math.hypot(*map(float, self.mean)) > MAX_WIND_SPEED:",
     "        if max(self.mean) > MAX_WIND_SPEED:", f"{WIND} {ENVS}"),
    ("an_envs/envs/tasks.py", "        if np.abs(ws).max() > MAX_LENGTH:",
     "        if ws.max() > MAX_LENGTH:", ENVS),
    # Tiny and signed values the tasks took (538-545).
    ("an_envs/envs/tasks.py", '        at_least("speed", self.speed, MIN_SPEED, " m/s")\n', "",
     ENVS),
    ("an_envs/sensors.py", "        steps = round(k) if math.isfinite(k) else 0",
     "        steps = round(k)", f"{SENSORS} {ENVS}"),
    ("an_envs/envs/tasks.py", "    unit = abs(s_des)\n", "    unit = s_des\n", ENVS),
    ("an_envs/envs/tasks.py", "    if unit < MIN_S_DES:", "    if False:", ENVS),
    ("an_envs/envs/tasks.py", "        progress = (e_prev - e) / self._error_unit",
     "        progress = (e_prev - e) / self.s_des", ENVS),
    ("an_envs/envs/tasks.py", "np.minimum(err / self._error_unit, 10.0)",
     "np.minimum(err / self.s_des, 10.0)", ENVS),
    ("an_envs/envs/tasks.py", "        return arrived & (hold >= self.hold_time - 1e-9)",
     "        return hold >= self.hold_time - 1e-9", ENVS),
    ("an_envs/envs/tasks.py", "        success = on & (self.hold >= self.hold_time - 1e-9)",
     "        success = self.hold >= self.hold_time - 1e-9", ENVS),
    # The PettingZoo envs' reward weights (546-547).
    ("an_envs/multiagent/parallel.py",
     '        at_most("formation_weight", self.formation_weight, MAX_WEIGHT)\n', "", ZOO),
    ("an_envs/multiagent/parallel.py",
     '        at_most("consensus_weight", self.consensus_weight, MAX_WEIGHT)\n', "", ZOO),
    # A plume's lengths (548-554).
    ("an_envs/fields.py", "        if not MIN_PLUME_WIDTH <= p4 <= MAX_LENGTH:",
     "        if not 0.0 < p4 <= MAX_LENGTH:", FIELDS),
    ("an_envs/fields.py", "                if abs(value) > MAX_LENGTH:",
     "                if False:", FIELDS),
    ("an_envs/fields.py",
     '            for term in ("offset", "amplitude", "exp_scale"):',
     '            for term in ("offset",):', FIELDS),
    ("an_envs/fields.py", '        check_bounded("LinePlume.source", src, MAX_LENGTH)\n', "",
     FIELDS),
    ("an_envs/fields.py", "        if big > 1e150 or 0.0 < big < 1e-150:", "        if False:",
     FIELDS),
    ("an_envs/fields.py",
     '        at_least("LinePlume.width", self.width, MIN_PLUME_WIDTH, " m")\n', "", FIELDS),
    ("an_envs/fields.py",
     '            at_most(f"LinePlume.{name}", getattr(self, name), MAX_LENGTH, " m")',
     "            pass", FIELDS),
    # PlumeFollowing's potential progress (555-560; 557 and 559 rewritten when it became the
    # default).
    ("an_envs/envs/tasks.py",
     '        if self.progress_rule == "tangent":\n            moved = dot_of(',
     '        if True:\n            moved = dot_of(', MISSIONS),
    ("an_envs/envs/tasks.py",
     '        if self.progress_rule == "tangent":\n            return np.add.reduce(',
     '        if True:\n            return np.add.reduce(', MISSIONS),
    ("an_envs/fields.py", "along + (z_raw - z) * tz", "along", MISSIONS),
    ("an_envs/fields.py", "(0.0, 8.0 / 9.0)", "(0.0, 1.0)", MISSIONS),
    ("an_envs/fields.py", "return 0.0 * z_after", "return z_after - z_before", MISSIONS),
    ("an_envs/scenarios/__init__.py", "                         else v if k in choices",
     "                         else v if False", SCENARIOS),
    # The per-state outward distances follow the judge's rule (561).
    ("baselines/runner.py", '    moved = task.path_moves(point, traj["t"])',
     '    moved = np.sum(np.diff(point, axis=0) * task.axis_offset(point, traj["t"])[1][1:], -1)',
     MISSIONS),
    # The potential progress from the offsets the judge keeps (562-564).
    ("an_envs/fields.py", "return norm(perp), tangent, d", "return norm(perp), tangent, 0.0 * d",
     MISSIONS),
    ("an_envs/envs/tasks.py", "float(self.plume._axis_arc(z0, z))",
     "float(self.plume._axis_arc(z, z0))", MISSIONS),
    ("an_envs/envs/tasks.py", "return arc + offset_after[2] - offset_before[2]",
     "return arc + offset_after[2]", MISSIONS),
    # A single env's action checked on floats, and its judge's row as numbers (565-572).
    ("an_envs/envs/cluster_env.py", "return np.array([min(max(v, -1.0), 1.0) for v in values])",
     "return np.array(values)", ENVS),
    ("an_envs/envs/cluster_env.py", "if math.isfinite(sum(values)):", "if True:", ENVS),
    ("an_envs/envs/cluster_env.py", 'action.dtype.char in "fd" and action.shape == shape',
     'action.dtype.char in "fd"', f"{ENVS} {RENDER}"),
    ("an_envs/envs/tasks.py", "return float(reward), info, bool(success), np.int64(success)",
     "return float(reward), info, bool(success), np.int64(0)", ENVS),
    ("an_envs/envs/tasks.py", 'info["time_near_source"] = np.float64(hold)',
     'info["time_near_source"] = np.float64(0.0)', ENVS),
    ("an_envs/envs/tasks.py", '"acquired": np.float64(acquired * 1.0),',
     '"acquired": np.float64(success * 1.0),', MISSIONS),
    ("an_envs/envs/tasks.py", "if last is None or last[0] is not truth or last[1] is not one:",
     "if last is None or last[0] is not truth:", MISSIONS),
    ("an_envs/envs/engine.py", "judge = self.task.evaluate_one if one else self.task.evaluate",
     "judge = self.task.evaluate", f"{ENVS} {ZOO}"),
    # The observation clipped before its float32 cast (573).
    ("an_envs/envs/engine.py",
     "np.maximum(obs, -OBS_BOUND, out=out)", "np.maximum(obs.astype(np.float32), -OBS_BOUND)",
     ENVS),
    # A single env's moving source and hold on numbers (574-577).
    ("an_envs/envs/tasks.py", "ax, ay = plume._axis_xy(plume._clip_z(0.0), t)",
     "ax, ay = plume._axis_xy(plume._clip_z(0.0), 0.0)", ENVS),
    ("an_envs/envs/tasks.py", "hold = self.hold.item() + dt if arrived else 0.0",
     "hold = self.hold.item() + dt", ENVS),
    ("an_envs/envs/tasks.py", "self.hold.item() + dt if arrived",
     "self.hold.item() + 2 * dt if arrived", ENVS),
    ("an_envs/envs/tasks.py", "np.int64(2 if success else 1 if hold > 0 else 0)",
     "np.int64(2 if success else 0)", ENVS),
    ("an_envs/fields.py",
     "return float(profile.derivative(z)) if isinstance(z, float) else profile.derivative(z)",
     "return float(profile(z)) if isinstance(z, float) else profile.derivative(z)",
     f"{ENVS} {FIELDS}"),
    ("an_envs/fields.py", "return float(profile(u)) if isinstance(u, float) else profile(u)",
     "return float(profile(0.0)) if isinstance(u, float) else profile(u)", f"{ENVS} {FIELDS}"),
    ("an_envs/dynamics.py", 'with np.errstate(over="ignore", invalid="ignore"):',
     "with np.errstate():", "tests/test_backends.py"),
    ("an_envs/envs/engine.py", 'positive("reading_scale", reading_scale), MIN_READING_SCALE',
     'positive("reading_scale", reading_scale), 0.0', ENVS),
    ("an_envs/dynamics.py", '    with np.errstate(invalid="ignore"):\n        return np.tan(',
     '    with np.errstate():\n        return np.tan(', "tests/test_backends.py"),
    ("an_envs/flight.py", "    if max(new_rate.max(), -new_rate.min()) > MAX_YAW_RATE:\n",
     "    if False:\n", "tests/test_backends.py"),
    ("an_envs/dynamics.py", "    if not all_within(state.yaw_rate, MAX_YAW_RATE):\n",
     "    if False:\n", "tests/test_backends.py"),
    ("an_envs/flight.py", "for bad in (1, 2, 3):", "for bad in (1, 2):", "tests/test_backends.py"),
)  # fmt: skip


def stale() -> list[int]:
    """The mutants whose text no longer occurs exactly once in their file."""
    return [i for i, (path, old, _, _) in enumerate(MUTANTS)
            if (ROOT / path).read_text().count(old) != 1]  # fmt: skip


def _pytest(tests: list[str]) -> tuple[bool, str | None]:
    """Run ``pytest -q -x`` on ``tests``: ``(a test failed, the first failed test's node id)``.

    The node id is None if pytest failed before any test did (the mutant broke an import, say).
    """
    # The list's own check (tests/test_bench.py) would fail under any mutant, whose text is
    # then not in its file: it skips itself where this variable is set.
    env = {**os.environ, MUTATED: "1"}
    result = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
                             *tests], cwd=ROOT, capture_output=True, text=True,
                            env=env)  # fmt: skip
    if result.returncode == 5:  # pytest's "no tests ran"
        raise SystemExit(f"no test ran in {' '.join(tests)}: {result.stdout.strip()[-300:]}")
    failed = [line.split(" ", 1)[1].split(" - ", 1)[0] for line in result.stdout.splitlines()
              if line.startswith(("FAILED ", "ERROR "))]  # fmt: skip
    return result.returncode != 0, failed[0] if failed else None


def run(index: int, first: str | None = None) -> tuple[bool, str | None]:
    """Apply mutant ``index``, run its tests, restore the file: ``(a test failed, which)``.

    ``first``, a test's node id, runs alone before the mutant's files; if it fails, they do not.
    """
    path, old, new, tests = MUTANTS[index]
    file = ROOT / path
    source = file.read_text()
    file.write_text(source.replace(old, new))
    try:
        if first is not None:
            killed, killer = _pytest([first])
            if killed:
                return True, killer or first
        return _pytest(tests.split())
    finally:
        file.write_text(source)


def _key(index: int) -> list[str]:
    """What a killer file records a mutant by: its index, file and both texts."""
    path, old, new, _ = MUTANTS[index]
    return [str(index), path, old, new]


def read_killers(path: Path) -> dict[int, str]:
    """The killers recorded in ``path`` (empty if there is none) for the mutants as they are."""
    if not path.is_file():
        return {}
    current = {tuple(_key(i)): i for i in range(len(MUTANTS))}
    entries = json.loads(path.read_text())
    return {current[tuple(e["mutant"])]: e["test"] for e in entries
            if tuple(e["mutant"]) in current}  # fmt: skip


def write_killers(path: Path, killers: dict[int, str]) -> None:
    """Write ``killers`` (mutant index to a test's node id) to ``path``, in index order."""
    # One entry a line, so that a rerun's changes read as a diff of lines.
    lines = (json.dumps({"mutant": _key(i), "test": killers[i]}) for i in sorted(killers))
    path.write_text("[\n" + ",\n".join(lines) + "\n]\n")


def _indices(text: str) -> list[int]:
    """``"0,3,7-9"`` as ``[0, 3, 7, 8, 9]``; a ``ValueError`` for anything else."""
    chosen = []
    for part in text.split(","):
        first, dash, last = part.partition("-")
        if dash and int(last) < int(first):
            raise ValueError(part)
        chosen += range(int(first), int(last) + 1) if dash else [int(first)]
    return chosen


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--only",
        help="comma-separated mutant indices or ranges A-B, both ends included (default: all)",
    )
    parser.add_argument("--list", action="store_true", help="print the mutants and stop")
    parser.add_argument(
        "--killers",
        type=Path,
        help="JSON file of each mutant's first failing test: run it first, record new ones",
    )
    args = parser.parse_args()
    chosen = range(len(MUTANTS))
    if args.only is not None:
        try:
            chosen = _indices(args.only)
        except ValueError:
            parser.error(
                f"--only takes comma-separated mutant indices or ranges A-B, got {args.only!r}"
            )
        bad = [i for i in chosen if not 0 <= i < len(MUTANTS)]
        if bad:
            parser.error(f"--only: no mutant {bad} (there are {len(MUTANTS)}, from 0)")
    if args.list:
        for i in chosen:
            path, old, new, tests = MUTANTS[i]
            print(f"{i:2d} {path}: {old.strip()!r} -> {new.strip()!r} ({tests})")
        return
    gone = stale()
    if gone:
        sys.exit(f"mutants {gone} no longer apply to the code: update MUTANTS")
    paths = sorted({MUTANTS[i][0] for i in chosen})
    dirty = subprocess.run(["git", "status", "--porcelain", "--", *paths], cwd=ROOT,
                           capture_output=True, text=True).stdout.strip()  # fmt: skip
    if dirty:
        sys.exit(f"commit or stash these first, which the mutants edit in place:\n{dirty}")
    # A terminated run (kill, a CI job cancelled) must put the mutated file back as Ctrl-C does:
    # as SystemExit, SIGTERM unwinds through run()'s finally.
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
    counts = {"KILLED": 0, "SURVIVED": 0}
    killers = read_killers(args.killers) if args.killers else {}
    first = sorted({killers[i] for i in chosen if i in killers})
    if first:
        # A recorded test that fails on the code as it is would "kill" every mutant it is
        # first for: each must pass unmutated, once, before it may judge a mutant alone.
        failed, which = _pytest(first)
        if failed:
            sys.exit(f"a recorded killer fails on the code as it is ({which}): rerun without "
                     "--killers, or delete its entry")  # fmt: skip
        print(f"{len(first)} recorded killers pass on the code as it is", flush=True)
    for i in chosen:
        tic = time.perf_counter()
        killed, killer = run(i, killers.get(i))
        verdict = "KILLED" if killed else "SURVIVED"
        counts[verdict] += 1
        if args.killers:
            if killer is not None:
                killers[i] = killer
            else:
                killers.pop(i, None)
            write_killers(args.killers, killers)
        path, old, new, _ = MUTANTS[i]
        print(f"{i:2d} {verdict:8s} {time.perf_counter() - tic:4.0f} s  {path}: "
              f"{old.strip()[:50]!r} -> {new.strip()[:40]!r}"
              + (f"  by {killer}" if killer else ""), flush=True)  # fmt: skip
    print(f"KILLED: {counts['KILLED']}; SURVIVED: {counts['SURVIVED']}")


if __name__ == "__main__":
    main()
