"""Many fits at once: :func:`fit_many`.

The closed-form methods run vectorised over all point sets (see
:mod:`visionfit.fitting.many.scatter`): the inputs are concatenated once, and validation,
centring, the sums of monomials and the factors made from them, the solves,
classification and geometry are whole-array operations on stacks of sets of
similar size. The results are :class:`StackedFitResult` objects that read
their values from those arrays and build their conic and ellipse only when
asked. Sets that a vectorised screen cannot clear (non-finite values, too few
points, near-collinear or repeated points, huge offsets, a failed rank test)
are handed to :func:`visionfit.fit` one by one, so every set gets exactly the
single-fit answer or error. The iterative fits loop over :func:`visionfit.fit`,
except the geometric ones, whose runs go in lockstep with the per-point work of all
sets shared (:mod:`visionfit.fitting.many.lockstep`).
"""

from __future__ import annotations

import math

import numpy as np

from ..._arrays import positions_in_segments, segment_starts
from ...errors import FitError
from ...geometry.conic_arrays import central_geometry_stack, classify_stack
from ...geometry.ellipse_distance import _closest_on_canonical
from ...geometry.hyperbola import hyperbola_distance
from ..geometric import _foot_newton
from ..registry import (
    _ITERATIVE_OPTIONS,
    MAX_COORDINATE,
    MAX_RAW_OFFSET_RATIO,
    METHODS,
    MIN_RAW_RADIUS,
    FitResult,
    _checked,
    fit,
    is_complex,
)
from ..statistical import STATISTICAL_FITTERS
from ..validation import check_normalize, has_masked_values, paton_raw_unclear
from .lockstep import geometric_in_lockstep
from .moments import (
    centred_moments,
    cholesky_entries,
    normalised,
    scatter_entries,
    take_entries,
    triangular_times,
    upper_matrix,
)
from .results import IN_STACK, FitResults, SolvedStack
from .scatter import (
    _LINEAR_FIRST,
    FRAME_FREE,
    STACKED_METHODS,
    fitzgibbon_entries,
    raw_monomial_map,
    solve_hyper,
    solve_stack,
    solve_taubin,
    to_caller_frame,
)

ERROR_STATUS = "error"


