"""What an image file's header says, read before decoding: its size, format and EXIF orientation.

Pillow's format plugins read the header of an image held in memory without
decoding its pixels. They are called directly, not through ``PIL.Image.open``,
whose own decompression-bomb check raises on large images before their size can
be read: visionfit applies its own pixel limit (see
:data:`visionfit.io.images.DEFAULT_MAX_PIXELS`) and says how large the image is.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

#: Formats whose EXIF orientation OpenCV applies when it reads a file (cv2.imread with
#: its default flags); visionfit decodes with IMREAD_UNCHANGED and applies it itself.
ORIENTED_FORMATS = frozenset({"JPEG", "MPO", "PNG", "WEBP"})

#: EXIF orientation tag.
_ORIENTATION_TAG = 0x0112


@dataclass(frozen=True)
class Header:
    """An image file's header: ``width`` x ``height`` pixels, Pillow's ``format`` name and
    the EXIF ``orientation`` (1 to 8; 1 when absent)."""

    width: int
    height: int
    format: str
    orientation: int = 1

    @property
    def pixels(self) -> int:
        return self.width * self.height


def read_header(data: bytes) -> Header | None:
    """The header of an encoded image, or None when Pillow does not recognise it.

    Examples
    --------
    >>> import cv2, numpy as np
    >>> ok, png = cv2.imencode(".png", np.zeros((3, 5), np.uint8))
    >>> read_header(png.tobytes())
    Header(width=5, height=3, format='PNG', orientation=1)
    >>> read_header(b"not an image") is None
    True
    """
    from PIL import Image

    prefix = data[:16].ljust(16, b"\0")      # plugins' checks read fixed offsets of the prefix
    for load_plugins in (Image.preinit, Image.init):
        load_plugins()
        for name in list(Image.ID):
            opened = _open_with(Image.OPEN[name], data, prefix)
            if opened is not None:
                return Header(int(opened.size[0]), int(opened.size[1]), str(opened.format),
                              _orientation(opened))
    return None


def _open_with(plugin, data: bytes, prefix: bytes):
    """The plugin's lazily opened image (header read, pixels not decoded), or None."""
    factory, accept = plugin
    if accept is not None:
        try:
            verdict = accept(prefix)      # Pillow >= 10 may give a warning text instead of False
        except Exception:  # noqa: BLE001 - a check that cannot read the prefix does not accept it
            return None
        if isinstance(verdict, str) or not verdict:
            return None
    try:
        return factory(io.BytesIO(data), "")
    except Exception:  # noqa: BLE001 - a plugin rejects a header in many ways; OpenCV gets its turn
        return None


def _orientation(opened) -> int:
    try:
        value = opened.getexif().get(_ORIENTATION_TAG, 1)
    except Exception:  # noqa: BLE001 - a broken EXIF block is no orientation, as for OpenCV
        return 1
    return int(value) if isinstance(value, int) and 1 <= value <= 8 else 1


def apply_orientation(image: np.ndarray, orientation: int) -> np.ndarray:
    """The image turned and flipped as EXIF ``orientation`` asks (OpenCV's ``ApplyExifOrientation``).

    Examples
    --------
    >>> a = np.arange(6).reshape(2, 3)
    >>> apply_orientation(a, 6).tolist()          # turned 90 degrees clockwise
    [[3, 0], [4, 1], [5, 2]]
    """
    if orientation in (5, 6, 7, 8):
        image = np.swapaxes(image, 0, 1)
    flip = {2: (1,), 3: (0, 1), 4: (0,), 6: (1,), 7: (0, 1), 8: (0,)}.get(orientation, ())
    return np.ascontiguousarray(np.flip(image, flip) if flip else image)
