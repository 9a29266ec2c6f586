"""Edges with sub-pixel precision: smoothing, gradient, Canny with automatic thresholds,
and refinement of every edge pixel to the maximum of the gradient magnitude.

The refinement follows Devernay's scheme: for an edge pixel whose gradient is
mostly horizontal the magnitudes of its left and right neighbours, mostly
vertical its upper and lower ones, give a parabola whose vertex is the edge's
crossing of that row (or column). The parabola is fitted to the logarithm of
the magnitude, which is exact for a Gaussian-blurred step edge: its gradient
profile along any line is a Gaussian. Everything is vectorised over the edge
pixels. The edge map also holds, for every pixel near an edge, the exact nearest
edge point (:attr:`EdgeMap.nearest`), which validation looks samples up in.

The gradient magnitude is computed with numpy (``sqrt(gx*gx + gy*gy)`` in float32,
each operation correctly rounded), not ``cv2.magnitude``, whose result changes in the
last bit with the way OpenCV splits the image between its threads: detection is
bit-reproducible. It is computed only where it is needed (a subsample for the
automatic thresholds, the edge pixels and their neighbours for the refinement), and
the full-size gradient images are freed before the maps are built: the peak memory
of edge detection is about 20 bytes per image pixel (float32 image and its halvings,
two gradient images, Canny's int16 input, its output and working map). On images over
two megapixels the gradient is worked out in bands of rows, so that no smoothed copy
of the whole image is made (:func:`gradient`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import ParameterError
from .local_thresholds import canny_gain, seeded
from .structure_tensor import PLANE_BAND_PIXELS, banded_gradient, gradient_in_bands

#: Gaussian smoothing applied before the gradient, in pixels.
DEFAULT_SIGMA = 1.0

#: The low Canny threshold as a fraction of the high one.
DEFAULT_LOW_RATIO = 0.4

#: Smallest automatic high threshold, in gray levels per pixel (0..255 image scale).
MIN_HIGH_THRESHOLD = 2.0

#: How far (pixels) the nearest-edge map reaches from the edges by default: beyond it no
#: edge point can support a sample at tolerances up to a pixel (see
#: :func:`visionfit.detection.verification.reach`).
DEFAULT_REACH = 3

#: Largest reach of the exact nearest-edge map (a disc of offsets); farther reaches use a
#: distance transform.
DISC_REACH = 8

#: Gradients are scaled by this before being rounded to the int16 OpenCV's Canny wants.
_CANNY_SCALE = 16.0


@dataclass
class EdgeMap:
    """Sub-pixel edge points of an image and where they came from.

    Attributes
    ----------
    points : ndarray, shape (N, 2)
        Sub-pixel (x, y) positions.
    normals : ndarray, shape (N, 2)
        Unit gradient directions (pointing from dark to bright).
    magnitude : ndarray, shape (N,)
        Gradient magnitude (gray levels per pixel on the 0..255 scale).
    pixels : ndarray, shape (N, 2), int
        The integer (x, y) pixel each point was refined from.
    index : ndarray, shape (H, W), int32
        ``index[y, x]`` is the point refined from pixel (x, y), or -1.
    nearest_grid : ndarray, shape (H + 2 m, W + 2 m), int32
        The nearest-edge map with a margin of ``m = margin`` pixels on every side
        (read it through :attr:`nearest` or :meth:`nearest_ids`).
    thresholds : (float, float)
        The Canny thresholds used (low, high), in gray levels per pixel.
    reach : int
        How far ``nearest`` reaches from the edge pixels, pixels.
    margin : int
        The margin of ``nearest_grid``.
    blur : ndarray, shape (N,), optional
        The edge's width: the standard deviation (pixels, across the edge) of the Gaussian
        that the gradient profile is, smoothing included (inf where the profile has no
        maximum); see :func:`edge_blur`.
    """

    points: np.ndarray
    normals: np.ndarray
    magnitude: np.ndarray
    pixels: np.ndarray
    index: np.ndarray
    nearest_grid: np.ndarray
    thresholds: tuple[float, float]
    reach: int = DEFAULT_REACH
    margin: int = 0
    blur: np.ndarray | None = None

    @property
    def nearest(self) -> np.ndarray:
        """(H, W) int32: ``nearest[y, x]`` is the point refined from the edge pixel nearest
        to pixel (x, y) when that is at most ``reach`` pixels away, else -1 (a view)."""
        m = self.margin
        h, w = self.index.shape
        return self.nearest_grid[m:m + h, m:m + w]

    def nearest_ids(self, rows: np.ndarray, cols: np.ndarray, overwrite: bool = False) -> np.ndarray:
        """``nearest[rows, cols]`` for integer-valued float arrays inside the image, by one flat lookup (into ``rows`` if ``overwrite``)."""
        flat = np.multiply(rows, self.nearest_grid.shape[1], out=rows if overwrite else None)  # exact in any order
        flat += cols + self.margin * (self.nearest_grid.shape[1] + 1)
        return self.nearest_grid.ravel().take(flat.astype(np.intp))

    @functools.cached_property
    def columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """x, y, normal x and normal y of the points, each a contiguous array (for lookups)."""
        return tuple(np.ascontiguousarray(a[:, j]) for a in (self.points, self.normals) for j in (0, 1))

    @property
    def shape(self) -> tuple[int, int]:
        return self.index.shape

    def __len__(self) -> int:
        return len(self.points)


def image_gradient(image: np.ndarray, sigma: float = DEFAULT_SIGMA) -> tuple[np.ndarray, np.ndarray]:
    """The gradient the detector uses: :func:`gradient` of a gray image, :func:`color_gradient`
    of an (H, W, C) one.

    Examples
    --------
    >>> gx, gy = image_gradient(np.zeros((8, 8, 2), np.float32))
    >>> gx.shape
    (8, 8)
    """
    return gradient(image, sigma) if image.ndim == 2 else color_gradient(image, sigma)

def magnitude(gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """``sqrt(gx^2 + gy^2)`` in float32, the same to the bit however the arrays are split.

    Examples
    --------
    >>> magnitude(np.float32([3.0]), np.float32([4.0])).tolist()
    [5.0]
    """
    out = np.multiply(gx, gx, dtype=np.float32)
    out += np.multiply(gy, gy, dtype=np.float32)
    return np.sqrt(out, out=out)


def gradient(gray: np.ndarray, sigma: float = DEFAULT_SIGMA) -> tuple[np.ndarray, np.ndarray]:
    """Smoothed image derivatives (d/dx, d/dy) in gray levels per pixel (Gaussian, then Sobel / 8).

    Planes of more than four times :data:`~visionfit.detection.structure_tensor.PLANE_BAND_PIXELS`
    pixels are worked out in bands of rows (the same to the bit,
    :func:`~visionfit.detection.structure_tensor.gradient_in_bands`): no smoothed copy of the
    whole image is made.
    """
    if gray.ndim == 2 and gray.shape[0] * gray.shape[1] > 4 * PLANE_BAND_PIXELS:
        return gradient_in_bands(gray, functools.partial(_smoothed_gradient, sigma=sigma), _halo(sigma))
    return _smoothed_gradient(gray, sigma=sigma)


def _smoothed_gradient(gray: np.ndarray, buffers=None, sigma: float = DEFAULT_SIGMA) -> tuple[np.ndarray, np.ndarray]:
    """:func:`gradient` of a whole image, into ``buffers`` (smoothed image, d/dx, d/dy) if given."""
    smooth, gx, gy = (None, None, None) if buffers is None else buffers
    if sigma > 0:
        smooth = cv2.GaussianBlur(gray, (0, 0), sigma, dst=smooth, borderType=cv2.BORDER_REPLICATE)
    else:
        smooth = gray
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, dst=gx, ksize=3, scale=0.125, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1, dst=gy, ksize=3, scale=0.125, borderType=cv2.BORDER_REPLICATE)
    return gx, gy


def _halo(sigma: float) -> int:
    """Rows of image a row of :func:`gradient` depends on, either side: the Gaussian's reach (4 sigma on
    float images) and Sobel's pixel, with a margin."""
    return math.ceil(4 * sigma) + 3


