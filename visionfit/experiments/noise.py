"""Noise: reference ellipses, points perturbed with seeded Gaussian noise, the fits compared.

The study's run perturbs each point set once. The extension repeats it over many
seeds and noise levels and reports, per method, the mean and spread of the
semi-axis and eccentricity errors.

Eccentricity errors use the fitted conic's eccentricity whatever its kind (a
hyperbola's is above 1), so a trial that returns a hyperbola counts as "more
elongated" rather than being dropped; a geometric fit that finds no finite
ellipse (its iterate grows without bound over a fixed arc) counts with its
limit, eccentricity 1. Semi-axis errors are over the trials that gave an ellipse,
and the fraction of those is reported beside them.
"""

from __future__ import annotations

import math
import os
import signal
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from ..drawing.figures import Curve, fit_curve, new_figure, plot_fits
from ..drawing.palette import METHOD_COLORS
from ..fitting.registry import STUDY_METHODS
from ..geometry.conics import Conic
from ..geometry.points import perturb
from ._common import ExperimentResult, Output, Table, by_kind, cell, fit_all, names, pct, returns, sample, shape_of

#: The study's reference ellipses, by their conic equations.
REFERENCES = {
    "ptsruido1a": ((29.0, -42.0, 29.0, 0.0, 0.0, -800.0), "29x^2 - 42xy + 29y^2 - 800 = 0",
                   "points spread around the whole ellipse"),
    "ptsruido2a": ((74.0, -140.0, 74.0, 0.0, 0.0, -576.0), "74x^2 - 140xy + 74y^2 - 576 = 0",
                   "points on the high-curvature end only"),
}
SIGMA = 0.1
SWEEP_SIGMAS = (0.025, 0.05, 0.1, 0.2)
TRIALS = 60
#: A method is "consistently" more (less) elongated when this fraction of trials says so.
CONSISTENT = 0.75

STUDY = ("Points spread around the whole ellipse barely move; points only on the high-curvature end change "
         "a lot for paton and rosin, make gander, bookstein and fitzgibbon less elongated, and leave the "
         "geometric fit acceptable.")


def reference(name: str) -> Conic:
    """The reference conic of a noise point set."""
    return Conic(REFERENCES[name][0])


def _eccentricity(result) -> float:
    """The fitted conic's eccentricity; 1 for a parabola or an unbounded geometric fit; NaN if degenerate."""
    if result.kind in ("ellipse", "hyperbola"):
        return result.conic.eccentricity
    if result.kind == "parabola" or (result.method == "geometric" and result.status == "unbounded"):
        return 1.0
    return math.nan


def _errors(result, ref: Conic) -> dict:
    (_, (a0, b0), _), e0 = ref.geometry, ref.eccentricity
    ellipse = result.kind == "ellipse"
    a, b = result.ellipse.semi_axes if ellipse else (math.nan, math.nan)
    return {"da": a - a0, "db": b - b0, "de": _eccentricity(result) - e0, "ellipse": ellipse}


# --- the study's single run ------------------------------------------------------------
def _single(name, sigma, seed, index, out: Output):
    ref = reference(name)
    pts = perturb(sample(name), sigma, np.random.default_rng([seed, index]))
    results = fit_all(pts)
    rows = [dict(shape_of_reference(ref), da=0.0, db=0.0, de=0.0)]
    data = {}
    for m, r in results.items():
        data[m] = dict(shape_of(r), **_errors(r, ref))
        rows.append(data[m])
    figures = [out.figure(f"noise_{name}_{m}", lambda r=r: plot_fits(
        pts, [Curve(ref, "reference", "reference"), fit_curve(r, f"{r.method} ({r.kind})" if r.conic else None)],
        title=f"{name} + noise (sigma {sigma:g}), {r.method}", point_label="perturbed points"))
        for m, r in results.items()]
    columns = [("method", "method"), ("kind", "kind"), ("cx", "centre x"), ("cy", "centre y"),
               ("a", "semi-axis a"), ("b", "semi-axis b"), ("eccentricity", "eccentricity"),
               ("angle", "angle (rad)"), ("da", "error a"), ("db", "error b"), ("de", "error ecc."),
               ("rms", "RMS distance")]
    table = Table(f"noise_{name}", f"{name} ({REFERENCES[name][2]}) + Gaussian noise, sigma {sigma:g}, "
                  f"seed {seed}: reference {REFERENCES[name][1]} against each fit", columns, rows)
    return data, table, [f for f in figures if f]


