"""Routes for point sets and their fits: make, move, read, write, fit, cross-check, plot."""

from __future__ import annotations

import io
from typing import Annotated

import numpy as np
from fastapi import APIRouter, File, Request, UploadFile
from fastapi.responses import Response

from .._version import __version__
from ..cross_check import PEERS, crosscheck
from ..drawing.palette import METHOD_COLORS, PALETTE, PEER_COLORS
from ..errors import FitError, PointFileError, VisionfitError
from ..experiments import NAMES
from ..fitting.registry import METHODS, RECOMMENDED_METHOD, STUDY_METHODS, fit
from ..geometry.points import change_axes, ellipse_points, perturb, rotate, translate
from ..io.json_values import finite
from ..io.point_files import format_points, parse_points
from . import limits
from .models import (
    DETECT_DEFAULTS,
    ExportPointsRequest,
    FitRequest,
    FitResponse,
    FitRow,
    GenerateRequest,
    PlotRequest,
    PointsResponse,
    SessionResponse,
    TransformRequest,
)

router = APIRouter(prefix="/api")

_ROW_FIELDS = set(FitRow.model_fields)


def checked_points(points) -> list:
    """Points as a JSON list, refused when a transform made them non-finite or too large."""
    arr = np.asarray(points, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(arr)) or (arr.size and np.abs(arr).max() > limits.MAX_COORDINATE):
        raise VisionfitError(f"the result has coordinates beyond +-{limits.MAX_COORDINATE:g}; "
                             "use smaller parameters")
    return arr.tolist()


@router.get("/session", response_model=SessionResponse)
def session(request: Request):
    """What the page needs to start: the methods, defaults, limits and the command line's files."""
    return {"version": __version__, "methods": list(METHODS), "study_methods": list(STUDY_METHODS),
            "recommended": RECOMMENDED_METHOD, "peers": list(PEERS), "experiments": list(NAMES),
            "colors": {**METHOD_COLORS, **PEER_COLORS},
            "detection_palette": ["#%02x%02x%02x" % rgb for rgb in PALETTE],
            "detect_defaults": DETECT_DEFAULTS, "limits": limits.as_dict(),
            "files": request.app.state.studio.files}


@router.post("/points/generate", response_model=PointsResponse)
def generate(body: GenerateRequest):
    """Points on an ellipse; Gaussian noise of ``noise_factor`` times the semi-minor axis."""
    noise = body.noise_factor * min(body.semi_axes)
    pts = ellipse_points(body.center, body.semi_axes, body.angle, body.n, tuple(body.t_range), noise, body.seed)
    return {"points": checked_points(pts), "source": "generated"}


@router.post("/points/transform", response_model=PointsResponse)
def transform(body: TransformRequest):
    """Translate, rotate, perturb or change the axes of the points."""
    pts = np.asarray(body.points, dtype=float).reshape(-1, 2)
    if body.kind == "translate":
        out = translate(pts, body.offset)
    elif body.kind == "rotate":
        out = rotate(pts, body.angle, body.about)
    elif body.kind == "noise":
        out = perturb(pts, body.sigma, body.seed)
    else:
        out = change_axes(pts, body.origin, body.angle)
    return {"points": checked_points(out), "source": body.kind}


@router.post("/points/parse", response_model=PointsResponse)
async def parse(file: Annotated[UploadFile, File()]):
    """Read an uploaded point file: the study's format, plain two-column text or CSV."""
    name = file.filename or "upload"
    try:
        text = (await file.read()).decode("utf-8")
    except UnicodeDecodeError:
        raise PointFileError(f"{name}: not a text file of points") from None
    pts = parse_points(text, name)
    if len(pts) > limits.MAX_POINTS:
        raise PointFileError(f"{name}: {len(pts)} points, more than the studio's limit of {limits.MAX_POINTS}")
    return {"points": pts.tolist(), "source": name}


@router.post("/points/export", response_class=Response,
             responses={200: {"content": {"text/plain": {}, "text/csv": {}}}})
def export_points(body: ExportPointsRequest):
    """The points as a file: the study's format (count line, then ``x y``) or CSV."""
    text = format_points(body.points, body.format)
    name, media = ("points.csv", "text/csv") if body.format == "csv" else ("points.txt", "text/plain")
    return Response(text, media_type=media, headers={"Content-Disposition": f'attachment; filename="{name}"'})


