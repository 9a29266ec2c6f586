"""Ellipses from thresholded regions: ``detect(image, source="regions")``.

The "contour extraction" half of ellipse detection, as OpenCV's fitEllipse sample
does it (threshold, contours, fit), with sub-pixel outlines and robust fits:

1. The gray image (:func:`~visionfit.io.images.to_gray`, 0..255), smoothed by
   ``sigma``, is thresholded: by default midway between the median gray levels
   of the two classes Otsu's method splits the pixels into (where a blurred step
   between two levels crosses at its true edge; Otsu's own split lies anywhere
   between them on a two-level picture), or at a given gray level, or
   ``"adaptive"``: each pixel against the mean of its neighbourhood (a Gaussian
   window of :data:`ADAPTIVE_WINDOW` times the shorter side).
2. ``cv2.findContours`` of the foreground (pixels above the level) with a two-level
   hierarchy gives every boundary between foreground and background once: the
   outer boundaries of bright regions and the boundaries of their holes, which
   are the outlines of dark regions. Outlines are cut where they run along the
   image's border (that is the frame, not the region), so partly visible regions
   keep the part that is theirs.
3. Each outline pixel is moved along the gradient to where the smoothed image
   crosses the level (linear interpolation between samples a quarter pixel
   apart): sub-pixel outline points.
4. Robust fits, the score and the rule that rejects outlines that are not
   ellipses: :mod:`.region_fits`.

Rooms it may import: geometry, io, fitting (it is part of :mod:`visionfit.detection`).
"""

from __future__ import annotations

import cv2
import numpy as np
from skimage.filters import threshold_otsu

from .._arrays import split_by_sizes
from ..io.images import to_gray
from .region_fits import region_detections, sample_image

#: The adaptive threshold compares each pixel with a Gaussian-weighted local mean whose
#: sigma is this fraction of the image's shorter side.
ADAPTIVE_WINDOW = 1 / 16

#: Outline points are looked for this far (pixels) on either side of their pixel, along the gradient.
SEARCH = 2.0

#: Step (pixels) of the samples along the gradient.
STEP = 0.25

_SMALLEST_SIDE = 8


def detect_regions(image, p: dict) -> list[dict]:
    """The detections of ``source="regions"`` (see the module docstring), sorted by score,
    each as the fields of a :class:`~visionfit.Detection`.

    ``p`` holds :func:`~visionfit.detection.parameters.check_parameters`' checked parameters.
    """
    gray = to_gray(image, max_pixels=p["max_pixels"])
    if min(gray.shape) < _SMALLEST_SIDE or float(gray.max() - gray.min()) < 1e-3:
        return []
    if p["max_axis"] is None:
        p["max_axis"] = float(max(gray.shape))
    smooth = cv2.GaussianBlur(gray, (0, 0), p["sigma"], borderType=cv2.BORDER_REPLICATE) if p["sigma"] > 0 else gray
    level = threshold_level(smooth, p["threshold"])
    outlines = region_outlines(smooth > level, min_points=_fewest_points(p["min_axis"]))
    detections = region_detections(outlines_points(smooth, level, outlines), smooth, p)
    detections.sort(key=lambda d: -d["score"])
    return detections


def threshold_level(smooth: np.ndarray, rule) -> np.ndarray | float:
    """The threshold: Otsu's level, the given gray level, or (``"adaptive"``) a map of local means.

    Examples
    --------
    >>> img = np.zeros((20, 20), np.float32); img[5:15, 5:15] = 200
    >>> 0 < threshold_level(img, "otsu") < 200, threshold_level(img, 100.0)
    (True, 100.0)
    """
    if rule == "otsu":
        return _between_class_medians(smooth)
    if rule == "adaptive":
        return _local_mean(smooth, max(2.0, ADAPTIVE_WINDOW * min(smooth.shape)))
    return float(rule)


