"""``fit_many`` against a loop of cv2.fitEllipseDirect, in process CPU time.

Rerun with::

    python scripts/bench_fit_many_cpu.py                       # 10,000 sets of 50 points, 11 rounds
    python scripts/bench_fit_many_cpu.py --rounds 21 --out scripts/results/bench_fit_many_cpu.md
    python scripts/bench_fit_many_cpu.py --rounds 21 --busy --out scripts/results/bench_fit_many_cpu_busy.md

The same sets and the same measurements as the "Many fits at once" part of
``scripts/bench_fit.py`` (the loop, ``fit_many`` with the columns read, with every
``ellipse`` read, taubin and hyper with the columns read), each timed in turn in every
round, the fastest round kept; but timed by the process's CPU clock, not the wall
clock. On a machine shared with other work the wall clock also counts the time the
process waits for a core, which hits a 50 ms loop and a 20 ms batch unevenly; CPU time
counts only the process's own work (other processes still slow it through shared
caches). Run it with ``PYTHONPATH`` at another checkout to compare two versions of the
code in turns on the same machine; ``--busy`` keeps a CPU-bound process running beside
the measurements (as ``bench_fit.py --busy``).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np
from bench_fit import batch_sets, busy_core

import visionfit


def cpu_minimums(funcs: dict, rounds: int) -> dict:
    """The least process CPU time of each function over ``rounds`` rounds, each timed in turn."""
    for func in funcs.values():
        func()
    best = dict.fromkeys(funcs, math.inf)
    for _ in range(rounds):
        for name, func in funcs.items():
            start = time.process_time()
            func()
            best[name] = min(best[name], time.process_time() - start)
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", type=int, default=10_000)
    parser.add_argument("--points", type=int, default=50)
    parser.add_argument("--rounds", type=int, default=11)
    parser.add_argument("--out", type=Path, default=None, help="also write the report here")
    parser.add_argument("--busy", action="store_true", help="run a CPU-bound process beside the measurements")
    args = parser.parse_args(argv)
    sets = batch_sets(args.sets, args.points)
    f32 = [s.astype(np.float32) for s in sets]

    def columns(method):
        results = visionfit.fit_many(sets, method)
        return results.centers, results.semi_axes, results.angles

    funcs = {"loop": lambda: [cv2.fitEllipseDirect(s) for s in f32],
             "fitzgibbon": lambda: columns("fitzgibbon"),
             "ellipses": lambda: [r.ellipse for r in visionfit.fit_many(sets, "fitzgibbon")],
             "taubin": lambda: columns("taubin"), "hyper": lambda: columns("hyper")}
    with busy_core(args.busy):
        t = cpu_minimums(funcs, args.rounds)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    head = (f"# fit_many in process CPU time\n\nCommand: `python scripts/bench_fit_many_cpu.py --sets {args.sets} "
            f"--points {args.points} --rounds {args.rounds}{' --busy' if args.busy else ''}`; load average {load:.1f} at the end, "
            f"{os.cpu_count()} CPUs{'; a CPU-bound process beside the measurements' if args.busy else ''}; visionfit from {Path(visionfit.__file__).parent.parent}.\n")
    rows = [("loop of cv2.fitEllipseDirect", "loop", "1.00x the loop's speed"),
            ("`fit_many` fitzgibbon, columns read", "fitzgibbon", f"{t['loop'] / t['fitzgibbon']:.2f}x the loop's speed"),
            ("the same, every `ellipse` read", "ellipses", f"{t['loop'] / t['ellipses']:.2f}x the loop's speed"),
            ("`fit_many` taubin, columns read", "taubin", f"{t['taubin'] / t['fitzgibbon']:.2f}x fitzgibbon's time"),
            ("`fit_many` hyper, columns read", "hyper", f"{t['hyper'] / t['fitzgibbon']:.2f}x fitzgibbon's time")]
    lines = [head, "| what | CPU time | ratio |", "|---|---|---|"]
    lines += [f"| {label} | {t[key] * 1e3:.1f} ms | {ratio} |" for label, key, ratio in rows]
    report = "\n".join(lines) + "\n"
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(report)
    print(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
