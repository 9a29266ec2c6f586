"""Robust ellipse fits of region outlines, their scores, and which of them are ellipses.

Region outlines are ragged (thresholded noise, texture, touching neighbours), so
each is fitted robustly: a direct fit (fitzgibbon) of all its points, then
:data:`ROUNDS` times the points farther from the fit than :data:`INLIER_SIGMAS`
robust standard deviations of the distances (1.4826 times their median; never
closer than ``tolerance``) are dropped and the rest refitted. The final fit of the
kept points is the geometric (orthogonal-distance) fit started from the robust
one, unless ``fitter`` names another registry method; the blur correction of
:func:`~visionfit.detect` follows when ``correct_blur``.

An outline is an ellipse when the fit explains its shape, judged at the outline's own
scale. Its points' signed distances to the ellipse are averaged along it over a tenth
of its points (:data:`SMOOTHING`, :func:`window`): the outline's shape without its
raggedness, whatever its size. Raggedness is what varies along the outline faster
than a tenth of it; a shape that is not an ellipse differs from its best ellipse
slowly: a square by a wave of a quarter of its perimeter (order 4), which a moving
average over a tenth keeps at 0.76 of its height (sin(0.4 pi) / (0.4 pi)), a
five-pointed star by one of a fifth (kept at 0.64), an egg, a rounded rectangle, a
bump or a notch by a deviation as wide as themselves. The averaged distances are
judged at a tolerance that grows with the ellipse, ``t = max(tolerance, RAGGED * b)``
(:func:`shape_support`):

- ``score``: the share of the ellipse's perimeter where the averaged distance is
  within ``t`` (gaps of up to two samples, about two pixels, bridged), at least ``min_score``;
- ``coverage``: the share of its 24 sectors a third supported, at least ``min_coverage``;
- the RMS of the averaged distances at most ``max(max_rms, RAGGED * b)``.

A square's best ellipse meets its outline only near eight points, a star's less:
neither is reported, ragged or not. Both the window and the tolerance scale with the
outline, so the rule is the same for a blob of 12 px and one of 120 px: an outline
blotchy at a scale of 10-40 px (the top blob of OpenCV's fitEllipse sample picture,
``ellipses.jpg``), which an average over a fixed 15 points (about 9 px there) left
as ragged as it was, is judged at its own scale. Why a tenth, measured on the lumpy
blobs of ``scripts/bench_regions.py`` (bumps of 0.06 b RMS, 8 scenes): averaged over a
twentieth of their outlines 16 of the 48 blobs are too ragged; over three twentieths 5
of the 8 rounded rectangles pass; a tenth finds all 48 and rejects all 32 squares, stars,
rounded rectangles and eggs, as lumpy as the blobs.

A region cut by the image's border is judged on what the frame lets be seen: the
score is the supported share of the part of the ellipse's perimeter inside the image
(at least :data:`FRAME_MARGIN` from its border, where outlines are cut off), while the
coverage is still the share of all 24 sectors, so ``min_coverage`` asks that about
half of the ellipse be seen and supported. An outline cut by the border is open: its
distances are averaged within its ends, not around them.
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
from .final_corrections import blur_steps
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

#: The share of an outline's points averaged for its shape (:func:`window`).
SMOOTHING = 0.1

#: An outline whose ends are farther apart than this (pixels) is open: a piece cut by the image's border.
CLOSED_GAP = 3.0

#: The part of an ellipse within this distance (pixels) of the image's border, whose outline pixels
#: are cut off (:func:`~.regions.region_outlines`), counts neither for nor against its score.
FRAME_MARGIN = 1.0

#: How far (pixels) on either side of its outline a region's contrast is read.
CONTRAST_STEP = 2.0


def region_detections(point_sets: list[np.ndarray], smooth: np.ndarray, p: dict) -> list[dict]:
    """The ellipses among the outlines (see the module docstring), each as the fields of a
    :class:`~visionfit.Detection` of source ``"region"``; ``smooth`` is the smoothed gray
    image the outlines came from.

    All outlines are fitted and judged together (:mod:`.region_stack`). Outlines whose
    first direct fit is far from an ellipse (under half ``min_score``) are not refitted;
    the final fits run only on outlines whose robust fit passes the rule. The points' exact
    distances to a fit are computed once: those to the first fits serve its shape test and
    the first robust round, those of the last robust round the robust fits' shape test.
    """
    tol = p["tolerance"]
    outlines = Stack([s for s in point_sets if len(s) >= 6])
    first, ok = direct_fits(outlines, np.ones(len(outlines.points), bool))
    first[~ok] = 1.0
    ok &= _in_range(first, p)
    outlines, first = outlines.subset(ok), first[ok]
    at_first = signed_distances(first, outlines)
    frame = smooth.shape
    ok = _support(first, outlines, tol, *at_first, frame=frame)[0] >= 0.5 * p["min_score"]
    outlines, first, at_first = outlines.subset(ok), first[ok], _of_sets(at_first, outlines, ok)
    robust, keep, ok, at_robust = _robust_fits(first, outlines, tol, at_first)
    ok &= _in_range(robust, p)
    ok[ok] = _passes(robust[ok], _support(robust[ok], outlines.subset(ok), tol, *_of_sets(at_robust, outlines, ok),
                                          frame=frame), p)
    keep = keep[ok[outlines.group]]
    outlines, robust = outlines.subset(ok), robust[ok]
    kept = outlines.masked(keep)
    final, make_fits, method = _final_fits(robust, kept, p)
    ok = _in_range(final, p)
    score, coverage, rms = shape_support_many(final[ok], outlines.subset(ok), tol, frame)
    passed = np.flatnonzero(ok)[_passes(final[ok], (score, coverage, rms), p)]
    polarity, contrast = _polarities_and_contrasts(final[passed], kept.subset(_chosen(passed, kept.k)), smooth)
    fits = make_fits(passed)
    kept_sets = kept.sets()
    at = {k: j for j, k in enumerate(np.flatnonzero(ok))}
    return [{"ellipse": Ellipse(final[k, :2], final[k, 2:4], final[k, 4]), "score": float(score[at[k]]),
             "coverage": float(coverage[at[k]]), "polarity": int(polarity[i]), "contrast": float(contrast[i]),
             "points": kept_sets[k], "fit": fits[i], "method": method, "source": "region"}
            for i, k in enumerate(passed.tolist())]


def _chosen(indices: np.ndarray, k: int) -> np.ndarray:
    """A (k,) mask, True at ``indices``."""
    mask = np.zeros(k, bool)
    mask[indices] = True
    return mask


def _of_sets(per_point: tuple, stack: Stack, keep: np.ndarray) -> tuple:
    """Per-point arrays of ``stack``'s points, for its sets with ``keep`` True only."""
    rows = keep[stack.group]
    return tuple(v[rows] for v in per_point)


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


