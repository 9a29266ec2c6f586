"""One entry point for every fitting method: :func:`fit`, returning a :class:`FitResult`."""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from ..errors import ConicError, FitError
from ..geometry.conic_algebra import _central_geometry, classify, wrap_angle
from ..geometry.conics import Conic, Ellipse
from . import lean
from .algebraic import ALGEBRAIC_FITTERS, fit_fitzgibbon, no_ellipse_through
from .geometric import SOLVERS, fit_geometric_ellipse, rms_radius
from .geometric_small import SMALL_N, fit_small
from .jeffreys import fit_jeffreys_ellipse
from .lean import caller_coefficients
from .lean_methods import LEAN_METHODS, lean_fit
from .result import FitResult, LazyFitResult, _kept, ellipse_conic  # noqa: F401  (FitResult: its home for many of its readers)
from .runaway import settled
from .sampson import fit_sampson_ellipse
from .statistical import STATISTICAL_FITTERS
from .uncertainty import (
    bound_at_fit,
    fit_covariance,
    residual_sigma,
    solution_parameters,
)
from .validation import (  # noqa: F401  (re-exported: fit_many and crosscheck read them here)
    COLLINEAR_TOL,
    MAX_COORDINATE,
    MAX_RAW_OFFSET_RATIO,
    MIN_RAW_RADIUS,
    _offset_guard,
    as_points,
    check_fittable,
    check_normalize,
    check_options,
    is_complex,
)

#: The study's six methods.
STUDY_METHODS = ("paton", "rosin", "gander", "bookstein", "fitzgibbon", "geometric")

#: Every method: the study's six, then the statistically motivated ones.
METHODS = STUDY_METHODS + ("taubin", "hyper", "sampson", "jeffreys")

#: Methods whose answer does not change when the points are moved rigidly.
INVARIANT_METHODS = ("gander", "bookstein", "fitzgibbon", "geometric", "taubin", "hyper", "sampson",
                     "jeffreys")

#: The most accurate method for users who measure, decided by scripts/bench_fit.py: the
#: lowest RMS error of cx, cy, a, b in all four regimes (full arc sigma 1: 1.005 x the KCR
#: bound; half arc sigma 0.5: 1.02; quarter arc sigma 0.1: 1.04; quarter arc sigma 0.5: 0.95,
#: where geometric and sampson reach 1.39 and cv2.fitEllipse 1.29). It trades a small bias on
#: short noisy arcs for a much lighter tail; "sampson" is the fastest first-order optimal fit.
RECOMMENDED_METHOD = "jeffreys"

#: Every closed-form fitter by name. The statistical ones always work in normalised coordinates.
CLOSED_FORM_FITTERS = {**ALGEBRAIC_FITTERS, **STATISTICAL_FITTERS}

def _algebraic_fit(pts, method, normalize, centroid, radius, called=None) -> Conic:
    fitter = CLOSED_FORM_FITTERS[method]
    normalised = normalize or method in STATISTICAL_FITTERS
    if not normalised:
        _offset_guard(method, centroid, radius, called)
    q = (pts - centroid) / radius
    if method == "fitzgibbon" and no_ellipse_through(q):     # decided in one frame for both
        raise FitError(_NO_ELLIPSE)
    if normalised:
        conic = Conic.from_reference(fitter(q), centroid, radius)
    else:
        conic = Conic(fitter(pts), origin=centroid, scale=radius)
    if method == "fitzgibbon" and conic.kind != "ellipse":
        raise FitError(f"fitzgibbon: the best conic with 4AC - B^2 = 1 is {_a(conic.kind)}, "
                       "not an ellipse (the points lie close to a degenerate conic)")
    return conic


_NO_ELLIPSE = ("fitzgibbon: the points lie on a line pair or two parallel lines (such as four "
               "collinear points and one more) or on a parabola, and no ellipse is closest to them")


def _a(kind: str) -> str:
    """The kind with its article: "an ellipse", "a degenerate conic"."""
    return {"ellipse": "an ellipse", "degenerate": "a degenerate conic"}.get(kind, f"a {kind}")


