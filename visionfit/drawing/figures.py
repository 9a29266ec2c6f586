"""Figures of point-set fits: the points, optional index labels, fitted conics, a legend.

Ellipses are drawn whole; hyperbolas with both branches, clipped to the view;
parabolas and degenerate conics (line pairs) by contouring the implicit function
``A x^2 + B xy + C y^2 + D x + E y + F = 0`` over the view. Axes always have
equal scale. Figures are plain :class:`matplotlib.figure.Figure` objects on the
non-interactive Agg canvas: no display and no pyplot global state, so they are
safe to make from any thread or worker.

Examples
--------
>>> import visionfit
>>> from visionfit.drawing.figures import plot_fits
>>> pts = visionfit.Ellipse((0, 0), (3, 1), 0.3).sample(12)
>>> fig = plot_fits(pts, [visionfit.fit(pts, "fitzgibbon")], labels=True)
>>> [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
['fitzgibbon (ellipse)', 'points']
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..errors import DrawError, VisionfitError
from ..geometry.conics import Conic, Ellipse
from ..geometry.hyperbola import hyperbola_branches
from ..io.files import describe_os_error, replacing
from .palette import FIGURE_PALETTE, METHOD_COLORS, REFERENCE_COLOR

STYLES = {"reference": "-", "obtained": "--"}
SAVE_FORMATS = ("png", "svg", "eps", "pdf")

#: An ellipse is shown whole only if it is at most this many times larger than the points' extent.
MAX_ZOOM_OUT = 3.0
#: Largest ratio of the long side of an automatic view to its short side.
MAX_VIEW_ASPECT = 1.6

_SAMPLES = 720
_LEGEND_WIDTH = 2.8


@dataclass(frozen=True)
class Curve:
    """A conic to draw: the curve (None for "no conic"), its legend label, style and colour.

    ``style`` is ``"reference"`` (solid) or ``"obtained"`` (dashed). A curve
    with ``conic=None`` only adds its label to the legend, e.g. for a
    geometric fit that found no finite ellipse.
    """

    conic: Conic | None
    label: str
    style: str = "obtained"
    color: str | None = None

    def __post_init__(self):
        if self.style not in STYLES:
            raise VisionfitError(f"curve style must be one of {sorted(STYLES)}, got {self.style!r}")


def fit_curve(result, label: str | None = None, style: str = "obtained", color: str | None = None) -> Curve:
    """A :class:`Curve` for a :class:`~visionfit.FitResult`, labelled with its method and kind."""
    if label is None:
        label = f"{result.method} ({result.kind})" if result.conic is not None else \
            f"{result.method}: no finite ellipse ({result.status})"
    return Curve(result.conic, label, style, color or METHOD_COLORS.get(result.method))


def _as_curve(item) -> Curve:
    if isinstance(item, Curve):
        return item
    if isinstance(item, Ellipse):
        return Curve(item.to_conic(), "ellipse")
    if isinstance(item, Conic):
        return Curve(item, item.kind)
    if hasattr(item, "conic") and hasattr(item, "method"):
        return fit_curve(item)
    raise VisionfitError(f"cannot draw a {type(item).__name__}: give a FitResult, Conic, Ellipse or Curve")


# --- the view ---------------------------------------------------------------------
def _box_of(points) -> np.ndarray:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.array([p.min(axis=0), p.max(axis=0)])


def _ellipse_box(e: Ellipse) -> np.ndarray:
    c, s = math.cos(e.angle), math.sin(e.angle)
    half = np.array([math.hypot(e.a * c, e.b * s), math.hypot(e.a * s, e.b * c)])
    return np.array([np.asarray(e.center) - half, np.asarray(e.center) + half])


def auto_view(points=None, curves=(), margin: float = 0.12) -> tuple[float, float, float, float]:
    """``(xmin, xmax, ymin, ymax)`` around the points and every ellipse not much larger than them.

    Hyperbolas, parabolas and very large ellipses are clipped to the view the
    points (and the other curves) define.
    """
    boxes = [] if points is None or len(points) == 0 else [_box_of(points)]
    base = max(float(np.max(boxes[0][1] - boxes[0][0])), 1e-9) if boxes else None
    for curve in curves:
        conic = curve.conic
        if conic is None or conic.kind != "ellipse":
            continue
        box = _ellipse_box(conic.to_ellipse())
        if base is None or np.max(box[1] - box[0]) <= MAX_ZOOM_OUT * base:
            boxes.append(box)
    if not boxes:
        return (-1.0, 1.0, -1.0, 1.0)
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    # A single point (or points closer than rounding far from the origin) still gets a view
    # wide enough for its ends to be distinct floats.
    smallest = max(1e-9, 1e-6 * float(np.max(np.abs(np.concatenate([lo, hi])))))
    pad = margin * max(float(np.max(hi - lo)), smallest)
    return _no_thinner_than((lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad), MAX_VIEW_ASPECT)


def _no_thinner_than(view, ratio):
    """Widen the short side of the view so that neither side exceeds ``ratio`` times the other."""
    xmin, xmax, ymin, ymax = view
    w, h = xmax - xmin, ymax - ymin
    if h * ratio < w:
        grow = (w / ratio - h) / 2
        ymin, ymax = ymin - grow, ymax + grow
    elif w * ratio < h:
        grow = (h / ratio - w) / 2
        xmin, xmax = xmin - grow, xmax + grow
    return (xmin, xmax, ymin, ymax)


# --- curves as polylines ----------------------------------------------------------------
def _hyperbola_branches(conic: Conic, view) -> list[np.ndarray]:
    """Both branches, sampled far enough to cross the (equal-aspect-enlarged) view."""
    (cx, cy), (a, b), angle = conic.geometry
    xmin, xmax, ymin, ymax = view
    corners = np.array([[xmin, ymin], [xmin, ymax], [xmax, ymin], [xmax, ymax]])
    reach = 2.0 * float(np.max(np.hypot(corners[:, 0] - cx, corners[:, 1] - cy))) + a + b
    t_max = max(math.acosh(max(1.0, reach / a)), math.asinh(reach / b))
    # Uniform in t resolves the vertex, uniform in sinh(t) resolves the far arms.
    t = np.unique(np.concatenate([np.linspace(-t_max, t_max, _SAMPLES),
                                  np.arcsinh(np.linspace(-math.sinh(t_max), math.sinh(t_max), _SAMPLES))]))
    return [_clip(branch, view) for branch in hyperbola_branches((cx, cy), (a, b), angle, t)]


def _clip(line: np.ndarray, view) -> np.ndarray:
    """The polyline with runs far outside the view replaced by NaN breaks (smaller vector files)."""
    xmin, xmax, ymin, ymax = view
    w, h = xmax - xmin, ymax - ymin
    pad = max(w, h)
    inside = ((line[:, 0] >= xmin - pad) & (line[:, 0] <= xmax + pad)
              & (line[:, 1] >= ymin - pad) & (line[:, 1] <= ymax + pad))
    keep = inside | np.roll(inside, 1) | np.roll(inside, -1)
    out = line.copy()
    out[~keep] = np.nan
    return out


def _draw_curve(ax, curve: Curve, view, index: int) -> None:
    color = curve.color or (REFERENCE_COLOR if curve.style == "reference" else FIGURE_PALETTE[index % len(FIGURE_PALETTE)])
    style = dict(color=color, linestyle=STYLES[curve.style], linewidth=2.0 if curve.style == "reference" else 1.6)
    conic = curve.conic
    if conic is None:
        ax.add_line(Line2D([], [], label=curve.label, **style))
        return
    kind = conic.kind
    if kind == "ellipse":
        pts = conic.to_ellipse().sample(_SAMPLES)
        ax.plot(*np.vstack([pts, pts[:1]]).T, label=curve.label, **style)
    elif kind == "hyperbola":
        for i, branch in enumerate(_hyperbola_branches(conic, view)):
            ax.plot(*branch.T, label=curve.label if i == 0 else None, **style)
    else:
        _contour(ax, conic, view, style)
        ax.add_line(Line2D([], [], label=curve.label, **style))


def _contour(ax, conic: Conic, view, style) -> None:
    xmin, xmax, ymin, ymax = view
    w, h = xmax - xmin, ymax - ymin
    xs = np.linspace(xmin - w, xmax + w, 601)
    ys = np.linspace(ymin - h, ymax + h, 601)
    X, Y = np.meshgrid(xs, ys)
    Z = conic.evaluate(np.column_stack([X.ravel(), Y.ravel()])).reshape(X.shape)
    if np.nanmin(Z) < 0 < np.nanmax(Z):
        ax.contour(X, Y, Z, levels=[0.0], colors=[style["color"]], linestyles=[style["linestyle"]],
                   linewidths=[style["linewidth"]])


# --- the figure ---------------------------------------------------------------------------
def new_figure(width: float = 6.4, height: float = 5.2) -> Figure:
    """A figure on the Agg canvas (no display needed)."""
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _figure_for(view) -> Figure:
    """A figure whose plot area has the view's shape, with room for an outside legend."""
    w, h = view[1] - view[0], view[3] - view[2]
    side = 5.0
    width, height = (side, side * h / w) if w >= h else (side * w / h, side)
    return new_figure(width + 0.9 + _LEGEND_WIDTH, height + 0.9)


