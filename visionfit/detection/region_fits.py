"""Robust ellipse fits of region outlines, their scores, and which of them are ellipses.

Region outlines are ragged (thresholded noise, texture, touching neighbours), so
each is fitted robustly: a direct fit (fitzgibbon) of all its points, then
:data:`ROUNDS` times the points farther from the fit than :data:`INLIER_SIGMAS`
robust standard deviations of the distances (1.4826 times their median; never
closer than ``tolerance``) are dropped and the rest refitted. The final fit of the
kept points is the geometric (orthogonal-distance) fit started from the robust
one, unless ``fitter`` names another registry method; the blur correction of
:func:`~visionfit.detect` follows when ``correct_blur``.

An outline is an ellipse when the fit explains its shape. Its points' signed
distances to the ellipse are averaged along it over :data:`SMOOTHING` points (the
outline's shape without its raggedness), and judged at a tolerance that grows with
the ellipse, ``t = max(tolerance, RAGGED * b)`` (:func:`shape_support`):

- ``score``: the share of the ellipse's perimeter where the averaged distance is
  within ``t`` (gaps of up to two samples, about two pixels, bridged), at least ``min_score``;
- ``coverage``: the share of its 24 sectors a third supported, at least ``min_coverage``;
- the RMS of the averaged distances at most ``max(max_rms, RAGGED * b)``.

A square's best ellipse meets its outline only near eight points, a star's less:
neither is reported.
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

#: Outline points averaged (at most) for an outline's shape (:func:`window`).
SMOOTHING = 15

#: How far (pixels) on either side of its outline a region's contrast is read.
CONTRAST_STEP = 2.0


def region_detections(point_sets: list[np.ndarray], smooth: np.ndarray, p: dict) -> list[dict]:
    """The ellipses among the outlines (see the module docstring), each as the fields of a
    :class:`~visionfit.Detection` of source ``"region"``; ``smooth`` is the smoothed gray
    image the outlines came from.

    Outlines whose first direct fit is far from an ellipse (under half ``min_score``)
    are not refitted; the final fits run only on outlines whose robust fit passes the rule.
    """
    sets = [s for s in point_sets if len(s) >= 6]
    first = [f.ellipse for f in fit_many(sets, "fitzgibbon", normalize=True, residuals=False)]
    hopeful = [(e, pts) for e, pts in zip(first, sets)
               if _in_range(e, p) and shape_support(e, pts, p["tolerance"])[0] >= 0.5 * p["min_score"]]
    robust = [(e, kept, pts) for e, kept, pts in _robust_fits(hopeful, p) if _in_range(e, p)
              and _passes(e, shape_support(e, pts, p["tolerance"]), p)]
    out = []
    for (_, kept, pts), (final, result, method) in zip(robust, _final_fits(robust, p)):
        if not _in_range(final, p):
            continue
        support = shape_support(final, pts, p["tolerance"])
        if not _passes(final, support, p):
            continue
        score, coverage, _ = support
        polarity, contrast = _polarity_and_contrast(final, kept, smooth)
        out.append({"ellipse": final, "score": score, "coverage": coverage, "polarity": polarity,
                    "contrast": contrast, "points": kept, "fit": result, "method": method, "source": "region"})
    return out


def _in_range(ellipse, p: dict) -> bool:
    return ellipse is not None and in_axis_range(ellipse, p["min_axis"], p["max_axis"])


def _passes(ellipse, support: tuple, p: dict) -> bool:
    """The rule of the module docstring."""
    score, coverage, rms = support
    return score >= p["min_score"] and coverage >= p["min_coverage"] and rms <= max(p["max_rms"], RAGGED * ellipse.b)


def _robust_fits(found: list[tuple], p: dict) -> list[tuple]:
    """(ellipse, kept points, all points) of each (ellipse, points) after the robust refits."""
    outlines = [pts for _, pts in found]
    kept = list(outlines)
    ellipses = [e for e, _ in found]
    for _ in range(ROUNDS):
        trimmed = [_inliers(e, pts, p["tolerance"]) for e, pts in zip(ellipses, kept)]
        if all(len(t) == len(k) for t, k in zip(trimmed, kept)):
            break
        kept = [t if len(t) >= 6 else k for t, k in zip(trimmed, kept)]
        ellipses = [f.ellipse for f in fit_many(kept, "fitzgibbon", normalize=True, residuals=False)]
    return list(zip(ellipses, kept, outlines))


def _inliers(ellipse, pts: np.ndarray, tolerance: float) -> np.ndarray:
    if ellipse is None:
        return pts
    d = ellipse.distance(pts)
    return pts[d <= max(tolerance, INLIER_SIGMAS * 1.4826 * float(np.median(d)))]


def _final_fits(found: list[tuple], p: dict) -> list[tuple]:
    """(ellipse or None, fit, method) of the final fit of each robust one's kept points."""
    method = "geometric" if p["fitter"] == "auto" else p["fitter"]
    sets = [spread(kept, p["max_fit_points"]) for _, kept, _ in found]
    if not sets:
        return []
    if method == "geometric":
        fits = fit_many(sets, method, normalize=True, init=[e for e, _, _ in found], xtol=FINAL_XTOL)
    else:
        fits = fit_many(sets, method, normalize=True)
    finals = [f.ellipse for f in fits]
    if p["correct_blur"]:
        good = [k for k, e in enumerate(finals) if e is not None]
        corrected = blur_corrected([finals[k] for k in good], [found[k][1] for k in good], p["sigma"] ** 2)
        for k, e in zip(good, corrected):
            finals[k] = e
    return [(e, f, method) for e, f in zip(finals, fits)]


