"""visionfit.detect beside EdgeDrawing on scenes drawn by OpenCV, not by the benchmark's own renderer.

``visionfit.bench.scenes`` paints every shape by supersampling an exact inside test, and the
detector was tuned beside it. These scenes come from another hand: filled ellipses and ellipses
drawn as lines 3 px wide (``cv2.ellipse``, anti-aliased, thickness 2), in random colours, on
a shaded background, opaque, so that later shapes hide parts of earlier ones; then a Gaussian
blur of 0.5-1.5 px, noise of 2-8 gray levels and JPEG compression at quality 60-95, in colour.
The ground truth is each ellipse as drawn (a line's centre line). An ellipse whose outline is
at least 75 % visible (not under a later filled shape or line) is to be found; one less
visible is ignored: a detection of it (IoU >= 0.5) counts neither way, as in the photographs'
"ignore". Match: IoU >= 0.8, one-to-one, as in ``scripts/bench_detect.py``. Each scene is
drawn at 640x480 and the same seed at 320x240 and 1600x1200 (the shapes scale with the image).

    python scripts/detect_drawn_scenes.py [--scenes 16] [--out FILE]

(with the OpenCV contrib build for the peer, see ``scripts/bench_detect.py``; without it only
visionfit runs.)
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import cv2
import numpy as np
from bench_detect import match, without_ignored
from bench_detect_peers import PEER, detectors

import visionfit
from visionfit import Ellipse

SIZES = ((320, 240), (640, 480), (1600, 1200))

#: An ellipse with at least this fraction of its outline in sight is to be found.
VISIBLE = 0.75

#: cv2.ellipse's thickness 2 paints a line 3 px wide (anti-aliased).
LINE_THICKNESS = 2


def drawn_scene(seed: int, size=(640, 480)):
    """(RGB uint8 image, ellipses as drawn, visible fraction of each outline)."""
    rng = np.random.default_rng(seed)
    w, h = size
    yy, xx = np.mgrid[0:h, 0:w]
    background = rng.uniform(60, 190) + rng.uniform(-40, 40) * (xx / w) + rng.uniform(-40, 40) * (yy / h)
    image = np.dstack([background + rng.uniform(-20, 20) for _ in range(3)])
    truth, filled = [], []
    for _ in range(rng.integers(3, 8)):
        a = rng.uniform(0.04, 0.3) * min(w, h)
        b = a * rng.uniform(0.3, 1.0)
        centre = (rng.uniform(a, w - a), rng.uniform(a, h - a))
        degrees = rng.uniform(0, 180)
        colour = rng.uniform(0, 255, 3)
        if abs(colour.mean() - background.mean()) < 40:          # visible in gray too
            colour = np.clip(colour + 80 * np.sign(colour.mean() - background.mean() + 1e-9), 0, 255)
        thickness = -1 if rng.random() < 0.6 else LINE_THICKNESS
        fixed = [round(v * 16) for v in (*centre, a, b)]
        cv2.ellipse(image, fixed[:2], fixed[2:], degrees, 0, 360, tuple(float(c) for c in colour), thickness,
                    cv2.LINE_AA, 4)
        truth.append(Ellipse((fixed[0] / 16, fixed[1] / 16), (fixed[2] / 16, fixed[3] / 16), math.radians(degrees)))
        filled.append(thickness < 0)
    image = cv2.GaussianBlur(image, (0, 0), rng.uniform(0.5, 1.5)) + rng.normal(0, rng.uniform(2, 8), image.shape)
    _, buffer = cv2.imencode(".jpg", np.clip(image, 0, 255).astype(np.uint8),
                              [cv2.IMWRITE_JPEG_QUALITY, int(rng.integers(60, 96))])
    image = cv2.imdecode(buffer, cv2.IMREAD_COLOR)[:, :, ::-1].copy()
    return image, truth, visible_fractions(truth, filled)


def visible_fractions(truth: list[Ellipse], filled: list[bool]) -> list[float]:
    """Per ellipse, the fraction of 360 points of its outline under no shape drawn after it
    (inside a filled one, or within 3 px of a line)."""
    out = []
    for k, e in enumerate(truth):
        points = e.sample(360)
        hidden = np.zeros(len(points), dtype=bool)
        for later, solid in zip(truth[k + 1:], filled[k + 1:]):
            u = later.to_local(points)
            r = np.hypot(u[:, 0] / later.a, u[:, 1] / later.b)
            hidden |= (r <= 1.05) if solid else (np.abs(r - 1) * later.b < 3)
        out.append(1.0 - hidden.mean())
    return out


def scored(found: list[Ellipse], truth: list[Ellipse], visible: list[float]) -> tuple[int, int, int]:
    """(matches, detections that count, ellipses to find): the less visible ellipses are ignored
    as the photographs' "ignore" ones are (``bench_detect.without_ignored``)."""
    seen = [t for t, v in zip(truth, visible) if v >= VISIBLE]
    counted = without_ignored(found, [t for t, v in zip(truth, visible) if v < VISIBLE], seen)
    return len(match(counted, seen)), len(counted), len(seen)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=16, help="scenes per size (default 16)")
    parser.add_argument("--out", type=Path, help="also write the table here")
    args = parser.parse_args(argv)
    if args.scenes < 1:
        parser.error("--scenes must be at least 1")
    if args.out and not args.out.parent.is_dir():
        parser.error(f"--out {args.out}: no folder {args.out.parent}")
    runs = {"visionfit": lambda image: [d.ellipse for d in visionfit.detect(image)]}
    peer = detectors(only=[PEER]).get(PEER)
    if peer:
        runs[PEER] = peer
    lines = ["| image | detector | P | R | F | found / to find | false |", "|---|---|---:|---:|---:|---:|---:|"]
    for size in SIZES:
        totals = {name: np.zeros(3, int) for name in runs}
        for seed in range(args.scenes):
            image, truth, visible = drawn_scene(seed, size)
            for name, run in runs.items():
                totals[name] += scored(run(image), truth, visible)
        for name, (tp, found, expected) in totals.items():
            p, r = tp / found if found else 1.0, tp / expected
            f = 2 * p * r / (p + r) if p + r else 0.0
            lines.append(f"| {size[0]}x{size[1]} | {name} | {p:.3f} | {r:.3f} | {f:.3f} | {tp} / {expected} | {found - tp} |")
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