def plot_fits(points=None, curves=(), *, labels: bool = False, title: str | None = None, ax=None,
              view=None, legend: bool = True, point_label: str = "points") -> Figure:
    """Draw points and conics on equal-scale axes; return the figure.

    Parameters
    ----------
    points : array_like (N, 2), optional
    curves : sequence
        :class:`~visionfit.FitResult`, :class:`~visionfit.Conic`,
        :class:`~visionfit.Ellipse` or :class:`Curve` items, drawn in order.
    labels : bool
        Write each point's index (1-based, the order of the point file) beside it.
    title : str, optional
    ax : matplotlib Axes, optional
        Draw into these axes instead of a new figure.
    view : (xmin, xmax, ymin, ymax), optional
        The region to show; default :func:`auto_view`.
    legend : bool
    point_label : str
        Legend entry of the points.
    """
    curves = [_as_curve(c) for c in curves]
    pts = None if points is None else np.asarray(points, dtype=float).reshape(-1, 2)
    view = tuple(view) if view is not None else auto_view(pts, curves)
    if ax is None:
        ax = _figure_for(view).add_subplot()
    for i, curve in enumerate(curves):
        _draw_curve(ax, curve, view, i)
    if pts is not None and len(pts):
        ax.plot(pts[:, 0], pts[:, 1], "o", color="black", markersize=4.5, markerfacecolor="#ffd21f",
                markeredgewidth=0.9, label=point_label, zorder=5)
        if labels:
            _label_points(ax, pts)
    ax.set_xlim(view[0], view[1])
    ax.set_ylim(view[2], view[3])
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, color="#dddddd", linewidth=0.6)
    ax.set_axisbelow(True)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    if title:
        ax.set_title(title, fontsize="medium")
    if legend:
        _legend(ax)
    return ax.figure


