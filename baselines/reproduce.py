"""``an-envs reproduce``: every paper scenario, K seeds, a report on each figure the paper gives.

Each check states the paper's value, ours (mean and sd over seeds), a tolerance and pass or fail.
The formation checks use the paper's own acceptance band, 0.5-2 times the 1.8 m GPS sigma.
Scenarios that fly a documented departure from the paper as printed (:data:`DEPARTURES`) are
checked against the same figures in a table of their own, not counted with the paper's. A check
that our runs have been seen to fail names the entry of ``docs/paper-notes.md`` that works out why
(:data:`CAUSES`); the report lists each failing check under its cause, and those without one
apart, as possible regressions.
"""

from __future__ import annotations

import json
import sys
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from an_envs._machine import describe, machine
from an_envs._validation import count, flag
from an_envs.envs.tasks import MIN_FOLLOW
from an_envs.scenarios import SCENARIO_NAMES, Scenario, load_scenario

from .runner import fly, write_outputs

GPS_SIGMA = 1.8
BAND = (0.5 * GPS_SIGMA, 2.0 * GPS_SIGMA)
QUICK = ("seek-static-1", "iso-nav-B")
#: The paper's plume missions end by their own Transition B. The env's judge, on ground truth,
#: would often end the episode first, so here its outward distance is put beyond reach.
PLUME_JUDGE_OFF = {"min_follow": 1e9}
#: Seconds a run goes on once its mission has ended (Transition B or C): enough to show the
#: hold in the figures; the rest of the scenario's duration would only hold it longer.
HOLD_AFTER_END = 60.0
#: Shipped scenarios that fly a documented departure (docs/paper-notes.md), and the paper
#: scenario whose figures they are checked against.
DEPARTURES = {
    "seek-static-4-vertical-x2": "seek-static-4",  # App. A's vertical input gain doubled
    "seek-moving-vertical-x2": "seek-moving",
    "plume-1-3-vertical-x2": "plume-1-3",
    "plume-2-vertical-x2": "plume-2",
    "plume-1-3-trend": "plume-1-3",  # State 2's descent by robot 1's trend, not eq 23's ring
    "plume-2-trend": "plume-2",
}
#: Shipped scenarios the paper promises but shows no figure for: their outcomes are reported,
#: with nothing to check them against.
WITHOUT_FIGURE = {"iso-map-C": "the third slicing orientation Sec. V.D promises, n_hat = Y"}

# Entries of docs/paper-notes.md, by their bold titles, that work out why a check fails.
VERTICAL_CAP = "Trial IV's heading error (Fig. 7: 0.30 rad; ours 0.46)."
TETRAHEDRON_RMS = "Formation RMS error."
PLUME_END = "Why Transition B cannot come at the paper's times with D1 as printed"
RING_DESCENT = "Eq 23's descent leads back toward the source below the ring's peak."
PRISM_RMS = "The prism's length RMS on the plume missions, taken apart."
PLUME_CHAOS = "One seed is not enough for the plume checks."
#: Why a check has been seen to fail: each key is the title of the ``docs/paper-notes.md`` entry
#: that works it out, as printed there in bold; each value says it in a sentence for the report.
CAUSES = {
    VERTICAL_CAP: (
        "eq 2's vertical speed is capped at App. A's Ku_z / Kv_z = 0.88 m/s, a third of the "
        "3 m/s eq 11 commands down the gradient, so the cluster's velocity tilts toward the "
        "horizontal; with Ku_z doubled (the `-vertical-x2` departures) both heading errors pass"
    ),
    TETRAHEDRON_RMS: (
        "in flight the tetrahedron's lengths sit near the band's top (L12 3.0 m at 3 m/s in "
        "`python examples/hold_formation.py`), as the paper's own 3.5 m does, and every run "
        "must lie inside the band; seek-moving's L12 over seeds 0-5 is 2.76-3.76 m"
    ),
    PLUME_END: (
        "with D1 and Table X as printed, the prominence of a cluster centred on the plume "
        "falls below s_term only at z = 304 m (plume 1) or 412 m (plume 2), far beyond where "
        "the paper's Transition B comes, 64-65 s after acquisition"
    ),
    RING_DESCENT: (
        "eq 23 steers by the ring robots, which one arm off the axis see D1 rise outward up "
        "to z = 93 m (73 m with plume 2's 25 m arms), so below that its descent can head back "
        "toward the source; steered by robot 1's trend (the `-trend` departures) it goes outward"
    ),
    PRISM_RMS: (
        "with noise and wind off the mission's own motion leaves 4.1 m on plume-1-3, most of "
        "it in State 1, where eq 26 pitches the prism at 5 degrees/s and asks the front plane "
        "to climb faster than eq 2's 0.88 m/s cap, and 2.2 m on plume-2, where the GPS noise "
        "through the 1 Hz sample-and-hold (3.2-3.5 m with the wind off) and the wind add the "
        "rest"
    ),
    PLUME_CHAOS: (
        "the plume missions are chaotic: a last-bit change in the state moved plume 1's "
        "acquisition from 265 s to 467 s, and the starts were chosen for App. A's gains "
        '(`docs/scenarios.md`, "The departures\' starts")'
    ),
}


