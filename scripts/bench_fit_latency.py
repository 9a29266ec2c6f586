"""Per-call latency of the iterative fits against OpenCV, robust to a busy machine.

Rerun with::

    python scripts/bench_fit_latency.py                      # 20, 100, 1000 and 100,000 points
    python scripts/bench_fit_latency.py --sizes 20 --samples 100

``scripts/bench_fit.py`` times loops of calls; on a machine shared with other work a
loop of a slow fit is rarely left alone from start to end, while the microsecond cv2
calls are, which inflates the ratios. Here every sample is one call (cv2: a loop
of 20 calls, divided by 20), the fits and their peers are timed in turn in every
round, and each takes the fastest of its samples: the call least disturbed by
other work, for each function alike. The same points as ``bench_fit.py`` (a
noisy full ellipse, semi-axes 100 and 50, sigma 1).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import cv2
import numpy as np
from bench_fit import noisy_ellipse

import visionfit

METHODS = ("geometric", "sampson")
_CV2_REPEAT = 20


def fastest(funcs, samples: int) -> list[float]:
    """The fastest single call of each function over ``samples`` rounds, timed in turn."""
    best = [math.inf] * len(funcs)
    for func in funcs:
        func()
    for _ in range(samples):
        for i, func in enumerate(funcs):
            start = time.perf_counter()
            func()
            best[i] = min(best[i], time.perf_counter() - start)
    return best


def measure(n: int, samples: int) -> dict:
    pts = noisy_ellipse(n)
    f32 = pts.astype(np.float32)
    funcs = [lambda: [cv2.fitEllipse(f32) for _ in range(_CV2_REPEAT)],
             lambda: [cv2.fitEllipseDirect(f32) for _ in range(_CV2_REPEAT)]]
    funcs += [lambda m=m: visionfit.fit(pts, m) for m in METHODS]
    ellipse, direct, *fits = fastest(funcs, samples)
    return {"cv2.fitEllipse": ellipse / _CV2_REPEAT, "cv2.fitEllipseDirect": direct / _CV2_REPEAT,
            **dict(zip(METHODS, fits))}


def table(results: dict) -> str:
    sizes = list(results)
    lines = ["| method | " + " | ".join(f"{n} pts" for n in sizes) + " |", "|---|" + "---|" * len(sizes)]
    for name in ("cv2.fitEllipse", "cv2.fitEllipseDirect"):
        lines.append(f"| {name} | " + " | ".join(f"{results[n][name] * 1e6:.1f} us" for n in sizes) + " |")
    for m in METHODS:
        cells = [f"{results[n][m] * 1e6:.0f} us ({results[n][m] / results[n]['cv2.fitEllipse']:.1f}x / "
                 f"{results[n][m] / results[n]['cv2.fitEllipseDirect']:.1f}x)" for n in sizes]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + ("\n\nCells: fastest single call, then (ratio to cv2.fitEllipse / ratio to "
                               "cv2.fitEllipseDirect); cv2 gets float32 points prepared in advance.\n")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[20, 100, 1000, 100000])
    parser.add_argument("--samples", type=int, default=300, help="rounds (100,000 points: a tenth, at least 5)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "bench_fit_latency.md")
    args = parser.parse_args(argv)
    results = {n: measure(n, args.samples if n <= 10000 else max(5, args.samples // 10)) for n in args.sizes}
    text = "# Iterative fits: fastest single call against OpenCV\n\n" + table(results)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
