"""The image detection works on: gray, or, for colour pictures, gray and two colour channels.

:func:`edge_image` gives the gray image of :func:`~visionfit.io.images.to_gray`
unless colour edges are asked for (``color=True``, detect's default) and the picture has
colour. Then it gives three channels: the gray image itself, and :data:`CHROMA_WEIGHT`
times the colour differences R - Y and B - Y (Y the luma the gray image is made of),
stretched by the gray image's gain (without an offset: they are differences), so that the
same picture at any gain and offset still gives the same edges. The gradient of the three
is :func:`~visionfit.detection.edges.color_gradient`: an edge of gray level alone gives the gray gradient, one of
colour alone the colour channels' step. A picture whose channels are all equal (gray
stored as RGB) is gray and takes the gray path, bit for bit.

The colour channels count half (:data:`CHROMA_WEIGHT`): photographs' colour is often
coarser than their gray level (JPEG stores it at half resolution), and at full weight
it pulls edges where both change off the gray edge (``scripts/bench_color.py``).
"""

from __future__ import annotations

import os

import numpy as np

from .._arrays import row_blocks
from ..io.images import RGB_WEIGHTS, read_image, to_gray

#: The weight of the colour differences R - Y and B - Y beside the gray level.
CHROMA_WEIGHT = 0.5

#: Rows of pixels converted at a time hold about this many pixels (bounds the float64 copies).
_CHUNK_PIXELS = 1 << 19


def edge_image(image, color: bool, max_pixels: int) -> np.ndarray:
    """The gray image, or with ``color`` and a colour picture the (H, W, 3) float32 stack of
    gray, R - Y and B - Y described in the module docstring.

    Parameters
    ----------
    image : str, path-like or array_like
        As for :func:`~visionfit.detect`.
    color : bool
        Whether a colour picture gives its colour channels too.
    max_pixels : int
        Largest width x height accepted.

    Raises
    ------
    ImageError
        As :func:`~visionfit.io.images.to_gray`.

    Examples
    --------
    >>> img = np.zeros((4, 4, 3), np.uint8); img[:, 2:, 0] = 90
    >>> edge_image(img, True, 100).shape, edge_image(img, False, 100).shape
    ((4, 4, 3), (4, 4))
    """
    if isinstance(image, (str, os.PathLike)):
        image = read_image(image, max_pixels=max_pixels)
    gray = to_gray(image, max_pixels=max_pixels)     # checks the array: shape, dtype, size, NaN
    arr = np.asarray(image)
    if not color or arr.ndim != 3 or arr.shape[2] < 3:
        return gray
    rgb = arr[:, :, :3].view(np.uint8) if arr.dtype == bool else arr[:, :, :3]
    if np.array_equal(rgb[:, :, 0], rgb[:, :, 1]) and np.array_equal(rgb[:, :, 0], rgb[:, :, 2]):
        return gray
    chunks = row_blocks(rgb.shape[0], rgb.shape[1], _CHUNK_PIXELS)
    # the luma of each chunk's halves, kept for the colour channels below (the same arrays)
    # unless that would hold more than 8 bytes a pixel of a large picture
    kept = [_half_luma(rgb, rows) for rows in chunks] if gray.size <= _KEEP_LUMA_PIXELS else None
    gain = _half_gain(rgb, bool(gray.any()), chunks, kept)
    if gain is None:
        return gray
    out = np.empty(gray.shape + (3,), dtype=np.float32)
    out[:, :, 0] = gray
    for k, rows in enumerate(chunks):
        _colour_differences(out[rows], rgb[rows], _half_luma(rgb, rows) if kept is None else kept[k], gain)
    return out


#: Pictures of at most this many pixels keep the luma of their halves (float64) from the gain to
#: the colour channels, as the detector holds their gradient (16 MB at most).
_KEEP_LUMA_PIXELS = 1 << 21


def _half_luma(rgb: np.ndarray, rows: slice) -> np.ndarray:
    """The luma of the halves of the rows' channels (float64, the halves in one pass: ``x * 0.5``
    is ``x / 2`` exactly; halves: no overflow near the float64 limit)."""
    return np.multiply(rgb[rows], 0.5, dtype=np.float64) @ RGB_WEIGHTS.astype(np.float64)


#: The colour differences are worked out in blocks of rows of about this many pixels (their
#: float64 intermediates then stay in the cache).
_BLOCK_PIXELS = 1 << 15


def _colour_differences(out: np.ndarray, rgb: np.ndarray, luma: np.ndarray, gain: float) -> None:
    """``out[:, :, 1]`` and ``out[:, :, 2]`` = (R / 2 - luma) and (B / 2 - luma) times ``gain``
    (float64, then float32), block of rows by block."""
    for rows in row_blocks(out.shape[0], out.shape[1], _BLOCK_PIXELS):
        for channel, source in ((1, 0), (2, 2)):
            difference = np.multiply(rgb[rows, :, source], 0.5, dtype=np.float64)
            difference -= luma[rows]
            difference *= gain
            out[rows, :, channel] = difference


def _half_gain(rgb: np.ndarray, gray_varies: bool, chunks: list[slice], kept=None):
    """:data:`CHROMA_WEIGHT` times the gray image's stretch, per half gray level; None for a
    picture that does not vary at all. A picture of one gray level (colour alone) is
    stretched by its channels' range instead. The luma of the halves is taken over the row
    ``chunks``, or from ``kept`` (:func:`_half_luma` of each chunk)."""
    if gray_varies:
        lo, hi = np.inf, -np.inf
        for k, rows in enumerate(chunks):
            luma = _half_luma(rgb, rows) if kept is None else kept[k]
            lo, hi = min(lo, float(luma.min())), max(hi, float(luma.max()))
    else:
        lo, hi = float(rgb.min()) / 2, float(rgb.max()) / 2
    if not hi - lo > 4.0 * float(np.finfo(np.float32).eps) * max(abs(lo), abs(hi)):
        return None
    return CHROMA_WEIGHT * 255.0 / (hi - lo)