@dataclass
class Check:
    """One reported figure, ours beside the paper's."""

    section: str
    quantity: str
    paper: str
    ours: str
    tolerance: str
    passed: bool
    departure: str = ""  # the departure's scenario, or "" for the paper as printed
    cause: str = ""  # the CAUSES entry that explains a failure of it, or "" for none known
    per_run: list[str] = field(default_factory=list)  # each run's own value, by its seed


def _stat(values) -> tuple[float, float]:
    v = np.array([x for x in values if x is not None], float)
    if v.size == 0:
        return float("nan"), float("nan")
    return float(v.mean()), float(v.std())


def _fmt(values, unit="") -> str:
    m, s = _stat(values)
    missing = sum(1 for x in values if x is None)
    text = "none" if np.isnan(m) else f"{m:.2f} +- {s:.2f}{unit}"
    return text + (f" ({missing} of {len(values)} runs: none)" if missing else "")


def _near(values, target, tol) -> bool:
    return all(x is not None and abs(x - target) <= tol for x in values)


def _per_run(runs: list[dict], values, show=None) -> list[str]:
    """``"seed S: value"`` for each run, ``show`` formatting the value (two decimals if None).

    A run without a ``seed`` (a hand-made one) is named by its place instead.
    """

    def text(v):
        if show is not None:
            return show(v)
        return "none" if v is None else f"{v:.2f}"

    def name(k, r):
        return f"seed {r['seed']}" if "seed" in r else f"run {k + 1}"

    return [f"{name(k, r)}: {text(v)}" for k, (r, v) in enumerate(zip(runs, values))]


def _reached(ok: bool) -> str:
    return "reached" if ok else "not reached"


def _held(ok: bool) -> str:
    return "held" if ok else "not held"


def _if_above(cause: str, values, limit: float) -> str:
    """``cause`` if a run lies above ``limit`` or has no value (the direction it works out)."""
    return cause if any(v is None or v > limit for v in values) else ""


def _band_checks(section, runs, paper_rms) -> list[Check]:
    checks = []
    for name, paper in paper_rms.items():
        vals = [r["formation_rms_m"][name] for r in runs]
        # Only a length above the band is worked out; one below it would be news.
        checks.append(Check(section, f"{name} RMS error (m)", f"{paper}", _fmt(vals),
                            "within the paper's band 0.9-3.6 m (0.5-2 GPS sigma)",
                            all(BAND[0] <= v <= BAND[1] for v in vals),
                            cause=_if_above(TETRAHEDRON_RMS, vals, BAND[1]),
                            per_run=_per_run(runs, vals)))  # fmt: skip
    return checks


def _slice_outcomes(runs: list[dict]) -> tuple[list[int], list[np.ndarray]]:
    """Per mapping run: how many slices it completed, and the steps between its ``n_des``."""
    done = [sum(s["completed"] for s in r["slices"]) for r in runs]
    gaps = [np.diff([s["n_des"] for s in r["slices"]]) for r in runs]
    return done, gaps


