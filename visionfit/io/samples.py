"""Where the shipped samples are: the repository's ``samples/`` or the installed copy.

:func:`sample_path` finds one by its name inside the samples folder, from any working
folder, e.g. ``sample_path("points/ptsesp1.txt")`` or ``sample_path("images/glass_rim.png")``.
"""

from __future__ import annotations

from pathlib import Path, PurePosixPath

from ..errors import ImageError, PointFileError, VisionfitError


def samples_dir() -> Path:
    """The folder of the shipped samples: ``samples/`` beside the package in a source
    checkout, ``visionfit/samples`` in an installed copy."""
    package = Path(__file__).resolve().parents[1]
    for candidate in (package.parent / "samples", package / "samples"):
        if (candidate / "points").is_dir():
            return candidate
    raise PointFileError("the shipped samples are not installed next to the visionfit package")


def sample_names() -> list[str]:
    """The names of every shipped sample file, as :func:`sample_path` takes them."""
    root = samples_dir()
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*")
                  if p.is_file() and not p.name.startswith(".") and "__pycache__" not in p.parts)


def sample_path(name: str) -> Path:
    """The path of one shipped sample file, by its name inside the samples folder.

    Parameters
    ----------
    name : str
        A relative name with forward slashes, such as ``"points/ptsesp1.txt"``,
        ``"images/glass_rim.png"`` or ``"coins_ground_truth.json"``.

    Raises
    ------
    ImageError, PointFileError or VisionfitError
        When no shipped sample has that name (an ImageError under ``images/``, a
        PointFileError under ``points/``); the message lists the shipped names.

    Examples
    --------
    >>> sample_path("points/ptsinv1.txt").name
    'ptsinv1.txt'
    """
    if not isinstance(name, str) or not name:
        raise VisionfitError(f"a sample name is a non-empty string such as 'points/ptsesp1.txt', got {name!r}")
    parts = PurePosixPath(name).parts
    path = samples_dir().joinpath(*parts)
    if name.startswith("/") or ".." in parts or "\\" in name or not path.is_file():
        error = {"images": ImageError, "points": PointFileError}.get(parts[0] if parts else "", VisionfitError)
        raise error(f"no shipped sample named {name!r}; the samples are: {', '.join(sample_names())}")
    return path


def sample_points_path(name: str) -> Path:
    """Path of one of the study's point sets, e.g. ``sample_points_path("ptsinv1")``."""
    path = samples_dir() / "points" / (name if name.endswith(".txt") else f"{name}.txt")
    if not path.is_file():
        raise PointFileError(f"no shipped point set named {name!r}")
    return path
