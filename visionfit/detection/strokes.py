"""Strokes: the two edges of a thin line-drawn ellipse reported as one detection.

A ring drawn as a line 1.5-3 px wide has two edges, and the detector finds both: two
concentric ellipses of opposite polarity a few pixels apart. :func:`merge_strokes` makes
them one :class:`~visionfit.Detection` of the line's centre line, with the line's
``width`` and its two ``edges`` (inner, outer).

Two detections are one stroke when they are *parallel* (the inner one inside the outer,
their normal distance the same all round within :data:`PARALLEL_TOLERANCE`), of
opposite polarity (a band darker or brighter than both its sides), and the band between
them is a line rather than two objects: its own width, measured on the image's gray levels
across it (:func:`~visionfit.detection.band_profile.band_width`, which models the picture's
blur), at most :data:`MAX_STROKE_SIGMAS` blur scales ``s = sqrt(sigma^2 + gradient blur
variance)``, and the edges' mean distance at most :data:`MAX_STROKE_FRACTION` of the inner
edge's semi-minor axis. At the default sigma of 1 that is lines up to 3.2 px wide: the thin
strokes of 1.5-3 px, with room for the measurement's spread (lines 3 px wide measure 2.8-3.1
px, blurred and noisy). Where the measurement cannot be trusted (a line too thin for its blur,
narrower than :data:`RESOLVED_BLURS` times it, or a width more than :data:`PLAUSIBLE_EXCESS`
over the edges' distance: the next ring of a target in the profile), the edges decide alone:
a line when at most :data:`EDGE_SIGMAS` blur scales apart (3.6 px at sigma 1: so close that
the smoothing of one reaches the other). A line too thin for its blur is one dip in the profile
whose flanks the picture's own blur ``b`` (the band fit's) pushes apart as well: its scale is then
the larger of ``s`` and ``sqrt(b^2 + sigma^2)`` (a 1.5 px line blurred by 1.5 px has edges 4.1 px
apart). The
edges' distance alone cannot tell: the smoothing pulls the edges of a thin line apart, and
the picture's own blur farther still (a 3 px line blurred by 1 px has edges 3.8 px apart,
as far as those of a sharp 4 px band). The rim of a glass, with edges 5-8 px apart, stays two
detections. Only edges at most :data:`MAX_SEPARATION_SIGMAS` blur scales apart are
measured. Edges are paired from the outside in, each with the next
detection nested inside it, so that concentric rings closer to each other than their
width are not paired across the gap between them.

The centre line is fitted to both edges' supporting points, each moved along its
edge's normal by half the edges' distance (the two edges of a line are offset curves
of its centre line); the fit is then corrected for the blur by the mean of the two
edges' corrections. Smoothing pulls the two edges of a thin line apart (a 1.5 px line
at sigma 1 has edges 2.8 px apart), so the reported ``width`` is the band's measured width
(:func:`~visionfit.detection.band_profile.band_width`), or where that cannot be trusted the
width of the sharp line whose edges the same edge detector puts at the measured distance
(:func:`edge_separation`, computed once per sigma).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from ..fitting.many.dispatch import fit_many
from ..geometry.conics import Ellipse
from .band_profile import band_width
from .edges import detect_edges
from .final_corrections import outward_normals, spread

__all__ = ["EDGE_SIGMAS", "MAX_SEPARATION_SIGMAS", "MAX_STROKE_FRACTION", "MAX_STROKE_SIGMAS", "PARALLEL_TOLERANCE",
           "PLAUSIBLE_EXCESS", "RESOLVED_BLURS", "edge_separation", "merge_strokes", "stroke_width"]

#: Widest line that is a stroke, in blur scales ``s`` (see the module docstring).
MAX_STROKE_SIGMAS = 2.65

#: Edges at most this many blur scales ``s`` apart are one line, whatever its measured width:
#: the smoothing of one reaches the other (at three blur scales a Gaussian has fallen to 1 %).
EDGE_SIGMAS = 3.0

#: A measured width more than this (px) over the edges' distance is not trusted.
PLAUSIBLE_EXCESS = 0.5

#: A line narrower than this many times its blur (as :func:`~visionfit.detection.band_profile.band_width`
#: measures both) is not resolved: its width and darkness trade off, and its edges decide.
RESOLVED_BLURS = 1.5

#: Edges farther apart than this, in blur scales ``s``, are no stroke, whatever the image shows
#: (a line of :data:`MAX_STROKE_SIGMAS` blurred by 1.5 px has edges about 3.7 ``s`` apart).
MAX_SEPARATION_SIGMAS = 4.5

#: Largest band between two edges that is a stroke, as a fraction of the inner edge's semi-minor axis.
MAX_STROKE_FRACTION = 1.0

#: (px, fraction of the band): the normal distance between a stroke's edges may vary round the
#: ellipse by at most this (the edges of a line are offset curves; a glass rim's are not).
PARALLEL_TOLERANCE = (0.5, 0.25)

#: The gradient's own blur variance (px^2) when none is given (the pipeline's
#: ``GRADIENT_BLUR_VARIANCE``, which it passes).
_GRADIENT_VARIANCE = 0.47

#: The centre-line fit uses at most this many of both edges' points, evenly spread; it is
#: fitzgibbon's when both edges were (their support went all round), else the geometric fit,
#: stopped at this parameter step (relative; as the pipeline's final fits).
FIT_POINTS = 200
FIT_XTOL = 1e-4

#: Points sampled on each ellipse to measure the distance between two edges.
_SAMPLES = 48

#: Widths of the calibration rings of :func:`edge_separation`, in blur scales ``s``.
_WIDTHS = np.arange(0.2, 4.01, 0.1)

#: Supersampling of the calibration rings (per axis).
_SUPERSAMPLING = 4


@functools.lru_cache(maxsize=16)
def _separation_table(sigma: float, blur_variance: float) -> tuple[np.ndarray, np.ndarray]:
    """(widths, edge separations) of sharp, anti-aliased rings of radius ``20 + 6 s`` (px)
    detected at this sigma: the edges' mean distances from the centre, outer minus inner."""
    s = math.sqrt(blur_variance)
    radius = 20.0 + 6.0 * s
    side = int(2 * (radius + 4.0 * s + 8.0 * s)) + 8
    centre = np.array([side / 2 + 0.37, side / 2 + 0.61])
    sub = (np.arange(side * _SUPERSAMPLING) + 0.5) / _SUPERSAMPLING - 0.5
    r_sub = np.hypot(sub[None, :] - centre[0], sub[:, None] - centre[1])
    widths, seps = s * _WIDTHS, []
    for width in widths:
        inside = (np.abs(r_sub - radius) <= width / 2).astype(np.float32)
        cover = inside.reshape(side, _SUPERSAMPLING, side, _SUPERSAMPLING).mean(axis=(1, 3))
        pts = detect_edges(255.0 * (1.0 - cover), sigma, thresholds=(0.05, 0.1), reach=0).points
        r = np.hypot(*(pts - centre).T)
        outer, inner = r[r > radius], r[r < radius]
        seps.append(outer.mean() - inner.mean() if outer.size and inner.size else np.nan)
    seps = np.asarray(seps)
    good = np.isfinite(seps)
    return widths[good], np.maximum.accumulate(seps[good])