def _robust_fits(ellipses: np.ndarray, outlines: Stack, tolerance: float, at_fit: tuple) -> tuple:
    """(ellipses, kept (M,) per point, ok (K,), at_fit) after the robust refits of the module
    docstring: each round drops the kept points farther than INLIER_SIGMAS robust standard
    deviations (at least ``tolerance``) and refits the rest, unless under six would be left.
    ``at_fit`` is the (signed distances, foot points) of every point at ``ellipses``, and is
    returned for the returned ellipses.

    An outline whose round drops nothing is done: its fit and distances would not change
    again, so later rounds work on the others only."""
    distance, foot = (v.copy() for v in at_fit)
    keep = np.ones(len(outlines.points), bool)
    ok = np.ones(outlines.k, bool)
    ellipses = ellipses.copy()
    active, stale = np.ones(outlines.k, bool), np.zeros(outlines.k, bool)
    for _ in range(ROUNDS):
        if stale.any():
            _update_distances(distance, foot, ellipses, outlines, stale)
        rows = active[outlines.group]
        sub, kept = outlines.subset(active), keep[rows]
        d = np.abs(distance[rows])
        limit = np.maximum(tolerance, INLIER_SIGMAS * 1.4826 * group_medians(sub, d, kept))
        trimmed = kept & (d <= limit[sub.group])
        enough = np.bincount(sub.group[trimmed], minlength=sub.k) >= 6
        trimmed |= kept & ~enough[sub.group]
        changed = np.zeros(outlines.k, bool)
        changed[np.flatnonzero(active)[np.bincount(sub.group[trimmed != kept], minlength=sub.k) > 0]] = True
        if not changed.any():
            break
        keep[rows] = trimmed
        refit, fitted = direct_fits(outlines.subset(changed), keep[changed[outlines.group]])
        ellipses[changed] = refit
        ok[changed] &= fitted
        ellipses[~ok] = 1.0           # a harmless circle in place of no ellipse; ok says so
        active = stale = changed
    if stale.any():
        _update_distances(distance, foot, ellipses, outlines, stale)
    return ellipses, keep, ok, (distance, foot)


