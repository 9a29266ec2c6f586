"""Per-call latency of the closed-form fits against OpenCV, each fit timed in turn with its peers.

Rerun with::

    python scripts/bench_fit_latency.py                 # 20 and 1,000 points
    python scripts/bench_fit_latency.py --sizes 20,100,1000,10000 --rounds 40
    python scripts/bench_fit_latency.py --methods geometric --sizes 20,100,1000 --general

``bench_fit.py --only speed`` times each function in its own stretch of the run; on a shared
machine whose load changes from second to second, a method and its peer can then meet
different loads. Here every round times a batch of calls of each peer and of each method in
turn (batches of about a millisecond), and each gets the fastest of its rounds: the ratios
compare times taken under the same load. ``--general`` also times the geometric fit's general
path (``solver="lm"``, the default: any option selects it), beside its small-set lean path. ``--cpu`` reads the process's CPU time instead of the wall clock (other processes'
turns on the core are then not counted; threads of this process are).
"""

from __future__ import annotations

import argparse
import sys
import time

import cv2
import numpy as np
from bench_fit import CLOSED_FORM, noisy_ellipse

import visionfit


def _batch(func, calls: int, clock) -> float:
    start = clock()
    for _ in range(calls):
        func()
    return (clock() - start) / calls


def fastest_interleaved(funcs: dict, rounds: int, clock, batch_time: float = 1e-3) -> dict:
    """The fastest time per call of each function over ``rounds`` rounds, each of which runs
    a batch of calls of every function in turn (each batch about ``batch_time`` long: short
    enough that some batches run between other processes' turns on the core)."""
    calls = {name: max(1, int(batch_time / max(_batch(func, 3, time.perf_counter), 1e-9)))
             for name, func in funcs.items()}
    best = dict.fromkeys(funcs, float("inf"))
    for _ in range(rounds):
        for name, func in funcs.items():
            best[name] = min(best[name], _batch(func, calls[name], clock))
    return best


#: The general path of a method, by the option (its default value) that selects it.
GENERAL = {"geometric": {"solver": "lm"}}


def latency_table(sizes, methods, rounds: int, clock, general: bool = False) -> str:
    columns = methods + [f"{m}, general path" for m in methods if general and m in GENERAL]
    lines = ["| points | cv2.fitEllipse | cv2.fitEllipseDirect | " + " | ".join(columns) + " |",
             "|---|---|---|" + "---|" * len(columns)]
    for n in sizes:
        pts = noisy_ellipse(n)
        f32 = pts.astype(np.float32)
        funcs = {"ellipse": lambda f32=f32: cv2.fitEllipse(f32), "direct": lambda f32=f32: cv2.fitEllipseDirect(f32)}
        funcs.update({m: (lambda m=m, pts=pts: visionfit.fit(pts, m)) for m in methods})
        funcs.update({f"{m}, general path": (lambda m=m, pts=pts: visionfit.fit(pts, m, **GENERAL[m]))
                      for m in methods if general and m in GENERAL})
        best = fastest_interleaved(funcs, rounds, clock)
        e, d = best["ellipse"], best["direct"]
        cells = [f"{best[m] * 1e6:.0f} us ({best[m] / e:.1f}x / {best[m] / d:.1f}x)" for m in columns]
        lines.append(f"| {n} | {e * 1e6:.1f} us | {d * 1e6:.1f} us | " + " | ".join(cells) + " |")
    return "\n".join(lines) + ("\n\nCells: time per call, then (ratio to cv2.fitEllipse / ratio to "
                               "cv2.fitEllipseDirect); cv2 gets float32 points prepared in advance.\n")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="20,1000", help="point counts, comma-separated")
    parser.add_argument("--methods", default=",".join(CLOSED_FORM), help="methods, comma-separated")
    parser.add_argument("--rounds", type=int, default=100)
    parser.add_argument("--cpu", action="store_true", help="process CPU time instead of wall time")
    parser.add_argument("--general", action="store_true", help="also time the geometric fit's general path")
    args = parser.parse_args(argv)
    sizes = [int(v) for v in args.sizes.split(",")]
    methods = args.methods.split(",")
    unknown = set(methods) - set(visionfit.METHODS)
    if unknown:
        print(f"bench_fit_latency: unknown methods {sorted(unknown)}", file=sys.stderr)
        return 2
    clock = time.process_time if args.cpu else time.perf_counter
    print(f"Command: `python scripts/bench_fit_latency.py {' '.join(argv or sys.argv[1:])}`; "
          f"{'CPU' if args.cpu else 'wall'} time, fastest of {args.rounds} interleaved rounds.\n")
    print(latency_table(sizes, methods, args.rounds, clock, args.general))
    return 0


if __name__ == "__main__":
    sys.exit(main())