def _result(method, pts, conic, normalized, ellipse=None, rms_orthogonal=None, **extra) -> FitResult:
    """The result, its residuals computed when first read (``rms_orthogonal`` when not given)."""
    kind = conic.kind
    if ellipse is None and kind == "ellipse":
        ellipse = conic.to_ellipse()
    r = LazyFitResult(method=method, conic=conic, kind=kind, ellipse=ellipse, rms_algebraic=None,
                      rms_orthogonal=rms_orthogonal, n_points=len(pts), normalized=normalized, **extra)
    r._points = pts
    return r


def _start_ellipse(method, pts, centroid, radius, init, normalize, framed=None) -> tuple[Ellipse, str]:
    """The starting ellipse and the method that gave it (init None: hyper, else fitzgibbon;
    an Ellipse: that ellipse, "given"). ``framed``: the points' :func:`.lean.clear_frame`
    when they have one."""
    if isinstance(init, Ellipse):
        return init, "given"
    if init == "fitzgibbon" and normalize and framed is not None:
        start = _clear_fitzgibbon_start(pts, centroid, radius, framed)
        if start is not None:
            return start, init
    if init is None:
        hyper = _algebraic_fit(pts, "hyper", True, centroid, radius)
        if hyper.kind == "ellipse":
            return hyper.to_ellipse(), "hyper"
        return _fitzgibbon_start(method, pts, True, centroid, radius, f"hyper gives {_a(hyper.kind)}"), "fitzgibbon"
    if init not in CLOSED_FORM_FITTERS:
        raise FitError(f"{method}: init must be an Ellipse or one of {sorted(CLOSED_FORM_FITTERS)}, "
                       f"got {init!r}")
    if init == "fitzgibbon":
        return _fitzgibbon_start(method, pts, normalize, centroid, radius), init
    start = _algebraic_fit(pts, init, normalize, centroid, radius, called=method)
    if start.kind != "ellipse":
        raise FitError(f"{method}: the initial {init} fit is {_a(start.kind)}, not an ellipse; "
                       "start from fitzgibbon, which gives an ellipse whenever the points allow one")
    return start.to_ellipse(), init


#: Above this many points the fitzgibbon start is the frame's own fit (the general path's to
#: rounding; a second QR of the points would cost a tenth of a geometric fit on them).
_FRAMED_START = 4096


def _clear_fitzgibbon_start(pts, centroid, radius, framed) -> Ellipse | None:
    """The normalised fitzgibbon start, bit for bit the general path's up to
    :data:`_FRAMED_START` points, for points whose clear frame vouches that there is
    an ellipse through them (:func:`.lean.direct_fit` answers, so
    :func:`.algebraic.no_ellipse_through` is False): its ellipse from the reference
    coefficients, without the conic in the caller's coordinates. None: ask the
    general path."""
    ref = lean.direct_fit(framed, raw=False)
    if ref is None:
        return None
    if len(pts) > _FRAMED_START:
        ref, centroid, radius = np.array(ref), framed.centroid, framed.radius
    else:
        ref = fit_fitzgibbon((pts - centroid) / radius)
    if not np.all(np.isfinite(ref)) or not np.any(ref):
        return None
    unit = ref / np.linalg.norm(ref)
    if classify(unit) != "ellipse":
        return None
    (qx, qy), axes, angle = _central_geometry(unit, "ellipse")
    ox, oy, k = float(centroid[0]), float(centroid[1]), float(radius)
    return Ellipse((ox + k * qx, oy + k * qy), (axes[0] * k, axes[1] * k), angle)


def _fitzgibbon_start(method, pts, normalize, centroid, radius, before="") -> Ellipse:
    """Fitzgibbon's ellipse as a start, or a FitError that says why there is none."""
    try:
        return _algebraic_fit(pts, "fitzgibbon", normalize, centroid, radius).to_ellipse()
    except FitError as exc:
        also = f"{before}, and " if before else ""
        raise FitError(f"{method}: no starting ellipse: {also}{exc}") from None