def fit_many(point_sets, method: str = "fitzgibbon", *, normalize: bool | None = None,
             errors: str = "report", residuals: bool = True, **options) -> FitResults:
    """Fit every point set with one method; the same answers as :func:`fit` one by one.

    Parameters
    ----------
    point_sets : iterable of array_like, each (N_k, 2)
        The sets may have different sizes.
    method, normalize, **options
        As for :func:`visionfit.fit` (options only for the iterative methods). ``init``
        may also give one start per set: a list or tuple as long as the sets.
    errors : {"report", "raise"}
        What a set that cannot be fitted produces. "report" (default): a
        :class:`FitResult` with ``status == "error"``, ``kind == "none"``, no
        conic and the FitError's text as ``message``; the other sets are not
        affected. "raise": the first such set raises its FitError, its index
        prepended to the message.
    residuals : bool
        Whether the closed-form results offer ``rms_orthogonal`` (exact
        point-to-curve distances). They are computed, for every set of a stack
        at once, the first time one of them is read; False leaves them NaN and
        lets the results drop the points (sets refitted one by one, see
        below, still get them).

    Returns
    -------
    FitResults
        A sequence of one :class:`FitResult` per input set, in order (indexed,
        iterated and compared as a list), with the ellipses of all sets as
        columns: ``centers``, ``semi_axes``, ``angles``, ``status`` and
        ``to_opencv()`` (see :class:`~visionfit.fitting.many.results.FitResults`).

    Raises
    ------
    FitError
        An unknown method, option or ``errors`` value; with ``errors="raise"``,
        the first set that cannot be fitted.

    Notes
    -----
    The closed-form methods are vectorised: each set's normalised design
    matrix is reduced to a 6x6 triangular factor from its scatter matrix (Cholesky of
    ``D^T D``, from the sums of :func:`visionfit.fitting.many.moments.centred_moments`), and every method
    is solved from those factors for all sets at once. Forming ``D^T D``
    squares the condition number, so sets whose factor is poorly conditioned
    (exact or nearly exact points, near-degenerate sets), and any set a
    vectorised check cannot clear, are fitted by :func:`fit` itself. The
    results of the vectorised path are :class:`StackedFitResult` objects:
    read-only FitResults whose conic is built when first read, and the
    ellipses (and residuals) of a whole stack when the first is read (with
    residuals=True a stack keeps its points, for the residuals, as long as
    one of its results is alive).
    The invariant methods (gander, bookstein, fitzgibbon) are solved in
    normalised coordinates whatever ``normalize`` says (their answer is the
    same, up to rounding), after the single fit's offset guard when it is off
    (:data:`~visionfit.fitting.validation.MAX_RAW_OFFSET_RATIO`), so a set
    :func:`fit` refuses is refused here too; ``normalized`` in the results
    reports what was asked. Answers agree with :func:`fit` to about 1e-8
    relative (raw fits to the 5e-8 the guard allows).

    The iterative methods are fitted one set at a time, except the geometric
    fit: its runs go in lockstep, sharing the per-point work of each iteration
    (:mod:`visionfit.fitting.many.lockstep`), with exactly the single fits' answers.

    Examples
    --------
    >>> import visionfit
    >>> sets = [visionfit.Ellipse((0, 0), (5, 3), 0.2).sample(12), [[0, 0], [1, 1]]]
    >>> [r.status for r in visionfit.fit_many(sets, "fitzgibbon")]
    ['solved', 'error']
    >>> [round(v, 6) for v in visionfit.fit_many(sets[:1], "hyper")[0].ellipse.semi_axes]
    [5.0, 3.0]
    """
    if method not in METHODS:
        raise FitError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    if errors not in ("report", "raise"):
        raise FitError(f"errors must be 'report' or 'raise', got {errors!r}")
    check_normalize(normalize)
    sets = _listed(point_sets)
    if method in _ITERATIVE_OPTIONS:
        return _fit_iterative(sets, method, normalize, errors, options)
    if options:
        raise FitError(f"{method}: unexpected options {sorted(options)}")
    if method not in STACKED_METHODS:
        return FitResults([_fit_one(i, points, method, normalize, errors, {}) for i, points in enumerate(sets)])
    answered = np.zeros(len(sets), bool)
    stacks: list = []
    for members, Q, mask, n in _stacks(*_gather(sets)):
        try:
            _fit_stack(method, normalize, residuals, Q, mask, n, members, answered, stacks)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError, OverflowError):
            pass                       # left to the single fit, which says what went wrong
    results: list = [IN_STACK] * len(sets)
    for i in np.nonzero(~answered)[0].tolist():
        results[i] = _fit_one(i, sets[i], method, normalize, errors, {})
    return FitResults(results, stacks)


def _listed(point_sets) -> list:
    """The point sets as a list; a FitError for a number or a string instead of sets."""
    if isinstance(point_sets, (str, bytes)):
        raise FitError(f"point_sets must be an iterable of point sets, got a {type(point_sets).__name__}")
    try:
        return list(point_sets)
    except TypeError:
        raise FitError(f"point_sets must be an iterable of point sets, got {type(point_sets).__name__}") from None


def _fit_iterative(sets, method, normalize, errors, options) -> FitResults:
    """The iterative fits, ``init`` shared or one per set; the geometric ones in lockstep."""
    _checked(method, {k: v for k, v in options.items() if k != "init"})    # a bad option is no set's fault
    init = options.get("init")
    if isinstance(init, (list, tuple)):
        if len(init) != len(sets):
            raise FitError(f"{method}: init has {len(init)} entries for {len(sets)} point sets")
        per_set = [{**options, "init": start} for start in init]
    else:
        per_set = [options] * len(sets)
    results = [None] * len(sets)
    if method == "geometric":
        results = geometric_in_lockstep(sets, True if normalize is None else bool(normalize), per_set)
    return FitResults([r if r is not None else _fit_one(i, sets[i], method, normalize, errors, per_set[i])
                       for i, r in enumerate(results)])


