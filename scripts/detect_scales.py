"""Detection at any scale with default parameters: coins rescaled, blurred edges, large circles,
one scene from 480x360 to 7680x5760.

- ``skimage.data.coins()`` resized by 0.25x-8x (``cv2.resize``, INTER_LINEAR), against the
  annotated coins (``samples/coins_ground_truth.json``) scaled about pixel centres
  (``x' = (x + 0.5) s - 0.5``); a detection matches at IoU >= 0.8, one-to-one;
- a 400x400 disc blurred by a Gaussian of 2-10 px (noise 2 gray levels);
- circles of radius up to half the short side of a 4000x3000 image;
- one noiseless benchmark scene (six or more ellipses) upscaled 1x-16x, with the time per
  megapixel (wall time, in the environment as it is: numpy's and OpenCV's default threads).

EdgeDrawing (``cv2.ximgproc``, when this OpenCV has it) runs on the same images in the same
run. Usage::

    python scripts/detect_scales.py [--out scripts/results/detect_scales.md]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_detect import match
from bench_detect_peers import make_edge_drawing

import visionfit
from visionfit import Ellipse
from visionfit.bench.scenes import make_scene, paint
from visionfit.detection.pyramid import scaled_ellipse

ROOT = Path(__file__).resolve().parents[1]
COIN_SCALES = (0.25, 0.5, 1, 1.5, 2, 3, 4, 6, 8)


def detectors():
    out = {"visionfit": lambda image: [d.ellipse for d in visionfit.detect(image)]}
    if hasattr(cv2, "ximgproc"):
        out["EdgeDrawing"] = make_edge_drawing()
    return out


def timed(run, image):
    start = time.perf_counter()
    found = run(image)
    return found, time.perf_counter() - start


def rows(cases, dets):
    """One table row per case (label, image, truth): found / truth and false per detector."""
    lines = []
    for label, image, truth in cases:
        cells = []
        for run in dets.values():
            found, seconds = timed(run, image)
            n = len(match(found, truth))
            cells.append(f"{n} / {len(truth)} | {len(found) - n} | {1e3 * seconds:.0f}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def header(first, dets):
    names = list(dets)
    return [f"| {first} | " + " | ".join(f"{n} found | {n} false | {n} ms" for n in names) + " |",
            "|---|" + "---:|---:|---:|" * len(names)]


def coins_cases():
    with open(ROOT / "samples" / "coins_ground_truth.json") as f:
        truth = [Ellipse(r["center"], r["semi_axes"], r["angle"]) for r in json.load(f)["ellipses"]]
    from skimage import data
    for s in COIN_SCALES:
        image = data.coins() if s == 1 else cv2.resize(data.coins(), None, fx=s, fy=s, interpolation=cv2.INTER_LINEAR)
        yield f"coins {s:g}x ({image.shape[1]}x{image.shape[0]})", image, [scaled_ellipse(e, s) for e in truth]


def blur_cases():
    for blur in (2, 4, 6, 10):
        img = np.full((400, 400), 60, np.float32)
        e = Ellipse((200.3, 199.6), (120, 90), 0.4)
        paint(img, e, 200)
        img = cv2.GaussianBlur(img, (0, 0), blur) + np.random.default_rng(0).normal(0, 2, img.shape).astype(np.float32)
        yield f"disc 120x90, edges blurred by {blur} px", np.clip(img, 0, 255).astype(np.uint8), [e]


def circle_cases():
    yy, xx = np.mgrid[0:3000, 0:4000].astype(np.float32)
    for r in (500, 1000, 1499):
        e = Ellipse((2000.3, 1499.6), (r, r), 0.0)
        inside = np.clip(r - np.hypot(xx - 2000.3, yy - 1499.6) + 0.5, 0, 1)   # area-exact to ~1e-4 at these radii
        yield f"circle r = {r} on 4000x3000", (60 + 140 * inside).astype(np.uint8), [e]


def scene_cases():
    scene = make_scene("discs", 1000, clean=True)
    for s in (1, 2, 4, 8, 16):
        image = scene.image if s == 1 else cv2.resize(scene.image, None, fx=s, fy=s, interpolation=cv2.INTER_LINEAR)
        yield s, np.clip(np.rint(image), 0, 255).astype(np.uint8), [scaled_ellipse(e, s) for e in scene.ellipses]


def scene_rows(dets):
    lines = ["| scene upscaled | image | " + " | ".join(f"{n} found | {n} ms | {n} ms / Mpx" for n in dets) + " |",
             "|---|---|" + "---:|---:|---:|" * len(dets)]
    for s, image, truth in scene_cases():
        cells = []
        for run in dets.values():
            found, seconds = timed(run, image)
            mpx = image.size / 1e6
            cells.append(f"{len(match(found, truth))} / {len(truth)} | {1e3 * seconds:.0f} | {1e3 * seconds / mpx:.0f}")
        lines.append(f"| {s}x | {image.shape[1]}x{image.shape[0]} | " + " | ".join(cells) + " |")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "detect_scales.md"))
    args = ap.parse_args(argv)
    dets = detectors()
    for run in dets.values():
        run(make_scene("discs", 0).image)
    parts = [("Default parameters; a match is IoU >= 0.8, one-to-one; times are wall times "
              "with the default threads, on a 2-core machine."), "",
             *header("image", dets), *rows(coins_cases(), dets), "",
             *header("blurred edges", dets), *rows(blur_cases(), dets), "",
             *header("large circle", dets), *rows(circle_cases(), dets), "",
             *scene_rows(dets), ""]
    text = "\n".join(parts)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
