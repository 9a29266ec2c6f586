"""What :func:`~visionfit.fit` returns: :class:`FitResult`, and its lazy form whose residuals
are computed when first read."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry.conic_algebra import classify
from ..geometry.conics import Conic, Ellipse
from .algebraic import design_matrix
from .lean import caller_coefficients
from .uncertainty import standard_errors


@dataclass(slots=True)
class FitResult:
    """What a fit returns.

    Attributes
    ----------
    method : str
        The method's name, one of :data:`METHODS`.
    conic : Conic or None
        The fitted conic, in the caller's coordinates; None when the geometric
        fit found no finite ellipse (status "unbounded" or "degenerate").
    kind : str
        ``conic.kind``: "ellipse", "hyperbola", "parabola" or "degenerate";
        "none" when there is no conic.
    ellipse : Ellipse or None
        The fitted ellipse when ``kind == "ellipse"``.
    rms_algebraic : float
        ``sqrt(mean((D a)^2))`` with the coefficients scaled to ``||a|| = 1``.
    rms_orthogonal : float
        RMS Euclidean distance from the points to the fitted curve (ellipses and
        hyperbolas; NaN for parabolas and degenerate conics).
    n_points : int
    normalized : bool
        Whether the points were centred and scaled before an algebraic fit.
    converged : bool
        True for the closed-form methods and for an iterative fit that met its tolerance.
    status : str
        "solved" for the closed-form methods; for the iterative fits (geometric,
        sampson, jeffreys) one of "converged", "max_iterations", "unbounded",
        "degenerate", "stalled"; "error" for a set :func:`visionfit.fit_many`
        could not fit (``message`` holds the FitError's text, ``conic`` is None).
    message : str
    iterations : int
        0 for the closed-form methods.
    details : dict
        Method-specific extras (for the geometric fit: solver, initial method, cost).
    covariance : ndarray (5, 5) or None
        Estimated covariance of (cx, cy, a, b, angle) (order
        :data:`visionfit.fitting.uncertainty.PARAMETERS`) for the geometric and sampson
        fits: first-order (Gauss-Newton) covariance of the fit under isotropic
        Gaussian noise on the points, with ``sigma`` estimated from the residuals
        (see :mod:`visionfit.fitting.uncertainty`). None for the closed-form methods.
    sigma : float
        Estimated noise level ``sqrt(sum d_i^2 / (N - 5))``, d_i the orthogonal
        distances; NaN when there is no covariance.
    """

    method: str
    conic: Conic
    kind: str
    ellipse: Ellipse | None
    rms_algebraic: float
    rms_orthogonal: float
    n_points: int
    normalized: bool = False
    converged: bool = True
    status: str = "solved"
    message: str = "closed-form solution"
    iterations: int = 0
    details: dict = field(default_factory=dict)
    covariance: np.ndarray | None = None
    sigma: float = math.nan

    @property
    def std_errors(self) -> dict | None:
        """Standard errors ``{"cx", "cy", "a", "b", "angle": float}``, or None."""
        return standard_errors(self.covariance)

    def to_dict(self) -> dict:
        """A JSON-ready summary (coordinates as plain floats)."""
        out = {
            "method": self.method,
            "kind": self.kind,
            "coefficients": None if self.conic is None else [float(v) for v in self.conic.coeffs],
            "rms_algebraic": _json_float(self.rms_algebraic),
            "rms_orthogonal": _json_float(self.rms_orthogonal),
            "n_points": self.n_points,
            "normalized": self.normalized,
            "converged": self.converged,
            "status": self.status,
            "message": self.message,
            "iterations": self.iterations,
        }
        if self.kind in ("ellipse", "hyperbola"):
            center, axes, angle = self.conic.geometry
            out.update(center=list(center), semi_axes=list(axes), angle=angle,
                       eccentricity=self.conic.eccentricity)
        if self.ellipse is not None:
            out.update(self.ellipse.to_dict(), eccentricity=self.ellipse.eccentricity,
                       area=self.ellipse.area, perimeter=self.ellipse.perimeter)
        out.update({k: v for k, v in self.details.items() if isinstance(v, (str, int, float, bool))})
        if self.covariance is not None:
            out.update(sigma=_json_float(self.sigma), std_errors=self.std_errors,
                       covariance=[[float(v) for v in row] for row in self.covariance])
        return out


class LazyFitResult(FitResult):
    """A :class:`FitResult` of :func:`fit` whose ``rms_algebraic`` and ``rms_orthogonal``
    are computed from its points when first read (None until then: not computed yet), and
    whose ``covariance`` is computed when first read where ``_covariance_from`` (a function
    that returns it) is given. A closed-form result's ``conic`` and ``ellipse`` objects are
    built from their validated numbers when first read. Copies and pickles are plain
    FitResults."""

    __slots__ = ("_algebraic", "_conic", "_conic_parts", "_covariance", "_covariance_from", "_ellipse",
                 "_ellipse_parts", "_orthogonal", "_points")

    @property
    def covariance(self) -> np.ndarray | None:
        if self._covariance_from is not None:
            self._covariance, self._covariance_from = self._covariance_from(), None
        return self._covariance

    @covariance.setter
    def covariance(self, value) -> None:
        self._covariance, self._covariance_from = value, None

    @property
    def conic(self) -> Conic | None:
        parts = self._conic_parts
        if parts is not None:
            self._conic = _trusted_conic(*parts) if len(parts) == 5 else ellipse_conic(parts[0])
            self._conic_parts = None
        return self._conic

    @conic.setter
    def conic(self, value) -> None:
        self._conic, self._conic_parts = value, None

    @property
    def ellipse(self) -> Ellipse | None:
        if self._ellipse_parts is not None:
            self._ellipse, self._ellipse_parts = Ellipse._trusted(*self._ellipse_parts), None
        return self._ellipse

    @ellipse.setter
    def ellipse(self, value) -> None:
        self._ellipse, self._ellipse_parts = value, None

    def __reduce__(self):
        return FitResult, tuple(getattr(self, f) for f in FitResult.__dataclass_fields__)

    @classmethod
    def _closed_form(cls, method, conic_parts, kind, ellipse_parts, points, normalized: bool) -> LazyFitResult:
        """A closed-form method's result on its own copy of ``points`` (N, 2), every other
        field at its default; the dataclass constructor's work without its per-field calls.

        ``conic_parts``: (coefficients in p, origin, scale, unit coefficients in q), lists of
        finite floats (the conic's kind is ``kind``), or (an ellipse,) whose conic (by
        :func:`ellipse_conic`) is sure to be of that kind; ``ellipse_parts``: None or the
        ellipse's canonical (center, semi_axes, angle)."""
        r = object.__new__(cls)
        r._conic_parts, r._conic, r.kind, r.n_points, r.normalized = \
            (*conic_parts, kind), None, kind, len(points), normalized
        r._ellipse_parts, r._ellipse = ellipse_parts, None
        r.converged, r.status, r.message, r.iterations, r.details = True, "solved", "closed-form solution", 0, {}
        r.method, r._covariance, r._covariance_from, r.sigma = method, None, None, math.nan
        r._algebraic = r._orthogonal = None
        r._points = points.copy()
        return r

    @property
    def rms_algebraic(self) -> float:
        if self._algebraic is None:
            with np.errstate(all="ignore"):
                self._algebraic = _rms_algebraic(self._points, self.conic)
        return self._algebraic

    @rms_algebraic.setter
    def rms_algebraic(self, value) -> None:
        self._algebraic = value

    @property
    def rms_orthogonal(self) -> float:
        if self._orthogonal is None:
            with np.errstate(all="ignore"):
                self._orthogonal = _rms_orthogonal(self._points, self.conic, self.ellipse)
        return self._orthogonal

    @rms_orthogonal.setter
    def rms_orthogonal(self, value) -> None:
        self._orthogonal = value


def ellipse_conic(ellipse: Ellipse) -> Conic:
    """``ellipse.to_conic()`` (the same conic, to rounding), from plain floats.

    Examples
    --------
    >>> e = Ellipse((3, 2), (5, 2), 0.4)
    >>> bool(np.allclose(ellipse_conic(e).coeffs, e.to_conic().coeffs, rtol=1e-12))
    True
    """
    local = ellipse.frame_coefficients()
    coefficients = caller_coefficients(local, ellipse.center, ellipse.a, raw=False)
    if not all(map(math.isfinite, coefficients)):
        return ellipse.to_conic()                 # which says what is wrong
    norm = math.sqrt(sum(v * v for v in local))
    unit = [v / norm for v in local]
    return _trusted_conic(coefficients, ellipse.center, ellipse.a, unit, classify(unit))


def _trusted_conic(caller, origin, scale, unit, kind) -> Conic:
    """The conic of validated finite coefficient lists (see :meth:`LazyFitResult._closed_form`)."""
    coeffs = np.array(caller)
    coeffs.setflags(write=False)
    conic = Conic._trusted(coeffs, origin, scale, np.array(unit))
    conic._kind = kind
    return conic


def _kept(pts, points) -> np.ndarray:
    """The validated points ``pts`` of the caller's ``points``, copied when they are the
    caller's own array (a lazy residual must not see later changes to it)."""
    return pts.copy() if pts is points else pts


def _json_float(v: float):
    return float(v) if math.isfinite(v) else None


def _rms_algebraic(pts, conic) -> float:
    a = conic.coeffs / np.linalg.norm(conic.coeffs)
    return float(np.sqrt(np.mean((design_matrix(pts) @ a) ** 2)))


def _rms_orthogonal(pts, conic, ellipse=None) -> float:
    kind = conic.kind
    if kind == "ellipse":
        ellipse = conic.to_ellipse() if ellipse is None else ellipse
        return float(np.sqrt(np.mean(ellipse.distance(pts) ** 2)))
    if kind == "hyperbola":
        from ..geometry.hyperbola import hyperbola_distance

        center, axes, angle = conic.geometry
        return float(np.sqrt(np.mean(hyperbola_distance(pts, center, axes, angle) ** 2)))
    return math.nan