def _fit_one(index, points, method, normalize, errors, options) -> FitResult:
    try:
        return fit(points, method, normalize=normalize, **options)
    except FitError as exc:
        if errors == "raise":
            raise FitError(f"point set {index}: {exc}") from None
        return FitResult(method=method, conic=None, kind="none", ellipse=None,
                         rms_algebraic=math.nan, rms_orthogonal=math.nan,
                         n_points=_length(points), normalized=bool(normalize), converged=False,
                         status=ERROR_STATUS, message=str(exc))


def _length(points) -> int:
    try:
        return len(points)
    except TypeError:
        return 0


def _gather(sets):
    """(flat, offsets, sizes, fast): the points of every set that is a numeric (N >= 5, 2)
    array (or an OpenCV contour, (N, 1, 2)), in one float (P, 2) array, where each set
    starts in it and its size; ``fast`` lists those sets. The others are left to the
    single fit."""
    flat = _concatenated(sets)
    if flat is None:
        sets = [_as_contour_points(s) for s in sets]
        flat = _concatenated(sets)
    if flat is not None:
        sizes = np.fromiter(map(len, sets), np.intp, len(sets))
        return flat, segment_starts(sizes), sizes, np.nonzero(sizes >= 5)[0]
    arrays = [_as_float(s) for s in sets]
    fast = [i for i, a in enumerate(arrays) if a is not None and a.ndim == 2 and a.shape[1] == 2
            and a.shape[0] >= 5]
    sizes = np.zeros(len(sets), np.intp)
    sizes[fast] = [len(arrays[i]) for i in fast]
    flat = np.concatenate([arrays[i] for i in fast]) if fast else np.zeros((0, 2))
    offsets = np.zeros(len(sets), np.intp)
    offsets[fast] = segment_starts(sizes[fast])
    return flat, offsets, sizes, np.array(fast, np.intp)


def _as_contour_points(points):
    """An OpenCV contour, shape (N, 1, 2), as its (N, 2) points; anything else unchanged."""
    if isinstance(points, np.ndarray) and points.ndim == 3 and points.shape[1:] == (1, 2):
        return points.reshape(-1, 2)
    return points


def _concatenated(sets):
    """All sets as one float (P, 2) array when each is an (N, 2) array of numbers (or
    each an OpenCV contour), else None."""
    if not sets:
        return None
    try:
        flat = np.concatenate(sets)
    except (TypeError, ValueError):
        return None
    if isinstance(flat, np.ma.MaskedArray):     # a masked set among them: each is looked at (_as_float)
        return None
    if flat.ndim == 3 and flat.shape[1:] == (1, 2):
        flat = flat.reshape(-1, 2)
    if flat.ndim != 2 or flat.shape[1] != 2 or flat.dtype.kind not in "biuf":
        return None
    return flat.astype(float, copy=False)


def _as_float(points):
    if is_complex(points) or has_masked_values(points):     # left to the single fit, which says why
        return None
    try:
        return np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        return None


#: Most padded points in one stack (bounds the temporaries).
STACK_POINTS = 1 << 18

#: A batch whose sets fit in this many padded points forms a single stack.
SMALL_BATCH_POINTS = 1 << 13


