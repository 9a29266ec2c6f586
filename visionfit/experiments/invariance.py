"""Invariance: fit, move the points rigidly, fit again; which methods give the same ellipse?"""

from __future__ import annotations

import math

import numpy as np

from ..drawing.figures import Curve, plot_fits
from ..drawing.palette import METHOD_COLORS
from ..fitting.registry import STUDY_METHODS
from ..geometry.conic_algebra import similarity_matrix
from ..geometry.points import change_axes
from ._common import SHAPE_COLUMNS, ExperimentResult, Output, Table, fit_all, names, pct, sample, shape_of

#: Relative change of semi-axes and eccentricity below which a method counts as invariant
#: (the geometric fit stops at a step tolerance near 1e-10; closed forms differ by rounding).
INVARIANCE_TOL = 1e-6

#: (point set, origin of the new axes, rotation of the new axes, how the study put it)
CASES = (
    ("ptsinv1", (6.0, -6.0), 0.0, "every point moved by (-6, +6), as the samples' README specifies"),
    ("ptsinv2", (7.0, 7.0), math.pi / 4, "new axes with their origin at (7, 7), rotated by pi/4"),
)

STUDY = ("gander, bookstein, fitzgibbon and geometric give the same semi-axes and eccentricity; "
         "paton and rosin do not.")


def _compare(before, after_back, after) -> dict:
    """How much the fit changed: semi-axes, eccentricity (relative), centre (mapped back)."""
    b, a = shape_of(before), shape_of(after)
    if before.kind != "ellipse" or after.kind != "ellipse":
        return {"kind_before": before.kind, "kind_after": after.kind, "axes_change": math.inf,
                "eccentricity_change": math.inf, "centre_shift": math.inf}
    axes = max(abs(a["a"] - b["a"]) / b["a"], abs(a["b"] - b["b"]) / b["b"])
    ecc = abs(a["eccentricity"] - b["eccentricity"]) / b["eccentricity"]
    shift = math.dist(before.conic.center, after_back.center)
    return {"kind_before": before.kind, "kind_after": after.kind, "axes_change": axes,
            "eccentricity_change": ecc, "centre_shift": shift}


def _case(name, origin, angle, how, out: Output):
    pts = sample(name)
    moved = change_axes(pts, origin, angle)
    back = np.linalg.inv(similarity_matrix(origin, 1.0, angle))
    before, after = fit_all(pts), fit_all(moved)
    rows, comparison, figures = [], {}, []
    for m in STUDY_METHODS:
        after_back = after[m].conic.transformed(back)
        comparison[m] = _compare(before[m], after_back, after[m])
        rows += [dict(shape_of(before[m]), version="original"), dict(shape_of(after[m]), version="moved")]
        figures.append(out.figure(f"invariance_{name}_{m}", lambda m=m, ab=after_back: plot_fits(
            pts, [Curve(before[m].conic, f"{m}: fit of the original points", "reference", METHOD_COLORS[m]),
                  Curve(ab, f"{m}: fit of the moved points, mapped back", "obtained", "#000000")],
            labels=True, title=f"{name}, {m}: original vs moved")))
    columns = [("version", "points")] + SHAPE_COLUMNS[:-1]
    fits = Table(f"invariance_{name}", f"{name}: original and moved ({how})", columns, rows)
    change = Table(f"invariance_{name}_change", f"{name}: change caused by the move",
                   [("method", "method"), ("axes_change", "rel. change of semi-axes"),
                    ("eccentricity_change", "rel. change of eccentricity"),
                    ("centre_shift", "centre shift (mapped back)"), ("invariant", "invariant")],
                   [dict(method=m, invariant=_is_invariant(c), **c) for m, c in comparison.items()])
    return comparison, [fits, change], figures


def _is_invariant(c: dict) -> bool:
    return c["axes_change"] <= INVARIANCE_TOL and c["eccentricity_change"] <= INVARIANCE_TOL


def _finding(data: dict) -> str:
    invariant = [m for m in STUDY_METHODS if all(_is_invariant(data[s][m]) for s in data)]
    variant = [m for m in STUDY_METHODS if m not in invariant]
    worst_inv = max((data[s][m]["axes_change"] for s in data for m in invariant), default=0.0)
    sentence = (f"Moving the points leaves the semi-axes and eccentricity of {names(invariant)} unchanged "
                f"on {names(list(data))} (largest relative change {worst_inv:.1e})")
    if variant:
        worst = {m: max(data[s][m]["axes_change"] for s in data) for m in variant}
        changes = ", ".join(f"{m} by up to {pct(v)}" for m, v in worst.items())
        sentence += f", while it changes the semi-axes of {names(variant)} ({changes})"
    return sentence + "."


def run(out: Output, **_) -> ExperimentResult:
    data, tables, figures = {}, [], []
    for name, origin, angle, how in CASES:
        data[name], t, f = _case(name, origin, angle, how, out)
        tables += t
        figures += [p for p in f if p]
    setup = ("Each point set is fitted, then moved rigidly and fitted again: "
             + "; ".join(f"{name}: {how}" for name, _, _, how in CASES)
             + ". The moved fits are reported in the moved coordinates; in the figures they are mapped "
               "back onto the original points (solid: original fit, dashed black: moved fit mapped back). "
               f"A method counts as invariant when semi-axes and eccentricity change by at most "
               f"{INVARIANCE_TOL:g} (relative).")
    return ExperimentResult("invariance", "Invariance under rigid motion", setup, STUDY, [_finding(data)],
                            tables, figures, data, {"tolerance": INVARIANCE_TOL})