def edge_separation(width, sigma: float = 1.0, blur_variance: float | None = None):
    """Distance between the two detected edges of a sharp line ``width`` px wide (measured
    on a ring), at smoothing ``sigma``; ``blur_variance`` is ``sigma^2`` plus the
    gradient's own (default :data:`~visionfit.detection.pipeline.GRADIENT_BLUR_VARIANCE`).
    A float for a number, an array for an array of widths.

    Examples
    --------
    >>> round(edge_separation(8.0), 1)     # wide lines: their width
    8.0
    >>> 2.5 < edge_separation(1.5) < 3.0   # thin ones: the blur pulls the edges apart
    True
    """
    widths, seps = _separation_table(float(sigma), _variance(sigma, blur_variance))
    w = np.asarray(width, dtype=float)
    out = np.where(w > widths[-1], w - widths[-1] + seps[-1], np.interp(w, widths, seps))
    return float(out) if out.ndim == 0 else out


def stroke_width(separation: float, sigma: float = 1.0, blur_variance: float | None = None) -> float:
    """The width of the sharp line whose edges the detector puts ``separation`` px apart
    (the inverse of :func:`edge_separation`; at least 0.2 blur scales: thinner lines all
    have edges about two blur scales apart).

    Examples
    --------
    >>> round(stroke_width(edge_separation(2.0)), 2)
    2.0
    """
    widths, seps = _separation_table(float(sigma), _variance(sigma, blur_variance))
    if separation > seps[-1]:
        return float(separation - seps[-1] + widths[-1])
    return float(np.interp(separation, seps, widths))


def _variance(sigma: float, blur_variance: float | None) -> float:
    return float(sigma) ** 2 + _GRADIENT_VARIANCE if blur_variance is None else float(blur_variance)


