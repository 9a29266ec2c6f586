"""The images of a batch: folders (recursive), globs and text files listing paths.

Every INPUT is one of: a folder, searched recursively for files with an image
extension; a glob pattern (``plates/*.png``, ``**`` allowed), whose matches are
taken as they are (a broken file named ``.png`` must give its error line, not
vanish); a text file (``.txt``, ``.lst`` or ``.list``) with one path per line,
relative to the list's folder, blank lines and ``#`` comments skipped; or an
image path. Paths are kept in the order given (a folder's in sorted order) and
each only once.
"""

from __future__ import annotations

import glob
import os
from pathlib import Path

from ..errors import ParameterError
from ..io.images import IMAGE_SUFFIXES

#: Extensions of a text file that lists image paths.
LIST_SUFFIXES = frozenset({".txt", ".lst", ".list"})


def expand_inputs(inputs) -> list[str]:
    """The image paths that ``inputs`` name, in order and without repeats.

    Parameters
    ----------
    inputs : str, path-like or sequence of them
        Folders, glob patterns, list files or image paths.

    Returns
    -------
    list of str

    Raises
    ------
    ParameterError
        When an input names nothing: a missing path, a glob without matches, an
        empty folder or list (a usage error, before any work starts).

    Examples
    --------
    >>> import os, tempfile
    >>> folder = tempfile.mkdtemp()
    >>> for name in ("b.png", "a.jpg", "notes.md"):
    ...     open(os.path.join(folder, name), "w").close()
    >>> [os.path.basename(p) for p in expand_inputs(folder)]
    ['a.jpg', 'b.png']
    """
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    seen, paths = set(), []
    for item in inputs:
        for path in _expand_one(os.fspath(item)):
            if path not in seen:
                seen.add(path)
                paths.append(path)
    return paths


def _expand_one(item: str) -> list[str]:
    if not item.strip():                   # Path("") is the current folder
        raise ParameterError(f"{item!r}: an empty input; name a folder, a glob, a list file or an image")
    path = Path(item)
    if path.is_dir():
        return _nonempty(item, "a folder with no images", _folder_images(path))
    if path.is_file() and path.suffix.lower() in LIST_SUFFIXES:
        return _nonempty(item, "a list with no paths", _listed(path))
    if path.exists() or not glob.has_magic(item):
        if not path.exists():
            raise ParameterError(f"{item}: no such file or folder")
        return [item]
    return _nonempty(item, "a pattern that matches no file", sorted(
        p for p in glob.glob(item, recursive=True) if os.path.isfile(p)))


def _nonempty(item: str, what: str, paths: list[str]) -> list[str]:
    if not paths:
        raise ParameterError(f"{item}: {what}")
    return paths


def _folder_images(folder: Path) -> list[str]:
    found = []
    for root, dirs, files in os.walk(folder):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        found += [os.path.join(root, f) for f in sorted(files)
                  if not f.startswith(".") and Path(f).suffix.lower() in IMAGE_SUFFIXES]
    return found


def _listed(list_file: Path) -> list[str]:
    try:
        text = list_file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{list_file}: cannot read the list of images ({exc})") from None
    base = list_file.parent
    lines = (line.strip() for line in text.splitlines())
    return [str(base / line) if not os.path.isabs(line) else line
            for line in lines if line and not line.startswith("#")]