def _update_distances(distance: np.ndarray, foot: np.ndarray, ellipses: np.ndarray, outlines: Stack,
                      sets: np.ndarray) -> None:
    """The signed distances and foot points of the points of ``sets`` (K,) to their ellipses, in place."""
    rows = sets[outlines.group]
    distance[rows], foot[rows] = signed_distances(ellipses[sets], outlines.subset(sets))


def _final_fits(robust: np.ndarray, kept: Stack, p: dict) -> tuple:
    """(ellipses (K, 5), results, method) of the final fits of the kept points (at most
    ``max_fit_points`` of each, evenly spread), after the blur correction when ``correct_blur``;
    rows of failed fits are NaN. ``results(indices)`` gives the
    :class:`~visionfit.FitResult` of the fits at ``indices``."""
    method = "geometric" if p["fitter"] == "auto" else p["fitter"]
    if kept.k == 0:
        return np.zeros((0, 5)), (lambda indices: []), method
    points = kept.spread(p["max_fit_points"])
    if method == "geometric":
        final, steps, converged, at_fit = orthogonal_fits(robust, points, FINAL_XTOL)
        fits = _geometric_results(final, steps, converged, points, *at_fit)
    else:
        results = fit_many(points.sets(), method, normalize=True)
        final = np.column_stack([results.centers, results.semi_axes, results.angles])

        def fits(indices):
            return [results[k] for k in indices.tolist()]
    if p["correct_blur"]:
        _correct_blur(final, kept, p["sigma"] ** 2)
    return final, fits, method


def _correct_blur(rows: np.ndarray, kept: Stack, variance: float) -> None:
    """:func:`~.final_corrections.blur_corrected` of the finite rows (a >= b, angle in
    [0, pi)) and their kept points, in place."""
    good = np.all(np.isfinite(rows), axis=1)
    if not good.any():
        return
    e = rows[good]
    angles = e[:, 4].tolist()
    par = np.column_stack([e[:, :4], [math.cos(v) for v in angles], [math.sin(v) for v in angles]])
    points = kept.subset(good)
    da, db = blur_steps(par, points.points, points.sizes, variance)
    a, b = e[:, 2] + da, e[:, 3] + db
    with np.errstate(invalid="ignore"):
        plain = (b > 0) & (a >= b)         # otherwise Ellipse's rules: the axes swapped, or its error
    e[plain, 2], e[plain, 3] = a[plain], b[plain]
    for j in np.flatnonzero(~plain).tolist():
        c = Ellipse(e[j, :2], (a[j], b[j]), e[j, 4])
        e[j] = [*c.center, *c.semi_axes, c.angle]
    rows[good] = e


def _geometric_results(ellipses: np.ndarray, steps: np.ndarray, converged: np.ndarray, points: Stack,
                       distance: np.ndarray, foot: np.ndarray, jac: np.ndarray):
    """``results(indices)``: the :class:`~visionfit.FitResult` of each orthogonal-distance fit
    at ``indices`` (its points' ``distance``, ``foot`` points and the distances' derivatives
    ``jac`` at the fit): its residual, status, steps, and the first-order covariance at the fit.
    ``ellipses`` are the fits before any blur correction."""
    ellipses = ellipses.copy()

    def results(indices: np.ndarray) -> list:
        chosen = _chosen(indices, points.k)
        sub, rows = points.subset(chosen), chosen[points.group]
        d, f, e = distance[rows], foot[rows], ellipses[indices]
        rss = sub.sums(d * d)
        cov, decided = covariances(jac[rows], rss, sub)
        t = np.arctan2(f[:, 1] / e[sub.group, 3], f[:, 0] / e[sub.group, 2])
        return [_geometric_result(e[j], pts, tk, float(rss[j]), cov[j] if decided[j] else None,
                                  int(steps[k]), bool(converged[k]))
                for j, (k, pts, tk) in enumerate(zip(indices.tolist(), sub.sets(), np.split(t, sub.starts[1:])))]
    return results


