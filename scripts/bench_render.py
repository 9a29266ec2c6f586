"""Rendering speed: 50 ellipses on a 4000x3000 colour image.

Times ``visionfit.render`` (anti-aliased sub-pixel polylines, centres and axes marked,
labels) against drawing the same ellipses with ``cv2.ellipse`` (LINE_AA, integer
geometry, no labels) on the same image, in the same run. Usage::

    python scripts/bench_render.py [--repeat 5] [--out scripts/results/bench_render.md]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np
from timing import median_time

import visionfit as vf


def scene(seed: int = 0):
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 255, (3000, 4000, 3), dtype=np.uint8)  # RGB
    ellipses = [vf.Ellipse(rng.uniform([200, 200], [3800, 2800]), rng.uniform([20, 10], [600, 300]),
                           rng.uniform(0, np.pi)) for _ in range(50)]
    return image, ellipses


def cv2_draw(image, ellipses):
    out = image.copy()
    for e in ellipses:
        (cx, cy), (w, h), deg = e.to_opencv()
        cv2.ellipse(out, (round(cx), round(cy)), (round(w / 2), round(h / 2)), deg, 0, 360, (255, 200, 0), 7,
                    cv2.LINE_AA)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_render.md"))
    args = parser.parse_args()
    image, ellipses = scene()
    ours = median_time(lambda: vf.render(image, ellipses, centers=True, axes=True), args.repeat)
    peer = median_time(lambda: cv2_draw(image, ellipses), args.repeat)
    table = ("| task | visionfit.render (ms) | cv2.ellipse loop (ms) | ratio |\n|---|---:|---:|---:|\n"
             f"| 50 ellipses on 4000x3000 RGB | {1e3 * ours:.0f} | {1e3 * peer:.0f} | {ours / peer:.1f}x |\n")
    Path(args.out).write_text(table)
    print(table)


if __name__ == "__main__":
    main()
