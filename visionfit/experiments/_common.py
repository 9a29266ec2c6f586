"""What every experiment shares: fitting all methods, table rows, results, writing outputs."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import VisionfitError
from ..fitting.registry import STUDY_METHODS, fit
from ..io.files import describe_os_error, write_text
from ..io.point_files import load_points
from ..io.samples import sample_points_path
from ..io.tables import truncate

#: Resolution of the experiments' PNG figures (legible, and quick to render for 50-odd figures).
FIGURE_DPI = 120


def sample(name: str) -> np.ndarray:
    """One of the shipped point sets."""
    return load_points(sample_points_path(name))


def fit_all(points) -> dict:
    """``{method: FitResult}`` for the six methods, in raw coordinates (as the study did)."""
    return {m: fit(points, m) for m in STUDY_METHODS}


def shape_of(result) -> dict:
    """Kind, centre, semi-axes, eccentricity, angle, RMS distance and status of a fit (floats, NaN if none).

    For a hyperbola the semi-axes are (transverse, conjugate) and the eccentricity is > 1.
    """
    row = {"method": result.method, "kind": result.kind, "cx": math.nan, "cy": math.nan, "a": math.nan,
           "b": math.nan, "eccentricity": math.nan, "angle": math.nan}
    if result.conic is not None and result.kind in ("ellipse", "hyperbola"):
        (cx, cy), (a, b), angle = result.conic.geometry
        row.update(cx=cx, cy=cy, a=a, b=b, eccentricity=result.conic.eccentricity, angle=angle)
    row.update(rms=result.rms_orthogonal, status=result.status, iterations=result.iterations)
    return row


SHAPE_COLUMNS = [("method", "method"), ("kind", "kind"), ("cx", "centre x"), ("cy", "centre y"),
                 ("a", "semi-axis a"), ("b", "semi-axis b"), ("eccentricity", "eccentricity"),
                 ("angle", "angle (rad)"), ("rms", "RMS distance"), ("status", "status")]


def names(items) -> str:
    """``"a"``, ``"a and b"``, ``"a, b and c"``."""
    items = list(items)
    if not items:
        return "none"
    if len(items) == 1:
        return items[0]
    return f"{', '.join(items[:-1])} and {items[-1]}"


def cell(value) -> str:
    """A table cell: floats truncated to four decimals, as the study's tables."""
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return truncate(float(value))
    return "-" if value is None else str(value)


def by_kind(rows: dict) -> dict:
    """``{kind: [methods]}`` for rows ``{method: {"kind": ...}}``, in method order."""
    groups: dict = {}
    for m, r in rows.items():
        groups.setdefault(r["kind"], []).append(m)
    return groups


def returns(methods, kind: str) -> str:
    """``"m returns a hyperbola"`` or ``"m1 and m2 return hyperbolas"``."""
    if len(methods) == 1:
        return f"{methods[0]} returns {'an' if kind[0] in 'aeiou' else 'a'} {kind}"
    return f"{names(methods)} return {kind}s"


def pct(fraction: float) -> str:
    """A fraction as a percentage truncated to one decimal, for sentences."""
    return f"{truncate(100 * fraction, 1)}%"


@dataclass
class Table:
    """A results table: ``rows`` hold raw values; CSV and markdown show them truncated."""

    name: str
    title: str
    columns: list
    rows: list

    def text_rows(self) -> list[list[str]]:
        return [[cell(row.get(key)) for key, _ in self.columns] for row in self.rows]

    def to_markdown(self) -> str:
        head = [title for _, title in self.columns]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(r) + " |" for r in self.text_rows()]
        return "\n".join(lines)

    def write_csv(self, path: Path) -> None:
        """Write the table as CSV, whole or not at all (a VisionfitError saying why when it fails)."""
        buf = io.StringIO()
        writer = csv.writer(buf)
        writer.writerow([key for key, _ in self.columns])
        writer.writerows(self.text_rows())
        try:
            write_text(path, buf.getvalue())
        except OSError as exc:
            raise VisionfitError(f"{path}: cannot write ({describe_os_error(exc)})") from None

    def to_dict(self) -> dict:
        return {"name": self.name, "title": self.title, "columns": [k for k, _ in self.columns],
                "rows": [[_json_value(row.get(k)) for k, _ in self.columns] for row in self.rows]}


def _json_value(v):
    if isinstance(v, (np.floating, float)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    return v


@dataclass
class ExperimentResult:
    """One experiment's outcome.

    Attributes
    ----------
    name, title : str
    setup : str
        What was done (point sets, transforms, sigma, seed), one paragraph of markdown.
    study : str
        The study's own finding (DESIGN.md section 3), for comparison.
    findings : list of str
        Sentences generated from the numbers in ``data`` (never fixed text).
    tables : list of Table
    figures : list of str
        Paths of the figures, relative to the output folder (empty when none were written).
    data : dict
        The numbers behind the findings, for tests and further analysis.
    params : dict
    """

    name: str
    title: str
    setup: str
    study: str
    findings: list
    tables: list
    figures: list = field(default_factory=list)
    data: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"name": self.name, "title": self.title, "setup": self.setup, "study": self.study,
                "findings": list(self.findings), "tables": [t.to_dict() for t in self.tables],
                "figures": list(self.figures), "params": dict(self.params)}


class Output:
    """Where an experiment writes: figures (PNG) and tables (CSV) under ``out_dir``.

    With ``out_dir=None`` nothing is written and figures are not even drawn,
    which keeps a pure computation fast (tests, notebooks).
    """

    def __init__(self, out_dir=None, figures: bool = True):
        self.out_dir = None if out_dir is None else Path(out_dir)
        self.draw = figures and self.out_dir is not None
        if self.out_dir is not None:
            try:
                (self.out_dir / "figures").mkdir(parents=True, exist_ok=True)
                (self.out_dir / "tables").mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise VisionfitError(f"{self.out_dir}: cannot create the output folder "
                                     f"({describe_os_error(exc)})") from None

    def figure(self, name: str, make) -> str | None:
        """Draw ``make()`` (a function returning a Figure) and save it as figures/NAME.png."""
        if not self.draw:
            return None
        from ..drawing.figures import save_figure

        rel = f"figures/{name}.png"
        save_figure(make(), self.out_dir / rel, dpi=FIGURE_DPI)
        return rel

    def tables(self, tables) -> None:
        if self.out_dir is None:
            return
        for table in tables:
            table.write_csv(self.out_dir / "tables" / f"{table.name}.csv")
