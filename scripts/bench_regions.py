"""``detect(source="regions")`` beside OpenCV's fitEllipse sample and the edge detector.

The OpenCV sample (samples/cpp/fitellipse.cpp) thresholds the image, takes every
contour of six points or more and reports ``cv2.fitEllipse`` of it (here: Otsu's
threshold, both ``RETR_LIST`` contours of the foreground, and the semi-axis range of
the others: semi-minor at least 4 px). Pictures:

- blobs with ragged outlines (:func:`visionfit.bench.blobs.ragged_blobs`): bright and
  dark blobs, outlines ragged by 0.5, 1 and 2 px RMS, each scene with a square and a
  star that are not ellipses (a detection of them is a false one);
- lumpy blobs (``lumpy=LUMPY``): outlines pushed also by broad bumps (orders 4-24 of the
  perimeter, 6% of the semi-minor axis RMS), as the speckled blobs of OpenCV's own
  fitEllipse picture are, on 640x480 scenes with a square, a star, a rounded rectangle
  and an egg ragged and lumpy the same way;
- the shipped photographs with ground truth: ``skimage.data.coins()`` (24 coins) and
  ``coffee()`` (the cup's rim), and the demo's glass rim.

A detection matches a true ellipse at IoU >= 0.8, one to one. Reported: true and
false detections, recall, the median centre and semi-axis errors of the matches, and
the median time per image, wall and CPU (this process's, all its threads; same run, compare
ratios; each the shortest of ``--repeat`` runs), and the median over the pictures of each
picture's CPU time over the OpenCV sample's on it. On a busy machine the wall time of the longer
runs grows most (they are preempted more often); the CPU time is what the work costs.

    python scripts/bench_regions.py            # 12 scenes per raggedness, writes scripts/results/bench_regions.md
    python scripts/bench_regions.py --scenes 2 --repeat 1 --out /tmp/quick.md
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment
from skimage import data

import visionfit
from visionfit import Ellipse
from visionfit.bench.blobs import OTHERS, ragged_blobs

ROOT = Path(__file__).resolve().parent.parent
MATCH_IOU = 0.8

#: The lumpy blobs' broad bumps, RMS as a fraction of the semi-minor axis.
LUMPY = 0.06


def opencv_sample(image) -> list[Ellipse]:
    """Threshold (Otsu), contours, fitEllipse: OpenCV's fitEllipse sample."""
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    _, binary = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    contours, _ = cv2.findContours(binary, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    out = []
    for c in contours:
        if len(c) < 6:
            continue
        (cx, cy), (width, height), degrees = cv2.fitEllipse(c)
        if min(width, height) < 8:        # semi-minor axis under 4 px (and degenerate fits)
            continue
        e = Ellipse.from_opencv(((cx, cy), (width, height), degrees))
        if e.b >= 4 and e.a <= max(gray.shape):
            out.append(e)
    return out


DETECTORS = {
    "visionfit regions": lambda img: [d.ellipse for d in visionfit.detect(img, source="regions")],
    "OpenCV fitEllipse sample": opencv_sample,
    "visionfit edges": lambda img: [d.ellipse for d in visionfit.detect(img)],
}


def match(found, truth):
    if not found or not truth:
        return []
    iou = np.array([[f.iou(t) if math.dist(f.center, t.center) < f.a + t.a else 0.0 for t in truth] for f in found])
    ok = iou >= MATCH_IOU
    rows, cols = linear_sum_assignment(-(ok + 1e-3 * iou))
    return [(found[r], truth[c]) for r, c in zip(rows, cols) if ok[r, c]]


class Tally:
    def __init__(self):
        self.tp = self.false = self.n_truth = 0
        self.centre, self.axis, self.times, self.cpu = [], [], [], []

    def add(self, found, truth, seconds, cpu):
        pairs = match(found, truth)
        self.tp += len(pairs)
        self.false += len(found) - len(pairs)
        self.n_truth += len(truth)
        self.times.append(seconds)
        self.cpu.append(cpu)
        for f, t in pairs:
            self.centre.append(math.dist(f.center, t.center))
            self.axis += [abs(f.a - t.a), abs(f.b - t.b)]

    def row(self, name, peer: Tally) -> str:
        med = (lambda v: f"{statistics.median(v):.3f}" if v else "-")
        ratio = statistics.median(c / max(p, 1e-9) for c, p in zip(self.cpu, peer.cpu))
        return (f"| {name} | {self.tp} of {self.n_truth} | {self.false} | {self.tp / max(self.n_truth, 1):.3f} | "
                f"{med(self.centre)} | {med(self.axis)} | {1e3 * statistics.median(self.times):.1f} | "
                f"{1e3 * statistics.median(self.cpu):.1f} | {ratio:.1f} |")


#: The detector whose CPU time the others' are divided by, picture by picture.
PEER = "OpenCV fitEllipse sample"

HEAD = [("| detector | found | false | recall | median centre error (px) | median semi-axis error (px) | "
         "median time (ms) | median CPU time (ms) | CPU time / the sample's |"), "|---|---|---|---|---|---|---|---|---|"]


def rows(tallies: dict) -> list[str]:
    return [t.row(name, tallies[PEER]) for name, t in tallies.items()]


def run(pictures, ignore=(), repeat=1) -> dict:
    """Tallies per detector; detections of an ``ignore`` ellipse (IoU >= 0.8) and of no true one
    count neither way. Each detector's time on a picture is the shortest of ``repeat`` runs
    (other work on the machine only ever adds to a run's time)."""
    tallies = {name: Tally() for name in DETECTORS}
    for image, truth in pictures:
        for name, detector in DETECTORS.items():
            seconds = cpu = math.inf
            for _ in range(repeat):
                start, start_cpu = time.perf_counter(), time.process_time()
                found = detector(image)
                seconds = min(seconds, time.perf_counter() - start)
                cpu = min(cpu, time.process_time() - start_cpu)
            found = [f for f in found if any(f.iou(t) >= MATCH_IOU for t in truth)
                     or not any(f.iou(i) >= MATCH_IOU for i in ignore)]
            tallies[name].add(found, truth, seconds, cpu)
    return tallies


def photographs():
    def truth(path):
        return [Ellipse.from_dict(e) for e in json.loads(path.read_text())["ellipses"]]

    glass = json.loads((ROOT / "samples/images/glass_rim.json").read_text())["ellipses"]
    photos = [(f"{name} (OpenCV sample data)", visionfit.read_image(ROOT / f"samples/photos/{file}"),
               truth(ROOT / f"samples/photos/{name}.json")) for name, file in (("smarties", "smarties.png"),
                                                                               ("stuff", "stuff.jpg"))]
    return photos + [("coins (24 coins)", data.coins(), truth(ROOT / "samples/coins_ground_truth.json")),
            ("coffee (rim, outer edge)", data.coffee(), truth(ROOT / "samples/coffee_ground_truth.json")),
            ("glass rim (demo: rim, both edges, and base)",
             visionfit.read_image(ROOT / "samples/images/glass_rim.png"), [Ellipse.from_dict(e) for e in glass.values()])]


def _ignored(name: str) -> list[Ellipse]:
    """The ``ignore`` ellipses of ``samples/photos/<name>.json`` (real ones cut off or too faint)."""
    path = ROOT / "samples/photos" / f"{name}.json"
    return [Ellipse.from_dict(e) for e in json.loads(path.read_text()).get("ignore", [])] if path.exists() else []


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=12, help="scenes per raggedness (half bright, half dark blobs)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each detector per picture; the shortest is kept")
    ap.add_argument("--out", default=str(ROOT / "scripts/results/bench_regions.md"))
    args = ap.parse_args(argv)
    for detector in DETECTORS.values():       # warm up (imports, caches)
        detector(ragged_blobs(0)[0])
    lines = [(f"`python scripts/bench_regions.py --scenes {args.scenes} --repeat {args.repeat}` (times: the shortest "
              f"of {args.repeat} runs per picture, their median over the pictures)"), ""]
    for ragged in (0.5, 1.0, 2.0):
        scenes = [ragged_blobs(seed, ragged=ragged, bright=seed % 2 == 0)[:2] for seed in range(args.scenes)]
        lines += [(f"### Blobs with outlines ragged by {ragged:g} px RMS ({args.scenes} scenes of 6 blobs, "
                   "a square and a star)"), "", *HEAD]
        lines += rows(run(scenes, repeat=args.repeat)) + [""]
    scenes = [ragged_blobs(seed, shape=(480, 640), lumpy=LUMPY, others=OTHERS, ragged_others=True,
                           bright=seed % 2 == 0)[:2] for seed in range(args.scenes)]
    lines += [(f"### Lumpy blobs: bumps of {LUMPY:g} b RMS and 1 px raggedness ({args.scenes} scenes of 6 blobs, "
               "a square, a star, a rounded rectangle and an egg, as lumpy)"), "", *HEAD]
    lines += rows(run(scenes, repeat=args.repeat)) + [""]
    for title, image, truth in photographs():
        ignore = _ignored(title.split()[0])
        lines += [f"### {title}", "", *HEAD]
        lines += rows(run([(image, truth)], ignore, args.repeat)) + [""]
    text = "\n".join(lines)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    return text


if __name__ == "__main__":
    print(main(sys.argv[1:]))