def _geometric_result(row: np.ndarray, pts: np.ndarray, t: np.ndarray, rss: float, covariance, steps: int,
                      converged: bool) -> LazyFitResult:
    """The result of one orthogonal-distance fit (``covariance`` None: from the QR-based rule)."""
    e = Ellipse(row[:2], row[2:4], row[4])
    if covariance is not None:
        sigma = math.sqrt(rss / (len(pts) - 5))
    else:
        covariance, sigma, _ = fit_covariance(e, pts, (t, rss))
    status, message = (("converged", f"step below xtol={FINAL_XTOL:g}") if converged else
                       ("stalled", "no step lowers the cost further"))
    r = LazyFitResult(method="geometric", conic=e.to_conic(), kind="ellipse", ellipse=e, rms_algebraic=None,
                      rms_orthogonal=math.sqrt(rss / len(pts)), n_points=len(pts), normalized=True,
                      converged=converged, status=status, message=message, iterations=steps,
                      covariance=covariance, sigma=sigma,
                      details={"init": "fitzgibbon", "solver": "gn", "cost": rss})
    r._points = pts
    return r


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


def shape_support_many(ellipses: np.ndarray, outlines: Stack, tolerance: float, frame=None) -> tuple:
    """(score, coverage, shape RMS), arrays (K,), of each ellipse (K, 5) by its outline
    (:func:`shape_support`). With ``frame``, the (height, width) of the image the outlines
    lie in, the score is the supported share of the part of the perimeter inside the image
    (at least :data:`FRAME_MARGIN` from its border); the coverage is still of all sectors."""
    if outlines.k == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    return _support(ellipses, outlines, tolerance, *signed_distances(ellipses, outlines), frame=frame)


def _support(ellipses: np.ndarray, outlines: Stack, tolerance: float, distance: np.ndarray,
             foot: np.ndarray, frame=None) -> tuple:
    """:func:`shape_support_many` from the points' signed ``distance`` and ``foot`` points
    (:func:`~.region_stack.signed_distances`)."""
    if outlines.k == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    shape = _running_means(distance, outlines)
    a, b = ellipses[:, 2], ellipses[:, 3]
    near = np.abs(shape) <= np.maximum(tolerance, RAGGED * b)[outlines.group]
    g = outlines.group[near]
    t = np.arctan2(foot[near, 1] / b[g], foot[near, 0] / a[g])
    score, coverage = _perimeter_shares(t, g, ellipses, frame)
    return score, coverage, np.sqrt(outlines.sums(shape * shape) / outlines.sizes)


def window(n: int) -> int:
    """Points averaged along an outline of ``n`` points: the odd number just above
    :data:`SMOOTHING` (a tenth) of them.

    Examples
    --------
    >>> window(300), window(40), window(15)
    (31, 5, 1)
    """
    return int(_windows(np.asarray(n)))


def _windows(n: np.ndarray) -> np.ndarray:
    """:func:`window` of each outline size."""
    return np.floor(np.asarray(n) * SMOOTHING).astype(np.intp) // 2 * 2 + 1


def _running_means(values: np.ndarray, outlines: Stack) -> np.ndarray:
    """Each value averaged with its neighbours along its outline, :func:`window` of them:
    around a closed outline, and within an open one (a piece cut by the image's border,
    whose ends are over :data:`CLOSED_GAP` apart) over the neighbours it has."""
    n = outlines.sizes[outlines.group]
    half = _windows(n) // 2
    c = np.concatenate([[0.0], np.cumsum(values)])
    start = outlines.starts[outlines.group]
    total = c[start + n] - c[start]
    ends = outlines.points[outlines.starts + outlines.sizes - 1] - outlines.points[outlines.starts]
    closed = (np.hypot(ends[:, 0], ends[:, 1]) <= CLOSED_GAP)[outlines.group]

    def prefix(x):        # sum of the outline's first x values, for -n < x < 2n
        wrapped = np.where(x < 0, x + n, np.where(x > n, x - n, x))
        return c[start + wrapped] - c[start] + np.where(x < 0, -total, np.where(x > n, total, 0.0))

    i = outlines.local_index()
    lo, hi = np.where(closed, i - half, np.maximum(i - half, 0)), np.where(closed, i + half + 1, np.minimum(i + half + 1, n))
    return (prefix(hi) - prefix(lo)) / (hi - lo)