#: A multi-channel gradient is its first channel's where that carries at least this fraction
#: of the structure tensor's largest eigenvalue.
LEAD_FRACTION = 0.5

#: A multi-channel gradient takes the sign of its first channel's projection on it where that
#: is at least this fraction of its magnitude, else of the next channel's that is, and so on.
SIGN_FRACTION = 0.25


def color_gradient(image: np.ndarray, sigma: float = DEFAULT_SIGMA) -> tuple[np.ndarray, np.ndarray]:
    """The multi-channel gradient (d/dx, d/dy) of an (H, W, C) float32 image (Di Zenzo).

    Each channel's smoothed gradient (:func:`gradient`) enters the structure tensor
    ``J = sum_c g_c g_c^T``. Where the first channel's gradient ``g_0`` carries at least
    :data:`LEAD_FRACTION` of J's largest eigenvalue (``|g_0|^2 >= LEAD_FRACTION *
    lambda_max``) the result is ``g_0`` itself; elsewhere it points along J's principal
    eigenvector with length ``sqrt(lambda_max)``, the root sum of squares of the
    channels' gradients projected on that direction, and its sign is that of the first
    channel's projection on it where that is at least :data:`SIGN_FRACTION` of the
    length, else of the next channel's that is. With the gray image first
    (:func:`visionfit.detection.color.edge_image`), edges that are mostly gray are the
    gray edges, where they are, with "darker inside" keeping its meaning, and an edge of
    colour alone gets one sign all along. J is computed only where ``|g_0|^2`` is under
    :data:`LEAD_FRACTION` of its trace (4-26 % of a photograph), in bands of rows
    (:func:`~visionfit.detection.structure_tensor.banded_gradient`: the channels' gradients of
    one band at a time are held).

    Examples
    --------
    >>> img = np.zeros((20, 20, 2), np.float32); img[:, 10:, 1] = 200
    >>> gx, gy = color_gradient(img)
    >>> bool(gx[10, 10] > 0 and abs(gy[10, 10]) < 1e-3)
    True
    """
    return banded_gradient(image, lambda plane: gradient(plane, sigma), _halo(sigma), LEAD_FRACTION, SIGN_FRACTION)


