"""TOML scenarios (schema and errors) and the an-envs command line."""

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from conftest import assert_lines_inside_limits, axes_box

from an_envs.cli import main
from an_envs.scenarios import SCENARIO_NAMES, ScenarioError, load_scenario

PAPER = {"seek-static-1", "seek-static-2", "seek-static-3", "seek-static-4", "seek-moving",
         "iso-nav-A", "iso-nav-B", "iso-map-A", "iso-map-B", "iso-map-C", "plume-1-1",
         "plume-1-2", "plume-1-3", "plume-1-4", "plume-2"}  # fmt: skip


def test_every_paper_scenario_ships_and_builds_its_env():
    assert PAPER <= set(SCENARIO_NAMES)
    for name in SCENARIO_NAMES:
        sc = load_scenario(name)
        env = gym.make(sc.env_id, max_episode_steps=sc.max_episode_steps, **sc.env_kwargs)
        obs, _ = env.reset(seed=sc.seed)
        assert env.observation_space.contains(obs)
        start = sc.env_kwargs["start"]
        np.testing.assert_allclose(env.unwrapped.engine.targets[0, :3], start[:3])


#: Table V's tetrahedron and Tables X and XII's prisms (lengths in m, angles in degrees).
TABLE_V = {"L12": 30.0, "L13": 30.0, "LB4": 24.5, "alpha": 10.0, "beta": 60.0, "xi": 20.0}


def _prism(link):
    lengths = dict.fromkeys(("L_C2", "L_23", "L_C4", "L_45", "L_C6", "L_67", "L_C8", "L_89"), link)
    angles = {f"{a}_{i}": 0.0 for a in ("alpha", "beta") for i in (3, 4, 5, 6, 7, 9)}
    return {**lengths, "zeta": 90.0, **angles}


#: What the paper's tables say each shipped paper scenario flies: the formation, the speeds, and
#: Tables VI-VII's mapping or Tables XI and XIII's plume parameters (angles in degrees).
MAPPING = ("s_des", "n_hat", "delta_n", "s_threshold", "n_threshold", "delta_threshold",
           "rho_threshold", "gamma_threshold")  # fmt: skip
PLUME = ("s_prom", "delta_threshold", "psi_threshold", "s_term")
PAPER_TABLES = {
    "iso-map-A": (TABLE_V, 4.0, None, dict(zip(MAPPING, (8.0, (0, 0, 1), -110.0, 0.25, 10.0,
                                                         50.0, 10.0, 10.0)))),  # Table VI
    "iso-map-B": (TABLE_V, 5.0, None, dict(zip(MAPPING, (7.0, (1, 0, 0), -100.0, 0.5, 10.0,
                                                         50.0, 10.0, 10.0)))),  # Table VII
    **{f"plume-1-{k}": (_prism(35.0), 5.0, 5.0, dict(zip(PLUME, (20.0, 10.0, 15.0, 2.0))))
       for k in (1, 2, 3, 4)},  # Tables X and XI
    "plume-2": (_prism(25.0), 5.0, 5.0, dict(zip(PLUME, (20.0, 15.0, 15.0, 3.0)))),  # XII, XIII
    **{name: (TABLE_V, None, None, {}) for name in ("seek-static-1", "seek-static-2",
       "seek-static-3", "seek-static-4", "seek-moving", "iso-nav-A", "iso-nav-B")},
}  # fmt: skip
ANGLES = {"alpha", "beta", "xi", "zeta", "rho_threshold", "gamma_threshold", "psi_threshold"}


@pytest.mark.parametrize("name", sorted(PAPER_TABLES))
def test_each_paper_scenario_flies_the_papers_tables(name):
    from baselines import for_env

    shape, speed, rot_speed_deg, params = PAPER_TABLES[name]
    scenario = load_scenario(name)
    env = gym.make(scenario.env_id, **scenario.env_kwargs)
    engine = env.unwrapped.engine
    task, kin = engine.task, engine.kin
    for var, value in shape.items():
        value = np.deg2rad(value) if var.split("_")[0] in ANGLES else value
        assert engine.nominal[kin.index(var)] == pytest.approx(value, abs=1e-12), var
    if speed is not None:
        assert task.speed == speed
    if rot_speed_deg is not None:
        assert task.rot_speed == pytest.approx(np.deg2rad(rot_speed_deg))
    source = task.params if scenario.task == "IsosurfaceMapping" else task
    for key, value in params.items():
        value = np.deg2rad(value) if key in ANGLES else value
        got = getattr(source, key)
        assert np.allclose(got, value, rtol=1e-12, atol=0), (key, got, value)
    if scenario.task == "IsosurfaceMapping":
        assert for_env(env, policy_kwargs=scenario.policy).d_orbit == 1.0  # d_orbit = +1
    # Sec. II and Fig. 1: 1.8 m GPS noise and a Von Karman wind of 5 m/s.
    assert engine.sim.sensors.config.gps_sigma == 1.8
    assert engine.sim.wind.config.model == "von_karman" and engine.sim.wind.config.w20 == 5.0


