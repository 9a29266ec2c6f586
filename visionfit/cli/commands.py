"""What the point-file sub-commands ``fit`` and ``experiments`` do; :mod:`.image_commands` has
``detect`` and ``compare``, :mod:`.demo` the demo; :mod:`visionfit.cli.parser` parses the arguments."""

from __future__ import annotations

from pathlib import Path

from ..cross_check import table_number
from ..errors import FitError
from ..fitting.registry import METHODS, fit
from ..io.point_files import load_points
from ..io.tables import format_table, truncate
from .output import (
    UsageError,
    emit,
    emit_json,
    error_line,
    make_folder,
    note,
)

FIGURE_SUFFIXES = (".png", ".svg", ".eps", ".pdf")


# --- fit -------------------------------------------------------------------------------
class Refusal:
    """A method that refused the points: its name and the FitError's message, in the CLI's words."""

    def __init__(self, method: str, exc: FitError):
        self.method = method
        self.message = error_line(exc).removeprefix("visionfit: error: ").removeprefix(f"{method}: ")

    def to_dict(self) -> dict:
        return {"method": self.method, "kind": "none", "status": "error", "message": self.message}


def fit_command(args) -> int:
    points = load_points(args.points)
    methods = list(METHODS) if args.method == "all" else [args.method]
    results = [_fit_or_refusal(points, m, args.normalize) for m in methods]
    if all(isinstance(r, Refusal) for r in results):    # the points, not one method, are the problem
        raise FitError(f"{args.points}: {results[0].message}")
    fits = [r for r in results if not isinstance(r, Refusal)]
    if args.plot:
        plot_points(points, fits, args.plot, labels=args.labels, title=Path(args.points).name)
    if args.json:
        emit_json({"points": args.points, "fits": [r.to_dict() for r in results]})
    else:
        emit(fit_table(results))
    if args.plot:
        note(f"wrote {args.plot}", args.json)
    return 0


def _fit_or_refusal(points, method: str, normalize: bool):
    try:
        return fit(points, method, normalize=normalize)
    except FitError as exc:
        return Refusal(method, exc)


def _fit_row(result) -> dict:
    if isinstance(result, Refusal):
        return {"method": result.method, "kind": "none", "center": "-", "axes": "-", "ecc": "-", "angle": "-",
                "rms": "-", "status": "refused (see below)"}
    row = {"method": result.method, "kind": result.kind, "center": "-", "axes": "-", "ecc": "-", "angle": "-"}
    if result.conic is not None and result.kind in ("ellipse", "hyperbola"):
        (cx, cy), (p, q), angle = result.conic.geometry
        row.update(center=f"({table_number(cx)}, {table_number(cy)})", axes=f"({table_number(p)}, {table_number(q)})",
                   ecc=table_number(result.conic.eccentricity), angle=truncate(angle))
    row["rms"] = table_number(result.rms_orthogonal)
    iterative = result.method == "geometric"
    row["status"] = f"{result.status} ({result.iterations} it.)" if iterative else result.status
    return row


FIT_COLUMNS = [("method", "method"), ("kind", "kind"), ("center", "centre"), ("axes", "semi-axes"),
               ("ecc", "eccentricity"), ("angle", "angle (rad)"), ("rms", "RMS dist."), ("status", "status")]


def fit_table(results) -> str:
    """The study's table, one row per method (a refusal too), then a line for each that did not
    converge or refused, saying why."""
    notes = [f"{r.method}: {r.message}" for r in results
             if isinstance(r, Refusal) or r.status not in ("solved", "converged")]
    return "\n".join([format_table([_fit_row(r) for r in results], FIT_COLUMNS), *notes])


def plot_points(points, curves, path, labels=False, title=None) -> None:
    """Write a figure of the points and curves; the extension says the format."""
    from ..drawing.figures import plot_fits, save_figure

    if Path(path).suffix.lower() not in FIGURE_SUFFIXES:
        raise UsageError(f"{path}: write the figure as {', '.join(FIGURE_SUFFIXES)}")
    if Path(path).parent != Path(""):
        make_folder(Path(path).parent)
    save_figure(plot_fits(points, curves, labels=labels, title=title), path)


# --- experiments -------------------------------------------------------------------------
def experiments_command(args) -> int:
    from .. import experiments

    options = {"workers": args.jobs} if args.jobs is not None else {}
    if args.trials is not None:
        options["trials"] = args.trials
    report = experiments.run(args.name, Path(args.output), seed=args.seed, **options)
    for result in report.experiments.values():
        emit(f"{result.name}: {' '.join(result.findings)}\n")
    n_tables = sum(len(r.tables) for r in report.experiments.values())
    n_figures = sum(len(r.figures) for r in report.experiments.values())
    emit(f"wrote {report.path} with {n_tables} tables (tables/*.csv) and {n_figures} figures (figures/*.png)")
    return 0