def _iterative(method, pts, centroid, radius, *, init, normalize=True, solver="lm", framed=None, **options):
    e0, details = _iterative_start(method, pts, centroid, radius, init, normalize, solver, framed)
    if method == "geometric":
        options = {**options, "solver": solver, "frame": (centroid, radius)}
    if method == "jeffreys":     # from sampson's ellipse; none when sampson finds no finite one
        start = settled_fit("sampson", pts, fit_sampson_ellipse(pts, e0.center, e0.semi_axes, e0.angle), {})
        if start.status in ("unbounded", "degenerate"):
            return iterative_result(method, pts, normalize, details, start)
        e0 = Ellipse(start.center, start.semi_axes, start.angle)
    sol = settled_fit(method, pts, _ITERATIVE_FITTERS[method](pts, e0.center, e0.semi_axes, e0.angle, **options),
                      options)
    return iterative_result(method, pts, normalize, details, sol)


def settled_fit(method, pts, sol, options):
    """The iterative fit's answer ``sol`` under the one rule for a finite best ellipse
    (:func:`visionfit.fitting.runaway.settled`): restarted with the same options."""
    fitter = _ITERATIVE_FITTERS[method]

    def refit(previous):
        again = {**options, "sigma": previous.sigma} if method == "jeffreys" else options
        return fitter(pts, previous.center, previous.semi_axes, previous.angle, **again)

    return settled(sol, pts, refit)


_ITERATIVE_FITTERS = {"geometric": fit_geometric_ellipse, "sampson": fit_sampson_ellipse,
                      "jeffreys": fit_jeffreys_ellipse}


def _iterative_start(method, pts, centroid, radius, init, normalize, solver="lm", framed=None) -> tuple[Ellipse, dict]:
    """The starting ellipse of an iterative fit and the result's first details (init, solver)."""
    e0, init = _start_ellipse(method, pts, centroid, radius, init, normalize, framed)
    if method != "geometric":
        return e0, {"init": init}
    if solver not in SOLVERS:
        raise FitError(f"geometric: solver must be one of {SOLVERS}, got {solver!r}")
    return e0, {"init": init, "solver": solver}


def iterative_result(method, pts, normalize, details, sol) -> FitResult:
    """The FitResult of an iterative fit's solution ``sol`` to the points ``pts``."""
    details["cost"] = sol.cost
    ellipse = conic = None
    if sol.status not in ("unbounded", "degenerate"):    # raises the ConicError of non-finite parameters
        ellipse = Ellipse(sol.center, sol.semi_axes, sol.angle)
        conic = ellipse_conic(ellipse)
        sol = _too_thin_to_be_an_ellipse(sol, conic)
    message = sol.message
    if sol.status == "unbounded" and details.get("init") == "given":
        message += "; or the given starting ellipse is too far from the points (try the default start)"
    if sol.status == "max_iterations" and details.get("solver") == "gn":
        message += "; plain Gauss-Newton does not damp its steps, which can circle a minimum (solver='lm' does)"
    if sol.status == "unbounded" and details.get("solver") == "gn":
        message += "; or plain Gauss-Newton's undamped steps ran off (solver='lm' damps them)"
    common = dict(iterations=sol.iterations, status=sol.status, message=message,
                  converged=sol.converged, details=details)
    if sol.status in ("unbounded", "degenerate"):
        details["last_center"] = [float(v) for v in sol.center]
        details["last_semi_axes"] = [float(v) for v in sol.semi_axes]
        return FitResult(method=method, conic=None, kind="none", ellipse=None,
                         rms_algebraic=math.nan, rms_orthogonal=math.nan,
                         n_points=len(pts), normalized=normalize, **common)
    pending = None
    if method == "geometric":   # the solver's own feet: no second foot-point solve; the covariance when read
        covariance, rss = None, sol.cost
        sigma = residual_sigma(rss, len(pts))
        pending = _covariance_when_read(sol, ellipse, sigma)
    else:
        covariance, sigma, rss = fit_covariance(ellipse, pts)
    r = _result(method, pts, conic, normalize, ellipse=ellipse, rms_orthogonal=math.sqrt(rss / len(pts)),
                covariance=covariance, sigma=sigma, **common)
    r._covariance_from = pending
    return r


