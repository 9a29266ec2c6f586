"""Canny's hysteresis seeded next to quiet regions: a closed contrast boundary stands out
of its quiet side even where texture on the other side sets the image's thresholds.

The automatic high threshold is at least four times the image's median gradient
magnitude, taken to be its noise. On a textured picture the median is the texture's, and
a flat disc lying on it, plainly visible, can have an edge under that threshold all
round, if above the low one: Canny's hysteresis then keeps none of it, for want of a
seed. What makes the disc visible is that its inside is quiet. So where some block near
a pixel (the 3 x 3 blocks of :data:`BLOCK` x :data:`BLOCK` magnitude samples around it)
has a median magnitude (the lower median of its samples) below :data:`QUIET` times the
image's median, the high threshold there is lowered in proportion, to at most
:data:`LOWEST` of the global one: the faint range the detector searches anyway
(:data:`visionfit.detection.plausibility.FAINT_FRACTION`), whose local-contrast test
every ellipse under the global threshold must pass. Noise alone gives block medians near
the image's median, so a flat noisy image keeps its thresholds; no threshold goes under
:data:`~visionfit.detection.edges.MIN_HIGH_THRESHOLD`.

Only the seeds change (:func:`seeded`): an edge pixel still has to be a maximum of the
gradient above the global low threshold, so every chain the global thresholds keep is
kept unchanged, and the lowered thresholds add whole chains that reach them somewhere.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["BLOCK", "LOWEST", "QUIET", "canny_gain", "seeded"]

#: Lowest local threshold, as a fraction of the image's (the detector's faint range).
LOWEST = 0.5

#: A block is quiet below this fraction of the image's median magnitude; the gain reaches
#: ``1 / LOWEST`` at ``LOWEST`` times this.
QUIET = 0.25

#: Magnitude samples per block side (a block is ``BLOCK * step`` image pixels wide).
BLOCK = 4


def canny_gain(sample: np.ndarray, step: int, shape: tuple[int, int], median: float, high: float,
               floor: float) -> np.ndarray | None:
    """The gain (H, W) float32 on the gradient magnitude for Canny's seeds (the global high
    threshold over the local one), or None where it is 1 everywhere.

    ``sample`` is the magnitude at every ``step``-th pixel of every ``step``-th row of an
    image of ``shape``, ``median`` its median, ``high`` the image's high threshold and
    ``floor`` the least high threshold (no local threshold goes under it).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> texture = rng.uniform(5, 15, (64, 64)).astype(np.float32)
    >>> canny_gain(texture, 2, (128, 128), 10.0, 40.0, 2.0) is None
    True
    >>> texture[24:40, 24:40] = 0.5                  # a quiet patch
    >>> gain = canny_gain(texture, 2, (128, 128), 10.0, 40.0, 2.0)
    >>> float(gain.max()), float(gain[0, 0])
    (2.0, 1.0)
    """
    h, w = sample.shape
    hb, wb = h // BLOCK, w // BLOCK
    if hb < 1 or wb < 1 or median <= 0:
        return None
    bar = np.float32(QUIET * median)
    quiet = cv2.erode(_quiet_medians(sample[:hb * BLOCK, :wb * BLOCK], bar), np.ones((3, 3), np.uint8),
                      borderType=cv2.BORDER_REPLICATE)
    local = high * np.clip(quiet / bar, LOWEST, 1.0)
    local = np.maximum(local, min(floor, high))
    if float(local.min()) >= high:
        return None
    return _upsampled(high / local, BLOCK * step, shape)


def _quiet_medians(sample: np.ndarray, bar: np.float32) -> np.ndarray:
    """Per block of :data:`BLOCK` x :data:`BLOCK` samples, its lower median where that is under
    ``bar`` (at least half its samples are), else infinity: a block at or over the bar sets no
    local threshold (its gain is 1 either way), so only the quiet blocks are partitioned."""
    hb, wb = sample.shape[0] // BLOCK, sample.shape[1] // BLOCK
    half = BLOCK * BLOCK // 2    # the lower median: the half-th smallest
    # the share of each block's samples under the bar: an exact mean of zeros and ones
    rows, cols = np.nonzero(cv2.resize((sample < bar).astype(np.float32), (wb, hb), interpolation=cv2.INTER_AREA) >= 0.5)
    medians = np.full((hb, wb), np.inf, np.float32)
    blocks = sample.reshape(hb, BLOCK, wb, BLOCK)[rows, :, cols, :].reshape(-1, BLOCK * BLOCK)
    medians[rows, cols] = np.partition(blocks, half - 1, axis=1)[:, half - 1]
    return medians


def _upsampled(gain: np.ndarray, size: int, shape: tuple[int, int]) -> np.ndarray:
    """The blocks' gain (hb, wb) resized bilinearly to blocks of ``size`` pixels and cut or
    padded (the last row and column repeated) to ``shape``; resized into the result itself
    where it fits (no second image-sized copy)."""
    rows, cols = gain.shape[0] * size, gain.shape[1] * size
    if rows > shape[0] or cols > shape[1]:
        full = cv2.resize(gain, (cols, rows), interpolation=cv2.INTER_LINEAR)
        full = cv2.copyMakeBorder(full, 0, max(0, shape[0] - rows), 0, max(0, shape[1] - cols), cv2.BORDER_REPLICATE)
        return np.ascontiguousarray(full[:shape[0], :shape[1]])
    out = np.empty(shape, np.float32)
    cv2.resize(gain, (cols, rows), dst=out[:rows, :cols], interpolation=cv2.INTER_LINEAR)
    out[rows:, :cols] = out[rows - 1, :cols]
    out[:, cols:] = out[:, cols - 1:cols]
    return out


def seeded(mask: np.ndarray, dx: np.ndarray, dy: np.ndarray, gain: np.ndarray, high: float):
    """x and y (raster order) of the pixels of the chains of ``mask`` (Canny's edge pixels
    above its low threshold, 8-connected) on which ``gain`` times the magnitude of (dx, dy)
    exceeds ``high`` somewhere: Canny's hysteresis with its high threshold divided by the
    gain. Every chain the global thresholds keep is kept, unchanged.

    Examples
    --------
    >>> mask = np.zeros((5, 8), np.uint8); mask[1, 1:4] = 255; mask[3, 5:8] = 255
    >>> d = np.full((5, 8), 6, np.int16); zero = np.zeros_like(d)
    >>> gain = np.ones((5, 8), np.float32); gain[3, 7] = 2.0
    >>> xs, ys = seeded(mask, d, zero, gain, 10.0)
    >>> xs.tolist(), ys.tolist()
    ([5, 6, 7], [3, 3, 3])
    """
    found = cv2.findNonZero(mask)   # raster order, as np.nonzero, and much faster
    if found is None:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    found = found.reshape(-1, 2)
    xs, ys = found[:, 0].astype(np.intp), found[:, 1].astype(np.intp)
    flat = ys * mask.shape[1] + xs      # one flat index for every lookup (2-D fancy indexing is slow)
    _, labels = cv2.connectedComponents(mask, connectivity=8, ltype=cv2.CV_32S)
    own = labels.ravel().take(flat)
    del labels
    mx, my = dx.ravel().take(flat).astype(np.float32), dy.ravel().take(flat).astype(np.float32)
    strong = np.sqrt(mx * mx + my * my) * gain.ravel().take(flat) > high
    keep = np.zeros(int(own.max()) + 1, dtype=bool)
    keep[own[strong]] = True
    chosen = keep.take(own)
    return xs[chosen], ys[chosen]