def merge_strokes(detections: list, sigma: float, blur_variance: float, image: np.ndarray | None = None) -> list:
    """The detections with each stroke's two edges replaced by one detection of its centre line.

    Parameters
    ----------
    detections : list of Detection
        Final detections (after the blur correction, if any).
    sigma : float
        The smoothing they were detected with.
    blur_variance : float
        ``sigma^2`` plus the gradient's own blur variance (px^2): ``s^2`` of the module docstring.
    image : ndarray (H, W) or (H, W, C), optional
        The gray image they were found on (or a stack whose first channel is it, as
        :func:`~visionfit.detection.color.edge_image` makes), to measure the bands' widths on; without it
        the widths come from the edges' distances (:func:`stroke_width`).

    Returns
    -------
    list of Detection
        The others unchanged, and per stroke one detection with ``width`` and
        ``edges`` (inner, outer), ``source`` "stroke", ``polarity`` +1 for a line
        darker than its surroundings, -1 for a brighter one, the mean ``score``,
        ``coverage`` and ``contrast`` of its edges, and both edges' ``points``.

    Examples
    --------
    >>> import numpy as np, visionfit as vf
    >>> yy, xx = np.mgrid[0:120, 0:120]
    >>> r = np.hypot(xx - 60.3, yy - 59.8)
    >>> img = np.where(np.abs(r - 40) <= 1.0, 30, 220).astype(np.uint8)   # a 2 px ring
    >>> [(d.source, round(d.ellipse.a)) for d in vf.detect(img)]
    [('stroke', 40)]
    """
    scale = math.sqrt(blur_variance)
    widths = functools.partial(_line_width, image=image, sigma=sigma, blur_variance=blur_variance, scale=scale)
    pairs = _pairs(detections, MAX_SEPARATION_SIGMAS * scale, widths)
    if not pairs:
        return list(detections)
    merged = _merged(detections, pairs)
    used = {k for (i, o, _, _), stroke in zip(pairs, merged) if stroke is not None for k in (i, o)}
    return [d for k, d in enumerate(detections) if k not in used] + [s for s in merged if s is not None]


def _pairs(detections: list, limit: float, widths) -> list[tuple[int, int, float, float]]:
    """(inner, outer) indices of the strokes, paired from the outside in (module docstring),
    the mean distance between their ellipses (at most ``limit``) and the line's width
    (``widths(inner, outer, distance)`` gives whether they are a line, and its width)."""
    order = sorted(range(len(detections)), key=lambda k: -detections[k].ellipse.area)
    centres = np.array([detections[k].ellipse.center for k in order]).reshape(-1, 2)
    paired, pairs = set(), []
    for i, k in enumerate(order):
        if k in paired:
            continue
        outer = detections[k].ellipse
        near = np.flatnonzero(np.hypot(*(centres[i + 1:] - centres[i]).T) <= limit) + i + 1
        bands = ((order[j], _band(detections[order[j]].ellipse, outer, limit)) for j in near if order[j] not in paired)
        inner, band = next(((j, b) for j, b in bands if b is not None), (None, None))
        if inner is None or detections[inner].polarity == detections[k].polarity:
            continue
        line, width = widths(detections[inner].ellipse, outer, band)
        if line:
            paired.update((k, inner))
            pairs.append((inner, k, band, width))
    return pairs


def _line_width(inner: Ellipse, outer: Ellipse, separation: float, image, sigma: float,
                blur_variance: float, scale: float) -> tuple[bool, float]:
    """Whether two edges ``separation`` px apart are one line (module docstring), and its
    width: measured on the image (:func:`~visionfit.detection.band_profile.band_width`)
    where that is trustworthy (at most :data:`PLAUSIBLE_EXCESS` over their distance, and
    resolved: :data:`RESOLVED_BLURS`), else from their distance (:data:`EDGE_SIGMAS`,
    :func:`stroke_width`)."""
    measured = None if image is None else band_width(image if image.ndim == 2 else image[:, :, 0], inner, outer)
    # a band is no wider than its edges are apart (plus the spread of both): more means that
    # something else (the next ring of a target, clutter) is in the profile
    if measured is None or measured[0] > separation + PLAUSIBLE_EXCESS:
        return separation <= EDGE_SIGMAS * scale, stroke_width(separation, sigma, blur_variance)
    if measured[0] < RESOLVED_BLURS * measured[1]:
        # one blurred dip: its edges are its flanks, as far apart as the picture's blur and the smoothing put them
        return separation <= EDGE_SIGMAS * max(scale, math.hypot(measured[1], sigma)), \
            stroke_width(separation, sigma, blur_variance)
    return measured[0] <= MAX_STROKE_SIGMAS * scale, measured[0]


