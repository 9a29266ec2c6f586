"""Request and response models of the studio's JSON API (pydantic).

Every number a request carries is finite and bounded (:mod:`.limits`), so that
nothing reaches the library that it would have to refuse with a traceback, and
nothing comes back that JSON cannot hold.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from ..detection.parameters import COMMAND_LINE_PARAMETERS, DEFAULTS
from ..experiments import NAMES
from ..fitting.registry import METHODS
from .limits import MAX_COORDINATE, MAX_GENERATED, MAX_POINTS

Coordinate = Annotated[float, Field(allow_inf_nan=False, ge=-MAX_COORDINATE, le=MAX_COORDINATE)]
Positive = Annotated[float, Field(allow_inf_nan=False, gt=0, le=MAX_COORDINATE)]
NonNegative = Annotated[float, Field(allow_inf_nan=False, ge=0, le=MAX_COORDINATE)]
Point = tuple[Coordinate, Coordinate]
Points = Annotated[list[Point], Field(max_length=MAX_POINTS)]
Seed = Annotated[int, Field(ge=0, le=2**32 - 1)]
Method = Literal[METHODS]  # type: ignore[valid-type]
Number = float | None


class Strict(BaseModel):
    """A request model that refuses unknown fields (a misspelt option is an error, not ignored)."""

    model_config = ConfigDict(extra="forbid")


class ErrorResponse(BaseModel):
    """What every refused request gets: one sentence saying what was wrong."""

    error: str


# --- points --------------------------------------------------------------------------------
class PointsBody(Strict):
    points: Points


class PointsResponse(BaseModel):
    points: list[tuple[float, float]]
    source: str = ""


class GenerateRequest(Strict):
    """Points on an ellipse; the noise's standard deviation is ``noise_factor`` times the semi-minor axis."""

    center: Point = (0.0, 0.0)
    semi_axes: tuple[Positive, Positive] = (10.0, 5.0)
    angle: Coordinate = 0.0
    n: Annotated[int, Field(ge=1, le=MAX_GENERATED)] = 40
    t_range: tuple[Coordinate, Coordinate] = (0.0, 2 * math.pi)
    noise_factor: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    seed: Seed | None = None


class TransformRequest(Strict):
    """One transform of the points.

    ``translate`` by ``offset``; ``rotate`` by ``angle`` radians about ``about``;
    ``noise``: Gaussian noise of standard deviation ``sigma``; ``change_axes``:
    the study's "move the origin to ``origin`` and turn the axes by ``angle``".
    """

    points: Points
    kind: Literal["translate", "rotate", "noise", "change_axes"]
    offset: Point = (0.0, 0.0)
    angle: Coordinate = 0.0
    about: Point = (0.0, 0.0)
    origin: Point = (0.0, 0.0)
    sigma: NonNegative = 0.0
    seed: Seed | None = None


class ExportPointsRequest(Strict):
    points: Annotated[list[Point], Field(min_length=1, max_length=MAX_POINTS)]
    format: Literal["study", "csv"] = "study"


# --- fits ------------------------------------------------------------------------------------
class FitRequest(Strict):
    """Fit the points with each method; ``crosscheck`` adds OpenCV's and scikit-image's rows,
    compared with ``reference`` (default: the first method)."""

    points: Points
    methods: Annotated[list[Method], Field(min_length=1, max_length=len(METHODS))]
    crosscheck: bool = False
    reference: Method | None = None
    normalize: bool | None = None


class FitRow(BaseModel):
    """One row of the fit table: a visionfit fit (``source == "fit"``) or a cross-check peer."""

    method: str
    source: Literal["fit", "crosscheck"] = "fit"
    kind: str
    center: tuple[float, float] | None = None
    semi_axes: tuple[float, float] | None = None
    angle: Number = None
    eccentricity: Number = None
    coefficients: list[float] | None = None
    rms_orthogonal: Number = None
    rms_algebraic: Number = None
    converged: bool | None = None
    status: str = ""
    message: str = ""
    iterations: int | None = None
    sigma: Number = None
    std_errors: dict[str, Number] | None = None
    iou: Number = None
    center_distance: Number = None
    error: str | None = None


class FitResponse(BaseModel):
    n_points: int
    reference: str | None = None
    fits: list[FitRow]


