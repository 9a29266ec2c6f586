"""Cross-check: every visionfit method and OpenCV's and scikit-image's fits on the same points.

All results are converted to visionfit's convention (centre, semi-axes a >= b, angle of
the major axis in [0, pi)) and compared with a chosen reference fit. (The module is
``cross_check`` so that the function :func:`~visionfit.crosscheck` does not hide it.)

Rooms it may import: geometry, io, fitting.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import FitError, VisionfitError
from .fitting.registry import (
    METHODS,
    RECOMMENDED_METHOD,
    as_points,
    check_fittable,
    fit,
)
from .geometry.conics import Ellipse

PEERS = ("cv2.fitEllipse", "cv2.fitEllipseDirect", "cv2.fitEllipseAMS", "skimage.EllipseModel")

#: Where the reference goes when the requested one gives no ellipse: the first of these
#: with an ellipse (fitzgibbon always has one), else the first row with one.
FALLBACK_REFERENCES = (RECOMMENDED_METHOD, "fitzgibbon", "cv2.fitEllipseDirect")

#: Below this relative axis difference (a - b) / a the angle of an ellipse means little.
NEAR_CIRCLE = 0.01


#: OpenCV's fits take float32 points: larger coordinates would become infinities.
FLOAT32_MAX = float(np.finfo(np.float32).max)


def _peer_fit(name: str, pts: np.ndarray) -> Ellipse:
    if name.startswith("cv2."):
        import cv2

        func = getattr(cv2, name.split(".", 1)[1])
        largest = float(np.abs(pts).max())
        if largest > FLOAT32_MAX:
            raise FitError(f"{name} takes float32 points, and these reach {largest:.3g}, beyond its range "
                           f"({FLOAT32_MAX:.3g})")
        try:
            rect = func(pts.astype(np.float32))
        except cv2.error as exc:
            raise FitError(f"{name} failed: {str(exc).strip().splitlines()[-1]}") from None
        return Ellipse.from_opencv(rect)
    from skimage.measure import EllipseModel

    try:
        with np.errstate(all="ignore"):     # its divisions by zero on near-degenerate points: checked below
            model = EllipseModel.from_estimate(pts)
    except (ArithmeticError, TypeError, ValueError, np.linalg.LinAlgError) as exc:
        # scikit-image's own failures on near-degenerate points (e.g. a complex angle)
        raise FitError(f"{name} failed: {type(exc).__name__}: {exc}") from None
    if not model:
        raise FitError(f"{name} failed: {model}")
    return Ellipse.from_skimage(model)


@dataclass
class CrossCheckRow:
    """One method's answer and its differences from the reference.

    ``center_distance``, ``semi_axis_differences`` (a - a_ref, b - b_ref), ``angle_difference``
    (radians, modulo pi, in [0, pi/2]; None when either ellipse is a near-circle),
    ``iou`` (area overlap with the reference) and ``rms_distance`` (RMS orthogonal distance
    to the points). Fields are None when the method gave no ellipse; ``error`` then says why.
    ``fit`` is the full :class:`~visionfit.FitResult` of a visionfit method (None for
    the peers), e.g. to draw a hyperbola the row has no ellipse for.
    """

    name: str
    kind: str
    ellipse: Ellipse | None
    rms_distance: float | None = None
    center_distance: float | None = None
    semi_axis_differences: tuple[float, float] | None = None
    angle_difference: float | None = None
    iou: float | None = None
    note: str = ""
    fit: object = field(default=None, repr=False, compare=False)
    error: str = ""

    def to_dict(self) -> dict:
        d = {"name": self.name, "kind": self.kind,
             "ellipse": None if self.ellipse is None else self.ellipse.to_dict(),
             "rms_distance": self.rms_distance, "center_distance": self.center_distance,
             "semi_axis_differences": None if self.semi_axis_differences is None else list(self.semi_axis_differences),
             "angle_difference": self.angle_difference, "iou": self.iou}
        if self.note:
            d["note"] = self.note
        if self.error:
            d["error"] = self.error
        return d


@dataclass
class CrossCheck:
    """All rows of a cross-check, the reference's name and the number of points.

    ``reference`` is the row the differences are measured from. When the requested
    reference gave no ellipse, another row was used: ``requested_reference`` is then
    the one asked for and ``reference_note`` says why it was replaced (both are
    empty otherwise).
    """

    reference: str
    n_points: int
    rows: list[CrossCheckRow] = field(default_factory=list)
    requested_reference: str = ""
    reference_note: str = ""

    def row(self, name: str) -> CrossCheckRow:
        for r in self.rows:
            if r.name == name:
                return r
        raise KeyError(name)

    def to_dict(self) -> dict:
        d = {"reference": self.reference, "n_points": self.n_points, "rows": [r.to_dict() for r in self.rows]}
        if self.requested_reference:
            d["requested_reference"] = self.requested_reference
            d["reference_note"] = self.reference_note
        return d


def _is_near_circle(e: Ellipse) -> bool:
    return (e.a - e.b) / e.a < NEAR_CIRCLE


def _compare(row: CrossCheckRow, ref: Ellipse | None, pts: np.ndarray) -> None:
    e = row.ellipse
    if e is None:
        return
    row.rms_distance = float(np.sqrt(np.mean(e.distance(pts) ** 2)))
    if ref is None:
        return
    row.center_distance = float(math.hypot(e.center[0] - ref.center[0], e.center[1] - ref.center[1]))
    row.semi_axis_differences = (e.a - ref.a, e.b - ref.b)
    if _is_near_circle(e) or _is_near_circle(ref):
        row.note = "near-circle: angle not meaningful"
    else:
        row.angle_difference = abs(math.remainder(e.angle - ref.angle, math.pi))
    row.iou = e.iou(ref)


def _own_row(method: str, pts: np.ndarray) -> CrossCheckRow:
    try:
        result = fit(pts, method, normalize=True)
    except FitError as exc:
        return CrossCheckRow(method, "none", None, error=str(exc))
    note = "" if result.converged else f"{result.status}: {result.message}"
    return CrossCheckRow(method, result.kind, result.ellipse, note=note, fit=result)


def _peer_row(name: str, pts: np.ndarray) -> CrossCheckRow:
    try:
        return CrossCheckRow(name, "ellipse", _peer_fit(name, pts))
    except VisionfitError as exc:           # the peer failed, or gave no ellipse (zero axes)
        return CrossCheckRow(name, "none", None, error=str(exc))


def crosscheck(points, reference: str = "geometric", methods=None) -> CrossCheck:
    """Fit the points with every method and every peer; compare each with the reference.

    Parameters
    ----------
    points : array_like, shape (N, 2)
    reference : str
        The row the others are compared with: a visionfit method or a peer name
        (``"cv2.fitEllipse"``, ``"cv2.fitEllipseDirect"``, ``"cv2.fitEllipseAMS"``,
        ``"skimage.EllipseModel"``). When it gives no ellipse (a hyperbola, or a
        geometric fit with no finite best ellipse), the first of
        :data:`FALLBACK_REFERENCES` that has one is used instead, and the
        result's ``requested_reference`` and ``reference_note`` say so.
    methods : sequence of str, optional
        visionfit methods to include (default: all of :data:`visionfit.METHODS`).
        visionfit's algebraic fits run with ``normalize=True`` here, as an image
        pipeline would use them.

    Returns
    -------
    CrossCheck

    Raises
    ------
    FitError
        For points no method can fit, or an unknown reference. A method that
        fails on valid points gets a row with its ``error`` instead.

    Examples
    --------
    >>> import visionfit as vf
    >>> pts = vf.Ellipse((50, 40), (30, 12), 0.5).sample(40, 0, 3)
    >>> cc = vf.crosscheck(pts)
    >>> round(cc.row("cv2.fitEllipseDirect").iou, 6), round(cc.row("fitzgibbon").center_distance, 9)
    (1.0, 0.0)
    """
    pts = as_points(points)
    check_fittable(pts)
    methods = _methods(methods)
    names = methods + list(PEERS)
    if reference not in names:
        raise FitError(f"unknown reference {reference!r}; choose one of {', '.join(names)}")
    rows = [_own_row(m, pts) for m in methods] + [_peer_row(p, pts) for p in PEERS]
    check = CrossCheck(reference=reference, n_points=len(pts), rows=rows)
    _choose_reference(check)
    ref = check.row(check.reference).ellipse
    for r in rows:
        _compare(r, ref, pts)
    return check


def _methods(methods) -> list[str]:
    """The visionfit methods to cross-check: all by default, else a sequence of their names."""
    if methods is None:
        return list(METHODS)
    if isinstance(methods, str) or not isinstance(methods, (list, tuple)):
        raise FitError(f"methods must be a list of method names, got {methods!r}")
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise FitError(f"unknown methods {unknown}; choose from {', '.join(METHODS)}")
    return list(methods)


def _choose_reference(check: CrossCheck) -> None:
    """Replace a reference without an ellipse by the first fallback that has one, saying why."""
    asked = check.row(check.reference)
    if asked.ellipse is not None:
        return
    with_ellipse = [r.name for r in check.rows if r.ellipse is not None]
    order = [n for n in FALLBACK_REFERENCES if n in with_ellipse] + with_ellipse
    if not order:
        return
    why = asked.error or asked.note or f"it gave a {asked.kind}, not an ellipse"
    check.requested_reference, check.reference = check.reference, order[0]
    check.reference_note = f"{asked.name} gave no ellipse ({why}); compared with {order[0]} instead"


#: Beyond this magnitude, table cells show numbers in ``%g`` style instead of 40 digits.
LARGE_NUMBER = 1e6


def table_number(value) -> str:
    """A table cell: truncated to four decimals, or ``%.10g`` beyond :data:`LARGE_NUMBER`.

    >>> table_number(2.71828), table_number(-1.5e40), table_number(None)
    ('2.7182', '-1.5e+40', '-')
    >>> table_number(3000012.34567)
    '3000012.346'
    """
    from .io.tables import truncate

    if value is not None and math.isfinite(value) and abs(value) >= LARGE_NUMBER:
        return f"{value:.10g}"
    return truncate(value)


def crosscheck_table(check: CrossCheck) -> str:
    """The cross-check as a plain-text table (values truncated to four decimals, %g beyond 1e6)."""
    from .io.tables import format_table

    if not isinstance(check, CrossCheck):
        raise FitError(f"crosscheck_table needs a CrossCheck (what crosscheck returns), got {type(check).__name__}")

    columns = [("name", "method"), ("kind", "kind"), ("center", "centre"), ("axes", "semi-axes"),
               ("angle", "angle"), ("dc", "d centre"), ("da", "d a"), ("db", "d b"), ("dangle", "d angle"),
               ("iou", "IoU"), ("rms", "RMS dist."), ("note", "note")]
    rows = []
    for r in check.rows:
        e = r.ellipse
        d = r.semi_axis_differences or (None, None)
        rows.append({
            "name": r.name + (" (ref)" if r.name == check.reference else ""), "kind": r.kind,
            "center": "-" if e is None else f"({table_number(e.center[0])}, {table_number(e.center[1])})",
            "axes": "-" if e is None else f"({table_number(e.a)}, {table_number(e.b)})",
            "angle": "-" if e is None else table_number(e.angle),
            "dc": table_number(r.center_distance), "da": table_number(d[0]), "db": table_number(d[1]),
            "dangle": table_number(r.angle_difference), "iou": table_number(r.iou), "rms": table_number(r.rms_distance),
            "note": r.error or r.note,
        })
    table = format_table(rows, columns)
    return f"{table}\nreference: {check.reference_note}" if check.reference_note else table


#: Rows whose ellipse overlaps the one they are compared with at least this much agree with it.
AGREE_IOU = 0.99


@dataclass
class Agreement:
    """Which rows of a cross-check agree with an ellipse: ``agree`` (names), ``differ``
    ((name, IoU) pairs, least IoU first), ``none`` (rows with no ellipse) and ``least``
    (the (name, IoU) of the row that overlaps least, None when no row has an ellipse)."""

    agree: list
    differ: list
    none: list
    least: tuple | None = None


def agreement(check: CrossCheck, ellipse: Ellipse | None = None, agree_iou: float = AGREE_IOU) -> Agreement:
    """Sort the rows by their overlap with ``ellipse`` (default: the reference's ellipse).

    Examples
    --------
    >>> pts = Ellipse((50, 40), (30, 12), 0.5).sample(40, 0, 3)
    >>> agreement(crosscheck(pts)).differ
    []
    """
    if ellipse is None:
        ellipse = check.row(check.reference).ellipse
    agree, ious, none = [], [], []
    for r in check.rows:
        if r.ellipse is None or ellipse is None:
            none.append(r.name)
            continue
        ious.append((r.name, r.ellipse.iou(ellipse)))
        if ious[-1][1] >= agree_iou:
            agree.append(r.name)
    ious.sort(key=lambda pair: pair[1])
    differ = [pair for pair in ious if pair[1] < agree_iou]
    return Agreement(agree, differ, none, ious[0] if ious else None)
