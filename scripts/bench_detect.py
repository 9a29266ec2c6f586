"""Benchmark ellipse detection on synthetic scenes with exact ground truth.

Runs visionfit.detect and, in the same run, the peers available here:
Canny + cv2.findContours + cv2.fitEllipse (always), cv2.ximgproc EdgeDrawing
(detectEllipses) and cv2.ximgproc.findEllipses (when cv2 has the contrib modules,
e.g. from opencv-contrib-python-headless), and skimage.transform.hough_ellipse
(on small images only: it is far too slow for 480x360).

A detection matches a ground-truth ellipse when their IoU is at least 0.8,
one-to-one (maximum matching, then largest total IoU). Reported: precision,
recall, F, median centre error and median semi-axis error of the matches, and
the median time per image.

The contrib peers need ``cv2.ximgproc``. opencv-contrib-python-headless is a superset
of the opencv-python-headless the project depends on, but the two wheels share the
``cv2`` package (installing both leaves them overwriting each other's files), so in a
benchmark environment replace one with the other (same version):

    pip uninstall -y opencv-python-headless
    pip install opencv-contrib-python-headless==<the same version>

(``pip check`` then reports visionfit's opencv-python-headless requirement as unmet;
everything visionfit uses is present. A later ``pip install -e .`` puts
opencv-python-headless back over the shared files, and the contrib modules are gone
again: reinstall the contrib wheel with ``--no-deps --force-reinstall`` after it.) Small-matrix linear algebra is much faster
with a single BLAS thread on this kind of machine, for every Python peer alike:

    OPENBLAS_NUM_THREADS=1 python scripts/bench_detect.py   # 12 scenes per family, writes scripts/results/bench_detect.md
    python scripts/bench_detect.py --scenes 3 --small 2 --out /tmp/quick.md
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

import visionfit
from visionfit import Ellipse
from visionfit.bench.scenes import FAMILIES, make_scene

MATCH_IOU = 0.8
MIN_AXIS, MAX_AXIS = 4.0, 240.0


def as_uint8(image):
    return image if image.dtype == np.uint8 else np.clip(np.rint(image), 0, 255).astype(np.uint8)


def run_visionfit(image):
    return [d.ellipse for d in visionfit.detect(image)]


def run_visionfit_direct(image):
    return [d.ellipse for d in visionfit.detect(image, fitter="fitzgibbon")]


def run_contours(image):
    """Canny (median-based thresholds) + findContours + fitEllipse, with a residual filter."""
    gray = as_uint8(image)
    med = float(np.median(gray))
    edges = cv2.Canny(cv2.GaussianBlur(gray, (5, 5), 1.0), max(10, 0.66 * med * 0.5), max(30, 1.33 * med * 0.5))
    contours, _ = cv2.findContours(edges, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    found = []
    for c in contours:
        if len(c) < 20:
            continue
        pts = c.reshape(-1, 2).astype(float)
        try:
            e = Ellipse.from_opencv(cv2.fitEllipse(c))
        except Exception:  # noqa: BLE001 - degenerate fits of the peer are simply not detections
            continue
        if not (e.b >= MIN_AXIS and e.a <= MAX_AXIS):
            continue
        if float(np.sqrt(np.mean(e.distance(pts) ** 2))) <= 1.0:
            found.append(e)
    return _dedupe(found)


def _dedupe(ellipses, max_iou=0.9):
    kept = []
    for e in ellipses:
        if all(e.iou(k) <= max_iou for k in kept if math.dist(e.center, k.center) < e.a + k.a):
            kept.append(e)
    return kept


def make_edge_drawing():
    ed = cv2.ximgproc.createEdgeDrawing()
    ed.setParams(cv2.ximgproc_EdgeDrawing_Params())

    def run(image):
        ed.detectEdges(as_uint8(image))
        found = ed.detectEllipses()
        out = []
        for cx, cy, r, a, b, deg in ([] if found is None else found.reshape(-1, 6)):
            axes = (r, r) if r > 0 else (a, b)
            if min(axes) > 0:
                out.append(Ellipse((cx, cy), axes, math.radians(deg)))
        return out

    return run


def run_find_ellipses(image):
    found = cv2.ximgproc.findEllipses(cv2.cvtColor(as_uint8(image), cv2.COLOR_GRAY2BGR))
    out = []
    for x, y, a, b, _score, angle in ([] if found is None else found.reshape(-1, 6)):
        if a > 0 and b > 0:
            out.append(Ellipse((x, y), (a, b), angle))
    return out


def run_hough(image):
    from skimage.feature import canny
    from skimage.transform import hough_ellipse

    gray = as_uint8(image)
    edges = canny(gray, sigma=1.5)
    # min_size and max_size bound the full major axis; accuracy is the minor-axis bin (px)
    result = hough_ellipse(edges, accuracy=3, threshold=6, min_size=12, max_size=2 * 25)
    if len(result) == 0:
        return []
    result = result[(result["b"] >= MIN_AXIS) & (result["a"] >= MIN_AXIS)]
    if len(result) == 0:
        return []
    result.sort(order="accumulator")
    result = result[::-1]
    top = float(result["accumulator"][0])
    out = []
    for row in result[:400]:
        if row["accumulator"] < 0.5 * top:
            break
        yc, xc, a, b, orientation = (float(row[k]) for k in ("yc", "xc", "a", "b", "orientation"))
        if a > 0 and b > 0:
            # skimage gives the orientation of axis a in (row, col) terms; as (x, y): pi/2 - theta.
            out.append(Ellipse((xc, yc), (a, b), math.pi / 2 - orientation))
    return _dedupe(out, 0.5)[:20]


def detectors(with_hough: bool):
    found = {"visionfit": run_visionfit, "visionfit (fitter=fitzgibbon)": run_visionfit_direct,
             "Canny+findContours+fitEllipse": run_contours}
    contrib = getattr(cv2, "ximgproc", None)
    if hasattr(contrib, "createEdgeDrawing"):
        found["EdgeDrawing.detectEllipses"] = make_edge_drawing()
    if hasattr(contrib, "findEllipses"):
        found["ximgproc.findEllipses"] = run_find_ellipses
    if not (hasattr(contrib, "createEdgeDrawing") and hasattr(contrib, "findEllipses")):
        print("note: this cv2 lacks the contrib ellipse detectors (see the docstring)", file=sys.stderr)
    if with_hough:
        found["skimage hough_ellipse"] = run_hough
    return found


def match(found, truth):
    """One-to-one matches at IoU >= 0.8: list of (detection, ground truth)."""
    if not found or not truth:
        return []
    iou = np.zeros((len(found), len(truth)))
    for i, f in enumerate(found):
        for j, t in enumerate(truth):
            if math.dist(f.center, t.center) < f.a + t.a:
                iou[i, j] = f.iou(t)
    ok = iou >= MATCH_IOU
    rows, cols = linear_sum_assignment(-(ok + 1e-3 * iou))
    return [(found[r], truth[c]) for r, c in zip(rows, cols) if ok[r, c]]


class Tally:
    def __init__(self):
        self.tp = self.n_found = self.n_truth = 0
        self.centre, self.axis, self.times = [], [], []

    def add(self, found, truth, seconds):
        pairs = match(found, truth)
        self.tp += len(pairs)
        self.n_found += len(found)
        self.n_truth += len(truth)
        self.times.append(seconds)
        for f, t in pairs:
            self.centre.append(math.dist(f.center, t.center))
            self.axis += [abs(f.a - t.a), abs(f.b - t.b)]

    def merged(self, other):
        out = Tally()
        for name in ("tp", "n_found", "n_truth"):
            setattr(out, name, getattr(self, name) + getattr(other, name))
        for name in ("centre", "axis", "times"):
            setattr(out, name, getattr(self, name) + getattr(other, name))
        return out

    def row(self):
        p = self.tp / self.n_found if self.n_found else 0.0
        r = self.tp / self.n_truth if self.n_truth else 0.0
        f = 2 * p * r / (p + r) if p + r else 0.0
        med = (lambda v: statistics.median(v) if v else float("nan"))
        return p, r, f, med(self.centre), med(self.axis), 1e3 * med(self.times)


def evaluate(dets, scenes):
    tallies = {name: {fam: Tally() for fam in FAMILIES} for name in dets}
    for scene in scenes:
        for name, run in dets.items():
            t0 = time.perf_counter()
            found = run(scene.image)
            tallies[name][scene.family].add(found, scene.ellipses, time.perf_counter() - t0)
    return tallies


def overall(tally_by_family):
    total = Tally()
    for t in tally_by_family.values():
        total = total.merged(t)
    return total


def table(title, tallies, families=True):
    lines = [f"### {title}", "",
             "| detector | precision | recall | F | median centre error (px) | median semi-axis error (px) "
             "| median time / image (ms) |" + ("".join(f" F {f} |" for f in FAMILIES) if families else ""),
             "|---|---|---|---|---|---|---|" + ("---|" * len(FAMILIES) if families else "")]
    for name, by_family in tallies.items():
        p, r, f, ce, ae, ms = overall(by_family).row()
        cells = f"| {name} | {p:.3f} | {r:.3f} | {f:.3f} | {ce:.4f} | {ae:.4f} | {ms:.1f} |"
        if families:
            cells += "".join(f" {by_family[fam].row()[2]:.3f} |" for fam in FAMILIES)
        lines.append(cells)
    return "\n".join(lines) + "\n" + speed_note(tallies)


PEER = "EdgeDrawing.detectEllipses"


def speed_note(tallies) -> str:
    """Each visionfit row's time against EdgeDrawing's, image by image (the same images, timed
    in turn): the ratio of the median times and the median of the per-image ratios, overall
    and per family (ratio of the median times)."""
    if PEER not in tallies:
        return ""
    notes = []
    for name, by_family in tallies.items():
        if name.startswith("visionfit"):
            own, peer = overall(by_family).times, overall(tallies[PEER]).times
            ratios = [a / b for a, b in zip(own, peer) if b > 0]
            families = ", ".join(f"{fam} {_median_ratio(by_family[fam].times, tallies[PEER][fam].times):.2f}x"
                                 for fam in by_family if by_family[fam].times)
            notes.append(f"{name} {_median_ratio(own, peer):.2f}x (per image: {statistics.median(ratios):.2f}x; "
                         f"by family: {families})")
    return f"\nTime against {PEER}: " + "; ".join(notes) + ".\n"


def _median_ratio(own, peer) -> float:
    return statistics.median(own) / statistics.median(peer)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=12, help="scenes per family (480x360)")
    ap.add_argument("--small", type=int, default=2, help="small 160x120 scenes per family for hough_ellipse (0: skip)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_detect.md"))
    args = ap.parse_args(argv)
    dets = detectors(with_hough=False)
    seeds = range(args.scenes)
    full = [make_scene(f, s) for f in FAMILIES for s in seeds]
    clean = [make_scene(f, 1000 + s, clean=True) for f in FAMILIES for s in seeds]
    for run in dets.values():   # warm-up (imports, OpenCV's first-call costs)
        run(full[0].image)
    parts = [f"Scenes: {len(full)} at 480x360 ({args.scenes} per family; blur, noise, texture, clutter), "
             f"{sum(len(s.ellipses) for s in full)} ground-truth ellipses. Match: IoU >= {MATCH_IOU}, one-to-one. "
             f"Python {platform.python_version()}, OpenCV {cv2.__version__}, one process on a shared 2-core machine.\n",
             table("All scenes (with blur, noise and clutter)", evaluate(dets, full)),
             table("Noiseless geometry (no blur, noise, texture or clutter; float images)", evaluate(dets, clean))]
    if args.small:
        small_dets = detectors(with_hough=True)
        small = [make_scene(f, 2000 + s, shape=(120, 160)) for f in FAMILIES for s in range(args.small)]
        small = [s for s in small if s.ellipses]
        parts.append(table(f"Small scenes (160x120, {len(small)} images) with skimage's hough_ellipse",
                           evaluate(small_dets, small), families=False))
    text = "\n".join(parts)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