def shape_of_reference(ref: Conic) -> dict:
    (cx, cy), (a, b), angle = ref.geometry
    return {"method": "reference", "kind": ref.kind, "cx": cx, "cy": cy, "a": a, "b": b,
            "eccentricity": ref.eccentricity, "angle": angle, "rms": 0.0}


def _single_finding(data: dict, sigma, seed) -> str:
    spread, curved = data
    rel = max(max(abs(r["da"]) / (r["a"] - r["da"]), abs(r["db"]) / (r["b"] - r["db"]))
              for r in data[spread].values() if r["ellipse"])
    rows = data[curved]
    rel_a = {m: abs(r["da"]) / (r["a"] - r["da"]) for m, r in rows.items() if r["ellipse"]}
    more = [m for m, r in rows.items() if r["de"] > 0]
    less = [m for m, r in rows.items() if r["de"] < 0]
    sentence = (f"With Gaussian noise of sigma {sigma:g} (seed {seed}) every method stays within "
                f"{pct(rel)} of the reference semi-axes on {spread}; on {curved} ")
    if rel_a:
        lo, hi = min(rel_a, key=rel_a.get), max(rel_a, key=rel_a.get)
        sentence += (f"the major semi-axis error of the ellipse fits ranges from {pct(rel_a[lo])} ({lo}) to "
                     f"{pct(rel_a[hi])} ({hi}), ")
    others = [returns(ms, kind) if kind != "none" else f"{names(ms)} find no finite ellipse"
              for kind, ms in by_kind(rows).items() if kind != "ellipse"]
    sentence += f"{names(more)} come out more elongated than the reference and {names(less)} less elongated"
    return sentence + (f" ({'; '.join(others)})" if others else "") + "."


# --- the many-seed sweep -------------------------------------------------------------------
def _trials(name: str, index: int, sigma: float, trials: int, seed: int) -> dict:
    """``{method: stats}`` over ``trials`` perturbations of one point set at one sigma.

    The random stream depends only on (seed, point set, sigma), so a level's
    numbers do not change when other levels are added to the sweep.
    """
    ref, pts = reference(name), sample(name)
    rng = np.random.default_rng([seed, index, round(sigma * 1e9)])
    errs = {m: [] for m in STUDY_METHODS}
    for _ in range(trials):
        for m, r in fit_all(perturb(pts, sigma, rng)).items():
            errs[m].append(_errors(r, ref))
    return {m: _stats(e, ref) for m, e in errs.items()}


def sweep(sigmas=SWEEP_SIGMAS, trials: int = TRIALS, seed: int = 0, workers: int | None = None) -> dict:
    """Error statistics ``{point set: {sigma: {method: stats}}}`` for both noise point sets.

    The (point set, sigma) cells run in ``workers`` processes (default: one per
    CPU; 1 runs them here); the results do not depend on it.
    """
    cells = [(name, i, float(s), trials, seed) for i, name in enumerate(REFERENCES) for s in sigmas]
    workers = min(len(cells), os.cpu_count() or 1) if workers is None else workers
    if workers > 1 and len(cells) > 1:
        stats = _in_workers(cells, workers)
    else:
        stats = [_trials(*cell) for cell in cells]
    out = {name: {} for name in REFERENCES}
    for (name, _, sigma, _, _), st in zip(cells, stats):
        out[name][sigma] = st
    return out


