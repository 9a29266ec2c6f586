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

from .._arrays import positions_in_segments, segment_starts
from ..fitting.many.dispatch import fit_many
from ..fitting.result import LazyFitResult
from ..fitting.uncertainty import fit_covariance
from ..geometry.conics import Ellipse
from .final_corrections import blur_corrected
from .region_stack import (
    Stack,
    covariances,
    direct_fits,
    group_medians,
    local_points,
    orthogonal_fits,
    signed_distances,
)
from .verification import GAP, SECTORS, sector_coverage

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

    All outlines are fitted and judged together (:mod:`.region_stack`). Outlines whose
    first direct fit is far from an ellipse (under half ``min_score``) are not refitted;
    the final fits run only on outlines whose robust fit passes the rule.
    """
    tol = p["tolerance"]
    outlines = Stack([s for s in point_sets if len(s) >= 6])
    first, ok = direct_fits(outlines, np.ones(len(outlines.points), bool))
    first[~ok] = 1.0
    ok &= _in_range(first, p)
    ok[ok] = shape_support_many(first[ok], outlines.subset(ok), tol)[0] >= 0.5 * p["min_score"]
    outlines, first = outlines.subset(ok), first[ok]
    robust, keep, ok = _robust_fits(first, outlines, tol)
    ok &= _in_range(robust, p)
    ok[ok] = _passes(robust[ok], shape_support_many(robust[ok], outlines.subset(ok), tol), p)
    keep = keep[ok[outlines.group]]
    outlines, robust = outlines.subset(ok), robust[ok]
    kept = outlines.masked(keep)
    final, fits, method = _final_fits(robust, kept, p)
    ok = _in_range(final, p)
    score, coverage, rms = shape_support_many(final[ok], outlines.subset(ok), tol)
    passed = np.flatnonzero(ok)[_passes(final[ok], (score, coverage, rms), p)]
    polarity, contrast = _polarities_and_contrasts(final, kept, smooth)
    kept_sets = kept.sets()
    at = {k: j for j, k in enumerate(np.flatnonzero(ok))}
    return [{"ellipse": Ellipse(final[k, :2], final[k, 2:4], final[k, 4]), "score": float(score[at[k]]),
             "coverage": float(coverage[at[k]]), "polarity": int(polarity[k]), "contrast": float(contrast[k]),
             "points": kept_sets[k], "fit": fits[k], "method": method, "source": "region"} for k in passed]


def _in_range(ellipses: np.ndarray, p: dict) -> np.ndarray:
    """Whether each ellipse's semi-axes are within ``min_axis`` and ``max_axis`` (the plain
    range: no slender exception as in :func:`~visionfit.detection.candidates.in_axis_range`);
    False for junk rows."""
    with np.errstate(invalid="ignore"):
        return (ellipses[:, 3] >= p["min_axis"]) & (ellipses[:, 2] <= p["max_axis"])


def _passes(ellipses: np.ndarray, support: tuple, p: dict) -> np.ndarray:
    """The rule of the module docstring, for each ellipse."""
    score, coverage, rms = support
    return (score >= p["min_score"]) & (coverage >= p["min_coverage"]) & \
        (rms <= np.maximum(p["max_rms"], RAGGED * ellipses[:, 3]))


def _robust_fits(ellipses: np.ndarray, outlines: Stack, tolerance: float) -> tuple:
    """(ellipses, kept (M,) per point, ok (K,)) after the robust refits of the module
    docstring: each round drops the kept points farther than INLIER_SIGMAS robust standard
    deviations (at least ``tolerance``) and refits the rest, unless under six would be left."""
    keep = np.ones(len(outlines.points), bool)
    ok = np.ones(outlines.k, bool)
    for _ in range(ROUNDS):
        distance = np.abs(signed_distances(ellipses, outlines)[0])
        limit = np.maximum(tolerance, INLIER_SIGMAS * 1.4826 * group_medians(outlines, distance, keep))
        trimmed = keep & (distance <= limit[outlines.group])
        enough = np.bincount(outlines.group[trimmed], minlength=outlines.k) >= 6
        trimmed |= keep & ~enough[outlines.group]
        if np.array_equal(trimmed, keep):
            break
        keep = trimmed
        ellipses, fitted = direct_fits(outlines, keep)
        ok &= fitted
        ellipses[~ok] = 1.0           # a harmless circle in place of no ellipse; ok says so
    return ellipses, keep, ok


def _final_fits(robust: np.ndarray, kept: Stack, p: dict) -> tuple[np.ndarray, list, str]:
    """(ellipses (K, 5), fits, method) of the final fits of the kept points (at most
    ``max_fit_points`` of each, evenly spread), after the blur correction when ``correct_blur``;
    rows of failed fits are NaN."""
    method = "geometric" if p["fitter"] == "auto" else p["fitter"]
    if kept.k == 0:
        return np.zeros((0, 5)), [], method
    points = kept.spread(p["max_fit_points"])
    if method == "geometric":
        final, steps, converged, at_fit = orthogonal_fits(robust, points, FINAL_XTOL)
        fits = _geometric_results(final, steps, converged, points, *at_fit)
    else:
        fits = list(fit_many(points.sets(), method, normalize=True))
        final = np.array([[*f.ellipse.center, *f.ellipse.semi_axes, f.ellipse.angle] if f.ellipse is not None
                          else [np.nan] * 5 for f in fits])
    if p["correct_blur"]:
        good = np.flatnonzero(np.all(np.isfinite(final), axis=1))
        sets = kept.sets()
        corrected = blur_corrected([Ellipse(final[k, :2], final[k, 2:4], final[k, 4]) for k in good],
                                   [sets[k] for k in good], p["sigma"] ** 2)
        for k, e in zip(good, corrected):
            final[k] = [*e.center, *e.semi_axes, e.angle]
    return final, fits, method


def _geometric_results(ellipses: np.ndarray, steps: np.ndarray, converged: np.ndarray, points: Stack,
                       distance: np.ndarray, foot: np.ndarray, jac: np.ndarray) -> list:
    """The :class:`~visionfit.FitResult` of each orthogonal-distance fit (its points'
    ``distance``, ``foot`` points and the distances' derivatives ``jac`` at the fit): its
    residual, status, steps, and the first-order covariance at the fit."""
    rss = points.sums(distance * distance)
    cov, decided = covariances(jac, rss, points)
    t = np.arctan2(foot[:, 1] / ellipses[points.group, 3], foot[:, 0] / ellipses[points.group, 2])
    out = []
    for k, (pts, tk) in enumerate(zip(points.sets(), np.split(t, points.starts[1:]))):
        e = Ellipse(ellipses[k, :2], ellipses[k, 2:4], ellipses[k, 4])
        if decided[k]:
            covariance, sigma = cov[k], math.sqrt(rss[k] / (len(pts) - 5))
        else:
            covariance, sigma, _ = fit_covariance(e, pts, (tk, float(rss[k])))
        status, message = (("converged", f"step below xtol={FINAL_XTOL:g}") if converged[k] else
                           ("stalled", "no step lowers the cost further"))
        r = LazyFitResult(method="geometric", conic=e.to_conic(), kind="ellipse", ellipse=e, rms_algebraic=None,
                          rms_orthogonal=math.sqrt(rss[k] / len(pts)), n_points=len(pts), normalized=True,
                          converged=bool(converged[k]), status=status, message=message, iterations=int(steps[k]),
                          covariance=covariance, sigma=sigma,
                          details={"init": "fitzgibbon", "solver": "gn", "cost": float(rss[k])})
        r._points = pts
        out.append(r)
    return out


def shape_support(ellipse, pts: np.ndarray, tolerance: float) -> tuple[float, float, float]:
    """(score, coverage, shape RMS) of an ellipse by an outline's points, in outline order.

    The points' signed distances to the ellipse are averaged along the outline over
    :func:`window` points (the outline's shape, without its raggedness); a point
    supports the ellipse where that average is within ``max(tolerance, RAGGED * b)``.
    The score is the supported share of the perimeter (samples about a pixel apart,
    the nearest to each supporting point's foot marked, gaps of up to
    :data:`~visionfit.detection.verification.GAP` samples bridged), the coverage the
    share of its sectors at least a third supported, and the shape RMS that of the
    averaged distances. :func:`shape_support_many` does this for many outlines at once.

    Examples
    --------
    >>> e = Ellipse((0, 0), (20, 10), 0.3)
    >>> score, coverage, rms = shape_support(e, e.sample(200, 0, math.pi), 1.0)   # half of it
    >>> round(score, 2), coverage, rms < 1e-9
    (0.51, 0.5, True)
    """
    row = np.array([[*ellipse.center, *ellipse.semi_axes, ellipse.angle]])
    score, coverage, rms = shape_support_many(row, Stack([np.asarray(pts, dtype=float)]), tolerance)
    return float(score[0]), float(coverage[0]), float(rms[0])


def shape_support_many(ellipses: np.ndarray, outlines: Stack, tolerance: float) -> tuple:
    """(score, coverage, shape RMS), arrays (K,), of each ellipse (K, 5) by its outline
    (:func:`shape_support`)."""
    if outlines.k == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    distance, foot = signed_distances(ellipses, outlines)
    shape = _circular_means(distance, outlines)
    a, b = ellipses[:, 2], ellipses[:, 3]
    near = np.abs(shape) <= np.maximum(tolerance, RAGGED * b)[outlines.group]
    g = outlines.group[near]
    t = np.arctan2(foot[near, 1] / b[g], foot[near, 0] / a[g])
    score, coverage = _perimeter_shares(t, g, a, b)
    return score, coverage, np.sqrt(outlines.sums(shape * shape) / outlines.sizes)


def window(n: int) -> int:
    """Points averaged along an outline of ``n`` points: :data:`SMOOTHING` of them, or for
    short outlines the odd number just above a tenth of them.

    Examples
    --------
    >>> window(300), window(40), window(15)
    (15, 5, 1)
    """
    return int(_windows(np.asarray(n)))


def _windows(n: np.ndarray) -> np.ndarray:
    """:func:`window` of each outline size."""
    return np.maximum(1, np.minimum(SMOOTHING, n // 10) // 2 * 2 + 1)


def _circular_means(values: np.ndarray, outlines: Stack) -> np.ndarray:
    """Each value averaged with its neighbours along its closed outline, :func:`window` of them."""
    n = outlines.sizes[outlines.group]
    half = _windows(n) // 2
    c = np.concatenate([[0.0], np.cumsum(values)])
    start = outlines.starts[outlines.group]
    total = c[start + n] - c[start]

    def prefix(x):        # sum of the outline's first x values, for -n < x < 2n
        wrapped = np.where(x < 0, x + n, np.where(x > n, x - n, x))
        return c[start + wrapped] - c[start] + np.where(x < 0, -total, np.where(x > n, total, 0.0))

    i = outlines.local_index()
    return (prefix(i + half + 1) - prefix(i - half)) / (2 * half + 1)


def _perimeter_shares(t: np.ndarray, g: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(score, coverage) of each ellipse from the parameters ``t`` of its supporting feet
    (``g`` their ellipse), on perimeter samples about a pixel apart (see :func:`shape_support`)."""
    k = len(a)
    m = np.maximum(SECTORS, np.ceil(2 * math.pi * a)).astype(np.intp)
    base = segment_starts(m)
    sample = np.repeat(np.arange(k), m)
    local = positions_in_segments(m)
    supported = np.zeros(len(sample), dtype=bool)
    supported[base[g] + np.rint(t * (m[g] / (2 * math.pi))).astype(np.intp) % m[g]] = True
    before, after = supported.copy(), supported.copy()
    for shift in range(1, GAP + 1):
        before |= supported[base[sample] + (local - shift) % m[sample]]
        after |= supported[base[sample] + (local + shift) % m[sample]]
    supported |= before & after
    ts = local * (2 * math.pi / m[sample])
    speed = np.hypot(a[sample] * np.sin(ts), b[sample] * np.cos(ts))
    score = np.bincount(sample, speed * supported, minlength=k) / np.bincount(sample, speed, minlength=k)
    return score, sector_coverage(sample * SECTORS + local * SECTORS // m[sample], supported, k)


def _polarities_and_contrasts(ellipses: np.ndarray, kept: Stack, smooth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per ellipse: +1 when the region is darker than its outside, else -1; and the median
    step of the smoothed gray level across the outline (:data:`CONTRAST_STEP` pixels out
    minus as many in, 0..255 scale) as a fraction of the image's range."""
    if kept.k == 0:
        return np.zeros(0, int), np.zeros(0)
    e = np.where(np.isfinite(ellipses), ellipses, 1.0)
    u, c, s = local_points(e, kept)
    a, b = e[kept.group, 2], e[kept.group, 3]
    nx, ny = u[:, 0] / (a * a), u[:, 1] / (b * b)       # the normal of the level curve through the point
    norm = np.maximum(np.hypot(nx, ny), 1e-300)
    nx, ny = (nx * c - ny * s) / norm, (nx * s + ny * c) / norm
    x, y = kept.points[:, 0], kept.points[:, 1]
    step = _sample(smooth, x + CONTRAST_STEP * nx, y + CONTRAST_STEP * ny) - \
        _sample(smooth, x - CONTRAST_STEP * nx, y - CONTRAST_STEP * ny)
    median = group_medians(kept, step, np.ones(len(step), bool))
    return np.where(median >= 0, 1, -1), np.abs(median) / 255.0


def _sample(image: np.ndarray, x: np.ndarray, y: np.ndarray, row: int = 1024) -> np.ndarray:
    """The image, bilinearly interpolated at (x, y) (edge pixels repeated beyond the border)."""
    n = len(x)
    pad = -n % row
    xs = np.concatenate([x, np.zeros(pad)]).astype(np.float32).reshape(-1, row)
    ys = np.concatenate([y, np.zeros(pad)]).astype(np.float32).reshape(-1, row)
    return cv2.remap(image, xs, ys, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).ravel()[:n].astype(np.float64)
