"""Point files: the study's point-file format and plain text/CSV, read and written.

The study's format: the first line holds the number of points n, then n lines
``x y`` separated by white space. Plain files have two columns separated by
white space, commas or semicolons, with an optional header line.
"""

from __future__ import annotations

import os
import re

import numpy as np

from ..errors import PointFileError

_SEPARATORS = re.compile(r"[\s,;]+")


def _parse_row(line: str, where: str) -> list[float]:
    fields = [f for f in _SEPARATORS.split(line.strip()) if f]
    try:
        values = [float(f) for f in fields]
    except ValueError:
        raise PointFileError(f"{where}: not a number in {line.strip()!r}") from None
    return values


def parse_points(text: str, source: str = "<text>") -> np.ndarray:
    """Parse a point set in the study's format or as two columns of numbers."""
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise PointFileError(f"{source}: no points in the file")
    first_no, first = lines[0]
    header = _parse_row_or_none(first)
    declared = None
    if header is None:
        lines = lines[1:]
    elif len(header) == 1:
        if header[0] != int(header[0]) or header[0] < 0:
            raise PointFileError(f"{source}:{first_no}: the point count {first.strip()!r} is not a whole number")
        declared = int(header[0])
        lines = lines[1:]
    rows = []
    for no, line in lines:
        values = _parse_row(line, f"{source}:{no}")
        if len(values) != 2:
            raise PointFileError(f"{source}:{no}: expected two numbers (x y), got {len(values)}")
        rows.append(values)
    if declared is not None and declared != len(rows):
        raise PointFileError(f"{source}: the first line says {declared} points but {len(rows)} follow")
    if not rows:
        raise PointFileError(f"{source}: no points in the file")
    pts = np.array(rows, dtype=float)
    if not np.all(np.isfinite(pts)):
        raise PointFileError(f"{source}: the points contain NaN or infinity")
    return pts


def _parse_row_or_none(line: str):
    try:
        return _parse_row(line, "")
    except PointFileError:
        return None


def load_points(path) -> np.ndarray:
    """Read an (N, 2) point set from a study point file, a text file or a CSV file.

    Raises
    ------
    PointFileError
        When the file is missing, unreadable, or holds anything but points.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise PointFileError(f"{path}: cannot read the point file ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise PointFileError(f"{path}: not a text file of points") from None
    return parse_points(text, path)


def format_points(points, fmt: str = "study") -> str:
    """Points as text: ``"study"`` (count line, then ``x y`` rows) or ``"csv"`` (``x,y`` header)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if fmt == "study":
        rows = [str(len(pts))] + [f"{x:.6f} {y:.6f}" for x, y in pts]
    elif fmt == "csv":
        rows = ["x,y"] + [f"{x!r},{y!r}" for x, y in pts.tolist()]
    else:
        raise PointFileError(f"unknown point format {fmt!r}; use 'study' or 'csv'")
    return "\n".join(rows) + "\n"


def save_points(path, points, fmt: str | None = None) -> None:
    """Write points; the format follows the extension (``.csv``) unless given."""
    path = os.fspath(path)
    fmt = fmt or ("csv" if path.lower().endswith(".csv") else "study")
    text = format_points(points, fmt)
    try:
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text)
    except OSError as exc:
        raise PointFileError(f"{path}: cannot write the point file ({exc.strerror or exc})") from None