class PlotRequest(Strict):
    """The plot as a figure file: the points, the fits of ``methods``, optionally the peers."""

    points: Points
    methods: Annotated[list[Method], Field(max_length=len(METHODS))] = []
    crosscheck: bool = False
    labels: bool = False
    view: tuple[Coordinate, Coordinate, Coordinate, Coordinate] | None = None
    format: Literal["png", "svg"] = "svg"


# --- images ----------------------------------------------------------------------------------
class ImageInfo(BaseModel):
    id: str
    name: str
    width: int
    height: int
    preview_width: int
    preview_height: int


class DetectRequest(Strict):
    """:func:`visionfit.detect`'s main parameters (None: its default)."""

    min_score: Annotated[float, Field(ge=0.0, le=1.0)] | None = None
    sigma: Annotated[float, Field(gt=0.0, le=20.0)] | None = None
    min_axis: Annotated[float, Field(ge=0.0, le=100000.0)] | None = None
    max_axis: Annotated[float, Field(gt=0.0, le=100000.0)] | None = None
    fitter: Literal[("auto",) + METHODS] | None = None  # type: ignore[valid-type]
    source: Literal["edges", "regions"] | None = None
    threshold: Literal["otsu", "adaptive"] | Annotated[float, Field(ge=0.0, le=255.0)] | None = None
    #: Edges of a colour picture: its colour gradient (detect's default) or its gray level's.
    edges: Literal["color", "gray"] | None = None

    def parameters(self) -> dict:
        """The parameters given, as :func:`visionfit.detect` keywords (``edges`` as ``color``)."""
        given = {k: v for k, v in self.model_dump().items() if v is not None}
        if "edges" in given:
            given["color"] = given.pop("edges") == "color"
        return given


class RenderRequest(DetectRequest):
    """Detection parameters plus how to draw: one colour (``#rrggbb``) or the palette."""

    color: Annotated[str, Field(pattern=r"^#[0-9a-fA-F]{6}$")] | None = None
    show_points: bool = False


class DetectionOut(BaseModel):
    """One detection, as ``visionfit detect --json`` writes it (with its supporting points)."""

    id: int
    center: tuple[float, float]
    semi_axes: tuple[float, float]
    angle: float
    score: float
    coverage: float
    polarity: int
    eccentricity: float
    method: str
    rms_distance: Number = None
    n_points: int
    fit_status: str
    source: str | None = None
    std_errors: dict[str, Number] | None = None
    points: list[tuple[float, float]] | None = None


class DetectResponse(BaseModel):
    image: str
    width: int
    height: int
    detections: list[DetectionOut]


# --- experiments -----------------------------------------------------------------------------
class ExperimentRequest(Strict):
    name: Literal[NAMES]  # type: ignore[valid-type]
    seed: Seed = 0
    trials: Annotated[int, Field(ge=2, le=200)] = 10


class ExperimentTable(BaseModel):
    name: str
    title: str
    columns: list[str]
    rows: list[list]


class ExperimentOut(BaseModel):
    name: str
    title: str
    setup: str
    study: str
    findings: list[str]
    tables: list[ExperimentTable]
    figures: list[str]


class ExperimentResponse(BaseModel):
    run: str
    experiments: list[ExperimentOut]
    markdown: str


# --- the session -----------------------------------------------------------------------------
class FileEntry(BaseModel):
    """A file named on the command line: its points, its image, or why it could not be read."""

    name: str
    kind: Literal["points", "image", "error"]
    points: list[tuple[float, float]] | None = None
    image: ImageInfo | None = None
    error: str | None = None


class SessionResponse(BaseModel):
    version: str
    methods: list[str]
    study_methods: list[str]
    recommended: str
    peers: list[str]
    colors: dict[str, str]
    detection_palette: list[str]
    experiments: list[str]
    detect_defaults: dict[str, float | str | bool | list | None]
    limits: dict[str, float]
    files: list[FileEntry]


DETECT_DEFAULTS = {k: DEFAULTS[k] for k in COMMAND_LINE_PARAMETERS}


class CrossCheckRowOut(BaseModel):
    name: str
    kind: str
    ellipse: dict | None = None
    rms_distance: Number = None
    center_distance: Number = None
    semi_axis_differences: tuple[Number, Number] | None = None
    angle_difference: Number = None
    iou: Number = None
    note: str | None = None
    error: str | None = None


class CrossCheckResponse(BaseModel):
    """:meth:`visionfit.CrossCheck.to_dict` of a detection's supporting points."""

    reference: str
    n_points: int
    rows: list[CrossCheckRowOut]