def shape_support(ellipse, pts: np.ndarray, tolerance: float) -> tuple[float, float, float]:
    """(score, coverage, shape RMS) of an ellipse by an outline's points, in outline order.

    The points' signed distances to the ellipse are averaged along the outline over
    :func:`window` points (the outline's shape, without its raggedness); a point
    supports the ellipse where that average is within ``max(tolerance, RAGGED * b)``.
    The score is the supported share of the perimeter (samples about a pixel apart,
    the nearest to each supporting point's foot marked, gaps of up to
    :data:`~visionfit.detection.verification.GAP` samples bridged), the coverage the
    share of its sectors at least a third supported, and the shape RMS that of the
    averaged distances.

    Examples
    --------
    >>> from visionfit.geometry.conics import Ellipse
    >>> e = Ellipse((0, 0), (20, 10), 0.3)
    >>> score, coverage, rms = shape_support(e, e.sample(200, 0, math.pi), 1.0)   # half of it
    >>> round(score, 2), coverage, rms < 1e-9
    (0.51, 0.5, True)
    """
    a, b = ellipse.semi_axes
    u = ellipse.to_local(pts)
    foot = foot_points_local(u, a, b)
    outside = np.where((u[:, 0] / a) ** 2 + (u[:, 1] / b) ** 2 > 1, 1.0, -1.0)
    shape = _circular_mean(outside * np.hypot(*(u - foot).T), window(len(pts)))
    near = np.abs(shape) <= max(tolerance, RAGGED * b)
    t = np.arctan2(foot[near, 1] / b, foot[near, 0] / a)
    score, coverage = _perimeter_share(t, a, b)
    return score, coverage, float(np.sqrt(np.mean(shape * shape)))


def window(n: int) -> int:
    """Points averaged along an outline of ``n`` points: :data:`SMOOTHING` of them, or for
    short outlines the odd number just above a tenth of them.

    Examples
    --------
    >>> window(300), window(40), window(15)
    (15, 5, 1)
    """
    return max(1, min(SMOOTHING, n // 10) // 2 * 2 + 1)


def _circular_mean(values: np.ndarray, width: int) -> np.ndarray:
    if width <= 1:
        return values
    half = width // 2
    padded = np.concatenate([values[-half:], values, values[:half]])
    c = np.concatenate([[0.0], np.cumsum(padded)])
    return (c[width:] - c[:-width]) / width


def _perimeter_share(t: np.ndarray, a: float, b: float) -> tuple[float, float]:
    """(score, coverage) of the perimeter samples nearest to parameters ``t`` (see :func:`shape_support`)."""
    m = max(SECTORS, math.ceil(2 * math.pi * a))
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