def build_checks(results: dict[str, list[dict]]) -> list[Check]:
    """The report's checks from each scenario's runs (missing scenarios are skipped)."""
    checks: list[Check] = []
    trials = {k: results[f"seek-static-{k}"] for k in range(1, 5) if f"seek-static-{k}" in results}
    if trials:
        reached = [r["success"] for runs in trials.values() for r in runs]
        checks.append(Check("IV.D.1", "static-source trials reaching the source",
                            "all 4 trials", f"{sum(reached)} of {len(reached)} runs", "all",
                            all(reached),
                            per_run=[f"trial {k} {line}" for k, runs in trials.items()
                                     for line in _per_run(runs, [r["success"] for r in runs],
                                                          _reached)]))  # fmt: skip
    if "seek-static-4" in results:
        runs = results["seek-static-4"]
        vals = [r["heading_error_rms_rad"] for r in runs]
        checks.append(Check("IV.D.1", "trial IV heading error RMS (rad)", "0.30", _fmt(vals),
                            "+- 0.15 rad", _near(vals, 0.30, 0.15),
                            cause=_if_above(VERTICAL_CAP, vals, 0.30),
                            per_run=_per_run(runs, vals)))  # fmt: skip
        vals = [r["time_to_source_s"] for r in runs]
        checks.append(Check("IV.D.1", "trial IV time to source (s)", "about 530", _fmt(vals),
                            "+- 200 s", _near(vals, 530.0, 200.0),
                            per_run=_per_run(runs, vals)))  # fmt: skip
        checks += _band_checks("IV.D.1", runs, {"L12": 3.5, "L13": 3.6, "LB4": 0.9})
    if "seek-moving" in results:
        runs = results["seek-moving"]
        vals = [r["heading_error_rms_rad"] for r in runs]
        checks.append(Check("IV.D.2", "heading error RMS (rad)", "0.22", _fmt(vals),
                            "+- 0.15 rad", _near(vals, 0.22, 0.15),
                            cause=_if_above(VERTICAL_CAP, vals, 0.22),
                            per_run=_per_run(runs, vals)))  # fmt: skip
        checks.append(Check("IV.D.2", "catches the source moving at ~75 % of its speed",
                            "yes, near 390 s", _fmt([r["time_to_source_s"] for r in runs], " s"),
                            "every run succeeds", all(r["success"] for r in runs),
                            per_run=_per_run(runs, [r["success"] for r in runs],
                                             _reached)))  # fmt: skip
        checks += _band_checks("IV.D.2", runs, {"L12": 3.5, "L13": 3.5, "LB4": 0.9})
    for tag in ("A", "B"):
        name = f"iso-nav-{tag}"
        if name in results:
            runs = results[name]
            vals = [r["time_to_surface_s"] for r in runs]
            if tag == "B":  # the paper times trial B only (Figs. 12-13); both start alike
                checks.append(Check("V.B", "trial B: time to reach s = 7 (s)", "about 200",
                                    _fmt(vals), "+- 100 s", _near(vals, 200.0, 100.0),
                                    per_run=_per_run(runs, vals)))  # fmt: skip
            else:
                checks.append(Check("V.B", "trial A: reaches s = 7", "yes (not timed)",
                                    _fmt(vals, " s"), "every run",
                                    all(v is not None for v in vals),
                                    per_run=_per_run(runs, vals)))  # fmt: skip
            checks.append(Check("V.B", f"trial {tag}: surface held (60 s on it)", "held",
                                f"{sum(r['success'] for r in runs)} of {len(runs)} runs",
                                "every run", all(r["success"] for r in runs),
                                per_run=_per_run(runs, [r["success"] for r in runs],
                                                 _held)))  # fmt: skip
    for tag, spacing, rms in (("A", -110.0, {"L12": 3.5, "L13": 3.5, "LB4": 0.9}),
                              ("B", -100.0, {"L12": 3.3, "L13": 3.0, "LB4": 1.4})):  # fmt: skip
        name = f"iso-map-{tag}"
        if name in results:
            runs = results[name]
            done, gaps = _slice_outcomes(runs)
            # Two completed slices or more, every run (so at least one gap each), all spaced.
            ok = min(done) >= 2 and all(np.allclose(g, spacing) for g in gaps)
            checks.append(Check("V.D", f"scenario {tag}: slices completed {spacing:+.0f} m apart",
                                "slices at the stated spacing", f"{done} slices",
                                "at least 2, spaced exactly delta_n", ok,
                                per_run=_per_run(runs, done, lambda n: f"{n} slices")))  # fmt: skip
            checks.append(Check("V.D", f"scenario {tag}: mapping ends by Transition C", "C",
                                ", ".join(r["terminated_by"] for r in runs), "every run",
                                all(r["terminated_by"] == "C" for r in runs),
                                per_run=_per_run(runs, [r["terminated_by"] for r in runs],
                                                 str)))  # fmt: skip
            checks += _band_checks("V.D", runs, rms)
    for name, acq, end in (("plume-1-3", 99.0, 163.0), ("plume-2", 114.0, 179.0)):
        if name in results:
            runs = results[name]
            vals = [r["time_plume_acquired_s"] for r in runs]
            checks.append(Check("VI.D", f"{name}: plume located (s)", f"about {acq:.0f}",
                                _fmt(vals), "+- 60 s", _near(vals, acq, 60.0),
                                cause=PLUME_CHAOS, per_run=_per_run(runs, vals)))  # fmt: skip
            vals = [r["time_plume_end_s"] for r in runs]
            checks.append(Check("VI.D", f"{name}: followed until (s)", f"about {end:.0f}",
                                _fmt(vals), "+- 60 s", _near(vals, end, 60.0),
                                cause=_if_above(PLUME_END, vals, end),
                                per_run=_per_run(runs, vals)))  # fmt: skip
            # Fig. 24: every trial follows the plume away from its source. B's time alone would
            # pass a cluster that followed it back down (docs/paper-notes.md). As far as the
            # env's judge asks.
            vals = [r["outward_following_m"] for r in runs]
            checks.append(Check("VI.D", f"{name}: outward along the axis in State 2 (m)",
                                "away from the source", _fmt(vals),
                                f"at least {MIN_FOLLOW:.0f} m, every run",
                                all(v >= MIN_FOLLOW for v in vals),
                                cause=RING_DESCENT, per_run=_per_run(runs, vals)))  # fmt: skip
            rms = [float(np.mean(list(r["formation_rms_m"].values()))) for r in runs]
            in_band = all(BAND[0] <= v <= BAND[1] for v in rms)
            checks.append(Check("VI.D", f"{name}: mean length RMS (m)", "about 3", _fmt(rms),
                                "within 0.9-3.6 m", in_band,
                                cause=_if_above(PRISM_RMS, rms, BAND[1]),
                                per_run=_per_run(runs, rms)))  # fmt: skip
    for variant, base in DEPARTURES.items():
        if variant in results:
            flown = build_checks({base: results[variant]})
            checks += [replace(c, departure=variant) for c in flown]
    return checks


