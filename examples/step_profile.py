"""Where one env's step spends its time, line by line, sampled by py-spy.

    python examples/step_profile.py [--backend numpy|numba] [--api gym|pettingzoo|mission]
                                    [--case CASE] [--seconds 20] [--rate 500] [--top 25]
                                    [--raw FILE]

``examples/step_instructions.py`` counts a step's instructions stage by stage; this says which
lines of Python the time goes to, with the sampling profiler ``py-spy`` (``pip install py-spy``;
it samples another process from outside, so the step runs at its own speed). It builds the case
as ``single_env_ab.py`` does (its ``STEP_MAKERS``: ``--case`` defaults to the api's first, the
tetrahedron's SourceSeeking for ``gym``), warms it up for 300 steps and then steps it for
``--seconds`` inside ``_profiled_loop``; only samples taken inside that loop are counted, so
imports, construction and warmup are left out. It prints two tables, in shares of those samples:

- each function's inclusive share (the samples with the function anywhere on the stack);
- each line's own share, charged to the deepest frame in ``an_envs`` or ``baselines`` (so the
  time NumPy, numba's dispatch or the generator spend for a line is that line's), with the
  line's source text.

A share is a fraction of samples, not a measurement of speed: on this shared machine the
absolute time per step drifts, but the shares of one run hold. ``--raw`` keeps py-spy's raw
output (one ``stack count`` line per distinct stack).
"""

from __future__ import annotations

import argparse
import linecache
import re
import shutil
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from single_env_ab import CASES, WARMED_STEP  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

#: The warmed-up ``step`` of ``sys.argv[1:5]``, stepped for ``sys.argv[5]`` seconds inside
#: ``_profiled_loop``, the frame a counted sample must have.
_PROFILED = (
    WARMED_STEP
    + r"""
import time


def _profiled_loop(seconds):
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        for _ in range(100):
            step()


_profiled_loop(float(sys.argv[5]))
"""
)

#: A frame of py-spy's raw output: ``function (file:line)``.
_FRAME = re.compile(r"^(?P<function>.*) \((?P<file>[^()]*):(?P<line>\d+)\)$")
_OURS = ("an_envs/", "baselines/")


def shares(raw: str, top: int = 25) -> tuple[int, list[tuple[float, str]], list[tuple[float, str]]]:
    """``(samples, by function, by line)`` of py-spy ``raw`` output, inside ``_profiled_loop``.

    Each list holds ``(percent of samples, what)``, largest first, at most ``top`` entries. A
    function counts once per sample however often it recurs on the stack; a line's own share is
    charged to the sample's deepest frame in ``an_envs`` or ``baselines`` (or its deepest frame,
    if none).
    """
    total = 0
    functions: Counter[str] = Counter()
    lines: Counter[str] = Counter()
    for row in raw.splitlines():
        stack, _, count = row.rpartition(" ")
        if not stack or not count.isdigit():
            continue
        frames = stack.split(";")
        loop = next((i for i, f in enumerate(frames) if f.startswith("_profiled_loop ")), None)
        if loop is None:
            continue
        n = int(count)
        total += n
        inner = frames[loop + 1 :]
        for name in {_function(f) for f in inner}:
            functions[name] += n
        ours = [f for f in inner if any(part in f for part in _OURS)]
        lines[(ours or inner or frames[loop : loop + 1])[-1]] += n
    if not total:
        return 0, [], []

    def table(counter):
        return [(100.0 * n / total, what) for what, n in counter.most_common(top)]

    return total, table(functions), table(lines)


def _function(frame: str) -> str:
    m = _FRAME.match(frame)
    return frame if m is None else f"{m['function']} ({m['file']})"


def _source(frame: str) -> str:
    m = _FRAME.match(frame)
    if m is None:
        return ""
    path = Path(m["file"])
    if not path.is_absolute():
        path = ROOT / path
    return linecache.getline(str(path), int(m["line"])).strip()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="numpy", choices=("numpy", "numba"))
    parser.add_argument("--api", default="gym", choices=tuple(CASES))
    parser.add_argument("--case", default=None, help="one of the api's cases (default: its first)")
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--rate", type=int, default=500, help="py-spy's samples per second")
    parser.add_argument("--top", type=int, default=25)
    parser.add_argument("--raw", type=Path, default=None, help="keep py-spy's raw output here")
    args = parser.parse_args(argv)
    case = CASES[args.api][0] if args.case is None else args.case
    if case not in CASES[args.api]:
        parser.error(f"--case {case!r} is not among {args.api}'s cases {CASES[args.api]}")
    if not (args.seconds > 0 and args.rate > 0 and args.top > 0):
        parser.error("--seconds, --rate and --top must be positive")
    if shutil.which("py-spy") is None:
        parser.error("py-spy is not installed (pip install py-spy)")
    with tempfile.TemporaryDirectory() as tmp:
        out = args.raw or Path(tmp) / "raw.txt"
        cmd = ["py-spy", "record", "--rate", str(args.rate), "--format", "raw", "--output",
               str(out), "--", sys.executable, "-c", _PROFILED, args.backend, case, args.api,
               "none", repr(args.seconds)]  # fmt: skip
        run = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if run.returncode != 0 or not out.is_file():
            sys.exit(f"py-spy failed (return code {run.returncode}):\n{run.stderr[-2000:]}")
        total, functions, lines = shares(out.read_text(), args.top)
    if not total:
        sys.exit("py-spy took no sample inside the stepping loop")
    print(f"{args.api} {args.backend} {case}: {total:,} samples inside the stepping loop\n")
    print("| inclusive share | function |\n|---|---|")
    for pct, what in functions:
        print(f"| {pct:.1f}% | `{what}` |")
    print("\n| own share | line | source |\n|---|---|---|")
    for pct, what in lines:
        print(f"| {pct:.1f}% | `{what}` | `{_source(what)}` |")


if __name__ == "__main__":
    main()