def _stacks(flat, offsets, sizes, indices):
    """(members, Q, mask, sizes): the sets grouped by size (within a power of two; all in
    one when they fit in :data:`SMALL_BATCH_POINTS`) into zero-padded (K, width, 2)
    stacks; runs of equal-size sets are views of ``flat``."""
    if not len(indices):
        return
    keys = np.ceil(np.log2(sizes[indices])).astype(int)
    if len(indices) * int(sizes[indices].max()) <= SMALL_BATCH_POINTS:
        keys[:] = 0      # padding a small batch costs less than a second stack
    for key in np.unique(keys):
        group = indices[keys == key]
        width = max(int(sizes[group].max()), 6)
        per = max(1, STACK_POINTS // width)
        for lo in range(0, len(group), per):
            members = group[lo:lo + per]
            nb, start = sizes[members], offsets[members]
            if np.all(nb == width) and np.all(np.diff(start) == width):
                Q = flat[start[0]:start[0] + width * len(members)].reshape(len(members), width, 2)
                yield members, Q, np.ones(Q.shape[:2], bool), nb
                continue
            rows = np.repeat(np.arange(len(members)), nb)
            cols = positions_in_segments(nb)
            Q = np.zeros((len(members), width, 2))
            Q[rows, cols] = flat[np.repeat(start, nb) + cols]
            mask = np.zeros((len(members), width), bool)
            mask[rows, cols] = True
            yield members, Q, mask, nb


def _fit_stack(method, normalize, residuals, Q, mask, n, index, answered, stacks) -> None:
    """Fit one stack of padded sets, marking as ``answered`` every set it can vouch for
    (its solved stack goes to ``stacks``)."""
    with np.errstate(all="ignore"):
        K, width = mask.shape
        padded = not np.all(n == width)
        # hyper's leverage terms take sums of monomials to degree 6, the others to 4
        centroid, sums = centred_moments(Q, mask if padded else None, 6 if method == "hyper" else 4)
        radius = np.sqrt((sums[3] + sums[5]) / n)          # the sums of x^2 and y^2
        cx, cy = centroid.T
        bad = ~np.isfinite(cx + cy) | ~(radius > 0) | ~np.isfinite(radius)
        bad |= np.maximum(np.abs(cx), np.abs(cy)) + np.sqrt(n) * radius > MAX_COORDINATE
        radius = np.where(bad, 1.0, radius)
        frame = _frame(method, normalize)
        if frame != "normalised":        # the single fit's guard, solved normalised or not
            offset = np.hypot(centroid[:, 0], centroid[:, 1])
            bad |= (radius < MIN_RAW_RADIUS) | (offset > MAX_RAW_OFFSET_RATIO * radius)
            if method == "paton":
                bad |= paton_raw_unclear(offset, radius)
        sums = normalised(sums, radius)
        r, ok = cholesky_entries(scatter_entries(sums))
        live = np.nonzero(ok & ~bad)[0]         # the others never reach the stacked solvers
        if not len(live):
            return
        if len(live) < K:
            Q, mask, n, index = Q[live], mask[live], n[live], index[live]
            centroid, radius, sums, r = centroid[live], radius[live], sums[:, live], take_entries(r, live)
        coeffs, ok = _solved(method, frame, Q, mask, centroid, radius, sums, r)
        if frame == "raw":
            L = raw_monomial_map(centroid, radius)
            caller, ref = coeffs, np.einsum("kji,kj->ki", L, coeffs)
        else:
            ref = coeffs
            caller = to_caller_frame(ref, centroid, radius)
        ok &= np.isfinite(_row_sums(caller) + _row_sums(ref))      # no NaN or infinity in either
        # D_raw a = D_norm L^T a, and L^T caller = ref: the residual of the unit-norm caller
        # coefficients is R ref / ||caller||
        linear_first = ref.T[_LINEAR_FIRST]
        residual2 = sum(row * row for row in triangular_times(r, linear_first))
        ref_norm = np.sqrt(np.einsum("ki,ki->k", ref, ref))
        unit = ref / ref_norm[:, None]
        kinds = classify_stack(unit)
        if method == "fitzgibbon":          # its non-ellipses get the single fit's FitError
            ok &= kinds == "ellipse"
        sel = np.nonzero(ok)[0]
        if not len(sel):
            return
        if len(sel) < len(ok):
            caller, ref, n, centroid, radius = caller[sel], unit[sel], n[sel], centroid[sel], radius[sel]
            residual2, kinds = residual2[sel], kinds[sel]
        else:
            ref = unit
        rms_alg = np.sqrt(residual2 / (np.einsum("ki,ki->k", caller, caller) * n))
        center, axes, angle = central_geometry_stack(ref, kinds)
        center = centroid + radius[:, None] * center
        axes = axes * radius[:, None]
        rms_orth = np.full(len(sel), math.nan)
        if residuals:
            every = len(sel) == len(Q)
            rms_orth = _deferred_residuals(Q if every else Q[sel], mask if every else mask[sel], n, kinds,
                                           center, axes, angle)
    _wrap_results(method, frame == "normalised" or bool(normalize), caller, ref, centroid, radius,
                  n, kinds, center, axes, angle, rms_alg, rms_orth, index[sel], answered, stacks)


def _solved(method, frame, Q, mask, centroid, radius, sums, r):
    """(coeffs, ok) of one method for the live sets of a stack: in the raw frame when
    ``frame`` is "raw", else in the normalised one."""
    if method == "fitzgibbon":          # the caller checks that the coefficients are finite
        return fitzgibbon_entries(r)
    if method == "hyper":
        return solve_hyper(Q, mask, centroid, radius, r, sums)
    if method == "taubin":
        return solve_taubin(r, sums)
    return solve_stack(method, upper_matrix(r), raw_monomial_map(centroid, radius) if frame == "raw" else None)


def _row_sums(a: np.ndarray) -> np.ndarray:
    """The sum of each row of a (K, 6) array (numpy's own loop: no threaded BLAS)."""
    return np.einsum("ki->k", a)


def _frame(method, normalize) -> str:
    """Where a stack is solved: "normalised" (asked for, or always), "either"
    (invariant: same answer in any frame, solved normalised) or "raw"."""
    if bool(normalize) or method in STATISTICAL_FITTERS:
        return "normalised"
    return "either" if method in FRAME_FREE else "raw"


def _wrap_results(method, normalized, caller, ref, centroid, radius, n, kinds, center, axes, angle,
                  rms_alg, rms_orth, targets, answered, stacks) -> None:
    """Mark the sets ``targets`` (an index array) as answered by one solved stack (their
    results are made when first read, see :class:`~.results.FitResults`)."""
    caller.setflags(write=False)
    stack = SolvedStack(method, normalized, caller, ref, centroid, radius, n, kinds, center, axes,
                        angle, rms_alg, rms_orth)
    answered[targets] = True
    stacks.append((stack, targets.tolist()))


# --- residuals of stacks -------------------------------------------------------------------

def _deferred_residuals(Q, mask, n, kinds, center, axes, angle):
    """A function computing :func:`_rms_orthogonal` of the stack when first called."""
    def compute():
        with np.errstate(all="ignore"):
            return _rms_orthogonal(Q, mask, n, kinds, center, axes, angle)
    return compute


def _rms_orthogonal(Q, mask, n, kinds, center, axes, angle) -> np.ndarray:
    """RMS exact orthogonal distance of each padded set to its ellipse or hyperbola."""
    out = np.full(len(n), np.nan)
    ell = np.nonzero(kinds == "ellipse")[0]
    if len(ell):
        c, s = np.cos(angle[ell])[:, None], np.sin(angle[ell])[:, None]
        dx = Q[ell, :, 0] - center[ell, :1]
        dy = Q[ell, :, 1] - center[ell, 1:]
        u0, u1 = np.abs(c * dx + s * dy).ravel(), np.abs(-s * dx + c * dy).ravel()
        shape = dx.shape
        a = np.broadcast_to(axes[ell, :1], shape).ravel()
        b = np.broadcast_to(axes[ell, 1:], shape).ravel()
        # warm Newton from the study's angle, validated; the bracketed solver for the rest
        t, done, _, _ = _foot_newton(np.column_stack([u0, u1]), a, b, np.arctan2(u1 / b, u0 / a))
        foot = np.column_stack([a * np.cos(t), b * np.sin(t)])
        rest = ~done
        if np.any(rest):
            foot[rest] = _closest_on_canonical(u0[rest], u1[rest], a[rest], b[rest])
        d2 = (u0 - foot[:, 0]) ** 2 + (u1 - foot[:, 1]) ** 2
        out[ell] = np.sqrt(np.sum(d2.reshape(shape) * mask[ell], axis=1) / n[ell])
    for k in np.nonzero(kinds == "hyperbola")[0]:
        dist = hyperbola_distance(Q[k][mask[k]], center[k], axes[k], angle[k])
        out[k] = math.sqrt(float(np.mean(dist**2)))
    return out