def _label_points(ax, pts) -> None:
    for i, (x, y) in enumerate(pts, start=1):
        ax.annotate(str(i), (x, y), xytext=(4, 4), textcoords="offset points", fontsize=7, color="#333333",
                    zorder=6)


def _legend(ax) -> None:
    """Outside the axes, on the right, so that it never hides a point or a curve."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", borderaxespad=0.0)


def save_figure(fig: Figure, path, dpi: int = 150) -> str:
    """Write the figure; the format follows the extension (png, svg, eps, pdf).

    The figure is written whole or not at all (:func:`visionfit.io.files.replacing`):
    a full disk, an error or Ctrl-C leaves no partial file. A failed write is a
    :class:`~visionfit.DrawError` that says why.
    """
    path = os.fspath(path)
    fmt = os.path.splitext(path)[1].lower().lstrip(".")
    if fmt not in SAVE_FORMATS:
        raise VisionfitError(f"{path}: cannot save a figure as {fmt or 'a file without extension'!r}; "
                             f"use one of {', '.join(SAVE_FORMATS)}")
    try:
        with replacing(path) as tmp:
            fig.savefig(tmp, format=fmt, dpi=dpi, bbox_inches="tight", pad_inches=0.08)
    except OSError as exc:
        raise DrawError(f"{path}: cannot write the figure ({describe_os_error(exc)})") from None
    return path