def auto_thresholds(magnitude: np.ndarray, low_ratio: float = DEFAULT_LOW_RATIO) -> tuple[float, float]:
    """Canny thresholds from the distribution of the gradient magnitude.

    The high threshold is the largest of: the 85th percentile of the magnitude
    (most of a photograph is not edge), four times its median (the noise and
    texture floor), and :data:`MIN_HIGH_THRESHOLD` (for noiseless images); all
    taken over every other pixel of every other row, or sparser on images over
    four megapixels (:func:`sample_step`).
    """
    step = sample_step(magnitude.shape)
    return _thresholds_and_median(magnitude[::step, ::step], low_ratio)[:2]


#: The automatic thresholds are percentiles of at most about this many gradient magnitudes.
THRESHOLD_SAMPLE = 1 << 20


def sample_step(shape: tuple[int, int]) -> int:
    """Row and column step of the sample the automatic thresholds are taken from: 2, or more
    on large images, so that it holds at most about :data:`THRESHOLD_SAMPLE` values (its
    percentiles are then as good, and the selection's time stays linear in pixels).

    Examples
    --------
    >>> sample_step((360, 480)), sample_step((5760, 7680))
    (2, 7)
    """
    return max(2, math.ceil(math.sqrt(shape[0] * shape[1] / THRESHOLD_SAMPLE)))


def thresholds_and_gain(gx: np.ndarray, gy: np.ndarray, low_ratio: float = DEFAULT_LOW_RATIO):
    """The automatic Canny thresholds (low, high) of a gradient and the per-pixel gain on it
    next to quiet regions (:func:`visionfit.detection.local_thresholds.canny_gain`; None where
    it is 1 everywhere), as :func:`detect_edges` uses them.

    Examples
    --------
    >>> img = np.full((64, 64), 100, np.float32); img[:, 32:] = 200
    >>> (low, high), gain = thresholds_and_gain(*gradient(img))
    >>> high, gain is None
    (2.0, True)
    """
    step = sample_step(gx.shape)
    sample = magnitude(gx[::step, ::step], gy[::step, ::step])
    low, high, median = _thresholds_and_median(sample, low_ratio)
    return (low, high), canny_gain(sample, step, gx.shape, median, high, MIN_HIGH_THRESHOLD)


