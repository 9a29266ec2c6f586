"""Cost of the geometric fit against the number of points (issue: O(N) per iteration).

Times ``visionfit.fit(points, "geometric")`` on 1,000 / 10,000 / 100,000 noisy points of
a pixel-scale ellipse, next to cv2.fitEllipse on the same points in the same run, and
writes a markdown table. Usage::

    python scripts/bench_geometric.py [--repeat 5] [--out scripts/results/bench_geometric.md]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

import visionfit as vf
from timing import median_time

SIZES = (1_000, 10_000, 100_000)


def measure(repeat: int) -> list[dict]:
    rows = []
    for n in SIZES:
        pts = vf.ellipse_points((1500, 900), (300, 120), 0.7, n, noise=1.0, seed=n)
        pts32 = pts.astype(np.float32)
        result = vf.fit(pts, "geometric")
        ours = median_time(lambda: vf.fit(pts, "geometric"), repeat)
        peer = median_time(lambda: cv2.fitEllipse(pts32), repeat)
        rows.append({"n": n, "ours": ours, "cv2": peer, "iterations": result.iterations, "status": result.status})
    return rows


def to_markdown(rows: list[dict]) -> str:
    lines = ["| points | geometric fit (ms) | iterations | cv2.fitEllipse (ms) | ratio to cv2 | time / time at 10x fewer points |",
             "|---:|---:|---:|---:|---:|---:|"]
    for i, r in enumerate(rows):
        growth = f"{r['ours'] / rows[i - 1]['ours']:.1f}x" if i else "-"
        lines.append(f"| {r['n']:,} | {1e3 * r['ours']:.1f} | {r['iterations']} | {1e3 * r['cv2']:.2f} | "
                     f"{r['ours'] / r['cv2']:.0f}x | {growth} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_geometric.md"))
    args = parser.parse_args()
    table = to_markdown(measure(args.repeat))
    Path(args.out).write_text(table)
    print(table)


if __name__ == "__main__":
    main()