def _covariance_when_read(sol, ellipse, sigma):
    """The function that gives the geometric fit's covariance, the KCR bound at ``ellipse`` from
    the solver's own feet (no second foot-point solve)."""
    def covariance():
        with np.errstate(all="ignore"):
            return bound_at_fit(ellipse, solution_parameters(sol, ellipse), sigma)
    return covariance


def _small_result(points, sol) -> FitResult | None:
    """:func:`iterative_result` of a converged small geometric fit ``sol`` (the same fields),
    built as the lean closed-form results are; None where that function must build it (an
    ellipse its own conic does not call one)."""
    (cx, cy), (a, b), angle = sol.center, sol.semi_axes, sol.angle
    if not (math.isfinite(cx + cy + a + b + angle) and a > 0 and b > 0):
        return None                             # (or a sum past the largest float)
    if b > a:                                   # Ellipse's canonical form
        a, b, angle = b, a, angle + math.pi / 2
    ellipse = Ellipse._trusted((cx, cy), (a, b), wrap_angle(angle))
    if _clearly_an_ellipse(cx, cy, a, b):
        parts = (ellipse,)                      # its conic built when first read
    else:
        local = ellipse.frame_coefficients()
        caller = caller_coefficients(local, ellipse.center, a, raw=False)
        if not all(map(math.isfinite, caller)):
            return None
        norm = math.sqrt(sum(v * v for v in local))
        unit = [v / norm for v in local]
        if classify(unit) != "ellipse":
            return None
        parts = (caller, ellipse.center, a, unit)
    n = len(points)
    r = LazyFitResult._closed_form("geometric", parts, "ellipse", None, points, True)
    r._ellipse = ellipse
    r.status, r.message, r.iterations = sol.status, sol.message, sol.iterations
    r.details = {"init": "fitzgibbon", "solver": "lm", "cost": sol.cost}
    r.sigma, r.rms_orthogonal = residual_sigma(sol.cost, n), math.sqrt(sol.cost / n)
    r._covariance_from = _covariance_when_read(sol, ellipse, r.sigma)
    return r


def _clearly_an_ellipse(cx, cy, a, b) -> bool:
    """Whether :func:`.result.ellipse_conic` of the ellipse of centre (cx, cy) and semi-axes
    a >= b is sure to have finite coefficients and to classify as an ellipse: in its own frame
    its unit coefficients have ``|B^2 - 4AC| / (A^2 + B^2/2 + C^2) = 4 r^2 / (1 + r^4)`` and
    a central value ratio of ``r^2 / sqrt(1 + r^4)``, r = b / a: above 1e-6 for r >= 1e-3, far
    above the tolerances (1e-10, 1e-12) and the coefficients' rounding (1e-9 of them); and with
    a in (1e-100, 1e100) and the centre within 1e100 a, the coefficients in the caller's
    coordinates stay below 1e210."""
    return b >= 1e-3 * a and 1e-100 < a < 1e100 and abs(cx) + abs(cy) < 1e100 * a


def _too_thin_to_be_an_ellipse(sol, conic):
    """``sol``, or status "degenerate" when its ellipse's conic ``conic`` does not classify
    as an ellipse (so thin that it cannot be told from a line segment): a result never
    carries an ellipse its own conic calls something else."""
    kind = conic.kind
    if kind == "ellipse":
        return sol
    a, b = max(sol.semi_axes), min(sol.semi_axes)
    return replace(sol, status="degenerate", message=(
        f"the ellipse collapsed towards a line segment (semi-axes {a:.3g} and {b:.3g}: its conic is "
        f"{_a(kind)})"))