def _thresholds_and_median(sample: np.ndarray, low_ratio: float) -> tuple[float, float, float]:
    p50, p85 = percentiles(np.ascontiguousarray(sample).ravel(), (50, 85))
    high = max(float(p85), 4.0 * float(p50), MIN_HIGH_THRESHOLD)
    return low_ratio * high, high, float(p50)


def percentiles(values: np.ndarray, q) -> np.ndarray:
    """``np.percentile(values, q)`` of a 1-D float array, bit for bit (linear interpolation).

    The order statistics it needs are selected in increasing order, each by one
    partition of what lies above the previous one (one partition with all of them
    at once is several times slower on images' many equal magnitudes).

    Examples
    --------
    >>> v = np.array([4, 1, 3, 2, 10], np.float32)
    >>> bool(np.all(percentiles(v, (50, 85)) == np.percentile(v, [50, 85])))
    True
    """
    n = values.size
    virtual = (n - 1) * np.true_divide(q, 100)
    below = np.floor(virtual).astype(np.intp)
    above = np.minimum(below + 1, n - 1)
    work = values.copy()
    selected, done = {}, 0
    for rank in sorted(set(below.tolist()) | set(above.tolist())):
        rest = work[done:]
        rest.partition(rank - done)
        selected[rank] = rest[rank - done]
        done = rank + 1
    a = np.array([selected[r] for r in below.tolist()])
    b = np.array([selected[r] for r in above.tolist()])
    t = virtual - below
    diff = b - a
    return np.where(t >= 0.5, b - diff * (1 - t), a + diff * t)


def detect_edges(gray: np.ndarray, sigma: float = DEFAULT_SIGMA, thresholds=None,
                 low_ratio: float = DEFAULT_LOW_RATIO, reach: int = DEFAULT_REACH, gradient=None) -> EdgeMap:
    """Canny edges of a gray float image, refined to sub-pixel positions.

    Parameters
    ----------
    gray : ndarray, shape (H, W) or (H, W, C), float32
        On a 0..255 scale (see :func:`visionfit.io.images.to_gray`); with channels, the
        edges of the colour gradient (:func:`color_gradient`).
    sigma : float
        Gaussian smoothing before the gradient.
    thresholds : (low, high), optional
        Canny thresholds in gray levels per pixel; automatic when omitted.
    low_ratio : float
        Low threshold as a fraction of the automatic high one.
    reach : int
        How far (pixels) the nearest-edge map ``EdgeMap.nearest`` reaches from the edges.
    gradient : (ndarray, ndarray), optional
        The image's :func:`image_gradient` at ``sigma``, when the caller holds it (read only).

    Examples
    --------
    >>> import numpy as np
    >>> img = np.zeros((40, 40), np.float32); img[:, 20:] = 255
    >>> em = detect_edges(img)
    >>> bool(np.allclose(em.points[:, 0], 19.5, atol=0.01))
    True
    """
    if isinstance(reach, bool) or not isinstance(reach, (int, np.integer)) or reach < 0:
        raise ParameterError(f"reach must be a non-negative integer number of pixels, got {reach!r}")
    gx, gy = image_gradient(gray, sigma) if gradient is None else gradient
    gain = None
    if thresholds is None:
        (low, high), gain = thresholds_and_gain(gx, gy, low_ratio)
    else:
        low, high = map(float, thresholds)
    xs, ys = _canny_pixels(gx, gy, low, high, gain)
    del gain
    refined = _refine(xs, ys, gx, gy)
    shape = gx.shape
    del gx, gy      # the maps below need only the refined points: free the gradient images first
    return _edge_map(*refined, shape, (float(low), float(high)), int(reach))


