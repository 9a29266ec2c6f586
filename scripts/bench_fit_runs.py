"""The fitting speed targets over several fresh processes: median, least and greatest ratio.

On a shared virtual machine the time per call of one process differs from the next one's by
up to 2x, for OpenCV and visionfit alike (cv2.fitEllipseDirect on 20 points takes 3 us in one
process and 6 us in the next), so a per-call ratio from a single run says little. This runs
``scripts/bench_fit.py --only speed`` (with any extra options, e.g. ``--busy`` or
``--one-thread``) in ``--runs`` fresh processes one after the other and tabulates each target's
ratio over the runs.

Rerun with::

    python scripts/bench_fit_runs.py --runs 7 --out scripts/results/bench_fit_runs.md
    python scripts/bench_fit_runs.py --runs 3 --quick          # smoke run
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

BENCH = Path(__file__).with_name("bench_fit.py")
TARGET_ROW = re.compile(r"^\| (?P<label>[^|]+?) \| (?P<bound>(at most|at least) [0-9.]+x) \| (?P<value>[0-9.]+)x \|")


def targets(report: str) -> dict[str, tuple[str, float]]:
    """The rows of a bench_fit report's Targets table: label -> (bound, measured ratio)."""
    rows, inside = {}, False
    for line in report.splitlines():
        inside = inside or line.startswith("## Targets")
        match = TARGET_ROW.match(line) if inside else None
        if match:
            rows[match["label"]] = (match["bound"], float(match["value"]))
    return rows


def one_run(extra: list[str]) -> dict[str, tuple[str, float]]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run.md"
        subprocess.run([sys.executable, str(BENCH), "--only", "speed", "--out", str(out), *extra],
                       check=True, stdout=subprocess.DEVNULL)
        return targets(out.read_text())


def met(bound: str, value: float) -> bool:
    """Whether ``value`` meets ``bound`` ("at most 8x", "at least 2x")."""
    _, sense, limit = bound.split()
    return value <= float(limit.rstrip("x")) if sense == "most" else value >= float(limit.rstrip("x"))


def table(runs: list[dict]) -> str:
    lines = ["| target | bound | median | least | greatest | runs meeting it | result |",
             "|---|---|---:|---:|---:|---:|---|"]
    for label, (bound, _) in runs[0].items():
        values = [run[label][1] for run in runs if label in run]
        median = statistics.median(values)
        meeting = sum(met(bound, v) for v in values)
        lines.append(f"| {label} | {bound} | {median:.2f}x | {min(values):.2f}x | {max(values):.2f}x | "
                     f"{meeting} of {len(values)} | {'met' if met(bound, median) else '**missed**'} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="fresh processes (default 7)")
    parser.add_argument("--out", type=Path, default=None, help="markdown report (default: print only)")
    args, extra = parser.parse_known_args(argv)
    if args.runs < 1:
        parser.error("--runs must be at least 1")
    runs = [one_run(extra) for _ in range(args.runs)]
    options = " ".join(extra) or "none"
    report = (f"# Fitting speed targets over {args.runs} fresh processes\n\n"
              f"Command: `python scripts/bench_fit_runs.py --runs {args.runs}` (bench_fit.py options: {options}); "
              f"each run is `bench_fit.py --only speed` in its own process.\n\n" + table(runs))
    print(report)
    if args.out:
        args.out.write_text(report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