def fit(points, method: str = "fitzgibbon", *, normalize: bool | None = None, **options) -> FitResult:
    """Fit a conic or ellipse to 2-D points with any of :data:`METHODS`.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        At least five distinct, finite, non-collinear (x, y) points.
    method : str
        One of :data:`METHODS`:

        - ``"paton"``: min ||D a||^2 s.t. ||a|| = 1 (SVD). Not invariant, any conic.
        - ``"rosin"``: min ||D a||^2 s.t. F = 1 (QR). Not invariant; fails for
          conics through the origin. Any conic.
        - ``"gander"``: min ||D a||^2 s.t. A + C = 1 (QR). Invariant, any conic.
        - ``"bookstein"``: min ||D a||^2 s.t. A^2 + B^2/2 + C^2 = 1. Invariant, any conic.
        - ``"fitzgibbon"``: min ||D a||^2 s.t. 4AC - B^2 = 1 (Halir-Flusser).
          Invariant, always an ellipse.
        - ``"geometric"``: min sum of squared orthogonal distances (Levenberg-Marquardt
          or Gauss-Newton, O(N) per iteration). Invariant, always an ellipse or a
          status saying there is no finite one. Reports ``covariance``.
        - ``"taubin"``: min ||D a||^2 / sum ||grad (d_i . a)||^2 (Taubin 1991).
          Invariant, any conic.
        - ``"hyper"``: HyperLS, Kanatani and Rangarajan's hyper least squares
          (2011): Taubin's normalisation plus the terms that cancel the
          second-order bias. Invariant, any conic.
        - ``"sampson"``: min sum of squared Sampson distances by Levenberg-Marquardt
          over (cx, cy, a, b, angle), started from hyper (fitzgibbon when hyper is
          not an ellipse). Invariant, always an ellipse or a status saying there is
          no finite one. Reports ``covariance``.
        - ``"jeffreys"``: the orthogonal-distance fit penalised by the Jeffreys
          prior (Firth's bias-reduced maximum likelihood, :mod:`visionfit.fitting.jeffreys`),
          started from sampson. Invariant, always an ellipse; the most accurate on
          short noisy arcs. Reports ``covariance``. See :data:`RECOMMENDED_METHOD`.
    normalize : bool, optional
        For the algebraic methods: centre the points on their centroid and scale
        them to unit RMS radius, fit, and map the conic back. Off by default, so
        that paton and rosin show the dependence on coordinates the study is about.
        Taubin, hyper, sampson and geometric always compute in normalised
        coordinates (they are invariant, so only rounding would differ); for the
        geometric and sampson fits this option applies to an explicit ``init``
        fit (default True there, False elsewhere).
    **options
        For ``"geometric"``: ``init`` (closed-form method for the start, default
        "fitzgibbon", or an :class:`Ellipse` to start from), ``solver`` ("lm" or
        "gn"), ``xtol``, ``ftol``, ``max_iter``, ``max_axis_ratio``. For
        ``"sampson"``: the same but ``solver``; ``init`` defaults to hyper,
        falling back to fitzgibbon. For ``"jeffreys"``: ``init``
        (for its sampson start), ``xtol`` (default 1e-9), ``max_iter`` (most
        steps of the penalised iteration, default 200: the study's samples
        converge in up to 140), ``sigma`` (noise level; default estimated from the
        start's residuals).

    Returns
    -------
    FitResult
        Its ``rms_algebraic`` and ``rms_orthogonal`` (closed-form methods) are computed
        from a copy of the points the first time they are read, and so is the geometric
        fit's ``covariance``.

    Raises
    ------
    FitError
        For fewer than five distinct points, NaN or infinity, a wrong shape,
        collinear points, coordinates too far from the origin for a raw
        algebraic fit, an unknown method or option.

    Examples
    --------
    >>> import visionfit
    >>> pts = visionfit.Ellipse((3, 2), (5, 2), 0.4).sample(20)
    >>> r = visionfit.fit(pts, "bookstein")
    >>> r.kind, [round(v, 6) for v in r.ellipse.semi_axes]
    ('ellipse', [5.0, 2.0])
    >>> noisy = visionfit.perturb(pts, 0.05, seed=1)
    >>> g = visionfit.fit(noisy, "geometric")
    >>> g.status, g.iterations < 20
    ('converged', True)
    """
    if method not in METHODS:
        raise FitError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    check_normalize(normalize)
    framed = lean.clear_frame(points, method in ("hyper", "geometric"))
    if framed is None:
        pts = _kept(as_points(points), points)
        centroid, radius = check_fittable(pts)
    else:
        if method in LEAN_METHODS and not options:
            try:
                lean_result = lean_fit(points, framed, method, bool(normalize))
            except (ZeroDivisionError, ValueError, OverflowError):
                lean_result = None
            if lean_result is not None:
                return lean_result
        if method == "geometric" and not options and normalize is not False and len(points) <= SMALL_N:
            small = _small_geometric(points, framed)
            if small is not None:
                return small
        pts = points.copy()
        centroid = pts.mean(axis=0)                # bit for bit check_fittable's, as fit_many's
        radius = rms_radius(pts - centroid)
    if method in _ITERATIVE_OPTIONS:
        normalize = True if normalize is None else bool(normalize)
        options = _checked(method, options)
        with _numerical_failures_as_fit_errors(method):
            return _iterative(method, pts, centroid, radius, normalize=normalize, framed=framed, **options)
    if options:
        raise FitError(f"{method}: unexpected options {sorted(options)}")
    normalize = bool(normalize) or method in STATISTICAL_FITTERS
    with _numerical_failures_as_fit_errors(method):
        conic = _algebraic_fit(pts, method, normalize, centroid, radius)
        return _result(method, pts, conic, normalize)