def _band(inner: Ellipse, outer: Ellipse, limit: float):
    """The mean normal distance between two parallel nested ellipses, when it is at most
    ``limit`` and :data:`MAX_STROKE_FRACTION` of the inner's minor semi-axis; else None."""
    spread = PARALLEL_TOLERANCE[0] + PARALLEL_TOLERANCE[1] * limit
    grow_a, grow_b = outer.a - inner.a, outer.b - inner.b
    if inner.area >= outer.area or grow_b > limit or grow_a > 2 * limit or abs(grow_a - grow_b) > spread:
        return None
    on_inner, on_outer = inner.sample(_SAMPLES), outer.sample(_SAMPLES)
    if not np.all(outer.contains(on_inner)) or np.any(inner.contains(on_outer)):
        return None
    dist = np.concatenate([outer.distance(on_inner), inner.distance(on_outer)])
    band = float(dist.mean())
    if band > min(limit, MAX_STROKE_FRACTION * inner.b):
        return None
    if np.ptp(dist) > PARALLEL_TOLERANCE[0] + PARALLEL_TOLERANCE[1] * band:
        return None
    return band


def _merged(detections: list, pairs: list) -> list:
    """One centre-line detection per (inner, outer) pair, or None where its fit fails."""
    sets, starts = [], []
    for i, o, band, _ in pairs:
        inner, outer = detections[i], detections[o]
        half = 0.5 * (band - _correction(outer) + _correction(inner))     # between the uncorrected edges
        sets.append(np.concatenate([_moved(inner.points, inner.fit.ellipse, half),
                                    _moved(outer.points, outer.fit.ellipse, -half)]))
        starts.append(_mean_ellipse(inner.fit.ellipse, outer.fit.ellipse))
    methods = ["fitzgibbon" if detections[i].method == detections[o].method == "fitzgibbon" else "geometric"
               for i, o, _, _ in pairs]
    fits = [None] * len(pairs)
    for method in dict.fromkeys(methods):
        members = [k for k, m in enumerate(methods) if m == method]
        chosen = [spread(sets[k], FIT_POINTS) for k in members]
        if method == "geometric":
            done = fit_many(chosen, method, normalize=True, init=[starts[k] for k in members], xtol=FIT_XTOL)
        else:
            done = fit_many(chosen, method, normalize=True)
        for k, fit in zip(members, done):
            fits[k] = fit
    return [_stroke(detections[i], detections[o], band, width, fit) for (i, o, band, width), fit in zip(pairs, fits)]


def _stroke(inner, outer, separation: float, width: float, fit):
    """The Detection of one stroke from its edges, their distance, the line's width and its
    centre-line fit (None without an ellipse)."""
    if fit.ellipse is None:
        return None
    f = fit.ellipse
    grow = [0.5 * sum(d.ellipse.semi_axes[j] - d.fit.ellipse.semi_axes[j] for d in (inner, outer))
            for j in (0, 1)]
    centre = Ellipse(f.center, (f.a + grow[0], f.b + grow[1]), f.angle)
    shift = 0.5 * max(separation - width, 0.0)
    edges = (_grown(inner.ellipse, shift), _grown(outer.ellipse, -shift))
    return dataclasses.replace(
        outer, ellipse=centre, score=0.5 * (inner.score + outer.score),
        coverage=0.5 * (inner.coverage + outer.coverage), contrast=0.5 * (inner.contrast + outer.contrast),
        points=np.concatenate([inner.points, outer.points]), fit=fit, method=fit.method,
        source="stroke", width=width, edges=edges)


def _correction(detection) -> float:
    """How much the blur correction grew the detection's semi-axes, on average."""
    return 0.5 * sum(detection.ellipse.semi_axes[j] - detection.fit.ellipse.semi_axes[j] for j in (0, 1))


def _mean_ellipse(first: Ellipse, second: Ellipse) -> Ellipse:
    return Ellipse(tuple(0.5 * (np.asarray(first.center) + second.center)),
                   (0.5 * (first.a + second.a), 0.5 * (first.b + second.b)), second.angle)


def _moved(points: np.ndarray, ellipse: Ellipse, distance: float) -> np.ndarray:
    """The points moved ``distance`` px along the ellipse's outward normal (at the points)."""
    return points + distance * outward_normals(ellipse, points)


def _grown(ellipse: Ellipse, by: float) -> Ellipse:
    return Ellipse(ellipse.center, (ellipse.a + by, ellipse.b + by), ellipse.angle)
