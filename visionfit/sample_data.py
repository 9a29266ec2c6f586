"""Where the shipped samples are: the repository's ``samples/`` or the installed copy."""

from __future__ import annotations

from pathlib import Path

from .errors import PointFileError


def samples_dir() -> Path:
    here = Path(__file__).resolve().parent
    for candidate in (here.parent / "samples", here / "samples"):
        if (candidate / "points").is_dir():
            return candidate
    raise PointFileError("the shipped samples are not installed next to the visionfit package")


def sample_points_path(name: str) -> Path:
    """Path of one of the study's point sets, e.g. ``sample_points_path("ptsinv1")``."""
    path = samples_dir() / "points" / (name if name.endswith(".txt") else f"{name}.txt")
    if not path.is_file():
        raise PointFileError(f"no shipped point set named {name!r}")
    return path
