"""``detect``: the ellipses in an image.

Pipeline (each step its own module): :mod:`~visionfit.io.images` (path or array to gray) ->
:mod:`~visionfit.detection.edges` (smoothing, gradient, Canny with automatic thresholds, sub-pixel
edge points) -> :mod:`~visionfit.detection.arcs` (chains, arcs) -> :mod:`~visionfit.detection.candidates`
(ellipses from single arcs and arc pairs) -> :mod:`~visionfit.detection.verification` (perimeter
support with gradient agreement, coverage) -> here: all candidates are verified together, then accepted in order
(single arcs by size, then arc pairs), each accepted ellipse claiming its edge points (candidates made mostly of them
are skipped), duplicates of the same polarity are removed (:mod:`~visionfit.detection.duplicates`), and the survivors
are refitted with the registry fitter on all their supporting edge points and sorted by score. Each step works on all
its candidates at once (supports, fits); Python loops only over candidates, never over points. All of this runs on
every level of an image pyramid (:mod:`~visionfit.detection.pyramid`: coarse detections refined down level by level,
the levels merged), so that the defaults work at any scale. Ellipses down to half of ``min_contrast`` are kept only
where their local contrast is high (:mod:`~visionfit.detection.plausibility`), down to 0.75 ``min_score`` only where
other detections hide the rest (:mod:`~visionfit.detection.hidden`); long ones closed at neither end (``closed_ends``), letter
bowls (crowds, rows, single glyphs: ``embedded``, ``text_lines``, ``counters``) and chance ones (``significance``) are removed.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import partial

import numpy as np

from .._arrays import median
from .._pages import small_pages
from ..fitting.many.dispatch import fit_many
from .arcs import find_arcs
from .candidate_fits import direct_fits
from .candidates import Candidate, in_axis_range
from .closed_ends import with_closed_ends
from .color import edge_image
from .detections import Detection, fit_result_from_dict
from .duplicates import without_duplicates
from .edges import EdgeMap, detect_edges
from .final_corrections import blur_corrected, spread
from .hidden import HiddenSearch, verified, with_hidden
from .parameters import DEFAULTS, check_parameters
from .plausibility import FAINT_FRACTION, locally_contrasted
from .proposals import all_candidates
from .pyramid import Stages, detect_levels, scaled_ellipse, scaled_points
from .shared_gradient import SharedGradient
from .significance import significant
from .strokes import merge_strokes
from .text_lines import without_letters
from .thin import refit_thin, slender_kept
from .verification import reach, support_many

__all__ = ["DEFAULTS", "Detection", "detect", "fit_result_from_dict"]

#: Variance (px^2) of the blur the gradient adds to the Gaussian's: the Sobel kernel and the
#: pixel footprint. Curved edges found at the gradient maximum of an image blurred by variance
#: s^2 lie s^2 k / 2 inside the true edge (k the curvature); measured on anti-aliased discs.
GRADIENT_BLUR_VARIANCE = 0.47

_SMALLEST_SIDE = 8

#: With ``fitter="auto"``, support covering at least this fraction of the sectors is fitted
#: with fitzgibbon, less with the geometric fit.
FULL_COVERAGE = 0.95

#: Tight support this complete needs no second refinement during verification.
COMPLETE_SCORE = 0.98

#: The first support of a candidate is collected this many times farther from it than
#: ``tolerance`` (and with 1.5 times the angle tolerance), to refit it from.
LOOSE_TOLERANCE = 2.0

#: Parameter-step tolerance of the final geometric fits (relative, in units of the points'
#: RMS radius; the fit's own default is 1e-10). Gauss-Newton steps shrink quadratically,
#: so the ellipse after a step of this size is much closer still: on benchmark scenes
#: the centres and semi-axes differ from the default's by under 1e-4 px (tested; the
#: detector's accuracy is about 0.004 px), with fewer iterations.
FINAL_XTOL = 1e-4

#: Verified ellipses at least this well supported claim their edge points.
CLAIM_SCORE = 0.8


@small_pages
def detect(image, **params) -> list[Detection]:
    """Find the ellipses in an image.

    Parameters
    ----------
    image : str, path-like or array_like
        A path to an image file, or an array (H, W), (H, W, 1|2|3|4) of bool,
        integer or float values (RGB channel order for arrays).
    min_axis : float, default 4.0
        Smallest semi-minor axis, pixels. Long slender ellipses (``b <= a / 5`` and
        ``a >= 5 min_axis``: 200 x 3 px, proposed from whole outlines by
        :mod:`~visionfit.detection.thin`) are kept down to half of it when they are
        well supported (score at least :data:`CLAIM_SCORE`) and their outline ends at
        their tips, inside the image (:func:`~visionfit.detection.thin.slender_kept`).
    max_axis : float, optional
        Largest semi-major axis, pixels; default the image's larger side.
    min_score : float, default 0.66
        Smallest supported fraction of the perimeter (0.75 of it where others hide the rest).
    min_coverage : float, default 0.5
        Smallest fraction of the 24 sectors of the ellipse with support.
    min_contrast : float, default 1.0
        Smallest median gradient magnitude along the support, in units of the
        Canny high threshold (``Detection.contrast``): faint edges that only just
        passed edge detection do not make an ellipse on their own. Ellipses down to half
        of it are kept when they stand out of their surroundings (local contrast, see
        :mod:`~visionfit.detection.plausibility`).
    fitter : str, default "auto"
        Final fit of the supporting points: one of :data:`visionfit.METHODS`
        (algebraic fitters run in normalised coordinates), or "auto": the
        geometric fit when the support leaves part of the ellipse uncovered
        (coverage below :data:`FULL_COVERAGE`), where algebraic fits are biased,
        and fitzgibbon when it goes all round, where both agree to well under a
        hundredth of a pixel and fitzgibbon is several times faster.
    sigma : float, default 1.0
        Gaussian smoothing before the gradient, in the pixels of each level of the image
        pyramid (:mod:`~visionfit.detection.pyramid`): the image and its halvings, so that
        wide (blurred) edges are found on a coarser level with the same smoothing.
    thresholds : (low, high), optional
        Canny thresholds in gray levels per pixel, on the 0..255 scale that
        :func:`~visionfit.io.images.to_gray` stretches the image's own range to;
        automatic by default (:func:`visionfit.detection.edges.auto_thresholds`).
    tolerance : float, default 1.0
        Largest distance (pixels) of a supporting edge point from the ellipse.
    angle_tolerance : float, default 20
        Largest angle (degrees) between a supporting point's gradient and the ellipse normal.
    max_rms : float, default 0.5
        Largest RMS orthogonal distance of the supporting points to the fitted ellipse.
    duplicate_iou : float, default 0.9
        Detections of the same polarity overlapping more than this are one ellipse;
        the two sides of a rim (opposite polarity) are always kept apart.
    correct_blur : bool, default True
        Undo the inward shift of curved edges that the smoothing causes (``s^2 k / 2``).
    max_fit_points : int, default 160
        The final fit uses at most this many of the supporting points, evenly
        spread (the geometric fit's cost grows with them; its accuracy barely does
        beyond this many sub-pixel points).
    max_pixels : int, default :data:`visionfit.io.images.DEFAULT_MAX_PIXELS`
        Largest image (width x height) accepted; a larger array or file is refused
        before any work (a file from its header, before it is decoded).
    color : bool, default True
        Colour edges on colour images (:mod:`visionfit.detection.color`): ellipses that differ
        from their background in colour alone are found too; False: gray (BT.601 luma) edges.
        Gray images give the same detections either way. Arrays are RGB: reverse a ``cv2.imread``
        one (BGR), ``image[:, :, ::-1]``.
    source : {"edges", "regions"}, default "edges"
        "regions": fit the outlines of thresholded regions instead of edge arcs
        (:mod:`visionfit.detection.regions`; ``min_contrast`` does not apply).
    threshold : "otsu", "adaptive" or float, default "otsu"
        With ``source="regions"``: midway between the two classes Otsu's method splits
        the gray image into, each pixel against its local mean, or a gray level 0..255
        of the image stretched to its own range.

    Returns
    -------
    list of Detection
        Sorted by decreasing score. A constant or tiny image gives an empty list.
        The two edges of an ellipse drawn as a thin line are one detection of its
        centre line (``source`` "stroke", with ``width`` and ``edges``; polarity +1
        for a line darker than its surroundings): two parallel nested detections of
        opposite polarity whose band, measured on the image, is at most
        :data:`~visionfit.detection.strokes.MAX_STROKE_SIGMAS` (2.65) blur scales
        ``sqrt(sigma^2 + 0.47)`` wide (3.2 px at sigma 1) and at most the inner
        one's semi-minor axis, paired from the outside in; wider bands, such as
        the two sides of a glass rim, stay two detections
        (:mod:`~visionfit.detection.strokes`).
        Those that chance would make in an image this size are left out: a faint small
        ellipse must stand out more on a larger image (:mod:`~visionfit.detection.significance`).
        The same picture at any gain and offset, in any dtype, gives the same
        detections (the gray image spans its own range), and two calls on the same
        image give identical ones.

    Raises
    ------
    ImageError
        For a missing or unreadable file, an empty array, a wrong shape or dtype, NaN
        values, or an image over ``max_pixels``.
    ParameterError
        For an unknown parameter, or one of the wrong type, length or range.

    Examples
    --------
    >>> import numpy as np
    >>> yy, xx = np.mgrid[0:100, 0:120]
    >>> img = np.where(((xx - 60.5) / 30) ** 2 + ((yy - 50) / 18) ** 2 <= 1, 200, 40)
    >>> [d.ellipse.center for d in detect(img.astype(np.uint8))] != []
    True
    """
    p = check_parameters(params)
    if p["source"] == "regions":
        from .regions import detect_regions
        return [Detection(**fields) for fields in detect_regions(image, p)]
    gray = edge_image(image, p["color"], p["max_pixels"])
    if min(gray.shape[:2]) < _SMALLEST_SIDE or float(gray.max() - gray.min()) < 1e-3:
        return []
    grad = SharedGradient(gray, p["sigma"])     # for the first edge level (small images), plausibility, significance
    faint, search = {**p, "min_contrast": FAINT_FRACTION * p["min_contrast"]}, HiddenSearch(partial(_detect_level, shared=grad), gray)
    detections = detect_levels(gray, faint, Stages(search, _refined, _loose_scores, _rescaled)) + search.candidates
    detections = with_hidden(locally_contrasted(detections, gray, p["min_contrast"], p["sigma"], grad), search.candidates, p, gray.shape)
    blur = p["sigma"] ** 2 + GRADIENT_BLUR_VARIANCE
    detections = merge_strokes(refit_thin(detections, p["sigma"], blur), p["sigma"], blur, gray)
    detections = [d for d in detections if in_axis_range(d.ellipse, p["min_axis"], math.inf if p["max_axis"] is None else p["max_axis"])]
    detections = significant(without_letters(with_closed_ends(detections, blur), gray, p["sigma"]), gray, p["sigma"], grad)
    return sorted(detections, key=lambda d: -d.score)


def _detect_level(gray: np.ndarray, p: dict, explained=None, shared=None) -> tuple[EdgeMap, list[Detection]]:
    """The edge map and the detections of one image (one level of the pyramid), with no arcs from the edges at the
    pixels ``explained`` (a boolean image, or None); the gradient from ``shared`` (a SharedGradient) where it has it."""
    held = None if shared is None else shared.of(gray, p["sigma"])
    edges = detect_edges(gray, p["sigma"], p["thresholds"], reach=reach(LOOSE_TOLERANCE * p["tolerance"]), gradient=held)
    if len(edges) < 5:
        return edges, []
    unexplained = edges if explained is None else replace(edges, index=np.where(explained, -1, edges.index))
    found = _search(edges, find_arcs(unexplained), p, unexplained)
    found = without_duplicates(found, p["duplicate_iou"], len(edges))
    return edges, _finals(found, edges, p)


def _refined(seeds: list[tuple], edges: EdgeMap, p: dict) -> list:
    """Per seed (ellipse, polarity, source), its detection on ``edges`` (verified and refitted
    from the seed as the candidate), or None."""
    candidates = [Candidate(e, polarity, np.zeros(0, np.intp), source, (k,))
                  for k, (e, polarity, source) in enumerate(seeds)]
    found = [r for r in _verify_all(candidates, edges, p) if r is not None]
    out = [None] * len(seeds)
    for cand, detection in _finals(found, edges, p, keyed=True):
        out[cand.arcs[0]] = detection
    return out


def _loose_scores(seeds: list[tuple], edges: EdgeMap, p: dict) -> list[float]:
    """Per seed (ellipse, polarity, source), its support score at the loose tolerances."""
    supports = support_many([e for e, _, _ in seeds], [pol for _, pol, _ in seeds], edges,
                            LOOSE_TOLERANCE * p["tolerance"], 1.5 * p["angle_tolerance"])
    return [s.score for s in supports]


def _rescaled(d: Detection, factor: float) -> Detection:
    """The detection in the pixels of an image ``factor`` times as large, its points refitted there."""
    points = scaled_points(d.points, factor)
    init = {"init": [scaled_ellipse(d.fit.ellipse, factor)], "xtol": FINAL_XTOL} if d.method == "geometric" else {}
    fit = fit_many([points], d.method, normalize=True, **init)[0]
    return replace(d, ellipse=scaled_ellipse(d.ellipse, factor), points=points, fit=fit)


def _search(edges: EdgeMap, arcs, p: dict, unexplained: EdgeMap | None = None) -> list[tuple]:
    """Verify single-arc candidates, then pairs of the arcs no verified ellipse explains.

    The arcs, and the thin candidates of whole sets of connected edge pixels, come from
    the ``unexplained`` edges (the edge map less the pixels another pyramid level's
    detections explain; default all of ``edges``); verification sees all of ``edges``.

    Each verified ellipse with a score of at least :data:`CLAIM_SCORE` claims its
    supporting edge points; a candidate whose own points are mostly claimed
    already is skipped, and so is a pair with an arc that is. Weaker ones claim
    nothing, so that a better candidate of the same edges still gets its turn
    (duplicates go later). Verification does not depend on the claims, so all
    candidates, single and pairs, are verified together first (:func:`_verify_all`);
    the claims then only decide which results count.
    """
    singles, pairs, thin = all_candidates(edges, arcs, edges if unexplained is None else unexplained,
                                          p["min_axis"], p["max_axis"])
    singles += thin
    results = _verify_all(singles + pairs, edges, p)
    claimed = np.zeros(len(edges), dtype=bool)
    found = _claiming(singles, results[:len(singles)], claimed)
    free = _mostly_free(arcs, claimed).tolist()
    open_pairs = [(c, r) for c, r in zip(pairs, results[len(singles):]) if all(free[k] for k in c.arcs)]
    found += _claiming([c for c, _ in open_pairs], [r for _, r in open_pairs], claimed)
    return found


def _claiming(candidates: list[Candidate], results: list, claimed: np.ndarray) -> list[tuple]:
    """The verified results of the candidates in order, each claiming its support (see :func:`_search`)."""
    out = []
    for cand, result in zip(candidates, results):
        # a candidate that did not verify neither claims nor counts, whatever the claims
        if result is None or 2 * np.count_nonzero(claimed[cand.ids]) > len(cand.ids):
            continue
        if result[1].score >= CLAIM_SCORE:
            claimed[result[1].ids] = True
        out.append(result)
    return out


def _mostly_free(arcs, claimed: np.ndarray) -> np.ndarray:
    """Per arc, whether at most half of its edge points are claimed."""
    if not arcs:
        return np.zeros(0, dtype=bool)
    sizes = np.array([len(arc.ids) for arc in arcs])
    owner = np.repeat(np.arange(len(arcs)), sizes)
    taken = np.bincount(owner, weights=claimed[np.concatenate([arc.ids for arc in arcs])], minlength=len(arcs))
    return 2 * taken <= sizes


def _verify_all(candidates: list[Candidate], edges: EdgeMap, p: dict) -> list:
    """Per candidate, (ellipse, support, candidate) or None: support collected loosely and
    refitted, then tightly and refitted (unless already complete), then checked.

    Each step runs on all the candidates still alive at once.
    """
    results = [None] * len(candidates)
    tol, ang = p["tolerance"], p["angle_tolerance"]
    live = [(k, cand.ellipse) for k, cand in enumerate(candidates)]
    for loose in (True, False):
        scale = (LOOSE_TOLERANCE, 1.5) if loose else (1.0, 1.0)
        supports = _supports(live, candidates, edges, scale[0] * tol, scale[1] * ang)
        kept = []
        for (k, ellipse), s in zip(live, supports):
            if s.score < 0.5 * p.get("cut_score", p["min_score"]) or len(s.ids) < 6:
                continue
            if not loose and s.score >= COMPLETE_SCORE:
                results[k] = (ellipse, s, candidates[k])
            else:
                kept.append((k, s))
        live = _refitted(kept, edges, p)
    for (k, ellipse), s in zip(live, _supports(live, candidates, edges, tol, ang)):
        if s.score >= p["min_score"] and s.coverage >= p["min_coverage"] and len(s.ids) >= 6:
            results[k] = verified(ellipse, s, candidates[k], p)
    return results


def _supports(live, candidates, edges, tolerance, angle_tolerance):
    return support_many([e for _, e in live], [candidates[k].polarity for k, _ in live], edges,
                        tolerance, angle_tolerance)


def _refitted(supported, edges: EdgeMap, p: dict) -> list:
    """(index, ellipse) of the direct fits to the supporting points that are in the axis range."""
    if not supported:
        return []
    fits = direct_fits(np.take(edges.points, np.concatenate([s.ids for _, s in supported]), axis=0),
                       [len(s.ids) for _, s in supported], min_axis=p["min_axis"], max_axis=p["max_axis"], max_rms=None)
    return [(k, f[0]) for (k, _), f in zip(supported, fits) if f is not None]


#: Supporting points refitted together at most (blocks of whole ellipses), to bound memory.
FINAL_BLOCK_POINTS = 100_000


def _finals(found: list[tuple], edges: EdgeMap, p: dict, keyed: bool = False) -> list:
    """The detections: each found ellipse refitted to its supporting points (see
    :func:`_final_fits`), then checked for support and contrast, in blocks of at most
    :data:`FINAL_BLOCK_POINTS` supporting points; ``keyed``: (candidate, detection) pairs."""
    out, block, size = [], [], 0
    for f in found:
        if block and size + len(f[1].ids) > FINAL_BLOCK_POINTS:
            out += _finals_of_block(block, edges, p, keyed)
            block, size = [], 0
        block.append(f)
        size += len(f[1].ids)
    return out + _finals_of_block(block, edges, p, keyed)


def _finals_of_block(found: list[tuple], edges: EdgeMap, p: dict, keyed: bool) -> list:
    """:func:`_finals` of some found ellipses, all at once; slender ones are checked
    (:func:`~visionfit.detection.thin.slender_kept`) before their final fits, which are slow
    for them, and after."""
    found = [f for f in found if slender_kept(f[0], f[2].polarity, f[1].score, edges, p["min_axis"], CLAIM_SCORE)]
    if not found:
        return []
    fitted = _final_fits(found, edges, p)
    supports = support_many([f[0] for f in fitted], [f[4].polarity for f in fitted], edges,
                            p["tolerance"], p["angle_tolerance"])
    out = []
    for (final, result, method, points, cand), s in zip(fitted, supports):
        if s.score < p["min_score"] or not slender_kept(final, cand.polarity, s.score, edges, p["min_axis"], CLAIM_SCORE):
            continue
        contrast = median(np.take(edges.magnitude, s.ids)) / edges.thresholds[1]
        if contrast >= p["min_contrast"]:
            d = Detection(ellipse=final, score=s.score, coverage=s.coverage, polarity=cand.polarity,
                          contrast=contrast, points=points, fit=result, method=method, source=cand.source)
            out.append((cand, d) if keyed else d)
    return out


def _final_fits(found: list[tuple], edges: EdgeMap, p: dict) -> list[tuple]:
    """(ellipse, fit, method, points, candidate) of the final fits to the supporting points
    that succeed, lie close enough to their points and stay in the axis range, in order.

    The closed-form fits of one method run as one :func:`~visionfit.fit_many` batch; the
    geometric fits start from the verified ellipse.
    """
    methods = [p["fitter"] if p["fitter"] != "auto" else "fitzgibbon" if s.coverage >= FULL_COVERAGE
               else "geometric" for _, s, _ in found]
    points = [np.take(edges.points, s.ids, axis=0) for _, s, _ in found]
    results = [None] * len(found)
    for method in dict.fromkeys(methods):
        members = [k for k, m in enumerate(methods) if m == method]
        sets = [spread(points[k], p["max_fit_points"]) for k in members]
        if method == "geometric":      # from the verified ellipse, not from a new algebraic fit
            fits = fit_many(sets, method, normalize=True, init=[found[k][0] for k in members], xtol=FINAL_XTOL)
        else:
            fits = fit_many(sets, method, normalize=True)
        for k, result in zip(members, fits):
            results[k] = result
    good = [k for k, r in enumerate(results) if r.ellipse is not None
            and not r.rms_orthogonal > p["max_rms"]]
    finals = [results[k].ellipse for k in good]
    if p["correct_blur"]:
        finals = blur_corrected(finals, [points[k] for k in good], p["sigma"] ** 2 + GRADIENT_BLUR_VARIANCE)
    return [(final, results[k], methods[k], points[k], found[k][2]) for k, final in zip(good, finals)
            if in_axis_range(final, p["min_axis"], p["max_axis"])]
