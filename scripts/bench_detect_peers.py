"""The detectors scripts/bench_detect.py compares, each a function image -> list of Ellipse.

visionfit gets the image as it is (gray or RGB); the peers get what they take:
an 8-bit gray image (BT.601 luma of an RGB one), or for findEllipses 8-bit BGR.
"""

from __future__ import annotations

import math
import sys

import cv2
import numpy as np

import visionfit
from visionfit import Ellipse

#: The contours baseline keeps fits with a semi-minor axis of at least this (px): smaller ones are
#: mostly noise contours, and the thin scenes have b >= 3.
MIN_AXIS = 2.5
PEER = "EdgeDrawing.detectEllipses"


def as_uint8(image):
    return image if image.dtype == np.uint8 else np.clip(np.rint(image), 0, 255).astype(np.uint8)


def gray_uint8(image):
    image = as_uint8(image)
    return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image


def run_visionfit(image):
    return [d.ellipse for d in visionfit.detect(image)]


def run_visionfit_direct(image):
    return [d.ellipse for d in visionfit.detect(image, fitter="fitzgibbon")]


def run_visionfit_gray(image):
    return [d.ellipse for d in visionfit.detect(image, color=False)]


def run_contours(image):
    """Canny (median-based thresholds) + findContours + fitEllipse, with a residual filter."""
    gray = gray_uint8(image)
    med = float(np.median(gray))
    edges = cv2.Canny(cv2.GaussianBlur(gray, (5, 5), 1.0), max(10, 0.66 * med * 0.5), max(30, 1.33 * med * 0.5))
    contours, _ = cv2.findContours(edges, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    found = []
    for c in contours:
        if len(c) < 20:
            continue
        pts = c.reshape(-1, 2).astype(float)
        e = _fit_contour(c)
        if e is None or not (e.b >= MIN_AXIS and e.a <= max(gray.shape)):
            continue
        if float(np.sqrt(np.mean(e.distance(pts) ** 2))) <= 1.0:
            found.append(e)
    return dedupe(found)


def _fit_contour(contour):
    try:
        return Ellipse.from_opencv(cv2.fitEllipse(contour))
    except (cv2.error, ValueError, visionfit.VisionfitError):   # a degenerate fit is no detection
        return None


def dedupe(ellipses, max_iou=0.9):
    kept = []
    for e in ellipses:
        if all(e.iou(k) <= max_iou for k in kept if math.dist(e.center, k.center) < e.a + k.a):
            kept.append(e)
    return kept


def make_edge_drawing():
    ed = cv2.ximgproc.createEdgeDrawing()
    ed.setParams(cv2.ximgproc_EdgeDrawing_Params())

    def run(image):
        ed.detectEdges(gray_uint8(image))
        found = ed.detectEllipses()
        out = []
        for cx, cy, r, a, b, deg in ([] if found is None else found.reshape(-1, 6)):
            axes = (r, r) if r > 0 else (a, b)
            if min(axes) > 0:
                out.append(Ellipse((cx, cy), axes, math.radians(deg)))
        return out

    return run


def run_find_ellipses(image):
    image = as_uint8(image)
    bgr = cv2.cvtColor(image, cv2.COLOR_RGB2BGR) if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    found = cv2.ximgproc.findEllipses(bgr)
    out = []
    for x, y, a, b, _score, angle in ([] if found is None else found.reshape(-1, 6)):
        if a > 0 and b > 0:
            out.append(Ellipse((x, y), (a, b), angle))
    return out


#: findEllipses takes about 30 s on a 4000 x 3000 scene: it is not run on images larger than this.
run_find_ellipses.max_pixels = 4_000_000


def run_hough(image):
    from skimage.feature import canny
    from skimage.transform import hough_ellipse

    edges = canny(gray_uint8(image), sigma=1.5)
    # min_size and max_size bound the full major axis; accuracy is the minor-axis bin (px)
    result = hough_ellipse(edges, accuracy=3, threshold=6, min_size=12, max_size=2 * 25)
    if len(result) == 0:
        return []
    result = result[(result["b"] >= 4) & (result["a"] >= 4)]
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
    return dedupe(out, 0.5)[:20]


def detectors(with_hough: bool = False, with_fitzgibbon: bool = False, only=None, with_gray: bool = False):
    """The detectors available here, by name (``only``: names or parts of names to keep)."""
    found = {"visionfit": run_visionfit}
    if with_fitzgibbon:
        found["visionfit (fitter=fitzgibbon)"] = run_visionfit_direct
    if with_gray:
        found["visionfit (color=False)"] = run_visionfit_gray
    found["Canny+findContours+fitEllipse"] = run_contours
    contrib = getattr(cv2, "ximgproc", None)
    if hasattr(contrib, "createEdgeDrawing"):
        found[PEER] = make_edge_drawing()
    if hasattr(contrib, "findEllipses"):
        found["ximgproc.findEllipses"] = run_find_ellipses
    if not (hasattr(contrib, "createEdgeDrawing") and hasattr(contrib, "findEllipses")):
        print("note: this cv2 lacks the contrib ellipse detectors (see the docstring)", file=sys.stderr)
    if with_hough:
        found["skimage hough_ellipse"] = run_hough
    if only:
        found = {name: run for name, run in found.items() if any(o.lower() in name.lower() for o in only)}
    return found