def thresholded_points(gx: np.ndarray, gy: np.ndarray, low: float, high: float, mag=None) -> tuple[np.ndarray, np.ndarray]:
    """The edge pixels (N, 2: x, y) and sub-pixel points (N, 2) of a gradient (:func:`gradient`) at the Canny
    thresholds ``low`` and ``high``, as :func:`detect_edges` finds them: for a caller with no use for an edge map
    (``mag``: the gradient's :func:`magnitude`, when it has it: its logarithm is then taken once, on a small image).

    Examples
    --------
    >>> img = np.zeros((40, 40), np.float32); img[:, 20:] = 255
    >>> pixels, points = thresholded_points(*gradient(img), 10.0, 20.0)
    >>> bool(np.allclose(points[:, 0], 19.5, atol=0.01))
    True
    """
    logs = None if mag is None else _log_magnitude(mag).ravel()
    xs, ys, offset, horizontal, *_ = _peaks(*_canny_pixels(gx, gy, low, high), gx, gy, logs)
    return np.column_stack([xs, ys]), _points(xs, ys, offset, horizontal)


def _canny_pixels(gx: np.ndarray, gy: np.ndarray, low: float, high: float,
                  gain: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """x and y of Canny's edge pixels (L2 gradient), in raster order; with a per-pixel
    ``gain``, a chain of pixels above ``low`` is kept where ``gain`` times the magnitude
    exceeds ``high`` anywhere on it (:func:`~visionfit.detection.local_thresholds.seeded`)."""
    # scaled, rounded and saturated to int16 in one pass each
    dx = cv2.multiply(gx, _CANNY_SCALE, dtype=cv2.CV_16S)
    dy = cv2.multiply(gy, _CANNY_SCALE, dtype=cv2.CV_16S)
    seed = high if gain is None else low
    mask = cv2.Canny(dx, dy, low * _CANNY_SCALE, seed * _CANNY_SCALE, L2gradient=True)
    if gain is not None:
        return seeded(mask, dx, dy, gain, high * _CANNY_SCALE)
    del dx, dy
    found = cv2.findNonZero(mask)   # raster order, as np.nonzero, and much faster
    found = np.zeros((0, 2), np.intp) if found is None else found.reshape(-1, 2).astype(np.intp)
    return found[:, 0], found[:, 1]


def _refine(xs, ys, gx, gy) -> tuple:
    """(xs, ys, points, normals, magnitudes, blur: :func:`edge_blur`) of the edge pixels refined to
    the maximum of the gradient magnitude (see the module docstring and :func:`_peaks`)."""
    xs, ys, offset, horizontal, curvature, gx32, gy32 = _peaks(xs, ys, gx, gy)
    gxs, gys = gx32.astype(np.float64), gy32.astype(np.float64)
    norm = np.hypot(gxs, gys)
    normals = np.column_stack([gxs / norm, gys / norm])
    blur = edge_blur(curvature, np.maximum(np.abs(gxs), np.abs(gys)) / norm)
    return xs, ys, _points(xs, ys, offset, horizontal), normals, norm, blur


def _peaks(xs, ys, gx, gy, logs=None) -> tuple:
    """(xs, ys, offset, horizontal, curvature, gx, gy) of the edge pixels off the border whose log magnitude (flat
    ``logs`` if given) peaks within a pixel along the row (horizontal) or column: offset, 2nd difference, gradient."""
    h, w = gx.shape
    inside = (xs > 0) & (xs < w - 1) & (ys > 0) & (ys < h - 1)
    xs, ys = xs[inside], ys[inside]
    flat_x, flat_y = gx.ravel(), gy.ravel()
    at = ys * w + xs
    gx32, gy32 = flat_x.take(at), flat_y.take(at)
    horizontal = np.abs(gx32) >= np.abs(gy32)
    step = np.where(horizontal, 1, w)      # to the neighbours along the row, or the column
    if logs is not None:
        m0, mm, mp = logs.take(at), logs.take(at - step), logs.take(at + step)
    else:
        m0 = _log_magnitude(magnitude(gx32, gy32))
        mm = _log_magnitude(magnitude(flat_x.take(at - step), flat_y.take(at - step)))
        mp = _log_magnitude(magnitude(flat_x.take(at + step), flat_y.take(at + step)))
    curvature = mm - 2 * m0 + mp
    with np.errstate(divide="ignore", invalid="ignore"):
        offset = np.where(curvature < 0, 0.5 * (mm - mp) / curvature, 0.0)
    keep = np.abs(offset) <= 1.0
    return xs[keep], ys[keep], offset[keep], horizontal[keep], curvature[keep], gx32[keep], gy32[keep]


def _log_magnitude(mag):
    return np.log(np.maximum(mag, np.float32(1e-6))).astype(np.float64)


def _points(xs, ys, offset, horizontal) -> np.ndarray:
    return np.column_stack([xs + np.where(horizontal, offset, 0.0), ys + np.where(horizontal, 0.0, offset)])


def edge_blur(curvature: np.ndarray, cosine: np.ndarray) -> np.ndarray:
    """Width of Gaussian edges from the second difference of the log gradient magnitude.

    Across a Gaussian-blurred step the gradient magnitude is a Gaussian of standard
    deviation ``s``, so its logarithm is a parabola whose second difference over one-pixel
    steps along a row (or column) at angle ``theta`` to the normal is
    ``-cos(theta)^2 / s^2``: ``s = cos(theta) / sqrt(-curvature)`` (inf where the profile
    has no maximum). It is the width the smoothing, the gradient kernel and the picture's
    own blur give the edge together, in the pixels of the image it was measured on.

    Examples
    --------
    >>> s = 2.0
    >>> edge_blur(np.array([-1 / s**2]), np.array([1.0])).tolist()
    [2.0]
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(curvature < 0, cosine / np.sqrt(np.maximum(-curvature, 1e-300)), np.inf).astype(np.float32)


def _edge_map(xs, ys, points, normals, norm, blur, shape, thresholds, reach) -> EdgeMap:
    index = np.full(shape, -1, dtype=np.int32)
    index.ravel()[ys * shape[1] + xs] = np.arange(len(xs), dtype=np.int32)
    grid, margin = _nearest_point(xs, ys, shape, reach)
    return EdgeMap(points=points, normals=normals, magnitude=norm, pixels=np.column_stack([xs, ys]),
                   index=index, nearest_grid=grid, thresholds=thresholds, reach=reach, margin=margin, blur=blur)


def _nearest_point(xs: np.ndarray, ys: np.ndarray, shape: tuple[int, int], reach: int) -> tuple[np.ndarray, int]:
    """For every pixel at most ``reach`` from an edge pixel, the index of the point of the
    nearest one (exact Euclidean distance; ties to the later offset); -1 elsewhere. Returns
    the map with a margin, and the margin.

    Point k was refined from pixel (xs[k], ys[k]). All edge pixels write their indices
    at one offset at a time, the farthest offsets first, so the nearest write wins; the
    map has a margin of ``reach`` pixels for the writes beyond the image's border (kept:
    cutting it off would copy the map). Beyond :data:`DISC_REACH` (a disc of hundreds of
    offsets) OpenCV's labelled distance transform (3x3 chamfer distances) gives the map
    instead, cut off at ``reach``, without a margin.
    """
    h, w = shape
    if reach > DISC_REACH:
        return _nearest_by_transform(xs, ys, shape, reach), 0
    padded = np.full((h + 2 * reach, w + 2 * reach), -1, dtype=np.int32)
    flat = padded.ravel()
    base = (ys + reach) * padded.shape[1] + (xs + reach)
    ids = np.arange(xs.size, dtype=np.int32)
    for offset in _disc_offsets(padded.shape[1], reach).tolist():
        flat[base + offset] = ids
    return padded, reach


def _nearest_by_transform(xs, ys, shape, reach) -> np.ndarray:
    if xs.size == 0:
        return np.full(shape, -1, dtype=np.int32)
    free = np.ones(shape, dtype=np.uint8)
    free[ys, xs] = 0
    distance, labels = cv2.distanceTransformWithLabels(free, cv2.DIST_L2, 3, labelType=cv2.DIST_LABEL_PIXEL)
    # the labels number the edge pixels from 1 in raster order, as the points are numbered from 0
    labels -= 1
    labels[distance > reach] = -1
    return labels


@functools.lru_cache(maxsize=16)
def _disc_offsets(row_length: int, radius: int) -> np.ndarray:
    """Flat offsets of the pixels of a disc in rows of ``row_length``, farthest first."""
    dy, dx = np.mgrid[-radius:radius + 1, -radius:radius + 1]
    d2 = (dx * dx + dy * dy).ravel()
    inside = d2 <= radius * radius
    flat = (dy.ravel() * row_length + dx.ravel())[inside]
    return flat[np.argsort(-d2[inside], kind="stable")]