#: Bins of the gray-level histogram that Otsu's split and the class medians are read from:
#: skimage's 256 bins of Otsu's method, each cut in 16 for the medians.
_OTSU_BINS, _FINE = 256, 16


def _between_class_medians(smooth: np.ndarray) -> float:
    """Midway between the medians of the two classes of Otsu's split, both read from one
    histogram (the medians interpolated within bins of 1/4096 of the gray range).

    Examples
    --------
    >>> img = np.zeros((20, 20), np.float32); img[5:15, 5:15] = 200
    >>> round(_between_class_medians(img), 1)
    100.0
    """
    lo, hi = float(smooth.min()), float(smooth.max())
    bins = _OTSU_BINS * _FINE
    counts = cv2.calcHist([np.ascontiguousarray(smooth, dtype=np.float32)], [0], None, [bins],
                          [lo, hi + (hi - lo) * 1e-6]).ravel()   # the top open: float32 keeps 1e-6
    split = _FINE * (threshold_otsu(hist=(counts.reshape(_OTSU_BINS, _FINE).sum(axis=1), np.arange(_OTSU_BINS)))
                     + 1) - _FINE // 2
    width = (hi - lo) / bins
    return float(0.5 * (_median(counts[split:], lo + split * width, width) + _median(counts[:split], lo, width)))


def _median(counts: np.ndarray, start: float, width: float) -> float:
    """The median of values binned in ``counts`` (bins of ``width`` from ``start``), spread evenly in each bin."""
    cum = np.cumsum(counts)
    half = 0.5 * cum[-1]
    j = int(np.searchsorted(cum, half))
    before = cum[j - 1] if j else 0.0
    return start + width * (j + (half - before) / counts[j])


def _local_mean(image: np.ndarray, sigma: float) -> np.ndarray:
    """The Gaussian-weighted local mean of ``image``: blurred at a resolution of about
    ``sigma / 4`` pixels, where the window is a few samples wide, and interpolated back
    (a blur of ``sigma`` at full size would cost the window's width per pixel)."""
    h, w = image.shape
    step = max(1.0, sigma / 4)
    small = cv2.resize(image, (max(1, round(w / step)), max(1, round(h / step))), interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small, (0, 0), sigma / step, borderType=cv2.BORDER_REPLICATE)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)


def _fewest_points(min_axis: float) -> int:
    """Outline pixels of the smallest region worth fitting: a disc of radius ``min_axis``
    has about 4 sqrt(2) min_axis of 8-connected outline pixels."""
    return max(8, int(4 * min_axis))


def region_outlines(mask: np.ndarray, min_points: int = 8) -> list[np.ndarray]:
    """Every boundary between the foreground (``mask``) and the background, as (N, 2)
    integer (x, y) foreground pixels in order, cut where it runs along the image's border.

    Examples
    --------
    >>> m = np.zeros((30, 30), bool); m[5:25, 5:25] = True; m[10:20, 10:20] = False
    >>> sorted(len(o) for o in region_outlines(m))
    [40, 76]
    """
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    h, w = mask.shape
    out = []
    for contour in contours:
        pts = contour.reshape(-1, 2)
        if len(pts) < min_points:
            continue
        on_border = (pts[:, 0] == 0) | (pts[:, 1] == 0) | (pts[:, 0] == w - 1) | (pts[:, 1] == h - 1)
        out += [piece for piece in _pieces(pts, on_border) if len(piece) >= min_points]
    return out


def _pieces(pts: np.ndarray, cut: np.ndarray) -> list[np.ndarray]:
    """The runs of a closed outline between its cut points (the whole outline when none is cut)."""
    if not cut.any():
        return [pts]
    first = int(np.argmax(cut))
    pts, cut = np.roll(pts, -first, axis=0), np.roll(cut, -first)     # start on a cut point
    edges = np.flatnonzero(np.diff(cut.astype(np.int8)))
    starts, ends = edges[::2] + 1, np.append(edges[1::2] + 1, len(pts))[:len(edges[::2])]
    return [pts[s:e] for s, e in zip(starts, ends)]