@np.errstate(all="ignore")         # as a decorator: no errstate object per call
def _small_fit_and_result(points, framed):
    """(:func:`.geometric_small.fit_small`'s solution, its :func:`_small_result`), floating-point
    warnings off."""
    sol = fit_small(framed)
    return sol, None if sol is None else _small_result(points, sol)


def _small_geometric(points, framed) -> FitResult | None:
    """The geometric fit by the lean small-set path (:mod:`.geometric_small`), or None."""
    try:
        sol, result = _small_fit_and_result(points, framed)
    except (ZeroDivisionError, ValueError, OverflowError, ConicError):
        return None                 # the general path answers, or says what is wrong
    if sol is None or result is not None:
        return result
    with _numerical_failures_as_fit_errors("geometric"):
        return iterative_result("geometric", points.copy(), True, {"init": "fitzgibbon", "solver": "lm"}, sol)


@contextmanager
def _numerical_failures_as_fit_errors(method: str):
    """Inputs at the edge of floating point can still break a factorisation: say so as a FitError."""
    try:
        with np.errstate(all="ignore"):
            yield
    except FitError:
        raise
    except ConicError as exc:
        raise FitError(f"{method}: the fit produced no usable conic ({exc})") from None
    except ValueError as exc:
        raise FitError(f"{method}: the fit failed numerically for these points ({exc})") from None
    except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError, OverflowError) as exc:
        raise FitError(f"{method}: the fit failed numerically for these points ({exc})") from None


_ITERATIVE_OPTIONS = {
    "geometric": {"init", "solver", "xtol", "ftol", "max_iter", "max_axis_ratio"},
    "sampson": {"init", "xtol", "ftol", "max_iter", "max_axis_ratio"},
    "jeffreys": {"init", "xtol", "max_iter", "sigma"},
}
_DEFAULT_INIT = {"geometric": "fitzgibbon", "sampson": None, "jeffreys": None}


def _checked(method: str, options: dict) -> dict:
    unknown = set(options) - _ITERATIVE_OPTIONS[method]
    if unknown:
        raise FitError(f"{method}: unexpected options {sorted(unknown)}")
    check_options(method, options)
    return {"init": _DEFAULT_INIT[method], **options}
