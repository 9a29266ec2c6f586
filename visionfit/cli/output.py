"""What the command line writes: standard output, and files (annotated images, figures, reports).

Every file goes through :mod:`visionfit.io.files` (written whole or not at all), and
every failure becomes a :class:`~visionfit.VisionfitError` that says why in words
("no space left on the device (the disk is full)"), standard output included.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from ..errors import VisionfitError
from ..io.files import describe_os_error, write_text
from ..io.images import WRITABLE_EXTENSIONS, save_image


class UsageError(VisionfitError):
    """A command line that asks for something impossible (exit status 2, like argparse's errors)."""


def emit(text: str = "", stream=None) -> None:
    """Print a line to standard output (or ``stream``) now; a write error is a VisionfitError.

    A full disk or a closed pipe shows at the write, not as a traceback when Python
    exits: the output is flushed here, and after a failure it is sent to the null
    device so that nothing tries to write it again.
    """
    stream = sys.stdout if stream is None else stream
    try:
        stream.write(text + "\n")
        stream.flush()
    except BrokenPipeError:
        discard(stream)
        raise
    except OSError as exc:
        discard(stream)
        raise VisionfitError(f"cannot write the output: {describe_os_error(exc)}") from None


def discard(stream) -> None:
    """Point the stream's file descriptor at the null device (nothing more reaches it, without errors)."""
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, stream.fileno())
        os.close(null)
    except (OSError, ValueError, AttributeError):
        pass


def emit_json(obj) -> None:
    emit(json.dumps(obj, indent=2))


def note(text: str, to_stderr: bool) -> None:
    """A "wrote ..." line: on stderr when stdout carries JSON or CSV, else on stdout."""
    if to_stderr:
        print(text, file=sys.stderr)
    else:
        emit(text)


def error_line(exc) -> str:
    """The one line an error prints, in the command line's words."""
    return f"visionfit: error: {str(exc).replace('normalize=True', '--normalize')}"


def report_error(exc) -> None:
    try:
        print(error_line(exc), file=sys.stderr, flush=True)
    except OSError:
        pass


# --- output files ---------------------------------------------------------------------
def image_output_kind(output: str) -> str:
    """``"file"`` when ``output`` names an image file, ``"folder"`` otherwise; a UsageError for
    a file name whose extension is no image format."""
    path = Path(output)
    if output.endswith(("/", os.sep)) or path.is_dir() or not path.suffix:
        return "folder"
    if path.suffix.lower() in WRITABLE_EXTENSIONS:
        return "file"
    raise UsageError(f"-o {output}: {path.suffix} is not an image format; name a .png, .jpg, .tif or .bmp "
                     "file, or a folder")


def unique_names(inputs: list[str], tag: str, suffix: str = ".png") -> list[str]:
    """Output file names for the inputs that tell them apart.

    Inputs of the same name from different folders keep as much of their folder
    as it takes (``a_x_detections.png``, ``b_x_detections.png``); the same input
    given again is numbered (``x_detections_2.png``).
    """
    parts = [list(Path(os.path.abspath(p)).with_suffix("").parts[1:]) or ["image"] for p in inputs]
    depth = [1] * len(inputs)
    for _ in range(max(len(p) for p in parts)):
        names = ["_".join(p[-d:]) for p, d in zip(parts, depth)]
        grow = [i for i in range(len(parts)) if depth[i] < len(parts[i]) and _differs(parts, names, i)]
        if not grow:
            break
        for i in grow:
            depth[i] += 1
    names, seen = [], {}
    for p, d in zip(parts, depth):
        base = "_".join(p[-d:]) + f"_{tag}"
        seen[base] = seen.get(base, 0) + 1
        names.append(base + (f"_{seen[base]}" if seen[base] > 1 else "") + suffix)
    return names


def _differs(parts, names, i) -> bool:
    """Whether another input with the same current name is a different file."""
    return any(names[j] == names[i] and parts[j] != parts[i] for j in range(len(parts)) if j != i)


def output_paths(output: str | None, inputs: list[str], tag: str) -> list[Path | None]:
    """Where each input's annotated image goes (None for no drawing)."""
    if not output:
        return [None] * len(inputs)
    if image_output_kind(output) == "file":
        if len(inputs) > 1:
            raise UsageError(f"-o {output}: {len(inputs)} inputs need an output folder, not a file")
        return [Path(output)]
    folder = Path(output)
    make_folder(folder)
    return [folder / name for name in unique_names(inputs, tag)]


def make_folder(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise VisionfitError(f"{folder}: cannot create the output folder ({describe_os_error(exc)})") from None


def write_image(path: Path, image) -> None:
    """Save an annotated image, creating missing parent folders."""
    if path.parent != Path(""):
        make_folder(path.parent)
    save_image(path, image)


def write_report(path: Path, text: str) -> None:
    try:
        write_text(path, text)
    except OSError as exc:
        raise VisionfitError(f"{path}: cannot write ({describe_os_error(exc)})") from None
