"""Robust ellipse fits of region outlines, their scores, and which of them are ellipses.

Region outlines are ragged (thresholded noise, texture, touching neighbours), so
each is fitted robustly: a direct fit (fitzgibbon) of all its points, then
:data:`ROUNDS` times the points farther from the fit than :data:`INLIER_SIGMAS`
robust standard deviations of the distances (1.4826 times their median; never
closer than ``tolerance``) are dropped and the rest refitted. The final fit of the
kept points is the geometric (orthogonal-distance) fit started from the robust
one, unless ``fitter`` names another registry method; the blur correction of
:func:`~visionfit.detect` follows when ``correct_blur``.

An outline is an ellipse when the fit explains it, judged at a tolerance that
grows with the ellipse's size, ``t = max(tolerance, RAGGED * b)``, since outlines
of larger regions are more ragged in pixels:

- ``score``: the share of the ellipse's perimeter with an outline point within
  ``t`` of it (gaps of up to two samples, about two pixels, bridged), at least
  ``min_score``;
- ``coverage``: the share of its 24 sectors a third supported, at least ``min_coverage``;
- the RMS distance of the kept points to the final fit, at most ``max(max_rms, RAGGED * b)``.

A square's best ellipse meets its outline only near eight points (a score of about
0.3 at the largest tolerance), a star's less: neither is reported; a regular
octagon (whose outline is within 4% of its circle) is.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ..fitting.many.dispatch import fit_many
from ..geometry.ellipse_distance import foot_points_local
from .candidates import in_axis_range
from .final_corrections import blur_corrected, spread
from .verification import GAP, SECTORS

#: Parameter-step tolerance of the final geometric fits (relative), as the edges' final fits
#: (:data:`visionfit.detection.pipeline.FINAL_XTOL`).
FINAL_XTOL = 1e-4

#: Robust refits of each outline.
ROUNDS = 3

#: Points farther than this many robust standard deviations from the fit are dropped.
INLIER_SIGMAS = 2.5

#: The tolerance of region scores grows to this fraction of the semi-minor axis.
RAGGED = 0.05

#: How far (pixels) on either side of its outline a region's contrast is read.
CONTRAST_STEP = 2.0


def region_detections(point_sets: list[np.ndarray], smooth: np.ndarray, p: dict) -> list[dict]:
    """The ellipses among the outlines (see the module docstring), each as the fields of a
    :class:`~visionfit.Detection` of source ``"region"``; ``smooth`` is the smoothed gray
    image the outlines came from."""
    sets = [s for s in point_sets if len(s) >= 6]
    robust = _robust_fits(sets, p)
    found = [(e, pts) for e, pts in robust if e is not None and in_axis_range(e, p["min_axis"], p["max_axis"])]
    out = []
    for (start, pts), (final, result, method) in zip(found, _final_fits(found, p)):
        if final is None or not in_axis_range(final, p["min_axis"], p["max_axis"]):
            continue
        tol = max(p["tolerance"], RAGGED * final.b)
        score, coverage = perimeter_support(final, pts, tol)
        if (score < p["min_score"] or coverage < p["min_coverage"]
                or not result.rms_orthogonal <= max(p["max_rms"], RAGGED * final.b)):
            continue
        polarity, contrast = _polarity_and_contrast(final, pts, smooth)
        out.append({"ellipse": final, "score": score, "coverage": coverage, "polarity": polarity,
                    "contrast": contrast, "points": pts, "fit": result, "method": method, "source": "region"})
    return out


def _robust_fits(sets: list[np.ndarray], p: dict) -> list[tuple]:
    """(ellipse or None, kept points) of each set after the robust refits."""
    kept = list(sets)
    ellipses = [None] * len(sets)
    for _ in range(ROUNDS + 1):
        fits = fit_many(kept, "fitzgibbon", normalize=True, residuals=False)
        ellipses = [f.ellipse for f in fits]
        trimmed = [_inliers(e, pts, p["tolerance"]) for e, pts in zip(ellipses, kept)]
        if all(len(t) == len(k) for t, k in zip(trimmed, kept)):
            break
        kept = [t if len(t) >= 6 else k for t, k in zip(trimmed, kept)]
    return list(zip(ellipses, kept))


def _inliers(ellipse, pts: np.ndarray, tolerance: float) -> np.ndarray:
    if ellipse is None:
        return pts
    d = ellipse.distance(pts)
    return pts[d <= max(tolerance, INLIER_SIGMAS * 1.4826 * float(np.median(d)))]


def _final_fits(found: list[tuple], p: dict) -> list[tuple]:
    """(ellipse or None, fit, method) of the final fit of each robust one's kept points."""
    method = "geometric" if p["fitter"] == "auto" else p["fitter"]
    sets = [spread(pts, p["max_fit_points"]) for _, pts in found]
    if not sets:
        return []
    if method == "geometric":
        fits = fit_many(sets, method, normalize=True, init=[e for e, _ in found], xtol=FINAL_XTOL)
    else:
        fits = fit_many(sets, method, normalize=True)
    finals = [f.ellipse for f in fits]
    if p["correct_blur"]:
        good = [k for k, e in enumerate(finals) if e is not None]
        corrected = blur_corrected([finals[k] for k in good], [found[k][1] for k in good], p["sigma"] ** 2)
        for k, e in zip(good, corrected):
            finals[k] = e
    return [(e, f, method) for e, f in zip(finals, fits)]