def outlines_points(smooth: np.ndarray, level, outlines: list[np.ndarray]) -> list[np.ndarray]:
    """:func:`outline_points` of each outline, all sampled in one pass."""
    if not outlines:
        return []
    found, points = _crossings(smooth, level, np.concatenate(outlines))
    ends = np.cumsum([len(o) for o in outlines])
    counts = np.diff(np.concatenate([[0], np.cumsum(found)[ends - 1]]))
    return split_by_sizes(points, counts)


def outline_points(smooth: np.ndarray, level, pixels: np.ndarray) -> np.ndarray:
    """Sub-pixel points of an outline: from each pixel, along the smoothed image's gradient,
    the nearest crossing of the threshold within :data:`SEARCH` pixels (pixels with none
    are dropped). ``level`` is a number or a map of levels (read at each pixel).

    Examples
    --------
    >>> img = np.zeros((20, 20), np.float32); img[:, 10:] = 200
    >>> outline_points(img, 100.0, np.array([[10, 5], [10, 6]])).round(3).tolist()
    [[9.5, 5.0], [9.5, 6.0]]
    """
    return _crossings(smooth, level, pixels)[1]


def _crossings(smooth: np.ndarray, level, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(found (N,) per pixel, the sub-pixel points of the pixels found) of :func:`outline_points`."""
    h, w = smooth.shape
    x, y = pixels[:, 0], pixels[:, 1]
    xm, xp = np.maximum(x - 1, 0), np.minimum(x + 1, w - 1)
    ym, yp = np.maximum(y - 1, 0), np.minimum(y + 1, h - 1)
    gx = (smooth[y, xp] - smooth[y, xm]).astype(np.float64)
    gy = (smooth[yp, x] - smooth[ym, x]).astype(np.float64)
    norm = np.hypot(gx, gy)
    good = norm > 0
    found = np.zeros(len(pixels), dtype=bool)
    if not good.any():
        return found, np.zeros((0, 2))
    x, y, nx, ny = x[good], y[good], gx[good] / norm[good], gy[good] / norm[good]
    here = level if np.ndim(level) == 0 else level[y, x][:, None].astype(np.float64)
    t = np.arange(-SEARCH, SEARCH + STEP / 2, STEP)
    near = np.abs(t) <= 1.0            # a pixel of the outline mostly has its crossing within one pixel
    s, hit = _nearest_crossings(smooth, here, x, y, nx, ny, t[near])
    if not hit.all():                  # the rest: the whole search (intervals nearer first, as above)
        rest = np.flatnonzero(~hit)
        s[rest], hit[rest] = _nearest_crossings(smooth, here if np.ndim(here) == 0 else here[rest],
                                                x[rest], y[rest], nx[rest], ny[rest], t)
    found[np.flatnonzero(good)[hit]] = True
    s, x, y, nx, ny = s[hit], x[hit], y[hit], nx[hit], ny[hit]
    return found, np.column_stack([x + s * nx, y + s * ny])


def _nearest_crossings(smooth, here, x, y, nx, ny, t) -> tuple[np.ndarray, np.ndarray]:
    """(offset along the normal, found) of each pixel's crossing of the level nearest to it
    among the sample intervals of ``t`` (consecutive offsets :data:`STEP` apart)."""
    sx = x[:, None] + t * nx[:, None]
    sy = y[:, None] + t * ny[:, None]
    f = sample_image(smooth, sx, sy) - here
    crossing = (f[:, :-1] <= 0) & (f[:, 1:] > 0)
    distance = np.where(crossing, np.abs(t[:-1] + STEP / 2), np.inf)
    j = np.argmin(distance, axis=1)
    rows = np.arange(len(j))
    hit = np.isfinite(distance[rows, j])
    f0, f1 = f[rows, j], f[rows, j + 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(hit, t[j] + STEP * (-f0 / (f1 - f0)), np.nan), hit