def write(tmp_path, text, name="mission.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


BASE = """name = "custom"
task = "SourceSeeking"
duration = 20.0
"""


@pytest.mark.parametrize(
    "extra, match",
    [
        ('colour = "red"\n', r"unknown key\(s\) \['colour'\] in the top level"),
        ("[mission]\nspeed_limit = 3.0\n", r"unknown key 'speed_limit' in \[mission\]"),
        ('[mission]\narrival_radius = "far"\n', "mission.arrival_radius must be a number"),
        ("[start]\nposition = [1.0, 2.0]\n", "start.position must be a list of 3 numbers"),
        ('field = "plume_9"\n', "field 'plume_9' is not one of"),
        ("[wind]\nstrength = 3.0\n", r"unknown key\(s\) \['strength'\] in \[wind\]"),
        ("[wind]\nw20 = -5.0\n", "w20"),
        ("seed = -1\n", "seed must be >= 0"),
        ("[field]\nplumes = [{ p1 = 10.0, p9 = 1.0 }]\n", r"unknown key\(s\) \['p9'\]"),
        # TOML reads 1e400 as inf, which reached D1Plume without the file's name.
        ("[field]\nplumes = [{ p1 = 1e400 }]\n", r"field.plumes\[0\].p1 must be a number, got inf"),
        ('[field]\nplumes = [{ p1 = "big" }]\n', "p1 must be a number or a profile table"),
        ("[vehicle]\nku = [12.63, 7.61, 6.63]\n", "vehicle.ku must be a list of 4 numbers"),
        ("[vehicle]\nkv = [1.43, 0.84, -7.56, 0.54]\n", "VehicleParams.kv entry"),
        ('[vehicle]\ndrag = "tailwind"\n', "VehicleParams.drag"),
        ("[vehicle]\nwings = 2\n", r"unknown key\(s\) \['wings'\] in \[vehicle\]"),
        # Values of the right type but out of range once reached gym.make, which failed without
        # naming the file; these others crashed the loader itself.
        ("[mission]\narrival_radius = -1.0\n", "arrival_radius must be positive"),
        ("dt = 1e300\n", "dt must be at most"),
        ("duration = 1e300\n", "more control steps than a run can count"),
        ('task = ["SourceSeeking"]\n', "task .* is not one of"),
        ("[speeds]\nrot_speed_deg = true\n", "speeds.rot_speed_deg must be a number"),
        ("[speeds]\nrot_speed = 0.1\n", r"unknown key\(s\) \['rot_speed'\] in \[speeds\]"),
        # An env argument's error names the key it came from, where the two differ.
        (
            "[speeds]\nrot_speed_deg = 1e300\n",
            r"rot_speed must be at most 100, got .* \(key speeds\.rot_speed_deg\)",
        ),
        ("dt = 0.0\n", "dt must be positive"),
        ("seed = 1.5\n", "seed must be an integer, got 1.5"),  # not flown as seed 1
        ("duration = 0.0\n", "duration must be positive"),
        ("[wind]\nw20 = [5.0]\n", "wind.w20 must be a number"),
        ("[wind]\nw20 = 1e300\n", "w20 must be at most"),
        ("[vehicle]\nku = 12.6\n", "vehicle.ku must be a list of 4 numbers"),
        ("[formation.shape]\nxi_deg = 20.0\nxi = 0.3\n", "gives 'xi' twice"),
        # [policy]: the scripted policy's own options, checked by building it.
        ('[policy]\ndescent = "trend"\n', r"\[policy\]: ExtremaSeekingPolicy has no option"),
        ("[policy]\nd_extrema = 0.5\n", r"\[policy\]: d_extrema"),
        ("[policy]\nd_extrema = [1.0]\n", "policy.d_extrema must be a number"),
        ("[policy]\nd_extrema = 1e400\n", "policy.d_extrema must be a number, got inf"),
        ("policy = 3\n", r"\[policy\] must be a table"),
        ("name = 3\n", "name must be a string, got 3"),
        ("description = [1]\n", "description must be a string"),
        ("[field]\nplumes = []\n", r"\[field\] needs a non-empty list 'plumes'"),
        ('[field]\nplumes = "D1"\n', r"\[field\] needs a non-empty list 'plumes'"),
        (
            "[field]\nplumes = [{ p1 = { offset = 9.0, period = -1.0 } }]\n",
            r"field.plumes\[0\].p1: Profile.period must be positive",
        ),
    ],
)
def test_schema_errors_name_the_key_and_the_file(tmp_path, extra, match):
    key = extra.split("=")[0].strip()
    base = "\n".join(line for line in BASE.splitlines() if not line.startswith(key + " ="))
    path = write(tmp_path, extra + base + "\n" if "[" not in key else base + "\n" + extra)
    with pytest.raises(ScenarioError, match=match) as err:
        load_scenario(path)
    assert "mission.toml" in str(err.value)


def test_a_plume_scenario_takes_its_progress_rule_by_name(tmp_path):
    # [mission]'s values were all numbers; PlumeFollowing's progress is a word, which the
    # task checks (and the file's name comes with its error).
    base = BASE.replace('"SourceSeeking"', '"PlumeFollowing"')
    scenario = load_scenario(write(tmp_path, base + '[mission]\nprogress = "tangent"\n'))
    assert scenario.env_kwargs["progress"] == "tangent"
    for bad in ('"arc"', "3"):
        with pytest.raises(ScenarioError, match=r"mission\.toml: progress must be one of "
                           r"\['tangent', 'potential'\]"):  # fmt: skip
            load_scenario(write(tmp_path, base + f"[mission]\nprogress = {bad}\n"))


def test_negative_duration_and_missing_keys(tmp_path):
    with pytest.raises(ScenarioError, match="duration must be positive"):
        load_scenario(write(tmp_path, BASE.replace("20.0", "-1.0")))
    with pytest.raises(ScenarioError, match="missing required key 'task'"):
        load_scenario(write(tmp_path, 'name = "x"\nduration = 3.0\n'))
    with pytest.raises(ScenarioError, match="unknown scenario"):
        load_scenario("seek-static-9")
    # A path that names no file, and a file that is not TOML, are named; neither a
    # FileNotFoundError nor the TOML parser's own error reaches the user.
    with pytest.raises(ScenarioError, match=r"scenario file '.*nowhere\.toml' does not exist"):
        load_scenario(tmp_path / "nowhere.toml")
    with pytest.raises(ScenarioError, match=r"mission\.toml: not valid TOML: "):
        load_scenario(write(tmp_path, BASE + "[mission\n"))
    for bad in (3, None, ["seek-static-1"]):  # was Path()'s TypeError
        with pytest.raises(ScenarioError, match="^a scenario is a shipped name or a TOML file's "):
            load_scenario(bad)


def test_field_as_a_sum_of_d1_plumes_with_profiles(tmp_path):
    text = (
        BASE
        + """[field]
plumes = [
  { p1 = { offset = 100.0, rate = 0.5 }, p4 = 20.0, x_p = { offset = -50.0, rate = 1.0 } },
  { p1 = 50.0, p3 = { exp_scale = 1.0, exp_rate = 0.03 }, p4 = 10.0 },
]
"""
    )
    # Two plumes have no single source: SourceSeeking cannot judge arrival without one.
    with pytest.raises(ScenarioError, match="needs a single D1Plume field"):
        load_scenario(write(tmp_path, text))
    sc = load_scenario(write(tmp_path, text + "[mission]\nsource = [0.0, 0.0, 0.0]\n"))
    f = sc.env_kwargs["field"]
    value = f.value(np.array([0.0, 0.0, 0.0]), 10.0)
    expected = 105.0 / ((40.0 / 20.0) ** 2 + 1.0) + 50.0 / (1.0 / 100.0 + 1.0)
    assert value == pytest.approx(expected)


def test_a_plume_table_without_p4_is_d1_with_its_default_width(tmp_path):
    from an_envs.fields import D1Plume

    text = BASE + "[mission]\nsource = [0.0, 0.0, 0.0]\n[field]\nplumes = [{ p1 = 10.0 }]\n"
    (plume,) = load_scenario(write(tmp_path, text)).env_kwargs["field"].terms
    assert plume.p4 == D1Plume(p1=10.0).p4 == 1.0  # docs/scenarios.md


def test_start_yaw_is_read_in_degrees_and_steps_are_counted_to_the_nearest(tmp_path):
    start = "[start]\nposition = [10.0, -20.0, 150.0]\nyaw_deg = 90.0\n"
    text = BASE.replace("20.0", "0.3") + start
    sc = load_scenario(write(tmp_path, text))
    assert sc.env_kwargs["start"] == (10.0, -20.0, 150.0, pytest.approx(np.pi / 2))
    # 0.3 / 0.1 is 2.9999999999999996 in floats: three control steps, not two.
    assert sc.max_episode_steps == 3
    env = gym.make(sc.env_id, max_episode_steps=sc.max_episode_steps, **sc.env_kwargs)
    env.reset(seed=0)
    engine = env.unwrapped.engine
    assert engine.targets[0, engine.kin.index("Psi_C")] == pytest.approx(np.pi / 2)
    ends = next(k for k in range(1, 10) if any(env.step(np.zeros(3, np.float32))[2:4]))
    assert ends == 3


def test_cli_list(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "an_envs/PlumeFollowing-v0" in out and "seek-static-4" in out and "plume_2" in out
    # The scenario table's columns line up, the departures' long names included.
    rows = out.split("scenarios:\n")[1].split("fields:")[0].splitlines()
    starts = {row.index(row.split()[1], len(row.split()[0]) + 2) for row in rows}
    assert len(rows) > 4 and len(starts) == 1, rows


def test_cli_run_writes_every_file(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    mission = write(tmp_path, BASE + "[start]\nposition = [0.0, 0.0, 60.0]\n")
    out = tmp_path / "out"
    assert main(["run", str(mission), "--seed", "3", "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"metrics.json", "trajectory.npz", "path3d.png", "readings.png",
            "heading_error.png"} <= names  # fmt: skip
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("scenario", "task", "seed", "success", "sim_time_s", "wall_time_s",
                "formation_rms_m", "time_to_source_s", "final_distance_m",
                "heading_error_rms_rad"):  # fmt: skip
        assert key in metrics
    assert metrics["seed"] == 3 and set(metrics["formation_rms_m"]) == {"L12", "L13", "LB4"}
    traj = np.load(out / "trajectory.npz")
    assert traj["true_pos"].shape[1:] == (4, 3) and len(traj["t"]) == len(traj["readings"])
    # The recorded velocity is the true cluster point's: its central differences agree, but for
    # the gusts' and the 1 Hz commands' kinks within a step.
    v, point, t = traj["velocity"], traj["point"], traj["t"]
    assert v.shape == point.shape == (len(t), 3)
    slope = (point[2:] - point[:-2]) / (t[2:] - t[:-2])[:, None]
    miss = np.linalg.norm(slope - v[1:-1], axis=-1)
    assert np.median(miss) < 0.1 * np.median(np.linalg.norm(v, axis=-1))


def test_cli_reports_schema_errors_without_a_traceback(tmp_path, capsys):
    bad = write(tmp_path, BASE + "oops = 1\n")
    assert main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "oops" in capsys.readouterr().err
    # A negative seed was a Gymnasium traceback; an output folder that cannot be made, an OSError.
    with pytest.raises(SystemExit) as exit_info:
        main(["run", str(write(tmp_path, BASE)), "--seed", "-1"])
    assert exit_info.value.code == 2
    assert "a seed must be an integer >= 0, got '-1'" in capsys.readouterr().err
    for bad in ("1.5", "abc"):  # not flown as seed 1, nor int()'s traceback
        with pytest.raises(SystemExit):
            main(["run", str(write(tmp_path, BASE)), "--seed", bad])
        assert f"a seed must be an integer >= 0, got '{bad}'" in capsys.readouterr().err
    blocker = write(tmp_path, "", name="not_a_folder")
    assert main(["run", str(write(tmp_path, BASE)), "--out", str(blocker / "o")]) == 1
    assert "not_a_folder" in capsys.readouterr().err


def test_a_runs_outputs_go_to_a_folder_given_as_a_str_or_a_path(tmp_path):
    pytest.importorskip("matplotlib")
    from baselines.runner import fly, write_outputs

    scenario = load_scenario(write(tmp_path, BASE))
    metrics, traj = fly(scenario)
    for out in (str(tmp_path / "as_str"), tmp_path / "as_path"):  # a str was an AttributeError
        paths = write_outputs(out, metrics, traj, scenario)
        assert {p.name for p in paths} >= {"metrics.json", "trajectory.npz", "path3d.png"}
        assert all(p.is_file() and p.parent == Path(out) for p in paths)


def test_reproduce_quick_mode_checks_real_outcomes(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    assert main(["reproduce", "--quick", "--out", str(tmp_path)]) == 0
    report = json.loads((tmp_path / "report.json").read_text())
    assert {c["section"] for c in report["checks"]} == {"IV.D.1", "V.B"}
    assert all(c["passed"] for c in report["checks"]), report["checks"]
    assert report["runs"]["seek-static-1"][0]["success"]
    assert report["machine"]["numpy"] == np.__version__ and "numpy_simd" in report["machine"]
    text = (tmp_path / "report.md").read_text()
    assert "| paper |" in text and "tolerance" in text
    assert (tmp_path / "iso-nav-B" / "seed-0" / "heading_error.png").is_file()


def test_reproduce_in_worker_processes_gives_the_same_report(tmp_path):
    pytest.importorskip("matplotlib")
    from baselines.reproduce import reproduce

    def outcome(report):
        runs = {name: [{k: v for k, v in m.items() if k != "wall_time_s"} for m in ms]
                for name, ms in report["runs"].items()}  # fmt: skip
        return report["checks"], runs

    serial = reproduce(str(tmp_path / "a"), seeds=2, quick=True, progress=False)  # a str too
    pooled = reproduce(tmp_path / "b", seeds=2, quick=True, progress=False, workers=2)
    assert outcome(serial) == outcome(pooled)
    assert [m["seed"] for m in pooled["runs"]["seek-static-1"]] == [0, 1]
    assert (tmp_path / "b" / "seek-static-1" / "seed-1" / "metrics.json").is_file()
    with pytest.raises(ValueError, match="workers"):
        reproduce(tmp_path / "c", quick=True, workers=0)


def test_reproduce_flies_one_process_per_cpu_unless_told(monkeypatch, tmp_path, capsys):
    # The main job uses the machine it is given; --workers still picks the count, and --seeds
    # and --quick reach the job too.
    import baselines.reproduce
    from an_envs import cli

    asked = []

    def fake(out, seeds, quick, workers):
        asked.append((out, seeds, quick, workers))
        return {"checks": [], "runs": {}}

    monkeypatch.setattr(baselines.reproduce, "reproduce", fake)
    assert main(["reproduce", "--quick", "--out", str(tmp_path)]) == 0
    assert main(["reproduce", "--out", str(tmp_path), "--workers", "1", "--seeds", "3"]) == 0
    assert asked == [(tmp_path, 1, True, cli.available_cpus()), (tmp_path, 3, False, 1)]
    assert cli.available_cpus() >= 1
    out = capsys.readouterr().out.splitlines()
    assert all(line.startswith("0 of 0 checks pass; ") for line in out)
    # It says how long the job took, and with how many processes.
    assert " s with 1 worker process; report: " in out[1]


def test_reproduce_says_how_many_checks_fail_with_no_documented_cause(monkeypatch, tmp_path,
                                                                     capsys):  # fmt: skip
    import baselines.reproduce

    def check(passed, cause, departure=""):
        return {"passed": passed, "cause": cause, "departure": departure}

    checks = [check(True, ""), check(False, "Formation RMS error."), check(False, ""),
              check(False, "", "seek-moving-vertical-x2")]  # fmt: skip
    monkeypatch.setattr(
        baselines.reproduce,
        "reproduce",
        lambda out, seeds, quick, workers: {"checks": checks, "runs": {}},
    )
    assert main(["reproduce", "--quick", "--out", str(tmp_path), "--workers", "1"]) == 0
    line = capsys.readouterr().out
    assert line.startswith("1 of 3 checks pass (documented departures: 0 of 1); "
                           "2 failing without a documented cause; ")  # fmt: skip


def test_report_checks_fail_honestly():
    from baselines.reproduce import build_checks

    run = {"success": False, "heading_error_rms_rad": 0.9, "time_to_source_s": None,
           "formation_rms_m": {"L12": 5.0, "L13": 3.0, "LB4": 1.0}}  # fmt: skip
    checks = {c.quantity: c for c in build_checks({"seek-static-4": [run]})}
    assert not checks["static-source trials reaching the source"].passed
    assert not checks["trial IV heading error RMS (rad)"].passed
    assert not checks["trial IV time to source (s)"].passed
    assert not checks["L12 RMS error (m)"].passed and checks["L13 RMS error (m)"].passed


def test_a_check_passes_only_if_every_run_passes_it():
    # "Every run must lie inside a check's tolerance, so more seeds can only fail more checks"
    # (README): one run outside fails the check, whichever runs lie inside.
    from an_envs.envs.tasks import MIN_FOLLOW
    from baselines.reproduce import build_checks

    def run(time_to_source):
        rms = {"L12": 2.0, "L13": 2.0, "LB4": 1.0}
        return {"success": True, "heading_error_rms_rad": 0.3, "formation_rms_m": rms,
                "time_to_source_s": time_to_source}  # fmt: skip

    time = "trial IV time to source (s)"
    assert {c.quantity: c for c in build_checks({"seek-static-4": [run(530.0)]})}[time].passed
    for runs in ([run(530.0), run(800.0)], [run(800.0), run(530.0)], [run(530.0), run(None)]):
        assert not {c.quantity: c for c in build_checks({"seek-static-4": runs})}[time].passed

    def mapping(slices, terminated_by="C"):
        return {"slices": [{"completed": True, "n_des": 600.0 - 110.0 * k} for k in range(slices)],
                "terminated_by": terminated_by, "formation_rms_m": {"L12": 2.0, "L13": 2.0,
                                                                    "LB4": 1.0}}  # fmt: skip

    def mapping_checks(*runs):
        return {c.quantity: c.passed for c in build_checks({"iso-map-A": list(runs)})}

    spaced = "scenario A: slices completed -110 m apart"
    ends = "scenario A: mapping ends by Transition C"
    assert mapping_checks(mapping(3), mapping(2)) == {**mapping_checks(mapping(3)), spaced: True}
    assert not mapping_checks(mapping(3), mapping(1))[spaced]  # at least two slices, every run
    assert not mapping_checks(mapping(3), mapping(0))[spaced]  # none at all is not spaced
    unfinished = mapping(2)
    unfinished["slices"][1]["completed"] = False  # its second slice begun, not completed
    assert not mapping_checks(mapping(3), unfinished)[spaced]
    wide = mapping(3)
    wide["slices"][2]["n_des"] -= 5.0
    assert not mapping_checks(mapping(3), wide)[spaced]  # exactly delta_n apart
    assert (
        mapping_checks(mapping(3))[ends]
        and not mapping_checks(mapping(3), mapping(3, "time"))[ends]
    )

    # The outcomes each run must reach: the source in every static trial, the surface in every
    # trial A, the plume followed outward in every run.
    def passed(results, quantity):
        return next(c for c in build_checks(results) if c.quantity == quantity).passed

    reached = "static-source trials reaching the source"
    assert passed({"seek-static-1": [run(530.0)], "seek-static-2": [run(530.0)]}, reached)
    assert not passed({"seek-static-1": [run(530.0)],
                       "seek-static-2": [{**run(None), "success": False}]}, reached)  # fmt: skip
    surface = {"success": True, "time_to_surface_s": 150.0, "formation_rms_m": {}}
    trial_a = "trial A: reaches s = 7"
    assert passed({"iso-nav-A": [surface, surface]}, trial_a)
    assert not passed({"iso-nav-A": [surface, {**surface, "time_to_surface_s": None}]}, trial_a)
    plume = {"time_plume_acquired_s": 99.0, "time_plume_end_s": 163.0,
             "formation_rms_m": {"L_C2": 3.0}, "outward_following_m": MIN_FOLLOW + 1.0}  # fmt: skip
    outward = "plume-1-3: outward along the axis in State 2 (m)"
    assert passed({"plume-1-3": [plume, plume]}, outward)
    assert not passed({"plume-1-3": [plume, {**plume, "outward_following_m": -80.0}]}, outward)


def test_the_moving_source_checks_read_every_runs_own_figures():
    # Sec. IV.D.2: the heading error (0.22 rad +- 0.15), the catch, and the three lengths' RMS
    # in the band, each passing only if every run does, and a run above the paper's figure
    # pointed at the note that works it out.
    from baselines.reproduce import TETRAHEDRON_RMS, VERTICAL_CAP, build_checks

    run = {"success": True, "heading_error_rms_rad": 0.22, "time_to_source_s": 390.0,
           "formation_rms_m": {"L12": 3.0, "L13": 3.0, "LB4": 1.0}}  # fmt: skip
    heading = "heading error RMS (rad)"
    caught = "catches the source moving at ~75 % of its speed"

    def checks(*runs):
        found = build_checks({"seek-moving": [{**r, "seed": k} for k, r in enumerate(runs)]})
        return {c.quantity: c for c in found if c.section == "IV.D.2"}

    ok = checks(run)
    assert set(ok) == {heading, caught, "L12 RMS error (m)", "L13 RMS error (m)",
                       "LB4 RMS error (m)"}  # fmt: skip
    assert all(c.passed and not c.cause for c in ok.values())
    assert checks(run, {**run, "heading_error_rms_rad": 0.36})[heading].passed
    worse = checks(run, {**run, "heading_error_rms_rad": 0.38})[heading]
    assert not worse.passed and worse.cause == VERTICAL_CAP
    assert worse.per_run == ["seed 0: 0.22", "seed 1: 0.38"]
    better = checks({**run, "heading_error_rms_rad": 0.06})[heading]
    assert not better.passed and not better.cause  # below the paper's is not worked out
    missed = checks(run, {**run, "success": False})[caught]
    assert not missed.passed and missed.per_run == ["seed 0: reached", "seed 1: not reached"]
    wide = checks(run, {**run, "formation_rms_m": {"L12": 3.0, "L13": 3.7, "LB4": 1.0}})
    assert (
        not wide["L13 RMS error (m)"].passed and wide["L13 RMS error (m)"].cause == TETRAHEDRON_RMS
    )
    assert wide["L12 RMS error (m)"].passed and wide["LB4 RMS error (m)"].passed


def test_every_cause_the_report_gives_is_an_entry_of_the_paper_notes():
    from baselines.reproduce import CAUSES

    notes = (Path(__file__).parents[1] / "docs" / "paper-notes.md").read_text()
    missing = [title for title in CAUSES if f"- **{title}**" not in notes]
    assert not missing, missing


def test_report_explains_each_failing_check_or_flags_it_as_news():
    from an_envs._machine import machine
    from baselines.reproduce import CAUSES, TETRAHEDRON_RMS, VERTICAL_CAP, _markdown, build_checks

    run = {"success": False, "heading_error_rms_rad": 0.47, "time_to_source_s": None,
           "formation_rms_m": {"L12": 3.8, "L13": 0.5, "LB4": 1.0}, "seed": 3}  # fmt: skip
    checks = {c.quantity: c for c in build_checks({"seek-static-4": [run]})}
    assert checks["trial IV heading error RMS (rad)"].cause == VERTICAL_CAP
    assert checks["L12 RMS error (m)"].cause == TETRAHEDRON_RMS
    # Below the band, or a heading error below the paper's, is not what the notes work out.
    assert not checks["L13 RMS error (m)"].passed and not checks["L13 RMS error (m)"].cause
    low = {**run, "heading_error_rms_rad": 0.05}
    assert not next(c for c in build_checks({"seek-static-4": [low]})
                    if c.quantity == "trial IV heading error RMS (rad)").cause  # fmt: skip
    text = _markdown(list(checks.values()), 1, False, machine())
    why = text[text.index("## Why the failing checks fail") :].splitlines()
    line = next(x for x in why if "trial IV heading error RMS (rad)" in x)
    assert CAUSES[VERTICAL_CAP] in line and f'"{VERTICAL_CAP}"' in line
    assert "trial IV heading error RMS (rad) (seed 3: 0.47)" in line  # which run, and its value
    assert "trial IV time to source (s) (seed 3: none)" in text
    assert "static-source trials reaching the source (trial 4 seed 3: not reached)" in text
    assert "L12 RMS error (m)" in next(x for x in why if CAUSES[TETRAHEDRON_RMS] in x)
    news = next(x for x in why if "No documented cause" in x)
    for quantity in ("static-source trials reaching the source", "trial IV time to source (s)",
                     "L13 RMS error (m)"):  # fmt: skip
        assert quantity in news
    assert "LB4" not in text[text.index("## Why") :]  # a passing check is not listed
    good = {**run, "success": True, "heading_error_rms_rad": 0.3, "time_to_source_s": 530.0,
            "formation_rms_m": {"L12": 3.0, "L13": 3.0, "LB4": 1.0}}  # fmt: skip
    assert "## Why" not in _markdown(build_checks({"seek-static-4": [good]}), 1, False, machine())


def test_a_plume_end_is_put_down_to_d1_only_when_it_comes_late_or_never():
    # The notes work out why Transition B comes later than the paper's (or not at all); one
    # that comes early is not what they explain.
    from baselines.reproduce import PLUME_END, build_checks

    run = {"time_plume_acquired_s": 99.0, "formation_rms_m": {"L_C2": 3.0},
           "outward_following_m": 150.0}  # fmt: skip
    end = "plume-1-3: followed until (s)"

    def cause(*ends):
        runs = [{**run, "time_plume_end_s": t} for t in ends]
        check = next(c for c in build_checks({"plume-1-3": runs}) if c.quantity == end)
        assert not check.passed
        return check.cause

    assert cause(163.0, 300.0) == PLUME_END
    assert cause(163.0, None) == PLUME_END  # one run never saw Transition B
    assert cause(163.0, 50.0) == ""


def test_plume_rms_parts_switches_off_what_its_variants_name():
    # examples/plume_rms_parts.py takes the plume missions' length RMS apart by these variants;
    # docs/paper-notes.md quotes its table, so each must change what it says and nothing else.
    import importlib.util

    from baselines.runner import make_env

    path = Path(__file__).resolve().parents[1] / "examples" / "plume_rms_parts.py"
    spec = importlib.util.spec_from_file_location("plume_rms_parts", path)
    parts = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(parts)
    seen = {}
    for variant, kwargs in parts.VARIANTS.items():
        engine = make_env(load_scenario("plume-2"), **kwargs).unwrapped.engine
        sensors = engine.sim.sensors
        seen[variant] = (engine.sim.wind.order > 0, sensors._sample_noisy, sensors._rate_noisy,
                         round(np.degrees(engine.task.rot_speed), 9))  # fmt: skip
    assert seen == {
        "paper": (True, True, True, 5.0),
        "noise off": (True, False, False, 5.0),
        "wind off": (False, True, True, 5.0),
        "noise and wind off": (False, False, False, 5.0),
        "R = 2.5 deg/s": (True, True, True, 2.5),
    }


def test_plume_checks_need_the_cluster_to_follow_outward():
    # Transition B at the paper's time passes its own check, but a run that followed the plume
    # back toward its source fails the outward one (Fig. 24: every trial moves away from it).
    from an_envs.envs.tasks import MIN_FOLLOW
    from baselines.reproduce import build_checks

    run = {"time_plume_acquired_s": 99.0, "time_plume_end_s": 163.0,
           "formation_rms_m": {"L_C2": 3.0}}  # fmt: skip
    inward = {"plume-1-3": [{**run, "outward_following_m": -80.0}]}
    outward = {"plume-1-3": [{**run, "outward_following_m": MIN_FOLLOW + 1.0}]}
    name = "plume-1-3: outward along the axis in State 2 (m)"
    checks = {c.quantity: c for c in build_checks(inward)}
    assert checks["plume-1-3: followed until (s)"].passed and not checks[name].passed
    assert {c.quantity: c for c in build_checks(outward)}[name].passed


def test_plume_formation_rms_ends_at_transition_b():
    from baselines import MappingState, PlumeState
    from baselines.runner import formation_rms

    lengths = np.array([[36.0], [34.0], [35.0], [80.0]])  # the hold after B drifts off
    state = np.array([1, 2, 2, int(PlumeState.DONE)])
    setpoint = np.array([35.0])
    expected = np.sqrt(2.0 / 3.0)
    assert formation_rms("PlumeFollowing", lengths, setpoint, state) == pytest.approx(expected)
    assert formation_rms("SourceSeeking", lengths, setpoint, np.zeros(4, int))[0] > 20.0
    mapping = np.array([1, 2, 2, int(MappingState.DONE)])  # and a mapping one at Transition C
    assert formation_rms("IsosurfaceMapping", lengths, setpoint, mapping) == pytest.approx(expected)


def _crafted_metrics(name, traj, success, agent=None, **info):
    """``_metrics`` of scenario ``name`` on a crafted trajectory: the formation holds its
    setpoints but for ``traj["length_error"]``, every step in state 1 unless ``traj`` says."""
    from baselines.runner import _metrics

    scenario = load_scenario(name)
    env = gym.make(scenario.env_id, **scenario.env_kwargs)
    env.reset(seed=0)
    engine = env.unwrapped.engine
    k = len(traj["t"])
    setpoints = engine.targets[0, engine.kin.length_index]
    traj = dict(traj)
    error = traj.pop("length_error", 0.0)  # (k, 1) or (k, n), from the formation's setpoints
    traj = {"state": np.ones(k, int), "lengths": setpoints + np.zeros((k, 1)) + error, **traj}
    info = {"is_success": success, "sim_time": float(traj["t"][-1]), "out_of_bounds": False,
            **info}  # fmt: skip
    return _metrics(scenario, engine, 0, info, traj, 1.0, success, agent)


def test_mapping_metrics_end_at_transition_c():
    """The last slice and the formation error stop at C: the hold after it is not mapping."""
    k, s_des = 8, 8.0  # iso-map-A's (Table VI)
    state = np.array([1, 2, 2, 2, 2, 3, 3, 3])  # Transition C at step 5
    traj = {
        "t": np.arange(1.0, k + 1), "state": state, "phase": np.array([0, 1, 1, 1, 1, 1, 1, 1]),
        "n_des": np.full(k, 600.0), "slices": np.array([0, 0, 0, 1, 1, 1, 1, 1], float),
        "true_readings": np.full((k, 4), s_des) + np.where(state == 3, 5.0, 0.0)[:, None],
        "length_error": np.where(state == 3, 30.0, 1.0)[:, None],
    }  # fmt: skip
    out = _crafted_metrics("iso-map-A", traj, False)
    assert [s["duration_s"] for s in out["slices"]] == [1.0, 1.0]  # steps 2-3, then 4-5
    assert [s["completed"] for s in out["slices"]] == [True, False]  # C came mid-slice
    assert [s["surface_error_rms"] for s in out["slices"]] == [0.0, 0.0]
    assert list(out["formation_rms_m"].values()) == pytest.approx([1.0] * 3)


def test_seeking_heading_error_is_the_rms_angle_to_the_gradient_before_arrival():
    # Sec. IV.D's heading error: the angle between the cluster's velocity and the gradient,
    # RMS over the steps before the one that arrives (all of them if it never arrives).
    velocity = np.array([[1.0, 0, 0]] * 4 + [[0.0, 1.0, 0]])  # the arriving step turned 90 deg
    gradient = np.array([[1.0, 0, 0], [1.0, 1.0, 0], [1.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0]])
    traj = {"t": np.arange(1, 6) * 0.1, "velocity": velocity, "gradient": gradient}
    out = _crafted_metrics("seek-static-1", traj, True, distance_to_source=20.0)
    assert out["heading_error_rms_rad"] == pytest.approx(np.sqrt((np.pi / 4) ** 2 / 4))
    assert out["time_to_source_s"] == pytest.approx(0.5)
    out = _crafted_metrics("seek-static-1", traj, False, distance_to_source=90.0)
    assert out["heading_error_rms_rad"] == pytest.approx(
        np.sqrt(((np.pi / 4) ** 2 + (np.pi / 2) ** 2) / 5)
    )
    assert out["time_to_source_s"] is None and out["final_distance_m"] == 90.0


def test_surface_metrics_start_at_the_first_step_on_the_surface():
    # Sec. V's surface error, |s_des - mean true reading|, RMS from the first step within
    # s_threshold (0.5) to the end, whatever it does after.
    scenario = load_scenario("iso-nav-A")
    s_des = gym.make(scenario.env_id, **scenario.env_kwargs).unwrapped.engine.task.s_des
    offsets = np.array([3.0, 1.0, 0.2, -0.3, 0.1, 0.6])
    traj = {"t": np.arange(1, 7) * 0.1, "true_readings": np.tile((s_des + offsets)[:, None], 4)}
    out = _crafted_metrics("iso-nav-A", traj, False)
    assert out["time_to_surface_s"] == pytest.approx(0.3)
    assert out["surface_error_rms"] == pytest.approx(np.sqrt(np.mean(offsets[2:] ** 2)))


def test_plume_metrics_count_each_loss_and_each_states_formation_error():
    from types import SimpleNamespace

    from an_envs.fields import paper_field
    from baselines import PlumeState
    from baselines.state_machine import TransitionRecord

    log = [TransitionRecord(0, 10.0, "LOCATE_PLUME", "FOLLOW_OUTWARD", "A1"),
           TransitionRecord(0, 20.0, "FOLLOW_OUTWARD", "REACQUIRE", "C1"),
           TransitionRecord(0, 25.0, "REACQUIRE", "FOLLOW_OUTWARD", "C2"),
           TransitionRecord(0, 30.0, "FOLLOW_OUTWARD", "REACQUIRE", "C1")]  # fmt: skip
    agent = SimpleNamespace(machine=SimpleNamespace(log=log))
    state = np.array([1, 2, 2, 3, 3, 3])
    field = paper_field("plume_1")
    z = np.linspace(40.0, 60.0, 6)
    traj = {"t": np.arange(1, 7) * 0.1, "state": state,
            "point": np.column_stack([field.axis(z, 0.0), z])}  # fmt: skip
    error = np.array([1.0, 2.0, 2.0, 3.0, 3.0, 3.0])[:, None]  # each state its own
    out = _crafted_metrics("plume-1-1", {**traj, "length_error": error}, False, agent,
                           outward_progress=5.0)  # fmt: skip
    assert out["reacquisitions"] == 2 and out["time_plume_acquired_s"] == 10.0
    assert out["time_plume_end_s"] is None
    assert out["formation_rms_by_state_m"] == {
        PlumeState.LOCATE_PLUME.name: pytest.approx(1.0),
        PlumeState.FOLLOW_OUTWARD.name: pytest.approx(2.0),
        PlumeState.REACQUIRE.name: pytest.approx(3.0),
    }
    assert out["outward_progress_m"] == 5.0


def test_reproduce_flies_plume_missions_to_their_own_transition_b(monkeypatch, tmp_path):
    # The env's judge, on ground truth, must not end a plume mission before the policy's B.
    import baselines.reproduce as rep

    seen = {}

    def fake_fly(scenario, seed=None, hold_after_end=None, **overrides):
        seen[scenario.name] = overrides, hold_after_end
        raise RuntimeError("stop")

    monkeypatch.setattr(rep, "fly", fake_fly)
    for name in ("plume-2", "seek-static-1"):
        with pytest.raises(RuntimeError, match="stop"):
            rep._fly_and_write((name, 0, str(tmp_path)))
    assert seen["plume-2"] == (rep.PLUME_JUDGE_OFF, rep.HOLD_AFTER_END)
    assert seen["seek-static-1"] == ({}, rep.HOLD_AFTER_END)
    assert rep.PLUME_JUDGE_OFF["min_follow"] > 5.0 * 600.0  # 5 m/s for 600 s: beyond reach


def test_following_progress_sums_state_2_steps_along_the_axis():
    from an_envs.envs.tasks import PlumeFollowing
    from an_envs.fields import LinePlume
    from baselines import PlumeState
    from baselines.runner import following_progress

    task = PlumeFollowing()
    task.bind(LinePlume(direction=(0.0, 1.0, 0.0)), 1)
    point = np.zeros((6, 3))
    point[:, 1] = [0.0, 2.0, 4.0, 3.0, 1.0, 6.0]  # along the axis (y)
    point[:, 0] = np.arange(6.0) * 7.0  # across it: never counts
    locate, follow, reacquire = (PlumeState.LOCATE_PLUME, PlumeState.FOLLOW_OUTWARD,
                                 PlumeState.REACQUIRE)  # fmt: skip
    # The step to point[k] was flown in state[k].
    state = np.array([locate, follow, follow, follow, reacquire, follow])
    traj = {"point": point, "state": state, "t": np.arange(6) * 0.1}
    assert following_progress(task, traj) == pytest.approx(2.0 + 2.0 - 1.0 + 5.0)
    # A run of one record has flown no step: nothing in any state, every state still named.
    from baselines.runner import outward_by_state

    first = {k: v[:1] for k, v in traj.items()}
    assert outward_by_state(task, first) == dict.fromkeys(PlumeState, 0.0)


def test_run_reports_the_mapping_policys_own_slices(monkeypatch):
    # The report counts slices and n_des as the scripted mission's tracker (on measurements)
    # saw them, not the env's judge (on ground truth); the policy builds its tracker lazily.
    import dataclasses

    import baselines.runner as runner
    from baselines import for_env

    agents = []

    def spy(env, **kwargs):
        agents.append(for_env(env, **kwargs))
        return agents[-1]

    monkeypatch.setattr(runner, "for_env", spy)
    scenario = dataclasses.replace(load_scenario("iso-map-A"), duration=150.0)
    metrics, traj = runner.fly(scenario)
    tracker = agents[0].tracker
    assert tracker.phase[0] == 1  # Transition A came (at about 71 s)
    assert traj["n_des"][-1] == tracker.n_des[0] and traj["slices"][-1] == tracker.slices[0]
    assert traj["phase"][-1] == tracker.phase[0]
    assert metrics["slices"] and metrics["slices"][0]["n_des"] == tracker.n_des[0]


def test_a_vehicle_table_reaches_the_simulator(tmp_path):
    """``[vehicle]`` sets eq 2's constants for the mission (here the vertical channel's gain,
    whose App. A value caps climb and descent at 0.877 m/s)."""
    from baselines.runner import make_env

    text = BASE + "[vehicle]\nku = [12.63, 7.61, 13.26, 1.89]\nsaturate = true\n"
    env = make_env(load_scenario(write(tmp_path, text)))
    params = env.unwrapped.engine.sim.vehicle_params
    assert params.ku == (12.63, 7.61, 13.26, 1.89) and params.saturate is True
    assert params.max_speeds[2] == pytest.approx(13.26 / 7.56)
    default = make_env(load_scenario(write(tmp_path, BASE, "plain.toml")))
    assert default.unwrapped.engine.sim.vehicle_params.ku[2] == 6.63
    with pytest.raises(ValueError, match="unknown VehicleParams field"):
        gym.make("an_envs/SourceSeeking-v0", vehicle={"wings": 2})


def test_plume_run_reports_the_policys_transitions_and_the_envs_judge():
    import dataclasses

    from baselines import PlumeState
    from baselines.runner import fly

    scenario = dataclasses.replace(load_scenario("plume-2"), duration=200.0)
    metrics, traj = fly(scenario, seed=0)
    for key in ("transitions", "time_plume_acquired_s", "time_plume_end_s", "reacquisitions",
                "time_success_s", "outward_progress_m", "outward_following_m"):  # fmt: skip
        assert key in metrics
    first = metrics["transitions"][0]
    assert (first["from"], first["to"]) == ("LOCATE_PLUME", "FOLLOW_OUTWARD")
    assert metrics["time_plume_acquired_s"] == first["t"]
    assert np.diff(traj["state"]).any()  # the recorded state follows the machine
    by_state = metrics["formation_rms_by_state_m"]
    assert set(by_state) == {PlumeState(k).name for k in np.unique(traj["state"])}
    assert all(v > 0 for v in by_state.values())
    assert metrics["success"] == (metrics["time_success_s"] is not None)
    if metrics["success"]:  # the judge needs min_follow = 50 m outward
        assert metrics["outward_progress_m"] >= 50.0


def test_report_checks_documented_departures_apart_from_the_paper():
    from baselines.reproduce import DEPARTURES, _markdown, build_checks

    assert set(DEPARTURES) <= set(SCENARIO_NAMES)
    fast = load_scenario("seek-static-4-vertical-x2")
    assert fast.env_kwargs["vehicle"]["ku"][2] == 2 * 6.63  # App. A's Ku_z doubled
    good = {"success": True, "heading_error_rms_rad": 0.30, "time_to_source_s": 520.0,
            "formation_rms_m": {"L12": 3.0, "L13": 3.0, "LB4": 1.0}}  # fmt: skip
    bad = {**good, "heading_error_rms_rad": 0.47}
    checks = build_checks({"seek-static-4": [bad], "seek-static-4-vertical-x2": [good]})
    paper = [c for c in checks if not c.departure]
    apart = [c for c in checks if c.departure == "seek-static-4-vertical-x2"]
    assert len(paper) == len(apart) and len(paper) + len(apart) == len(checks)
    heading = "trial IV heading error RMS (rad)"
    assert not next(c for c in paper if c.quantity == heading).passed
    assert next(c for c in apart if c.quantity == heading).passed
    from an_envs._machine import machine

    text = _markdown(checks, 1, False, machine())
    assert f"{sum(c.passed for c in paper)} of {len(paper)} checks pass." in text
    assert "Flown on: " in text and "NumPy" in text  # the outcome can depend on the CPU
    assert "## Documented departures" in text and "| seek-static-4-vertical-x2 |" in text
    assert (f"{sum(c.passed for c in apart)} of {len(apart)} checks pass; they are not counted "
            "above") in text  # fmt: skip
    rows = text.splitlines()
    for c in checks:  # each check's row, in its own table, gives its own verdict
        (row,) = [r for r in rows if r.startswith(f"| {c.departure or c.section} | {c.quantity} |")]
        assert row.endswith("| pass |" if c.passed else "| **fail** |"), row


def test_report_gives_the_outcome_of_a_scenario_without_a_paper_figure():
    """iso-map-C has no figure to check against; the report still says how its mission went."""
    from an_envs._machine import machine
    from baselines.reproduce import WITHOUT_FIGURE, _markdown, build_checks

    assert set(WITHOUT_FIGURE) <= set(SCENARIO_NAMES)

    def run(ends, t_c, n_slices):
        slices = [{"n_des": 290.0 - 100.0 * k, "completed": k < n_slices} for k in range(6)]
        return {"terminated_by": ends, "time_mapping_complete_s": t_c, "slices": slices}

    results = {"iso-map-C": [run("C", 1718.0, 5), run("time", None, 3)]}
    checks = build_checks(results)
    assert checks == []  # nothing counted: no figure
    text = _markdown(checks, 2, False, machine(), results)
    line = next(x for x in text.splitlines() if x.startswith("- `iso-map-C`"))
    assert "slices completed [5, 3], -100 m apart" in line
    assert "ended by C, time" in line
    assert "1718.00 +- 0.00 s (1 of 2 runs: none)" in line
    assert "## Scenarios without a paper figure" in text


@pytest.mark.parametrize(
    "name, context",
    [("plume-1-3", "plume axis"), ("seek-moving", "source path"), ("seek-static-4", "source"),
     ("iso-map-A", "isosurface")],
)  # fmt: skip
def test_path_figure_draws_the_field_context_inside_its_view(name, context):
    """``path3d.png`` shows what the mission steered by (the issue's "field context"), cut to
    the view: a plume axis, a source and its path, the isosurface's slices."""
    pytest.importorskip("matplotlib")
    from an_envs.fields import as_field
    from baselines.runner import path_figure

    scenario = load_scenario(name)
    n = 9 if scenario.task == "PlumeFollowing" else 4
    k = 50
    start = np.array(scenario.env_kwargs["start"][:3], float)
    end = start + [20.0, 30.0, 40.0]
    if scenario.task == "PlumeFollowing":  # onto the plume, as the mission flies
        end = np.array([*as_field(scenario.env_kwargs["field"]).axis(80.0), 80.0])
    point = start + np.linspace(0.0, 1.0, k)[:, None] * (end - start)
    traj = {"t": np.arange(1, k + 1) * 10.0, "point": point,
            "true_pos": point[:, None, :] + np.linspace(-20.0, 20.0, n)[None, :, None]}  # fmt: skip
    ax = path_figure(traj, scenario).axes[0]
    lo, hi = axes_box(ax)
    assert (traj["true_pos"] >= lo).all() and (traj["true_pos"] <= hi).all()
    assert_lines_inside_limits(ax)
    labels = {a.get_label() for a in [*ax.lines, *ax.collections]}
    if context == "isosurface":
        from matplotlib.contour import ContourSet

        assert any(isinstance(c, ContourSet) for c in ax.collections)
    else:
        assert context in labels, labels


def test_mapping_figure_draws_n_des_only_once_the_mission_has_a_slice_plane():
    pytest.importorskip("matplotlib")
    from an_envs.missions import DONE, LOCATE, MAP
    from baselines.runner import mapping_figure

    phase = np.array([LOCATE, LOCATE, MAP, MAP, DONE])
    n_des = np.array([0.0, 0.0, 628.0, 518.0, 518.0])  # the tracker's 0 before Transition A
    traj = {"t": np.arange(1.0, 6.0), "point": np.full((5, 3), 600.0), "phase": phase,
            "n_des": n_des, "readings": np.full((5, 4), 8.0)}  # fmt: skip
    ax = mapping_figure(traj, load_scenario("iso-map-A")).axes[0]
    line = next(x for x in ax.lines if x.get_label() == "n_des")
    drawn = np.asarray(line.get_ydata(), float)
    assert np.isnan(drawn[:2]).all() and (drawn[2:] == n_des[2:]).all()


def test_fly_ends_a_run_its_hold_after_the_missions_end(monkeypatch):
    """``reproduce`` flies a mission until its own end (Transition B or C) and then holds for
    ``hold_after_end`` seconds, not the rest of the scenario's duration."""
    import baselines.runner as runner
    from baselines import PlumeState

    class EndsAtStep30:
        def __init__(self, env, policy_kwargs=None):
            machine = {"state": np.array([PlumeState.LOCATE_PLUME]), "log": []}
            self.machine = type("Machine", (), machine)()
            self.steps, self.size = 0, env.action_space.shape

        def predict(self, obs):
            self.steps += 1
            if self.steps == 30:
                self.machine.state = np.array([PlumeState.DONE])
            return np.zeros(self.size, np.float32), None

    monkeypatch.setattr(runner, "for_env", EndsAtStep30)
    scenario = load_scenario("plume-1-3")
    _, traj = runner.fly(scenario, hold_after_end=5.0, min_follow=1e9)
    assert len(traj["t"]) == 30 + 50  # the end at step 30, then 5 s at dt = 0.1 s
    assert traj["t"][-1] == pytest.approx(8.0)
    for bad in (-1.0, float("nan"), "5"):  # "5" was a TypeError from the comparison
        with pytest.raises(ValueError, match="^hold_after_end must be non-negative and finite"):
            runner.fly(scenario, hold_after_end=bad)
    with pytest.raises(ValueError, match=r"^seed must be an integer >= 0, got 1.5"):
        runner.fly(scenario, seed=1.5)  # was flown as seed 1


def test_a_scenario_is_flown_by_name_or_path_as_it_is_loaded(tmp_path):
    # fly("seek-static-1") was an AttributeError on str.seed; a scenario file's path as well.
    import baselines.runner as runner

    mission = write(tmp_path, BASE)
    loaded, loaded_traj = runner.fly(load_scenario(mission))
    for spec in (mission, str(mission)):
        by_path, traj = runner.fly(spec)
        assert by_path["scenario"] == loaded["scenario"] == "custom"
        np.testing.assert_array_equal(traj["true_pos"], loaded_traj["true_pos"])
    env = runner.make_env("seek-static-1")
    assert env.spec.max_episode_steps == load_scenario("seek-static-1").max_episode_steps
    assert runner.policy_options("plume-1-3-trend") == load_scenario("plume-1-3-trend").policy
    for bad in ("x", ["descent"], {1: "trend"}):  # was a TypeError on the merge
        with pytest.raises(ValueError, match="^policy_kwargs must be a dict of policy options"):
            runner.policy_options("plume-1-3-trend", bad)
    with pytest.raises(ScenarioError, match="^a scenario is a shipped name or a TOML file's "):
        runner.fly(None)
    with pytest.raises(ValueError, match=r"^policy must be 'scripted', 'random' or a run folder"):
        runner.fly(mission, policy=3)  # was Path()'s TypeError


def test_cli_run_flies_a_learned_run_folder_on_its_own_task_only(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("matplotlib")
    zoo = Path(__file__).resolve().parents[1] / "policies" / "zoo"
    mission = write(tmp_path, BASE + "[start]\nposition = [0.0, 0.0, 60.0]\n")
    out = tmp_path / "out"
    seeker = str(zoo / "SourceSeeking-ppo")
    assert main(["run", str(mission), "--policy", seeker, "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["policy"] == seeker and metrics["task"] == "SourceSeeking"
    traj = np.load(out / "trajectory.npz")
    assert len(traj["action"]) == 200 and np.abs(traj["action"]).max() > 0.1  # it steered
    capsys.readouterr()
    for policy, match in [(str(zoo / "PlumeFollowing-ppo"), "trained on PlumeFollowing"),
                          (str(zoo / "SourceSeeking-per-drone-ppo"), "per-drone policy"),
                          (str(tmp_path), "not a run folder")]:  # fmt: skip
        assert main(["run", str(mission), "--policy", policy, "--out", str(tmp_path / "x")]) == 2
        assert match in capsys.readouterr().err


def test_trend_descent_follows_a_paper_plume_outward():
    # plume-1-2, seed 0: on this project's machine eq 23's ring descent went 72 m back toward
    # the source in State 2, robot 1's trend 172 m outward (python examples/plume_runs.py
    # [--descent trend]). The report's way: to the policy's own B, the env's judge out of reach.
    from baselines.reproduce import PLUME_JUDGE_OFF
    from baselines.runner import fly

    metrics, _ = fly(load_scenario("plume-1-2"), seed=0, hold_after_end=0.0,
                     policy_kwargs={"descent": "trend"}, **PLUME_JUDGE_OFF)  # fmt: skip
    assert metrics["policy_kwargs"] == {"descent": "trend"}
    assert metrics["time_plume_end_s"] is not None  # Transition B
    assert metrics["outward_following_m"] >= 50.0


def test_run_takes_the_scripted_policys_options_and_names_a_bad_one(tmp_path, capsys):
    from baselines.runner import fly

    path = write(tmp_path, 'name = "short-plume"\ntask = "PlumeFollowing"\nduration = 2.0\n'
                           '[policy]\npitch_limit_deg = 45.0\ndescent = "ring"\n')  # fmt: skip
    assert load_scenario(path).policy == {"pitch_limit": np.radians(45.0), "descent": "ring"}
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--policy-kwargs",
                 '{"descent": "trend", "trend_window": 5.0}']) == 0  # fmt: skip
    metrics = json.loads((out / "metrics.json").read_text())
    # The command line's options over the file's.
    assert metrics["policy_kwargs"] == {"pitch_limit": np.radians(45.0), "descent": "trend",
                                        "trend_window": 5.0}  # fmt: skip
    default = tmp_path / "default"
    assert main(["run", str(path), "--out", str(default)]) == 0
    assert json.loads((default / "metrics.json").read_text())["policy_kwargs"] == {
        "pitch_limit": np.radians(45.0),
        "descent": "ring",
    }
    random = tmp_path / "random"  # the file's options are the scripted policy's alone
    assert main(["run", str(path), "--out", str(random), "--policy", "random"]) == 0
    assert json.loads((random / "metrics.json").read_text())["policy_kwargs"] == {}
    for bad, match in [('{"descent": "up"}', "descent must be one of"),
                       ("[1]", "--policy-kwargs must be a JSON object"),
                       ('{"rotaton_law": "paper"}', "rotaton_law")]:  # fmt: skip
        assert main(["run", str(path), "--out", str(tmp_path / "bad"), "--policy-kwargs",
                     bad]) == 2  # fmt: skip
        assert match in capsys.readouterr().err
    with pytest.raises(ValueError, match="scripted policy's options"):
        fly(load_scenario(path), policy="random", policy_kwargs={"descent": "trend"})
    # Whatever flies a scenario's scripted mission builds its policy with the file's options.
    from baselines.runner import make_env, scripted_policy

    trend = load_scenario("plume-1-3-trend")
    assert scripted_policy(trend, make_env(trend)).descent == "trend"
    assert scripted_policy(trend, make_env(trend), {"descent": "ring"}).descent == "ring"


@pytest.mark.parametrize("name", ["seek-static-4", "iso-nav-B", "iso-map-B", "plume-1-3"])
def test_run_figures_plot_the_series_their_titles_name(name, monkeypatch, tmp_path):
    """``an-envs run``'s figures plot what they say: the mean of every drone's reading, the
    angle between the cluster's velocity and its gradient estimate (each task that steers by
    one), the slice coordinate ``P_B . n_hat``, the back plane's readings (Figs. 26, 28), and
    the path of every drone from the cluster point's start to its end."""
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from an_envs.cluster import Prism
    from an_envs.missions import LOCATE, MAP
    from baselines.runner import draw_figures

    drawn = {}
    monkeypatch.setattr(
        Figure, "savefig", lambda fig, path, **kw: drawn.update({Path(path).name: fig})
    )
    scenario = load_scenario(name)
    n = 9 if scenario.task == "PlumeFollowing" else 4
    k = 40
    rng = np.random.default_rng(0)
    start = np.array(scenario.env_kwargs["start"][:3], float)
    point = start + np.cumsum(rng.normal(0.0, 2.0, (k, 3)), axis=0)
    traj = {"t": np.arange(1, k + 1) * 1.0, "point": point,
            "true_pos": point[:, None, :] + rng.normal(0.0, 20.0, (k, n, 3)),
            "readings": rng.uniform(0.0, 10.0, (k, n)), "velocity": rng.normal(0.0, 1.0, (k, 3)),
            "gradient": rng.normal(0.0, 1.0, (k, 3)), "phase": np.full(k, MAP),
            "n_des": np.full(k, 500.0)}  # fmt: skip
    traj["phase"][:5] = LOCATE
    draw_figures(tmp_path, traj, scenario)

    def series(figure, axis=0):
        return {line.get_label(): np.asarray(line.get_ydata(), float)
                for line in drawn[figure].axes[axis].lines}  # fmt: skip

    (mean,) = series("readings.png").values()
    np.testing.assert_allclose(mean, traj["readings"].mean(axis=1))
    steers_by_gradient = scenario.task in (
        "SourceSeeking",
        "MovingSourceSeeking",
        "IsosurfaceNavigation",
    )
    assert ("heading_error.png" in drawn) == steers_by_gradient
    if steers_by_gradient:
        v, g = traj["velocity"], traj["gradient"]
        cos = np.sum(v * g, axis=1) / np.linalg.norm(v, axis=1) / np.linalg.norm(g, axis=1)
        (angle,) = series("heading_error.png").values()
        np.testing.assert_allclose(angle, np.arccos(cos))
    if scenario.task == "IsosurfaceMapping":
        n_hat = np.asarray(scenario.env_kwargs["n_hat"], float)
        assert abs(n_hat[2]) < 0.5  # a slicing orientation other than z's
        np.testing.assert_allclose(series("mapping.png")["P_B . n_hat"], point @ n_hat)
    if scenario.task == "PlumeFollowing":
        local = Prism().inverse(Prism().nominal(position=(0.0, 0.0, 0.0))).reshape(9, 4)
        back = np.flatnonzero(np.isclose(local[:, 0], local[0, 0]))  # the plane x_C of robot 1
        assert len(back) == 5
        plotted = series("back_plane.png")
        assert list(plotted) == [f"s{i + 1}" for i in back]
        for i in back:
            np.testing.assert_array_equal(plotted[f"s{i + 1}"], traj["readings"][:, i])
    ax = drawn["path3d.png"].axes[0]
    paths = [np.column_stack(line.get_data_3d()) for line in ax.lines
             if line.get_label().startswith("_child")]  # fmt: skip
    for i in range(n):  # every drone's path is drawn
        assert any(p.shape == (k, 3) and np.array_equal(p, traj["true_pos"][:, i]) for p in paths)
    marks = {c.get_label(): np.column_stack(c._offsets3d) for c in ax.collections
             if c.get_label() in ("start", "end")}  # fmt: skip
    np.testing.assert_array_equal(marks["start"], point[:1])
    np.testing.assert_array_equal(marks["end"], point[-1:])