def _in_workers(cells: list, workers: int) -> list:
    """The cells' statistics from worker processes that leave Ctrl-C to this one: on an
    interrupt (or any error) the cells not started are cancelled, and it propagates here."""
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_interrupts)
    try:
        stats = list(pool.map(_trials, *zip(*cells)))
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()
    return stats


def _ignore_interrupts() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _stats(errs: list, ref: Conic) -> dict:
    a0, b0 = ref.semi_axes
    ok = np.array([e["ellipse"] for e in errs])
    da, db = (np.array([e[k] for e in errs])[ok] for k in ("da", "db"))
    de_all = np.array([e["de"] for e in errs])
    de_all = de_all[np.isfinite(de_all)]
    de = np.array([e["de"] for e in errs])[ok]
    q25, q75 = np.percentile(de_all, [25, 75]) if de_all.size else (math.nan, math.nan)
    return {
        "trials": len(errs), "ellipse_rate": float(ok.mean()),
        "mean_da": _mean(da), "sd_da": _sd(da), "mean_db": _mean(db), "sd_db": _sd(db),
        "mean_de": _mean(de), "sd_de": _sd(de),
        "median_de": float(np.median(de_all)) if de_all.size else math.nan, "iqr_de": float(q75 - q25),
        "median_abs_de": float(np.median(np.abs(de_all))) if de_all.size else math.nan,
        "median_rel_da": float(np.median(np.abs(da)) / a0) if da.size else math.nan,
        "median_rel_db": float(np.median(np.abs(db)) / b0) if db.size else math.nan,
        "more_elongated": float(np.mean(de_all > 0)) if de_all.size else math.nan,
    }


def _mean(v):
    return float(np.mean(v)) if v.size else math.nan


def _sd(v):
    return float(np.std(v, ddof=1)) if v.size > 1 else math.nan


SWEEP_COLUMNS = [("sigma", "sigma"), ("method", "method"), ("ellipse_rate", "ellipse rate"),
                 ("mean_da", "mean err a"), ("sd_da", "sd err a"), ("mean_db", "mean err b"), ("sd_db", "sd err b"),
                 ("mean_de", "mean err ecc."), ("sd_de", "sd err ecc."), ("median_rel_da", "median abs err a / a"),
                 ("median_de", "median err ecc. (all)"), ("median_abs_de", "median abs err ecc. (all)"),
                 ("iqr_de", "IQR err ecc. (all)"), ("more_elongated", "frac. more elongated (all)")]


def _sweep_table(name, stats, trials, seed) -> Table:
    rows = [dict(sigma=s, method=m, **st) for s, per in stats.items() for m, st in per.items()]
    return Table(f"noise_sweep_{name}", f"{name}: {trials} seeded trials per sigma (seed {seed}); errors of "
                 "a, b and eccentricity over the trials that gave an ellipse, and over all trials (all)",
                 SWEEP_COLUMNS, rows)


def _sweep_figure(name, stats):
    fig = new_figure(14.0, 4.0)
    axes = fig.subplots(1, 3)
    sigmas = list(stats)
    panels = (("median_rel_da", "median |error of a| / a\n(trials with an ellipse)", True),
              ("median_abs_de", "median |error of eccentricity|\n(all trials)", True),
              ("ellipse_rate", "fraction of trials giving an ellipse", False))
    for ax, (key, label, log) in zip(axes, panels):
        for m in STUDY_METHODS:
            ax.plot(sigmas, [stats[s][m][key] for s in sigmas], marker="o", color=METHOD_COLORS[m], label=m,
                    linestyle="--" if m in ("paton", "rosin") else "-", markersize=4)
        ax.set_xscale("log")
        ax.set_xticks(sigmas, [f"{s:g}" for s in sigmas])
        ax.xaxis.set_minor_formatter(NullFormatter())
        if log:
            ax.set_yscale("log")
            ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.yaxis.set_minor_formatter(NullFormatter())
        else:
            ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel("noise sigma")
        ax.set_title(label, fontsize="medium")
        ax.grid(True, which="both", color="#dddddd", linewidth=0.6)
    axes[-1].legend(loc="upper left", bbox_to_anchor=(1.03, 1.0), fontsize="small", borderaxespad=0.0)
    fig.suptitle(f"{name}: error against noise level")
    return fig