def _progress(done: int, total: int, label: str) -> None:
    width = 30
    filled = round(width * done / total)
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {label:32s}")
    sys.stderr.flush()


def fly_for_report(scenario: Scenario, k: int = 0, **overrides) -> tuple[dict, dict]:
    """``(metrics, trajectory)`` of ``scenario`` flown as the report flies it, seed ``seed + k``.

    A plume mission flies to the policy's own Transition B, the env's judge out of reach; every
    run ends :data:`HOLD_AFTER_END` after its mission's end. ``overrides`` replace env kwargs.
    """
    judge = PLUME_JUDGE_OFF if scenario.task == "PlumeFollowing" else {}
    return fly(scenario, seed=scenario.seed + k, hold_after_end=HOLD_AFTER_END,
               **{**judge, **overrides})  # fmt: skip


def _fly_and_write(job: tuple[str, int, str]) -> tuple[str, int, dict]:
    name, k, out = job
    scenario = load_scenario(name)
    metrics, traj = fly_for_report(scenario, k)
    write_outputs(Path(out) / name / f"seed-{scenario.seed + k}", metrics, traj, scenario)
    return name, k, metrics


def reproduce(out: str | Path, seeds: int = 1, quick: bool = False, progress: bool = True,
              workers: int = 1) -> dict:  # fmt: skip
    """Run the scenarios, write every run's outputs and the report; returns the report.

    ``workers`` > 1 flies the runs in that many processes (longest scenarios first); every run
    is seeded on its own, so the report is the same.
    """
    out = Path(out)  # a str too: the report is written last, after minutes of runs
    quick, progress = flag("quick", quick), flag("progress", progress)
    seeds, workers = count("seeds", seeds), count("workers", workers)
    names = QUICK if quick else SCENARIO_NAMES
    jobs = [(name, k, str(out)) for name in names for k in range(seeds)]
    done: dict[tuple[str, int], dict] = {}
    if progress:
        _progress(0, len(jobs), "")
    if workers == 1:
        for job in jobs:
            name, k, metrics = _fly_and_write(job)
            done[name, k] = metrics
            if progress:
                _progress(len(done), len(jobs), f"{name} seed {k}")
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        longest_first = sorted(jobs, key=lambda j: -load_scenario(j[0]).duration)
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for future in as_completed([pool.submit(_fly_and_write, j) for j in longest_first]):
                name, k, metrics = future.result()
                done[name, k] = metrics
                if progress:
                    _progress(len(done), len(jobs), f"{name} seed {k}")
    if progress:
        sys.stderr.write("\n")
    results: dict[str, list[dict]] = {}
    for name, k, _ in jobs:
        results.setdefault(name, []).append(done[name, k])
    checks = build_checks(results)
    report = {"seeds": seeds, "quick": quick, "machine": machine(),
              "checks": [asdict(c) for c in checks], "runs": results}  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.json").write_text(json.dumps(report, indent=2))
    (out / "report.md").write_text(_markdown(checks, seeds, quick, report["machine"], results))
    return report


