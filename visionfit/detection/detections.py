"""Detections: what :func:`~visionfit.detection.pipeline.detect` returns, and their records.

A :class:`Detection` is one ellipse found in an image with the evidence for it (support,
points, fit). :meth:`Detection.to_dict` makes it JSON-ready and :meth:`Detection.from_dict`
restores it exactly; a dict that is not such a record is a :class:`~visionfit.errors.RecordError`
saying what is wrong with it.

It imports the geometry and fitting rooms' results and the package's errors.
"""

from __future__ import annotations

from collections.abc import Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConicError, RecordError
from ..fitting.registry import FitResult
from ..geometry.conics import Conic, Ellipse

__all__ = ["Detection", "fit_result_from_dict"]


@dataclass
class Detection:
    """One detected ellipse.

    Attributes
    ----------
    ellipse : Ellipse
        The ellipse (after the blur-bias correction when ``correct_blur``).
    score : float
        Supported fraction of the perimeter, 0..1.
    coverage : float
        Fraction of the ellipse's sectors with support.
    polarity : int
        +1 when the ellipse is darker than its outside (gradient points out), -1 when brighter.
    contrast : float
        Median gradient magnitude of the supporting points, in units of the high
        Canny threshold (so 1.0 is the weakest edge Canny starts a chain from).
    points : ndarray, shape (N, 2)
        The sub-pixel edge points that support it (those it was fitted to).
    fit : FitResult
        The fit to ``points`` (residual ``fit.rms_orthogonal``, status, iterations).
    method : str
        The fitter that made ``fit``.
    source : str
        What proposed it: "arc" or "arc pair"; "region" (``detect(source="regions")``: an
        outline of a thresholded region; then ``points`` are the outline points it was fitted
        to and ``contrast`` is the gray step across the outline as a fraction of the image's
        range); "stroke" for the centre line of a thin line-drawn ellipse (see
        :mod:`~visionfit.detection.strokes`).
    width : float or None
        A stroke's line width, pixels; None for an edge.
    edges : (Ellipse, Ellipse) or None
        A stroke's inner and outer edge; None for an edge.
    """

    ellipse: Ellipse
    score: float
    coverage: float
    polarity: int
    contrast: float
    points: np.ndarray = field(repr=False)
    fit: FitResult = field(repr=False)
    method: str = "geometric"
    source: str = "arc"
    width: float | None = None
    edges: tuple[Ellipse, Ellipse] | None = field(default=None, repr=False)

    def to_dict(self) -> dict:
        """JSON-ready, and :meth:`from_dict` restores it exactly."""
        return {
            "ellipse": self.ellipse.to_dict(),
            "score": self.score,
            "coverage": self.coverage,
            "polarity": self.polarity,
            "contrast": self.contrast,
            "points": self.points.tolist(),
            "fit": self.fit.to_dict(),
            "method": self.method,
            "source": self.source,
            "width": self.width,
            "edges": None if self.edges is None else [e.to_dict() for e in self.edges],
        }

    @classmethod
    def from_dict(cls, d: dict) -> Detection:
        """The detection a :meth:`to_dict` made (after a JSON round trip too).

        Raises
        ------
        RecordError
            When ``d`` is not such a dict: a key missing, a value of the wrong type or shape.
        """
        with _record("detection", d):
            return cls(ellipse=Ellipse.from_dict(d["ellipse"]), score=float(d["score"]),
                       coverage=float(d["coverage"]), polarity=int(d["polarity"]),
                       contrast=float(d["contrast"]),
                       points=_points(d["points"]),
                       fit=fit_result_from_dict(d["fit"]), method=str(d["method"]), source=str(d["source"]),
                       width=None if d.get("width") is None else float(d["width"]),
                       edges=None if d.get("edges") is None else _edges(d["edges"]))


_FIT_FIELDS = {"method", "kind", "coefficients", "rms_algebraic", "rms_orthogonal", "n_points",
               "normalized", "converged", "status", "message", "iterations", "center",
               "semi_axes", "angle", "eccentricity", "area", "perimeter", "covariance", "sigma", "std_errors"}


def fit_result_from_dict(d: dict) -> FitResult:
    """Rebuild a :class:`FitResult` from its ``to_dict()``.

    Raises
    ------
    RecordError
        When ``d`` is not such a dict.
    """
    with _record("fit result", d):
        return _fit_result(d)


def _fit_result(d: dict) -> FitResult:
    conic = None if d["coefficients"] is None else Conic(d["coefficients"])
    ellipse = Ellipse(d["center"], d["semi_axes"], d["angle"]) if "area" in d else None
    nan = float("nan")
    return FitResult(method=d["method"], conic=conic, kind=d["kind"], ellipse=ellipse,
                     rms_algebraic=nan if d["rms_algebraic"] is None else d["rms_algebraic"],
                     rms_orthogonal=nan if d["rms_orthogonal"] is None else d["rms_orthogonal"],
                     n_points=d["n_points"], normalized=d["normalized"], converged=d["converged"],
                     status=d["status"], message=d["message"], iterations=d["iterations"],
                     covariance=None if d.get("covariance") is None else np.asarray(d["covariance"], dtype=float),
                     sigma=nan if d.get("sigma") is None else d["sigma"],
                     details={k: v for k, v in d.items() if k not in _FIT_FIELDS})


@contextmanager
def _record(what: str, d):
    """Turn what a malformed record ``d`` raises into a RecordError saying what was wrong."""
    if not isinstance(d, Mapping):
        raise RecordError(f"not a {what} record: expected a dict, got {type(d).__name__}")
    try:
        yield
    except RecordError:
        raise
    except KeyError as exc:
        raise RecordError(f"not a {what} record: it has no {exc.args[0]!r}") from None
    except (TypeError, ValueError, IndexError, AttributeError, ConicError) as exc:
        raise RecordError(f"not a {what} record: {exc}") from None


def _points(values) -> np.ndarray:
    points = np.asarray(values, dtype=float)
    if points.size and (points.ndim != 2 or points.shape[1] != 2):
        raise ValueError(f"its points must be (N, 2), got shape {points.shape}")
    return points.reshape(-1, 2)


def _edges(values) -> tuple[Ellipse, Ellipse]:
    inner, outer = values
    return Ellipse.from_dict(inner), Ellipse.from_dict(outer)