def _bias_clause(per: dict) -> str:
    more = [m for m, s in per.items() if s["more_elongated"] >= CONSISTENT]
    less = [m for m, s in per.items() if s["more_elongated"] <= 1 - CONSISTENT]
    mixed = [m for m in per if m not in more and m not in less]
    parts = []
    if more:
        parts.append(f"{names(more)} {'are' if len(more) > 1 else 'is'} more elongated than the reference in "
                     + names(pct(per[m]["more_elongated"]) for m in more) + " of trials")
    if less:
        parts.append(f"{names(less)} {'are' if len(less) > 1 else 'is'} less elongated in "
                     + names(pct(1 - per[m]["more_elongated"]) for m in less))
    if mixed:
        parts.append(f"{names(mixed)} show{'' if len(mixed) > 1 else 's'} no consistent bias (median "
                     "eccentricity error " + names(cell(per[m]["median_de"]) for m in mixed) + ")")
    return names(parts)


def _sweep_finding(sweeps: dict, trials: int, sigma: float) -> str:
    spread, curved = sweeps
    top = max(sweeps[spread])
    worst = max(max(s["median_rel_da"], s["median_rel_db"]) for s in sweeps[spread][top].values())
    per = sweeps[curved][sigma]
    ranked = sorted(per, key=lambda m: per[m]["median_abs_de"])
    failing = [m for m in STUDY_METHODS if per[m]["ellipse_rate"] < 1]
    sentence = (f"Over {trials} seeds per noise level, on {spread} every method's median semi-axis error stays "
                f"within {pct(worst)} even at sigma {top:g}; on {curved} at sigma {sigma:g} " + _bias_clause(per))
    if failing:
        sentence += ("; the trials without an ellipse are "
                     + names(f"{pct(1 - per[m]['ellipse_rate'])} for {m}" for m in failing))
    return (sentence + "; the median |eccentricity error| ranks "
            + ", ".join(f"{m} {cell(per[m]['median_abs_de'])}" for m in ranked) + ".")


def run(out: Output, *, seed: int = 0, sigma: float = SIGMA, sigmas=SWEEP_SIGMAS, trials: int = TRIALS,
        workers: int | None = None, **_) -> ExperimentResult:
    single, tables, figures = {}, [], []
    for i, name in enumerate(REFERENCES):
        single[name], table, figs = _single(name, sigma, seed, i, out)
        tables.append(table)
        figures += figs
    sigmas = tuple(sorted(set(sigmas) | {sigma}))
    sweeps = sweep(sigmas, trials, seed, workers)
    for name in REFERENCES:
        tables.append(_sweep_table(name, sweeps[name], trials, seed))
        figures += [f for f in [out.figure(f"noise_sweep_{name}", lambda n=name: _sweep_figure(n, sweeps[n]))] if f]
    setup = ("Reference ellipses " + names(f"{REFERENCES[n][1]} ({n}, {len(sample(n))} {REFERENCES[n][2]})"
                                            for n in REFERENCES)
             + f". The study's run: the points perturbed once with Gaussian noise of sigma {sigma:g} on x and y "
               f"(seed {seed}); figures show the reference solid and each fit dashed. The extension: {trials} "
               f"seeded perturbations at each sigma in {', '.join(f'{s:g}' for s in sigmas)}. "
               "Eccentricity errors count a hyperbola by its eccentricity (> 1) and a geometric fit with no "
               "finite ellipse as eccentricity 1; semi-axis errors are over the trials that gave an ellipse.")
    findings = [_single_finding(single, sigma, seed), _sweep_finding(sweeps, trials, sigma)]
    return ExperimentResult("noise", "Noise: reference against obtained", setup, STUDY, findings, tables,
                            figures, {"single": single, "sweep": sweeps},
                            {"seed": seed, "sigma": sigma, "sigmas": list(sigmas), "trials": trials})
