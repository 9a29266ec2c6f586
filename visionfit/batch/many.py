"""``detect_many``: detection over many images in memory or on disk, on all cores or a Dask cluster."""

from __future__ import annotations

import os
from functools import partial

from ..detection.pipeline import detect
from ..errors import ImageError, VisionfitError
from ..io.images import read_image
from .executors import default_jobs, unordered
from .plan import make_settings
from .work import DEFAULT_MAX_PIXELS


def detect_many(images, *, jobs=None, client=None, max_pixels=DEFAULT_MAX_PIXELS, **params):
    """Yield ``(source, detections or error)`` for every image, in the order they finish.

    Parameters
    ----------
    images : iterable of paths or arrays
        Consumed lazily, a few at a time, so a generator of arrays is never all
        in memory at once.
    jobs : int, optional
        Worker processes (default: one per core; 1 runs in this process).
    client : distributed.Client, optional
        Run on this Dask cluster instead (paths are read by the workers).
    max_pixels : int
        Largest image file (width x height) read.
    **params
        Parameters of :func:`visionfit.detect`, checked before any work.

    Yields
    ------
    source : str or int
        The path as given, or the position of an array in ``images``.
    result : list of Detection or VisionfitError
        The detections, or the error that this one image raised (the others go on).

    Examples
    --------
    >>> import numpy as np
    >>> blank = np.zeros((40, 50), dtype=np.uint8)
    >>> [(source, found) for source, found in detect_many([blank, "no/such.png"], jobs=1)][0]
    (0, [])
    """
    make_settings(params, max_pixels, False)
    jobs = default_jobs() if jobs is None else jobs
    work = partial(_detect_one, params=params, max_pixels=max_pixels)
    for (source, _), result in unordered(work, _sources(images), fail=_lost, jobs=jobs, client=client,
                                         light=_is_path):
        yield source, result


def _is_path(item) -> bool:
    """Paths may share a Dask task; an array travels in a task of its own, so few are in flight."""
    return isinstance(item[1], (str, os.PathLike))


def _sources(images):
    for index, image in enumerate(images):
        is_path = isinstance(image, (str, os.PathLike))
        yield (os.fspath(image) if is_path else index), image


def _detect_one(item, params: dict, max_pixels: int):
    source, image = item
    try:
        if isinstance(image, (str, os.PathLike)):
            image = read_image(image, max_pixels=max_pixels)
        return detect(image, **params)
    except VisionfitError as exc:
        return exc
    except MemoryError:
        return ImageError(f"{source}: not enough memory to process the image")


def _lost(item, message: str) -> VisionfitError:
    return VisionfitError(f"{item[0]}: {message}")
