"""Point files: the study's point-file format and plain text/CSV, read and written.

The study's format: the first line holds the number of points n, then n lines
``x y`` separated by white space. Plain files have two columns separated by
white space, commas or semicolons, with an optional header line of words (such
as ``x,y``). Blank lines and lines starting with ``#`` are skipped, and so is a
UTF-8 byte-order mark.

Nothing is dropped silently: a first line is skipped only when it is exactly a
count (one non-negative integer, which must equal the number of rows that follow)
or clearly a header (words, none of them a number); any other line that is not
two numbers is an error that names its line number. Numbers are plain decimal
literals (``12``, ``-3.5``, ``1e-3``, ``nan``, ``inf``): Python's other spellings,
such as ``1_00``, are not numbers here.
"""

from __future__ import annotations

import os
import re
import stat

import numpy as np

from ..errors import PointFileError
from .files import describe_os_error, path_text, path_to_read, write_text

_SEPARATORS = re.compile(r"[\s,;]+")

#: A plain decimal number, or nan / inf / infinity (signed, any case).
_NUMBER = re.compile(r"[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|nan|inf|infinity)", re.IGNORECASE)

#: A point count: digits only.
_COUNT = re.compile(r"\d+")

#: A header word: starts with a letter or an underscore.
_WORD = re.compile(r"[^\W\d]", re.UNICODE)


def _fields(line: str) -> list[str]:
    return [f for f in _SEPARATORS.split(line.strip()) if f]


def _parse_row(line: str, where: str) -> list[float]:
    values = []
    for field in _fields(line):
        if not _NUMBER.fullmatch(field):
            raise PointFileError(f"{where}: not a number: {field!r} in {line.strip()!r}")
        values.append(float(field))
    return values


def _is_header(fields: list[str]) -> bool:
    """Words, none of them a number (``x y``, ``X;Y``, ``col_1,col_2``)."""
    return bool(fields) and all(_WORD.match(f) and not _NUMBER.fullmatch(f) for f in fields)


def parse_points(text: str, source: str = "<text>") -> np.ndarray:
    """Parse a point set in the study's format or as two columns of numbers.

    Raises
    ------
    PointFileError
        For anything but points (see the module docstring), naming the line.

    Examples
    --------
    >>> parse_points("2\\n1 2\\n3 4\\n").tolist()
    [[1.0, 2.0], [3.0, 4.0]]
    >>> parse_points("x,y\\n1,2\\n").tolist()
    [[1.0, 2.0]]
    """
    text = text.removeprefix("\ufeff")
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise PointFileError(f"{source}: no points in the file")
    declared, lines = _first_line(lines, source)
    rows = []
    for no, line in lines:
        values = _parse_row(line, f"{source}:{no}")
        if len(values) != 2:
            raise PointFileError(f"{source}:{no}: expected two numbers (x y), got {len(values)}")
        if not all(np.isfinite(values)):
            raise PointFileError(f"{source}:{no}: the point {line.strip()!r} has NaN or infinity "
                                 "(or a number beyond the float range)")
        rows.append(values)
    if declared is not None and declared != len(rows):
        raise PointFileError(f"{source}: the first line says {declared} points but {len(rows)} follow")
    if not rows:
        raise PointFileError(f"{source}: no points in the file")
    return np.array(rows, dtype=float)


def _first_line(lines: list[tuple[int, str]], source: str):
    """(declared count or None, the lines that hold points): the first line is a count,
    a header, or already a row of points."""
    no, first = lines[0]
    fields = _fields(first)
    if _is_header(fields):
        return None, lines[1:]
    if len(fields) == 1:
        if not _COUNT.fullmatch(fields[0]):
            raise PointFileError(f"{source}:{no}: the point count {fields[0]!r} is not a whole number >= 0 "
                                 "(the first line of a study point file is the number of points)")
        return int(fields[0]), lines[1:]
    return None, lines


def load_points(path) -> np.ndarray:
    """Read an (N, 2) point set from a study point file, a text file or a CSV file.

    A named pipe is read as far as its writer writes; one that nothing writes to is
    an empty file (its open does not wait for a writer).

    Raises
    ------
    PointFileError
        When ``path`` is no path, or the file is missing, unreadable, or holds anything
        but points.
    """
    path = path_to_read(path, "a point file", PointFileError)
    try:
        raw = _file_bytes(path)
    except ValueError:                  # a NUL character in the name
        raise PointFileError(f"{path!r}: not a valid file name (it contains a NUL character)") from None
    except OSError as exc:
        raise PointFileError(f"{path}: cannot read the point file ({describe_os_error(exc)})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise PointFileError(f"{path}: not a text file of points") from None
    return parse_points(text, path)


def _file_bytes(path: str) -> bytes:
    """The file's bytes; a named pipe is opened without waiting for a writer, then read as usual."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    with open(fd, "rb") as fh:
        if stat.S_ISFIFO(os.fstat(fd).st_mode):
            os.set_blocking(fd, True)     # with no writer a read ends at once, else it waits for the data
        return fh.read()


def format_points(points, fmt: str = "study") -> str:
    """Points as text: ``"study"`` (count line, then ``x y`` rows) or ``"csv"`` (``x,y`` header).

    Raises
    ------
    PointFileError
        For an unknown format, or points that are not an (N, 2) array (or an OpenCV
        contour, (N, 1, 2)) of finite numbers.
    """
    pts = _writable_points(points)
    if fmt == "study":
        rows = [str(len(pts))] + [f"{x:.6f} {y:.6f}" for x, y in pts]
    elif fmt == "csv":
        rows = ["x,y"] + [f"{x!r},{y!r}" for x, y in pts.tolist()]
    else:
        raise PointFileError(f"unknown point format {fmt!r}; use 'study' or 'csv'")
    return "\n".join(rows) + "\n"


def _writable_points(points) -> np.ndarray:
    """The points as a float (N, 2) array, or a PointFileError saying why they cannot be written."""
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PointFileError(f"points to write must be numbers in an (N, 2) array: {exc}") from None
    if (pts.ndim == 3 and pts.shape[1:] == (1, 2)) or pts.shape == (0,):    # an OpenCV contour; no points
        pts = pts.reshape(-1, 2)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise PointFileError(f"points to write must have shape (N, 2), got {pts.shape}")
    if not np.isfinite(pts).all():
        raise PointFileError("points to write contain NaN or infinity, which a point file cannot hold")
    return pts


def save_points(path, points, fmt: str | None = None) -> None:
    """Write points, whole or not at all; the format follows the extension (``.csv``) unless given.

    The text goes to a temporary file beside ``path`` that replaces it only once it is
    complete (:func:`visionfit.io.files.write_text`): a full disk or Ctrl-C leaves the
    previous file, or none, never a truncated one.

    Raises
    ------
    PointFileError
        For an unknown format, points that are not an (N, 2) array of finite numbers, or
        a write that fails (saying why: disk full, ...).
    """
    try:
        path = path_text(path)
    except OSError as exc:
        raise PointFileError(f"cannot write the point file: {describe_os_error(exc)}") from None
    fmt = fmt or ("csv" if path.lower().endswith(".csv") else "study")
    text = format_points(points, fmt)
    try:
        write_text(path, text)
    except OSError as exc:
        raise PointFileError(f"{path}: cannot write the point file ({describe_os_error(exc)})") from None
