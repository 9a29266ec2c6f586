"""One image's work, as a worker process or a Dask worker does it: read, detect, draw, one record.

:func:`process_image` never raises for a bad image: whatever goes wrong with
one file (missing, unreadable, corrupt, truncated, empty, over the pixel limit,
not an image, out of memory) becomes that image's error record, so the run goes
on. Workers read the images themselves; only the paths go out and only the
records come back.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

from ..detection.pipeline import detect
from ..detection.summary import detection_summary
from ..drawing.render import render
from ..errors import VisionfitError
from ..io.files import describe_os_error
from ..io.images import DEFAULT_MAX_PIXELS, read_image, save_image
from ..io.quiet import c_stderr_silenced


@dataclass(frozen=True)
class Settings:
    """What every image of a run is processed with.

    Attributes
    ----------
    params : dict
        Keyword arguments of :func:`visionfit.detect`.
    max_pixels : int
        Largest image accepted (width x height).
    with_points : bool
        Whether each detection's line carries its supporting edge points.
    params_hash : str
        The hash of all the above, written in every line (see :func:`.journal.params_hash`).
    """

    params: dict
    max_pixels: int = DEFAULT_MAX_PIXELS
    with_points: bool = False
    params_hash: str = ""


@dataclass(frozen=True)
class Task:
    """One image to process: its path, its file's fingerprint, where to draw it (or None)."""

    image: str
    fingerprint: dict | None = None
    render_path: str | None = None


def process_image(task: Task, settings: Settings) -> dict:
    """The record of one image: the ``detect --json`` object with status, error, hash and time.

    Examples
    --------
    >>> record = process_image(Task("no/such/image.png"), Settings({}))
    >>> record["status"], "not found" in record["error"]
    ('error', True)
    """
    start = time.perf_counter()
    record = {"image": task.image}
    try:
        record.update(_detect_file(task, settings))
        record.update(status="ok", error=None)
    except _RenderFailed as failure:
        record.update(failure.found, status="error", error=str(failure))
    except VisionfitError as exc:
        record.update(status="error", error=str(exc))
    except MemoryError:
        record.update(status="error", error=f"{task.image}: not enough memory to process the image")
    except Exception as exc:  # noqa: BLE001 - one image's failure must not stop the run
        record.update(status="error", error=f"{task.image}: unexpected {type(exc).__name__}: {exc}")
    return _finish(record, task, settings, time.perf_counter() - start)


def error_record(task: Task, settings: Settings, message: str) -> dict:
    """The record of an image that could not be processed at all (its worker kept dying)."""
    return _finish({"image": task.image, "status": "error", "error": f"{task.image}: {message}"},
                   task, settings, None)


def _finish(record: dict, task: Task, settings: Settings, seconds: float | None) -> dict:
    record.update(params_hash=settings.params_hash, file=task.fingerprint,
                  seconds=None if seconds is None else round(seconds, 6))
    return record


class _RenderFailed(VisionfitError):
    """The detections were found but the annotated image could not be written."""

    def __init__(self, message: str, found: dict):
        super().__init__(message)
        self.found = found


def _detect_file(task: Task, settings: Settings) -> dict:
    with c_stderr_silenced():              # libpng's own lines: the error record says what is wrong
        image = read_image(task.image, max_pixels=settings.max_pixels)
    detections = detect(image, **settings.params)
    found = {"width": int(image.shape[1]), "height": int(image.shape[0]),
             "detections": [detection_summary(d, i, settings.with_points) for i, d in enumerate(detections)]}
    if task.render_path:
        try:
            os.makedirs(os.path.dirname(task.render_path) or ".", exist_ok=True)
            save_image(task.render_path, render(image, detections, centers=True, points=settings.with_points))
        except (OSError, VisionfitError) as exc:
            raise _RenderFailed(f"{task.render_path}: cannot write the annotated image ({_reason(exc)})",
                                found) from None
    return found


def _reason(exc: Exception) -> str:
    return describe_os_error(exc) if isinstance(exc, OSError) else str(exc)
