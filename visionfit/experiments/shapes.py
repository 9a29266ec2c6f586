"""Specificity and eccentricity: what each method makes of awkward point sets.

Specificity: points along a hyperbola (ptsesp1) and along a very elongated
ellipse (ptsesp2). Eccentricity: a long thin ellipse (ptsexcen1) and points
near one vertex only (ptsexcen2), where the RMS orthogonal distance shows the
high-curvature bias of the algebraic distance.
"""

from __future__ import annotations

import math
from statistics import median

from ..drawing.figures import fit_curve, plot_fits
from ..fitting.registry import STUDY_METHODS
from ._common import (
    SHAPE_COLUMNS,
    ExperimentResult,
    Output,
    Table,
    by_kind,
    cell,
    fit_all,
    names,
    pct,
    returns,
    sample,
    shape_of,
)

ALGEBRAIC = tuple(m for m in STUDY_METHODS if m != "geometric")

SPECIFICITY_SETS = {"ptsesp1": "points along a hyperbola", "ptsesp2": "points along a very elongated ellipse"}
ECCENTRICITY_SETS = {"ptsexcen1": "points along a long, thin ellipse",
                     "ptsexcen2": "points near one vertex (the high-curvature end) of a thin ellipse"}

SPECIFICITY_STUDY = ("ptsesp1: paton, rosin, gander and bookstein return a hyperbola that follows the points; "
                     "fitzgibbon and geometric force an ellipse. ptsesp2: fitzgibbon returns an ellipse, the "
                     "other four algebraic methods return hyperbolas; the geometric fit has no good answer.")
ECCENTRICITY_STUDY = ("ptsexcen1: rosin returns a hyperbola, fitzgibbon's major semi-axis is clearly shorter than "
                      "the others'. ptsexcen2: the geometric fit is more elongated and closer to the points than "
                      "every algebraic fit.")


def _fit_sets(sets: dict, experiment: str, out: Output):
    data, tables, figures = {}, [], []
    for name, what in sets.items():
        pts = sample(name)
        results = fit_all(pts)
        rows = [shape_of(r) for r in results.values()]
        data[name] = {r["method"]: r for r in rows}
        tables.append(Table(f"{experiment}_{name}", f"{name}: {what} ({len(pts)} points)", SHAPE_COLUMNS, rows))
        for m, r in results.items():
            figures.append(out.figure(f"{experiment}_{name}_{m}", lambda r=r: plot_fits(
                pts, [fit_curve(r)], labels=True, title=f"{name}, {r.method}: {_describe(r)}")))
        figures.append(out.figure(f"{experiment}_{name}_all", lambda: plot_fits(
            pts, [fit_curve(r) for r in results.values()], title=f"{name}: all six methods")))
    return data, tables, [f for f in figures if f]


def _describe(result) -> str:
    if result.conic is None:
        return f"no finite ellipse ({result.status}, {result.iterations} iterations)"
    return result.kind


def _kinds_clause(name: str, rows: dict) -> str:
    parts = []
    for kind, methods in by_kind(rows).items():
        if kind == "none":
            continue
        rms = [rows[m]["rms"] for m in methods]
        spread = cell(min(rms)) + (f"-{cell(max(rms))}" if len(rms) > 1 else "")
        parts.append(f"{returns(methods, kind)} (RMS distance {spread})")
    geo = rows["geometric"]
    if geo["kind"] == "none":
        parts.append(f"the geometric fit finds no finite ellipse (status {geo['status']})")
    return f"on {name} " + names(parts)


def specificity(out: Output, **_) -> ExperimentResult:
    data, tables, figures = _fit_sets(SPECIFICITY_SETS, "specificity", out)
    finding = "; ".join(_kinds_clause(n, rows) for n, rows in data.items())
    setup = ("All six methods on " + names(f"{n} ({w})" for n, w in SPECIFICITY_SETS.items())
             + ". The kind of conic each returns, its parameters (a hyperbola's semi-axes are transverse and "
               "conjugate), the RMS orthogonal distance of the points to it, and the geometric fit's status.")
    return ExperimentResult("specificity", "Specificity: hyperbolas and elongated ellipses", setup,
                            SPECIFICITY_STUDY, [finding[0].upper() + finding[1:] + "."], tables, figures, data)


def _thin_clause(name: str, rows: dict) -> str:
    ellipses = {m: r for m, r in rows.items() if r["kind"] == "ellipse"}
    others = [f"{m} returns a {r['kind']}" for m, r in rows.items() if r["kind"] not in ("ellipse",)]
    shortest = min(ellipses, key=lambda m: ellipses[m]["a"])
    rest = [r["a"] for m, r in ellipses.items() if m != shortest]
    typical = median(rest) if rest else math.nan
    ratio = ellipses[shortest]["a"] / typical
    clause = f"on {name} " + (", ".join(others) + " and " if others else "")
    return (clause + f"{shortest}'s major semi-axis ({cell(ellipses[shortest]['a'])}) is the shortest, "
            f"{pct(ratio)} of the median of the other ellipse fits ({cell(typical)})")


def _vertex_clause(name: str, rows: dict) -> str:
    geo = rows["geometric"]
    if geo["kind"] != "ellipse":
        return f"on {name} the geometric fit finds no finite ellipse ({geo['status']})"
    alg = {m: rows[m] for m in ALGEBRAIC}
    longer = [m for m, r in alg.items() if not (r["kind"] == "ellipse" and r["a"] < geo["a"])]
    closer = [m for m, r in alg.items() if not r["rms"] > geo["rms"]]
    longest = max((r["a"] for r in alg.values() if r["kind"] == "ellipse"), default=math.nan)
    best_rms = min(r["rms"] for r in alg.values())
    clause = (f"on {name} the geometric ellipse has major semi-axis {cell(geo['a'])} "
              f"(the longest algebraic one: {cell(longest)}) and RMS distance {cell(geo['rms'])} "
              f"(the smallest algebraic one: {cell(best_rms)})")
    if not longer and not closer:
        return clause + ", so it is more elongated and closer to the points than every algebraic fit"
    return clause + (f"; {names(longer)} are at least as elongated" if longer else "") + \
        (f"; {names(closer)} are at least as close" if closer else "")


def eccentricity(out: Output, **_) -> ExperimentResult:
    data, tables, figures = _fit_sets(ECCENTRICITY_SETS, "eccentricity", out)
    first, second = data
    finding = _thin_clause(first, data[first]) + "; " + _vertex_clause(second, data[second])
    setup = ("All six methods on " + names(f"{n} ({w})" for n, w in ECCENTRICITY_SETS.items())
             + ". The RMS orthogonal distance of the points to each fit measures how close it really is: "
               "the algebraic distance favours fits that cut through the high-curvature end.")
    return ExperimentResult("eccentricity", "Eccentricity: thin ellipses and high-curvature ends", setup,
                            ECCENTRICITY_STUDY, [finding[0].upper() + finding[1:] + "."], tables, figures, data)