def _perimeter_shares(t: np.ndarray, g: np.ndarray, ellipses: np.ndarray, frame=None) -> tuple[np.ndarray, np.ndarray]:
    """(score, coverage) of each ellipse from the parameters ``t`` of its supporting feet
    (``g`` their ellipse), on perimeter samples about a pixel apart (see :func:`shape_support`;
    ``frame``: :func:`shape_support_many`)."""
    a, b = ellipses[:, 2], ellipses[:, 3]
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
    if frame is not None:
        speed = speed * _in_frame(ellipses[sample], ts, frame)
        supported &= speed > 0
    score = np.bincount(sample, speed * supported, minlength=k) / \
        np.maximum(np.bincount(sample, speed, minlength=k), 1e-300)
    return score, sector_coverage(sample * SECTORS + local * SECTORS // m[sample], supported, k)


def _in_frame(rows: np.ndarray, t: np.ndarray, frame) -> np.ndarray:
    """Whether the points at parameters ``t`` of the ellipses ``rows`` lie at least
    :data:`FRAME_MARGIN` inside an image of shape ``frame``."""
    c, s = np.cos(rows[:, 4]), np.sin(rows[:, 4])
    u, v = rows[:, 2] * np.cos(t), rows[:, 3] * np.sin(t)
    x, y = rows[:, 0] + c * u - s * v, rows[:, 1] + s * u + c * v
    h, w = frame
    return (x >= FRAME_MARGIN) & (x <= w - 1 - FRAME_MARGIN) & (y >= FRAME_MARGIN) & (y <= h - 1 - FRAME_MARGIN)


def _polarities_and_contrasts(ellipses: np.ndarray, kept: Stack, smooth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per ellipse: +1 when the region is darker than its outside, else -1; and the median
    step of the smoothed gray level across the outline (:data:`CONTRAST_STEP` pixels out
    minus as many in, 0..255 scale) as a fraction of the image's range."""
    if kept.k == 0:
        return np.zeros(0, int), np.zeros(0)
    e = np.where(np.isfinite(ellipses), ellipses, 1.0)
    u, c, s, a, b = local_points(e, kept)
    nx, ny = u[:, 0] / (a * a), u[:, 1] / (b * b)       # the normal of the level curve through the point
    norm = np.maximum(np.hypot(nx, ny), 1e-300)
    nx, ny = (nx * c - ny * s) / norm, (nx * s + ny * c) / norm
    x, y = kept.points[:, 0], kept.points[:, 1]
    step = sample_image(smooth, x + CONTRAST_STEP * nx, y + CONTRAST_STEP * ny) - \
        sample_image(smooth, x - CONTRAST_STEP * nx, y - CONTRAST_STEP * ny)
    median = group_medians(kept, step, np.ones(len(step), bool))
    return np.where(median >= 0, 1, -1), np.abs(median) / 255.0


#: Samples per row of the maps of :func:`sample_image` (OpenCV's remap takes maps of under 32767 rows and columns).
_ROW = 1024
_ROWS = 32000


def sample_image(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The image, bilinearly interpolated at (x, y) (any shape; edge pixels repeated beyond
    the border), as float64 of the shape of ``x``.

    Examples
    --------
    >>> img = np.array([[0, 10], [20, 30]], np.float32)
    >>> sample_image(img, np.array([0.5, 1.0]), np.array([0.5, 0.0])).tolist()
    [15.0, 10.0]
    """
    shape, n = np.shape(x), np.size(x)
    pad = -n % _ROW
    xs = np.concatenate([np.ravel(x), np.zeros(pad)]).astype(np.float32).reshape(-1, _ROW)
    ys = np.concatenate([np.ravel(y), np.zeros(pad)]).astype(np.float32).reshape(-1, _ROW)
    out = np.concatenate([cv2.remap(image, xs[i:i + _ROWS], ys[i:i + _ROWS], cv2.INTER_LINEAR,
                                    borderMode=cv2.BORDER_REPLICATE) for i in range(0, len(xs), _ROWS)] or [xs])
    return out.ravel()[:n].astype(np.float64).reshape(shape)
