"""Many fits at once: :func:`fit_many`.

The closed-form methods run vectorised over all point sets (see
:mod:`visionfit.stacked`): validation, centring, the QR factors, the solves,
classification, geometry and residuals are whole-array operations; Python
only loops over size buckets and, at the end, to wrap each answer in a
:class:`~visionfit.FitResult`. Sets that a vectorised screen cannot clear
(non-finite values, too few points, near-collinear or repeated points, huge
offsets, a failed rank test) are handed to :func:`visionfit.fit` one by one,
so every set gets exactly the single-fit answer or error. The geometric and
sampson fits loop over :func:`visionfit.fit`.
"""

from __future__ import annotations

import math

import numpy as np

from .conic import DEGENERATE_TOL, PARABOLA_TOL, Conic
from .ellipse import Ellipse, _closest_on_canonical
from .errors import FitError
from .geometric import _foot_newton
from .fitting import (MAX_COORDINATE, MAX_RAW_OFFSET_RATIO, METHODS, MIN_RAW_RADIUS, FitResult,
                      _ITERATIVE_OPTIONS, fit)
from .hyperbola import hyperbola_distance
from .stacked import (FRAME_FREE, STANDARD_ORDER, moment_factor, raw_monomial_map, solve_stack,
                      solve_statistical)
from .statistical import STATISTICAL_FITTERS

ERROR_STATUS = "error"