def fit_row(result) -> dict:
    """A table row from a :class:`~visionfit.FitResult` (its ``to_dict``, the table's fields)."""
    d = result.to_dict()
    return finite({k: v for k, v in d.items() if k in _ROW_FIELDS})


def error_row(method: str, message: str) -> dict:
    return {"method": method, "kind": "none", "status": "error", "message": message, "error": message}


def peer_rows(points, reference: str) -> list[dict]:
    """The cross-check's rows of OpenCV and scikit-image, compared with ``reference``."""
    check = crosscheck(points, reference=reference, methods=[reference])
    rows = []
    for r in check.rows:
        if r.name not in PEERS:
            continue
        row = {"method": r.name, "source": "crosscheck", "kind": r.kind, "rms_orthogonal": r.rms_distance,
               "iou": r.iou, "center_distance": r.center_distance, "angle": None,
               "status": "error" if r.error else "solved", "message": r.error or r.note, "error": r.error or None}
        if r.ellipse is not None:
            row.update(center=r.ellipse.center, semi_axes=r.ellipse.semi_axes, angle=r.ellipse.angle,
                       eccentricity=r.ellipse.eccentricity)
        rows.append(finite(row))
    return rows


def fit_results(points, methods, normalize):
    """``{method: FitResult or the FitError's message}`` for each method."""
    out = {}
    for method in methods:
        try:
            out[method] = fit(points, method, normalize=normalize)
        except FitError as exc:
            out[method] = str(exc)
    return out


@router.post("/fit", response_model=FitResponse)
def fit_points(body: FitRequest):
    """Fit the points with each method: one row per fit, a failed fit's row says why."""
    pts = np.asarray(body.points, dtype=float).reshape(-1, 2)
    methods = list(dict.fromkeys(body.methods))
    results = fit_results(pts, methods, body.normalize)
    rows = [error_row(m, r) if isinstance(r, str) else fit_row(r) for m, r in results.items()]
    reference = body.reference or methods[0]
    if body.crosscheck:
        try:
            rows += peer_rows(pts, reference)
        except FitError as exc:
            rows += [error_row(peer, str(exc)) | {"source": "crosscheck"} for peer in PEERS]
    return {"n_points": len(pts), "reference": reference if body.crosscheck else None, "fits": rows}


def _curves(pts, body: PlotRequest) -> list:
    from ..drawing.figures import Curve

    fits = [r for r in fit_results(pts, list(dict.fromkeys(body.methods)), None).values() if not isinstance(r, str)]
    curves = [r for r in fits if r.conic is not None]
    if body.crosscheck and body.methods:
        try:
            check = crosscheck(pts, reference=body.methods[0], methods=[body.methods[0]])
        except FitError:
            return curves
        curves += [Curve(r.ellipse.to_conic(), r.name, "reference", PEER_COLORS.get(r.name))
                   for r in check.rows if r.name in PEERS and r.ellipse is not None]
    return curves


@router.post("/plot", response_class=Response,
             responses={200: {"content": {"image/png": {}, "image/svg+xml": {}}}})
def plot(body: PlotRequest):
    """The points and fits as a figure file (PNG or SVG), in the page's view when given."""
    from ..drawing.figures import plot_fits

    pts = np.asarray(body.points, dtype=float).reshape(-1, 2)
    view = body.view
    if view is not None and not (view[0] < view[1] and view[2] < view[3]):
        raise VisionfitError("the view must be (xmin, xmax, ymin, ymax) with xmin < xmax and ymin < ymax")
    curves = _curves(pts, body)
    figure = plot_fits(pts if len(pts) else None, curves, labels=body.labels, view=view,
                       legend=bool(len(pts) or curves))
    buffer = io.BytesIO()
    figure.savefig(buffer, format=body.format, dpi=150, bbox_inches="tight", pad_inches=0.08)
    media = "image/svg+xml" if body.format == "svg" else "image/png"
    return Response(buffer.getvalue(), media_type=media,
                    headers={"Content-Disposition": f'attachment; filename="plot.{body.format}"'})