def _table(checks: list[Check], first: str) -> list[str]:
    lines = [f"| {first} | quantity | paper | ours (mean +- sd) | tolerance | result |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for c in checks:
        verdict = "pass" if c.passed else "**fail**"
        lines.append(f"| {c.departure or c.section} | {c.quantity} | {c.paper} | {c.ours} | "
                     f"{c.tolerance} | {verdict} |")  # fmt: skip
    return lines


def _without_figure(results: dict[str, list[dict]]) -> list[str]:
    """Markdown lines on the :data:`WITHOUT_FIGURE` mapping runs: outcomes, no verdict."""
    lines = []
    for name, what in WITHOUT_FIGURE.items():
        runs = results.get(name)
        if not runs:
            continue
        done, gaps = _slice_outcomes(runs)
        spacing = sorted({round(float(g), 1) for run_gaps in gaps for g in run_gaps})
        lines.append(
            f"- `{name}` ({what}): slices completed {done}, "
            f"{' / '.join(f'{g:+.0f}' for g in spacing) or 'no'} m apart; ended by "
            f"{', '.join(r['terminated_by'] for r in runs)}; Transition C at "
            f"{_fmt([r['time_mapping_complete_s'] for r in runs], ' s')}."
        )
    if lines:
        lines = [
            "",
            "## Scenarios without a paper figure",
            "",
            "Reported for what they show; nothing to check them against.",
            "",
            *lines,
        ]
    return lines


def _markdown(checks: list[Check], seeds: int, quick: bool, machine_info: dict,
              results: dict[str, list[dict]] | None = None) -> str:  # fmt: skip
    paper = [c for c in checks if not c.departure]
    departures = [c for c in checks if c.departure]
    lines = [
        "# Reproduction report",
        "",
        f"Seeds per scenario: {seeds}{' (quick mode)' if quick else ''}. "
        f"{sum(c.passed for c in paper)} of {len(paper)} checks pass.",
        "",
        f"Flown on: {describe(machine_info)}. The missions are chaotic and NumPy's kernels "
        "differ in the last bit between CPUs of other SIMD, so another machine can fly a seed "
        'to another outcome (`docs/paper-notes.md`, "Same seed, another machine").',
        "",
        *_table(paper, "section"),
    ]
    if departures:
        lines += [
            "",
            "## Documented departures from the paper as printed",
            "",
            "The same figures, flown with an option that `docs/paper-notes.md` argues the paper's "
            f"results imply. {sum(c.passed for c in departures)} of {len(departures)} checks pass; "
            "they are not counted above.",
            "",
            *_table(departures, "scenario"),
        ]
    lines += _without_figure(results or {})
    lines += _failures(checks)
    return "\n".join(lines) + "\n"


def _failures(checks: list[Check]) -> list[str]:
    """Markdown lines: the failing checks grouped by their :data:`CAUSES`, the rest apart."""
    failing = [c for c in checks if not c.passed]
    if not failing:
        return []
    lines = ["", "## Why the failing checks fail", "",
             "Each failing check (its departure's name where it has one), with each run's "
             "value by its seed, under what `docs/paper-notes.md` works out about it, in the "
             "entry named.", ""]  # fmt: skip

    def names(group):
        return "; ".join(
            f"{c.departure or c.section}: {c.quantity}"
            + (f" ({', '.join(c.per_run)})" if c.per_run else "")
            for c in group
        )

    for title, why in CAUSES.items():
        group = [c for c in failing if c.cause == title]
        if group:
            lines.append(f'- {names(group)}. Why: {why} (`docs/paper-notes.md`, "{title}").')
    unknown = [c for c in failing if not c.cause]
    if unknown:
        lines.append(f"- {names(unknown)}. No documented cause: we have not seen our runs fail "
                     "these, so this may be a regression.")  # fmt: skip
    return lines