def fit_many(point_sets, method: str = "fitzgibbon", *, normalize: bool | None = None,
             errors: str = "report", residuals: bool = True, **options) -> list[FitResult]:
    """Fit every point set with one method; the same answers as :func:`fit` one by one.

    Parameters
    ----------
    point_sets : iterable of array_like, each (N_k, 2)
        The sets may have different sizes.
    method, normalize, **options
        As for :func:`visionfit.fit` (options only for the iterative methods).
    errors : {"report", "raise"}
        What a set that cannot be fitted produces. "report" (default): a
        :class:`FitResult` with ``status == "error"``, ``kind == "none"``, no
        conic and the FitError's text as ``message``; the other sets are not
        affected. "raise": the first such set raises its FitError, its index
        prepended to the message.
    residuals : bool
        Compute ``rms_orthogonal`` (exact point-to-curve distances, the most
        expensive part of a batch). False leaves it NaN for the closed-form
        methods (sets refitted one by one, see below, still get it).

    Returns
    -------
    list of FitResult
        One per input set, in order.

    Raises
    ------
    FitError
        An unknown method, option or ``errors`` value; with ``errors="raise"``,
        the first set that cannot be fitted.

    Notes
    -----
    The closed-form methods are vectorised: each set's normalised design
    matrix is reduced to a 6x6 triangular factor from its moments (Cholesky of
    ``D^T D``, see :func:`visionfit.stacked.moment_factor`), and every method
    is solved from those factors for all sets at once. Forming ``D^T D``
    squares the condition number, so sets whose factor is poorly conditioned
    (exact or nearly exact points, near-degenerate sets), and any set a
    vectorised check cannot clear, are fitted by :func:`fit` itself. The
    invariant methods (gander, bookstein, fitzgibbon) are solved in
    normalised coordinates whatever ``normalize`` says (their answer is the
    same, up to rounding); ``normalized`` in the results reports what was
    asked. Answers agree with :func:`fit` to about 1e-8 relative.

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
    sets = list(point_sets)
    if method in _ITERATIVE_OPTIONS:
        return [_fit_one(i, s, method, normalize, errors, options) for i, s in enumerate(sets)]
    if options:
        raise FitError(f"{method}: unexpected options {sorted(options)}")
    results: list = [None] * len(sets)
    fast, arrays = _shape_screen(sets)
    for members, Q, mask in _stacks(fast, arrays):
        _fit_stack(method, normalize, residuals, Q, mask, members, results)
    for i, r in enumerate(results):
        if r is None:
            results[i] = _fit_one(i, sets[i], method, normalize, errors, {})
    return results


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


def _shape_screen(sets):
    """Indices of sets that are float (N >= 5, 2) arrays, and the converted arrays."""
    arrays, fast = [], []
    for i, s in enumerate(sets):
        try:
            a = np.asarray(s, dtype=float)
        except (TypeError, ValueError):
            a = None
        arrays.append(a)
        if a is not None and a.ndim == 2 and a.shape[1] == 2 and a.shape[0] >= 5:
            fast.append(i)
    return fast, arrays


#: Most padded points in one stack (bounds the temporaries).
STACK_POINTS = 1 << 16


def _stacks(indices, arrays):
    """(members, Q, mask): the sets grouped by size (within a power of two) into
    zero-padded (K, width, 2) stacks; equal sizes are stacked without padding."""
    if not indices:
        return
    sizes = np.array([len(arrays[i]) for i in indices])
    keys = np.ceil(np.log2(sizes)).astype(int)
    for key in np.unique(keys):
        group = np.asarray(indices)[keys == key]
        gsizes = sizes[keys == key]
        width = max(int(gsizes.max()), 6)
        per = max(1, STACK_POINTS // width)
        for lo in range(0, len(group), per):
            members, nb = group[lo:lo + per], gsizes[lo:lo + per]
            if np.all(nb == width):
                Q = np.stack([arrays[i] for i in members])
                yield members, Q, np.ones(Q.shape[:2], bool)
                continue
            rows = np.repeat(np.arange(len(members)), nb)
            cols = np.arange(int(nb.sum())) - np.repeat(np.cumsum(nb) - nb, nb)
            Q = np.zeros((len(members), width, 2))
            Q[rows, cols] = np.concatenate([arrays[i] for i in members])
            mask = np.zeros((len(members), width), bool)
            mask[rows, cols] = True
            yield members, Q, mask


def _fit_stack(method, normalize, residuals, Q, mask, index, results) -> None:
    """Fit one stack of padded sets, writing a FitResult for every set it can vouch for."""
    with np.errstate(all="ignore"):
        n = mask.sum(axis=1)
        sums = Q.sum(axis=1)
        bad = ~np.all(np.isfinite(sums), axis=1)
        centroid = np.where(bad[:, None], 0.0, sums / n[:, None])
        cx = (Q[..., 0] - centroid[:, :1]) * mask
        cy = (Q[..., 1] - centroid[:, 1:]) * mask
        radius = np.sqrt(np.sum(cx * cx + cy * cy, axis=1) / n)
        bad |= ~(radius > 0) | ~np.isfinite(radius)
        bad |= np.max(np.abs(centroid), axis=1) + np.sqrt(n) * radius > MAX_COORDINATE
        radius = np.where(bad, 1.0, radius)
        frame = _frame(method, normalize)
        if frame == "raw":
            offset = np.hypot(centroid[:, 0], centroid[:, 1])
            bad |= (radius < MIN_RAW_RADIUS) | (offset > MAX_RAW_OFFSET_RATIO * radius)
        Rp, ok = moment_factor(cx, cy, mask, radius)
        ok &= ~bad
        L = raw_monomial_map(centroid, radius)
        if method in STATISTICAL_FITTERS:
            coeffs = np.full((len(n), 6), np.nan)
            live = np.nonzero(ok)[0]
            if len(live):
                q = np.stack([cx[live], cy[live]], axis=-1) / radius[live, None, None]
                coeffs[live], solved = solve_statistical(method, q, mask[live])
                ok[live] &= solved
        else:
            coeffs, solved = solve_stack(method, Rp, L if frame == "raw" else None)
            ok &= solved
        if frame == "raw":
            caller, ref = coeffs, np.einsum("kji,kj->ki", L, coeffs)
        else:
            ref = coeffs
            caller = np.einsum("kji,kj->ki", raw_monomial_map(-centroid / radius[:, None], 1.0 / radius), ref)
        ok &= np.all(np.isfinite(caller), axis=1) & np.all(np.isfinite(ref), axis=1)
        sel = np.nonzero(ok)[0]
        if not len(sel):
            return
        caller, ref, n, centroid, radius = caller[sel], ref[sel], n[sel], centroid[sel], radius[sel]
        ref = ref / np.linalg.norm(ref, axis=1, keepdims=True)
        unit = caller / np.linalg.norm(caller, axis=1, keepdims=True)
        M = Rp[sel][:, :, STANDARD_ORDER] @ np.swapaxes(L[sel], 1, 2)
        rms_alg = np.linalg.norm(np.einsum("kij,kj->ki", M, unit), axis=1) / np.sqrt(n)
        kinds = classify_stack(ref)
        center, axes, angle = central_geometry_stack(ref, kinds)
        center = centroid + radius[:, None] * center
        axes = axes * radius[:, None]
        rms_orth = np.full(len(sel), np.nan)
        if residuals:
            rms_orth = _rms_orthogonal(Q[sel], mask[sel], n, kinds, center, axes, angle)
    _wrap_results(method, frame == "normalised" or bool(normalize), caller, ref, centroid, radius,
                  n, kinds, center, axes, angle, rms_alg, rms_orth, [index[k] for k in sel], results)


def _frame(method, normalize) -> str:
    """Where a stack is solved: "normalised" (asked for, or always), "either"
    (invariant: same answer in any frame, solved normalised) or "raw"."""
    if bool(normalize) or method in STATISTICAL_FITTERS:
        return "normalised"
    return "either" if method in FRAME_FREE else "raw"


def _wrap_results(method, normalized, caller, ref, centroid, radius, n, kinds, center, axes, angle,
                  rms_alg, rms_orth, targets, results) -> None:
    caller.setflags(write=False)
    origins = [tuple(c) for c in centroid.tolist()]
    columns = zip(origins, center.tolist(), axes.tolist(), angle.tolist(), rms_alg.tolist(),
                  rms_orth.tolist(), radius.tolist(), n.tolist(), kinds.tolist(), targets)
    for k, (origin, cen, ax, ang, ra, ro, sc, npts, kind, target) in enumerate(columns):
        conic = Conic._trusted(caller[k], origin, sc, ref[k])
        ellipse = Ellipse._trusted(tuple(cen), tuple(ax), ang) if kind == "ellipse" else None
        results[target] = FitResult(method, conic, kind, ellipse, ra, ro, npts, normalized)


# --- classification, geometry and residuals of stacks (mirroring visionfit.conic) -----------

def classify_stack(a) -> np.ndarray:
    """:func:`visionfit.conic.classify` for unit-norm coefficient rows."""
    A, B, C, D, E, F = a.T
    quad = A * A + B * B / 2 + C * C
    mats = np.stack([np.column_stack([A, B / 2, D / 2]), np.column_stack([B / 2, C, E / 2]),
                     np.column_stack([D / 2, E / 2, F])], axis=1)
    disc = B * B - 4 * A * C
    with np.errstate(divide="ignore", invalid="ignore"):
        f0 = _central_constant(a)
    kinds = np.where(disc > 0, "hyperbola", np.where(f0 * (A + C) < 0, "ellipse", "degenerate"))
    kinds = np.where((quad == 0) | (np.abs(disc) <= PARABOLA_TOL * quad), "parabola", kinds)
    return np.where(np.abs(np.linalg.det(mats)) <= DEGENERATE_TOL, "degenerate", kinds)


def _center(a):
    A, B, C, D, E, _ = a.T
    den = 4 * A * C - B * B
    return np.column_stack([(B * E - 2 * C * D) / den, (B * D - 2 * A * E) / den])


def _central_constant(a):
    center = _center(a)
    return a[:, 5] + (a[:, 3] * center[:, 0] + a[:, 4] * center[:, 1]) / 2


def _wrap(angle):
    w = np.fmod(angle, math.pi)
    w = np.where(w < 0, w + math.pi, w)
    return np.where(w >= math.pi, 0.0, w)


def central_geometry_stack(a, kinds):
    """Centre, semi-axes and angle (the reference frame) of each central conic; NaN otherwise."""
    central = (kinds == "ellipse") | (kinds == "hyperbola")
    a = np.where(central[:, None], a, np.array([1.0, 0, 1, 0, 0, -1]))
    A, B, C = a[:, 0], a[:, 1], a[:, 2]
    center, f0 = _center(a), _central_constant(a)
    alpha = 0.5 * np.arctan2(B, A - C)
    r = np.hypot(A - C, B)
    det2 = A * C - B * B / 4
    with np.errstate(divide="ignore", invalid="ignore"):
        plus = A + C >= 0
        a1 = np.where(plus, (A + C + r) / 2, 0.0)
        c1 = np.where(plus, np.where(a1 != 0, det2 / a1, 0.0), (A + C - r) / 2)
        a1 = np.where(plus, a1, np.where(c1 != 0, det2 / c1, 0.0))
        s1, s2 = -f0 / a1, -f0 / c1
        ell = kinds == "ellipse"
        e1, e2 = np.sqrt(np.where(ell, s1, 1.0)), np.sqrt(np.where(ell, s2, 1.0))
        h_first = s1 > 0
        h1 = np.sqrt(np.abs(np.where(h_first, s1, s2)))
        h2 = np.sqrt(np.abs(np.where(h_first, s2, s1)))
    major_first = np.where(ell, e1 >= e2, h_first)
    axes = np.where(ell[:, None], np.column_stack([np.maximum(e1, e2), np.minimum(e1, e2)]),
                    np.column_stack([h1, h2]))
    angle = _wrap(np.where(major_first, alpha, alpha + math.pi / 2))
    nan = ~central
    center[nan], axes[nan] = np.nan, np.nan
    return center, axes, np.where(nan, np.nan, angle)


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
        t, done = _foot_newton(np.column_stack([u0, u1]), a, b, np.arctan2(u1 / b, u0 / a))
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
