"""Thin ellipses: candidates that the arc stage cannot propose.

An ellipse with a semi-minor axis of a few pixels (200 x 4, say) has tips whose radius
of curvature ``b^2 / a`` is a fraction of a pixel and sides that are nearly straight:
the arc stage cuts its edge chains at the tips (corners) and drops the sides as
straight runs, so no arc turns enough to propose it. Here whole sets of connected edge
pixels, and pairs of neighbouring sets (the two sides, when the tips break the
outline), are fitted directly, when they are slender themselves; only fits that are thin (``b <= THIN_RATIO * a``) are kept as candidates, so
that the usual, better-conditioned arc candidates are not proposed twice. Verification
then decides as for any candidate: a straight edge supports one side of an ellipse
only, and two parallel straight edges (a bar) do not follow its tips.
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
from scipy.spatial import cKDTree

from .._arrays import segment_starts, split_by_sizes, unique_sorted
from ..fitting.many.dispatch import fit_many
from .arcs import MIN_POINTS
from .candidate_fits import SLENDER_RATIO, direct_fits
from .candidates import MAX_CANDIDATE_RMS, Candidate, in_axis_range
from .edges import EdgeMap
from .final_corrections import outward_normals, spread
from .strokes import edge_separation

__all__ = ["THIN_RATIO", "continues_past_tips", "refit_thin", "slender_kept", "thin_candidates", "thin_from_fits",
           "thin_sets", "tips_in_image"]

#: Largest b / a of a candidate proposed from whole chains: the slender ellipses that
#: :func:`~visionfit.detection.candidate_fits.axes_in_range` admits below ``min_axis``.
THIN_RATIO = SLENDER_RATIO

#: :func:`refit_thin` leaves out the points where the ellipse is narrower than this many
#: blur scales (the tips), where a straight line's model of the blur no longer holds.
TIP_WIDTH_SIGMAS = 3.0

#: The refits of :func:`refit_thin` use at most this many points, evenly spread, and stop at
#: this parameter step (relative; as the pipeline's final fits).
REFIT_POINTS = 160
REFIT_XTOL = 1e-4

#: Rounds of :func:`refit_thin` (each from the previous ellipse: the widths across it
#: are taken from the ellipse being refitted).
REFITS = 1

#: Each set of connected edge pixels is paired with this many of its nearest ones (by centroid),
#: those whose centroids are at most ``PAIR_REACH`` times the longer one's spread away (the two
#: sides of a thin ellipse: about ``0.85 b``, and its sides' spread is about ``0.58 a``).
CHAIN_NEIGHBOURS = 3
PAIR_REACH = 0.5

#: Neighbouring edge pixels whose gradient directions differ by more than this (radians) are
#: not joined in :func:`_coherent_components`: where a line or another outline crosses a thin
#: ellipse, its edges meet the ellipse's at the crossing angle.
COHERENCE_ANGLE = math.radians(20.0)

#: Fewest points of a set of :func:`_coherent_components`: the side of a thin ellipse with
#: ``a >= 24`` px (smaller sets cost more time than they found ellipses on the benchmark).
COHERENT_POINTS = 48

#: Distances (pixels) beyond which :func:`_trimmed_fits` drops the points of a set, in turn.
TRIM_DISTANCES = (3.0,)


def thin_candidates(edges: EdgeMap, min_axis: float, max_axis: float) -> list[Candidate]:
    """Candidates (source "chain") from slender sets of connected edge pixels and pairs of
    neighbouring ones whose direct fits are thin ellipses within the axis range, largest first.

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit.detection.edges import detect_edges
    >>> from visionfit.geometry.conics import Ellipse
    >>> yy, xx = np.mgrid[0:80, 0:240]
    >>> inside = Ellipse((120.3, 40.2), (100, 4), 0.1).contains(np.column_stack([xx.ravel(), yy.ravel()]))
    >>> img = np.where(inside.reshape(xx.shape), 220.0, 30.0).astype(np.float32)
    >>> [round(c.ellipse.a / 10) for c in thin_candidates(detect_edges(img), 2.0, 240.0)][:1]
    [10]
    """
    sets = thin_sets(edges)
    fits = direct_fits(np.take(edges.points, np.concatenate(sets), axis=0), [len(s) for s in sets],
                       max_axis=max_axis, max_rms=math.inf) if sets else []
    return thin_from_fits(edges, sets, fits, min_axis, max_axis)


def thin_sets(edges: EdgeMap) -> list[np.ndarray]:
    """The point sets :func:`thin_candidates` fits: the slender sets of connected edge pixels
    (all of them, and those of coherent gradient direction), then pairs of neighbouring ones
    (their direct fits then go to :func:`thin_from_fits`).

    Examples
    --------
    >>> from visionfit.detection.edges import detect_edges
    >>> from visionfit.geometry.conics import Ellipse
    >>> yy, xx = np.mgrid[0:80, 0:240]
    >>> inside = Ellipse((120.3, 40.2), (100, 4), 0.1).contains(np.column_stack([xx.ravel(), yy.ravel()]))
    >>> edges = detect_edges(np.where(inside.reshape(xx.shape), 220.0, 30.0).astype(np.float32))
    >>> sets = thin_sets(edges)
    >>> fits = direct_fits(np.take(edges.points, np.concatenate(sets), axis=0), [len(s) for s in sets])
    >>> [round(c.ellipse.a / 10) for c in thin_from_fits(edges, sets, fits, 2.0, 240.0)][:1]
    [10]
    """
    mask = cv2.compare(edges.index, -1, cv2.CMP_GT)
    flat, counts = (np.concatenate(parts) for parts in zip(_components(edges, mask),
                                                           _coherent_components(edges, mask.copy())))
    if len(counts) == 0:
        return []
    start = segment_starts(counts)
    centroids, length, slender = _shapes(edges, flat, counts, start)
    thin = _unique(flat, start, counts, np.flatnonzero(slender <= THIN_RATIO))
    sets = [flat[a:a + n] for a, n in zip(start[thin].tolist(), counts[thin].tolist())]
    if len(thin) >= 2:
        sets += [np.concatenate([sets[i], sets[j]]) for i, j in _neighbour_pairs(centroids[thin], length[thin])]
    return sets


def _neighbour_pairs(centroids: np.ndarray, length: np.ndarray) -> list[tuple[int, int]]:
    """Pairs (i, j), i < j, in increasing order, of sets among each other's
    :data:`CHAIN_NEIGHBOURS` nearest (by centroid) whose centroids are at most
    :data:`PAIR_REACH` times the longer one's spread ``length`` apart."""
    n = len(centroids)
    k = min(CHAIN_NEIGHBOURS + 1, n)
    dist, nbr = cKDTree(centroids).query(centroids, k=k)
    i, j, d = np.repeat(np.arange(n), k - 1), nbr[:, 1:].ravel(), dist[:, 1:].ravel()
    found = j < n
    i, j, d = i[found], j[found], d[found]
    reach = PAIR_REACH * length
    near = d <= np.maximum(reach[i], reach[j])
    key = unique_sorted(np.minimum(i, j)[near] * n + np.maximum(i, j)[near])
    return list(zip((key // n).tolist(), (key % n).tolist()))


def thin_from_fits(edges: EdgeMap, sets: list[np.ndarray], fits: list, min_axis: float, max_axis: float) -> list[Candidate]:
    """:func:`thin_candidates` given :func:`thin_sets` and their direct fits ``(ellipse, rms)``
    or None (``max_axis`` the only limit, no RMS limit; example at :func:`thin_sets`)."""
    if not sets:
        return []
    sets, fits = _trimmed_fits(edges, sets, fits, min_axis, max_axis)
    kept = [(ids, f[0]) for ids, f in zip(sets, fits) if f is not None and f[0].b <= THIN_RATIO * f[0].a]
    out = [Candidate(e, pol, ids, "chain") for (ids, e), pol in zip(kept, _polarities(edges, kept))]
    out.sort(key=lambda c: -len(c.ids))
    return out


def _trimmed_fits(edges: EdgeMap, sets: list[np.ndarray], fits: list, min_axis: float, max_axis: float) -> tuple[list, list]:
    """The sets and their direct fits (or None; ``fits``, the first ones), within
    :data:`MAX_CANDIDATE_RMS` of their points; a set whose fit is thin but not that close (a
    crossing line's or a shape's edge pixels joined to it, its RMS distance at most the trim
    distance) is fitted again without its points farther than each of :data:`TRIM_DISTANCES`
    from the previous fit."""
    sets, fits = list(sets), list(fits)
    for limit in TRIM_DISTANCES:
        redo = [k for k, f in enumerate(fits) if f is not None and MAX_CANDIDATE_RMS < f[1] <= limit
                and f[0].b <= THIN_RATIO * f[0].a]
        if not redo:
            break
        trimmed = _within(edges, [sets[k] for k in redo], [fits[k][0] for k in redo], limit)
        for k, ids, f in zip(redo, trimmed, _fits_of(edges, trimmed, max_axis)):
            sets[k], fits[k] = ids, f
    return sets, [f if f is not None and f[1] <= MAX_CANDIDATE_RMS and in_axis_range(f[0], min_axis, max_axis)
                  else None for f in fits]


def _within(edges: EdgeMap, sets: list[np.ndarray], ellipses: list, limit: float) -> list[np.ndarray]:
    """Per set, its points within ``limit`` of its ellipse, by first-order distance
    (``|f| / |grad f|`` of the implicit equation in the ellipse's frame: exact on the
    ellipse, close near it, enough to trim), all sets at once."""
    counts = np.array([len(ids) for ids in sets])
    ids = np.concatenate(sets)
    cx, cy, a, b, angle = _repeated(ellipses, counts)
    x, y, _, _ = edges.columns
    dx, dy = x.take(ids) - cx, y.take(ids) - cy
    c, s = np.cos(angle), np.sin(angle)
    u, v = dx * c + dy * s, dy * c - dx * s
    a2, b2 = a * a, b * b
    dist = np.abs(u * u / a2 + v * v / b2 - 1.0) / np.maximum(2.0 * np.hypot(u / a2, v / b2), 1e-300)
    keep = dist <= limit
    owner = np.repeat(np.arange(len(sets)), counts)
    return split_by_sizes(ids[keep], np.bincount(owner[keep], minlength=len(sets)))


def _repeated(ellipses: list, counts: np.ndarray) -> tuple:
    """Centre x, y, semi-axes a, b and angle of each ellipse, repeated ``counts`` times."""
    table = np.array([(e.center[0], e.center[1], e.a, e.b, e.angle) for e in ellipses])
    return tuple(np.repeat(table[:, j], counts) for j in range(5))


def _fits_of(edges: EdgeMap, sets: list[np.ndarray], max_axis: float) -> list:
    usable = [k for k, ids in enumerate(sets) if len(ids) >= 2 * MIN_POINTS]
    out = [None] * len(sets)
    if usable:
        fits = direct_fits(np.take(edges.points, np.concatenate([sets[k] for k in usable]), axis=0),
                           [len(sets[k]) for k in usable], max_axis=max_axis, max_rms=math.inf)
        for k, f in zip(usable, fits):
            out[k] = f
    return out


def _components(edges: EdgeMap, mask: np.ndarray | None = None,
                fewest: int = 2 * MIN_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """The edge points of each 8-connected set of edge pixels (of those where the uint8 ``mask``
    is set, default all) of at least ``fewest`` (unordered: only the sets are fitted), set
    after set in one array, and the sets' sizes."""
    mask = cv2.compare(edges.index, -1, cv2.CMP_GT) if mask is None else mask
    _, labels = cv2.connectedComponents(mask, connectivity=8)
    pix = edges.pixels
    label = labels.ravel().take(pix[:, 1] * labels.shape[1] + pix[:, 0])
    counts = np.bincount(label)
    big = counts >= fewest
    big[0] = False          # the background: points whose pixels are not in the mask
    members = np.flatnonzero(big[label])
    # grouped by label, in point order within one: one sort of unique keys (faster than a stable argsort)
    order = np.sort(label[members].astype(np.int64) * len(label) + members) % len(label)
    return order, counts[big]


def _coherent_components(edges: EdgeMap, mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """As :func:`_components`, without the edge pixels whose gradient direction differs from
    a neighbouring edge pixel's by more than :data:`COHERENCE_ANGLE`: where a line or another
    outline crosses a thin ellipse, the ellipse's outline is one set apart from what crosses
    it (and its tips, where the direction turns fast, cut it into its two sides). ``mask``:
    the uint8 mask of the edge pixels, if the caller has one to spare (it is changed)."""
    h, w = edges.index.shape
    x, y = edges.pixels[:, 0], edges.pixels[:, 1]
    # edge pixels lie off the border (see edges._refine), so their neighbours are in the image
    inner = len(edges) == 0 or (x.min() > 0 and x.max() < w - 1 and y.max() < h - 1)
    index = edges.index if inner else np.pad(edges.index, 1, constant_values=-1)
    width = index.shape[1]
    at = y * width + x if inner else (y + 1) * width + x + 1
    flat = index.ravel()
    broken = np.zeros(len(edges), dtype=bool)
    _, _, nx, ny = edges.columns
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        other = flat.take(at + (dy * width + dx))
        here = np.flatnonzero(other >= 0)
        there = other[here]
        apart = nx.take(here) * nx.take(there) + ny.take(here) * ny.take(there) < math.cos(COHERENCE_ANGLE)
        broken[here[apart]] = True
        broken[there[apart]] = True
    if not broken.any():
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    mask = cv2.compare(edges.index, -1, cv2.CMP_GT) if mask is None else mask
    mask[y[broken], x[broken]] = 0
    return _components(edges, mask, COHERENT_POINTS)


def _unique(flat: np.ndarray, start: np.ndarray, counts: np.ndarray, which: np.ndarray) -> np.ndarray:
    """The indices ``which`` of the sets (``flat[start:start + counts]`` each) without those
    that repeat an earlier one (the same points)."""
    first, last = flat[start[which]], flat[start[which] + counts[which] - 1]
    seen, out = set(), []
    for k, key in zip(which.tolist(), zip(counts[which].tolist(), first.tolist(), last.tolist())):
        if key not in seen:
            seen.add(key)
            out.append(k)
    return np.array(out, dtype=np.intp)


def _shapes(edges: EdgeMap, ids: np.ndarray, counts: np.ndarray,
            start: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per set of points (``ids[start:start + counts]`` each), their centroid, their spread
    along (the square root of the larger eigenvalue of their covariance) and the ratio of
    their spreads across and along: small for thin shapes."""
    pts = np.take(edges.points, ids, axis=0)
    centroids = np.add.reduceat(pts, start, axis=0) / counts[:, None]
    dx, dy = (np.ascontiguousarray(pts[:, j]) - np.repeat(centroids[:, j], counts) for j in (0, 1))
    sxx, sxy, syy = (np.add.reduceat(v, start) / counts for v in (dx ** 2, dx * dy, dy ** 2))
    half_gap = np.sqrt(0.25 * (sxx - syy) ** 2 + sxy ** 2)
    big, small = 0.5 * (sxx + syy) + half_gap, np.maximum(0.5 * (sxx + syy) - half_gap, 0.0)
    return centroids, np.sqrt(big), np.sqrt(small / np.maximum(big, 1e-300))


def _polarities(edges: EdgeMap, sets: list[tuple]) -> list[int]:
    """Per (ids, ellipse), +1 when the points' gradients point away from the ellipse's centre
    on the whole (darker inside), else -1; the products for all sets at once, each set's sum
    of its own."""
    if not sets:
        return []
    counts = [len(ids) for ids, _ in sets]
    ids = np.concatenate([ids for ids, _ in sets])
    centres = np.repeat(np.array([e.center for _, e in sets]), counts, axis=0)
    outward = np.einsum("ij,ij->i", edges.normals[ids], edges.points[ids] - centres)
    ends = np.cumsum(counts).tolist()
    return [1 if outward[b - n:b].sum() >= 0 else -1 for b, n in zip(ends, counts)]


#: :func:`continues_past_tips` looks this many semi-minor axes (and at least
#: ``CONTINUATION_MIN`` pixels) beyond each tip, and calls the outline continued where edge
#: pixels along the axis fill at least ``CONTINUED_FRACTION`` of that length on either side.
CONTINUATION_LENGTH = 3.0
CONTINUATION_MIN = 6.0
CONTINUED_FRACTION = 0.5

#: See :func:`continues_past_tips`.
TIP_MARGIN = 2.0

#: Edge pixels whose gradient is within this angle (radians) of the ellipse's minor axis run
#: along its major axis.
ALONG_ANGLE = math.radians(30.0)


def slender_kept(ellipse, polarity: int, score: float, edges: EdgeMap, min_axis: float,
                 well_supported: float) -> bool:
    """Whether a detection is kept as far as slenderness goes: any ellipse that is not slender
    (``b > THIN_RATIO * a``) is; a slender one only if its outline ends at its tips
    (:func:`continues_past_tips`: not a piece of a longer bar or strap), and one narrower than
    ``min_axis`` (in range by :func:`~visionfit.detection.candidate_fits.axes_in_range`) only
    with a support ``score`` of at least ``well_supported`` and both tips in the image
    (:func:`tips_in_image`).

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit.detection.edges import detect_edges
    >>> from visionfit.geometry.conics import Ellipse
    >>> edges = detect_edges(np.zeros((20, 20), np.float32))
    >>> slender_kept(Ellipse((10, 10), (8, 6), 0.0), 1, 0.7, edges, 4.0, 0.8)
    True
    >>> slender_kept(Ellipse((10, 10), (8, 1.5), 0.0), 1, 0.7, edges, 2.0, 0.8)
    False
    """
    if ellipse.b > THIN_RATIO * ellipse.a:
        return True
    if ellipse.b < min_axis and (score < well_supported or not tips_in_image(ellipse, edges.index.shape)):
        return False
    return not continues_past_tips(ellipse, polarity, edges)


def tips_in_image(ellipse, shape) -> bool:
    """Whether the image (``shape``: rows, columns) shows :data:`TIP_MARGIN` pixels past both
    tips: a line the border cuts may go on beyond it.

    Examples
    --------
    >>> from visionfit.geometry.conics import Ellipse
    >>> tips_in_image(Ellipse((50, 20), (40, 3), 0.0), (40, 100)), tips_in_image(Ellipse((50, 20), (49, 3), 0.0), (40, 100))
    (True, False)
    """
    h, w = shape
    cx, cy = ellipse.center
    c, s = math.cos(ellipse.angle), math.sin(ellipse.angle)
    past = ellipse.a + TIP_MARGIN
    return all(0 <= cx + t * past * c <= w - 1 and 0 <= cy + t * past * s <= h - 1 for t in (1, -1))


def continues_past_tips(ellipse, polarity: int, edges: EdgeMap) -> bool:
    """Whether both sides of a slender ellipse run on along its major axis past a tip: then
    it is a piece of a longer bar or line (a mortar joint, a wire), whose two parallel sides
    support the ellipse's sides and nearly all of its perimeter, not an ellipse that ends
    there.

    Beyond each tip (from ``b`` past it, where a fit a little short or blurred tips leave
    the ellipse's own edges), over ``max(CONTINUATION_LENGTH * b, CONTINUATION_MIN)`` pixels
    and within ``b + 1.5`` pixels of the axis, it counts on each side of the axis the edge
    pixels whose gradient is across the axis (within :data:`ALONG_ANGLE`) with the
    ellipse's ``polarity`` (+1: pointing away from the axis, darker inside); the outline
    is continued when on both sides they fill :data:`CONTINUED_FRACTION` of that length.

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit.detection.edges import detect_edges
    >>> from visionfit.geometry.conics import Ellipse
    >>> img = np.full((60, 200), 40.0, np.float32); img[27:33, 40:160] = 220.0   # a bright bar
    >>> continues_past_tips(Ellipse((100, 29.5), (30, 3), 0.0), -1, detect_edges(img))
    True
    >>> continues_past_tips(Ellipse((100, 29.5), (60, 3), 0.0), -1, detect_edges(img))
    False
    """
    length = max(CONTINUATION_LENGTH * ellipse.b, CONTINUATION_MIN)
    start = ellipse.a + ellipse.b
    reach = start + length
    cx, cy = ellipse.center
    h, w = edges.index.shape
    c, s = math.cos(ellipse.angle), math.sin(ellipse.angle)
    x0, x1 = max(0, int(cx - reach) - 1), min(w, int(cx + reach) + 2)
    y0, y1 = max(0, int(cy - reach) - 1), min(h, int(cy + reach) + 2)
    ids = edges.index[y0:y1, x0:x1]
    ids = ids[ids >= 0]
    if ids.size == 0:
        return False
    local = ellipse.to_local(edges.points[ids])
    side = np.sign(local[:, 1])
    outward = polarity * side * (edges.normals[ids] @ np.array([-s, c]))
    near = ((outward >= math.cos(ALONG_ANGLE)) & (np.abs(local[:, 0]) > start)
            & (np.abs(local[:, 0]) <= reach) & (np.abs(local[:, 1]) <= ellipse.b + 1.5))
    tip = np.sign(local[:, 0])
    return any(all(np.count_nonzero(near & (tip == t) & (side == y)) >= CONTINUED_FRACTION * length
                   for y in (1, -1)) for t in (1, -1))


def refit_thin(detections: list, sigma: float, blur_variance: float) -> list:
    """The detections, each thin one (``b <= THIN_RATIO * a``) refitted to its points
    corrected for the push of its other side.

    Across a thin ellipse, at parameter t, lies a line ``w = 2 b |sin t|`` wide; smoothing
    puts that line's two edges :func:`~visionfit.detection.strokes.edge_separation` apart,
    each ``(separation - w) / 2`` outside its true place (towards the tips the fit would
    otherwise run several pixels long). Each point is moved back along the normal by that
    much, the tips narrower than :data:`TIP_WIDTH_SIGMAS` blur scales are left out, and
    the ellipse is refitted (geometric, from the detection's), :data:`REFITS` times.
    """
    thin = [k for k, d in enumerate(detections) if d.ellipse.b <= THIN_RATIO * d.ellipse.a]
    current = {k: (detections[k].ellipse, None) for k in thin}
    for _ in range(REFITS):
        sets = {k: spread(_pushed_back(detections[k].points, e, sigma, blur_variance), REFIT_POINTS) for k, (e, _) in current.items()}
        sets = {k: pts for k, pts in sets.items() if len(pts) >= 6}
        fits = fit_many(list(sets.values()), "geometric", normalize=True,
                        init=[current[k][0] for k in sets], xtol=REFIT_XTOL) if sets else []
        current = {k: (f.ellipse, f) for k, f in zip(sets, fits) if f.ellipse is not None}
    out = list(detections)
    for k, (ellipse, fit) in current.items():
        out[k] = dataclasses.replace(detections[k], ellipse=ellipse, fit=fit, method="geometric")
    return out


def _pushed_back(points: np.ndarray, ellipse, sigma: float, blur_variance: float) -> np.ndarray:
    """The points moved inwards by the outward push of the ellipse's other side (see
    :func:`refit_thin`), without those at the tips."""
    local = ellipse.to_local(points)
    a, b = ellipse.a, ellipse.b
    width = 2 * b * np.abs(np.sin(np.arctan2(local[:, 1] / b, local[:, 0] / a)))
    keep = width >= TIP_WIDTH_SIGMAS * math.sqrt(blur_variance)
    push = 0.5 * (edge_separation(width[keep], sigma, blur_variance) - width[keep])
    return points[keep] - push[:, None] * outward_normals(ellipse, points[keep])
