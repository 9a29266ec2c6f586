"""Thin strokes and thin ellipses: how visionfit.detect reports them, measured on generated images.

Strokes: one ellipse per image drawn as an anti-aliased line 1.5-3 px wide (every pixel
within width / 2 of the centre-line ellipse, 8x8 supersampled:
``visionfit.bench.render.paint_stroke``), sharp, blurred (sigma 0.7, 1.0, 1.3 and 1.5; from 0.7 a
1.5 px line is a single ridge) or noisy (Gaussian, sigma 4 gray levels); random centres,
semi-major axes 14-110 px, axis ratios 0.35-1, angles. Reported: the share of images
with exactly one detection and that one a stroke, and for those the median and largest
centre-line centre error, the median semi-axis error and the median width error.

Thin ellipses: filled ellipses of semi-minor axis 3, 4, 5 px and semi-major axis 50-200
px at random angles, sharp, with ``min_axis=2`` and with the default: the share found
(IoU >= 0.8 with the truth, nothing else detected) and the median IoU.

    python scripts/bench_strokes.py [--images 24] [--out scripts/results/bench_strokes.md]
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
from pathlib import Path

import cv2
import numpy as np

import visionfit as vf
from visionfit.bench.render import paint, paint_stroke

CONDITIONS = {"sharp": (0.0, 0.0), "blur 0.7": (0.7, 0.0), "blur 1.0": (1.0, 0.0), "blur 1.3": (1.3, 0.0), "blur 1.5": (1.5, 0.0),
              "noise 4": (0.0, 4.0)}
WIDTHS = (1.5, 2.0, 2.5, 3.0)
SHAPE = (260, 320)


def _stroke_scene(rng, width, blur, noise):
    a = rng.uniform(14, 110)
    e = vf.Ellipse((160 + rng.random(), 130 + rng.random()), (a, a * rng.uniform(0.35, 1.0)), rng.uniform(0, math.pi))
    img = np.full(SHAPE, 200.0, np.float32)
    paint_stroke(img, e, width, 40.0)
    if blur:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    if noise:
        img = img + rng.normal(0, noise, SHAPE).astype(np.float32)
    return img, e


def stroke_row(width, blur, noise, n, seed):
    rng = np.random.default_rng(seed)
    one, centre, axes, widths = 0, [], [], []
    for _ in range(n):
        img, truth = _stroke_scene(rng, width, blur, noise)
        found = vf.detect(img)
        if len(found) == 1 and found[0].source == "stroke":
            d = found[0]
            one += 1
            centre.append(math.dist(d.ellipse.center, truth.center))
            axes += [abs(d.ellipse.a - truth.a), abs(d.ellipse.b - truth.b)]
            widths.append(d.width - width)
    return one / n, centre, axes, widths


def thin_row(b, min_axis, n, seed):
    rng = np.random.default_rng(seed)
    found_n, ious = 0, []
    for _ in range(n):
        truth = vf.Ellipse((250 + rng.random(), 150 + rng.random()), (rng.uniform(50, 200), b), rng.uniform(0, math.pi))
        img = np.full((300, 500), 40.0, np.float32)
        paint(img, truth, 200.0)
        found = vf.detect(img, **({} if min_axis is None else {"min_axis": min_axis}))
        best = max((d.ellipse.iou(truth) for d in found), default=0.0)
        if len(found) == 1 and best >= 0.8:
            found_n += 1
            ious.append(best)
    return found_n / n, ious


def _median(values):
    return f"{np.median(values):.4f}" if values else "-"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--images", type=int, default=24, help="images per row")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "bench_strokes.md")
    args = ap.parse_args(argv)
    lines = ["# Thin strokes and thin ellipses", "",
             (f"`python scripts/bench_strokes.py --images {args.images}`; {args.images} images per row. "
             f"Python {platform.python_version()}, OpenCV {cv2.__version__}."), "",
             "## Strokes (default parameters)", "",
             ("| condition | width (px) | one stroke | median centre error (px) | largest centre error (px) "
             "| median semi-axis error (px) | median width error (px) |"), "|---|---|---|---|---|---|---|"]
    for k, (name, (blur, noise)) in enumerate(CONDITIONS.items()):
        for j, width in enumerate(WIDTHS):
            share, centre, axes, widths = stroke_row(width, blur, noise, args.images, 100 * k + j)
            worst = f"{max(centre):.4f}" if centre else "-"
            lines.append(f"| {name} | {width} | {share:.2f} | {_median(centre)} | {worst} | {_median(axes)} "
                         f"| {_median(widths)} |")
            print(lines[-1], flush=True)
    lines += ["", "## Thin ellipses (filled, sharp)", "",
              "| semi-minor axis (px) | min_axis | found | median IoU |", "|---|---|---|---|"]
    for b in (3.0, 4.0, 5.0):
        for min_axis in (2.0, None):
            share, ious = thin_row(b, min_axis, args.images, int(10 * b))
            lines.append(f"| {b:g} | {'default (4)' if min_axis is None else f'{min_axis:g}'} | {share:.2f} "
                         f"| {_median(ious)} |")
            print(lines[-1], flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
