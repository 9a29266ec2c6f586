"""What a studio run keeps between requests: its images (with their last detections), its
experiment runs, and the files named on the command line."""

from __future__ import annotations

import os
import secrets
import shutil
import tempfile
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ImageError, VisionfitError
from ..io.files import describe_os_error
from ..io.image_header import read_header
from ..io.images import IMAGE_SUFFIXES, decode_image
from ..io.point_files import load_points
from .limits import (
    MAX_EXPERIMENT_RUNS,
    MAX_IMAGE_PIXELS,
    MAX_IMAGES,
    MAX_POINTS,
    PREVIEW_SIDE,
)


@dataclass
class StoredImage:
    """An image opened in the studio, and the detections of its last ``detect`` run."""

    id: str
    name: str
    pixels: np.ndarray
    detections: list | None = None
    parameters: dict = field(default_factory=dict)

    @property
    def width(self) -> int:
        return int(self.pixels.shape[1])

    @property
    def height(self) -> int:
        return int(self.pixels.shape[0])

    def preview_size(self) -> tuple[int, int]:
        """(width, height) of the preview: the image scaled down to :data:`PREVIEW_SIDE` at most."""
        scale = min(1.0, PREVIEW_SIDE / max(self.width, self.height))
        return max(1, round(self.width * scale)), max(1, round(self.height * scale))

    def info(self) -> dict:
        pw, ph = self.preview_size()
        return {"id": self.id, "name": self.name, "width": self.width, "height": self.height,
                "preview_width": pw, "preview_height": ph}


def check_pixel_count(width: int, height: int, name: str) -> None:
    """Refuse an image beyond :data:`MAX_IMAGE_PIXELS`."""
    if width * height > MAX_IMAGE_PIXELS:
        raise ImageError(f"{name}: {width}x{height} is {width * height} pixels, more than the studio's limit "
                         f"of {MAX_IMAGE_PIXELS}")


def read_limited_image(data: bytes, name: str) -> np.ndarray:
    """Decode an image file's bytes, refusing one beyond the pixel limit from its header, before decoding."""
    header = read_header(data)
    if header is not None:
        check_pixel_count(header.width, header.height, name)
    return decode_image(data, name, max_pixels=MAX_IMAGE_PIXELS)


class Images:
    """The images of a run, newest last; at most :data:`MAX_IMAGES` (the oldest are forgotten)."""

    def __init__(self):
        self._images: OrderedDict[str, StoredImage] = OrderedDict()
        self._lock = threading.Lock()

    def add(self, name: str, pixels: np.ndarray) -> StoredImage:
        image = StoredImage(secrets.token_hex(6), name, pixels)
        with self._lock:
            self._images[image.id] = image
            while len(self._images) > MAX_IMAGES:
                self._images.popitem(last=False)
        return image

    def get(self, image_id: str) -> StoredImage:
        with self._lock:
            image = self._images.get(image_id)
        if image is None:
            raise KeyError(image_id)
        return image


class ExperimentRuns:
    """Folders of experiment runs, each a temporary folder; at most :data:`MAX_EXPERIMENT_RUNS`."""

    def __init__(self):
        self._runs: OrderedDict[str, Path] = OrderedDict()
        self._lock = threading.Lock()

    def new(self) -> tuple[str, Path]:
        run_id = secrets.token_hex(6)
        folder = Path(tempfile.mkdtemp(prefix="visionfit-studio-"))
        with self._lock:
            self._runs[run_id] = folder
            while len(self._runs) > MAX_EXPERIMENT_RUNS:
                shutil.rmtree(self._runs.popitem(last=False)[1], ignore_errors=True)
        return run_id, folder

    def file(self, run_id: str, relative: str) -> Path:
        """A file inside a run's folder; KeyError for an unknown run or a path that leaves it."""
        with self._lock:
            folder = self._runs.get(run_id)
        if folder is None:
            raise KeyError(run_id)
        path = (folder / relative).resolve()
        if folder.resolve() not in path.parents or not path.is_file():
            raise KeyError(relative)
        return path

    def close(self) -> None:
        with self._lock:
            for folder in self._runs.values():
                shutil.rmtree(folder, ignore_errors=True)
            self._runs.clear()


def load_file(path, images: Images) -> dict:
    """A file named on the command line as a session entry: its points or its image, or its error."""
    name = os.fspath(path)
    try:
        if Path(name).suffix.lower() in IMAGE_SUFFIXES:
            try:
                data = Path(name).read_bytes()
            except OSError as exc:
                raise ImageError(f"cannot read {name}: {describe_os_error(exc)}") from None
            return {"name": name, "kind": "image",
                    "image": images.add(Path(name).name, read_limited_image(data, name)).info()}
        points = load_points(name)
        if len(points) > MAX_POINTS:
            raise VisionfitError(f"{name}: {len(points)} points, more than the studio's limit of {MAX_POINTS}")
        return {"name": name, "kind": "points", "points": points.tolist()}
    except VisionfitError as exc:
        return {"name": name, "kind": "error", "error": str(exc)}


class StudioState:
    """Everything a run keeps: images, experiment runs and the command line's files."""

    def __init__(self, paths=()):
        self.images = Images()
        self.experiments = ExperimentRuns()
        self.files = [load_file(p, self.images) for p in paths]
