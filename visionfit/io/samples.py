"""Where the shipped samples are: the repository's ``samples/`` or the installed copy."""

from __future__ import annotations

from pathlib import Path

from ..errors import PointFileError


def samples_dir() -> Path:
    """The folder of the shipped samples: ``samples/`` beside the package in a source
    checkout, ``visionfit/samples`` in an installed copy."""
    package = Path(__file__).resolve().parents[1]
    for candidate in (package.parent / "samples", package / "samples"):
        if (candidate / "points").is_dir():
            return candidate
    raise PointFileError("the shipped samples are not installed next to the visionfit package")


def sample_points_path(name: str) -> Path:
    """Path of one of the study's point sets, e.g. ``sample_points_path("ptsinv1")``."""
    path = samples_dir() / "points" / (name if name.endswith(".txt") else f"{name}.txt")
    if not path.is_file():
        raise PointFileError(f"no shipped point set named {name!r}")
    return path