def perimeter_support(ellipse, pts: np.ndarray, tolerance: float) -> tuple[float, float]:
    """(score, coverage) of an ellipse by outline points: the share of its perimeter (samples
    about a pixel apart, gaps of up to :data:`~visionfit.detection.verification.GAP` samples
    bridged) whose nearest outline points lie within ``tolerance``, and the share of its
    sectors at least a third supported.

    Examples
    --------
    >>> from visionfit.geometry.conics import Ellipse
    >>> e = Ellipse((0, 0), (20, 10), 0.3)
    >>> score, coverage = perimeter_support(e, e.sample(200, 0, math.pi), 1.0)   # half of it
    >>> round(score, 2), coverage
    (0.51, 0.5)
    """
    a, b = ellipse.semi_axes
    m = max(SECTORS, math.ceil(2 * math.pi * a))
    u = ellipse.to_local(pts)
    foot = foot_points_local(u, a, b)
    near = np.hypot(*(u - foot).T) <= tolerance
    t = np.arctan2(foot[near, 1] / b, foot[near, 0] / a)
    supported = np.zeros(m, dtype=bool)
    supported[np.rint(t * (m / (2 * math.pi))).astype(np.intp) % m] = True
    before, after = supported.copy(), supported.copy()
    for shift in range(1, GAP + 1):
        before |= np.roll(supported, shift)
        after |= np.roll(supported, -shift)
    supported |= before & after
    ts = np.arange(m) * (2 * math.pi / m)
    speed = np.hypot(a * np.sin(ts), b * np.cos(ts))
    score = float(np.sum(speed * supported) / np.sum(speed))
    sector = np.arange(m) * SECTORS // m
    hits = np.bincount(sector, weights=supported, minlength=SECTORS)
    sizes = np.bincount(sector, minlength=SECTORS)
    return score, float(np.count_nonzero(hits >= np.maximum(1, sizes // 3)) / SECTORS)


def _polarity_and_contrast(ellipse, pts: np.ndarray, smooth: np.ndarray) -> tuple[int, float]:
    """+1 when the region is darker than its outside, else -1; and the median step of the
    smoothed gray level across the outline (:data:`CONTRAST_STEP` pixels out minus as many
    in, 0..255 scale) as a fraction of the image's range."""
    a, b = ellipse.semi_axes
    foot = foot_points_local(ellipse.to_local(pts), a, b)
    normal = foot / np.array([a * a, b * b])
    normal /= np.hypot(normal[:, 0], normal[:, 1])[:, None]
    c, s = math.cos(ellipse.angle), math.sin(ellipse.angle)
    nx, ny = normal[:, 0] * c - normal[:, 1] * s, normal[:, 0] * s + normal[:, 1] * c
    steps = []
    for sign in (1.0, -1.0):
        sx = (pts[:, 0] + sign * CONTRAST_STEP * nx).astype(np.float32)[None]
        sy = (pts[:, 1] + sign * CONTRAST_STEP * ny).astype(np.float32)[None]
        steps.append(cv2.remap(smooth, sx, sy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)[0])
    step = float(np.median(steps[0].astype(np.float64) - steps[1]))
    return (1 if step >= 0 else -1), abs(step) / 255.0
