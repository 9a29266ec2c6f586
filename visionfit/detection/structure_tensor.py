"""Di Zenzo's multi-channel gradient, worked out in bands of rows.

:func:`banded_gradient` is the body of :func:`~visionfit.detection.edges.color_gradient`:
it takes the channels' gradient function as an argument, so that this module imports nothing
of the project but its array helpers (:func:`~visionfit._arrays.row_blocks`). Each band of rows gets its channels' gradients with a margin of ``halo`` rows
of image on either side (the smoothing and derivative kernels' reach: the band's rows are then
what the whole image gives, to the bit), so that no more than a band's channel gradients are held
at once. Within a band, the structure tensor and its principal direction
(:func:`principal_gradient`) are computed only at the pixels where the first channel may not lead.
:func:`gradient_in_bands` does the same for one plane: its gradient band by band into the two
whole-image outputs, with one set of band buffers for all the bands (no smoothed copy of the
whole plane is made, and no fresh memory is touched per band).
"""

from __future__ import annotations

import numpy as np

from .._arrays import row_blocks

#: Bands of rows hold about this many pixels (a photograph of up to a megapixel is one band).
BAND_PIXELS = 1 << 20


def banded_gradient(image: np.ndarray, gradient, halo: int, lead_fraction: float, sign_fraction: float,
                    band_pixels: int = BAND_PIXELS) -> tuple[np.ndarray, np.ndarray]:
    """The multi-channel gradient (gx, gy) of an (H, W, C) float32 image, as
    :func:`~visionfit.detection.edges.color_gradient` describes it, band by band.

    ``gradient(plane)`` gives a contiguous (h, w) plane's (d/dx, d/dy); ``halo`` is how many
    rows of the plane around a row that depends on.

    Examples
    --------
    >>> diff = lambda p: (np.gradient(p, axis=1).astype(np.float32), np.gradient(p, axis=0).astype(np.float32))
    >>> img = np.zeros((6, 8, 2), np.float32); img[:, 4:, 1] = 100
    >>> gx, gy = banded_gradient(img, diff, 1, 0.5, 0.25, band_pixels=16)
    >>> gx[3].tolist()
    [0.0, 0.0, 0.0, 50.0, 50.0, 0.0, 0.0, 0.0]
    """
    height, width, channels = image.shape
    bands = row_blocks(height, width, band_pixels)
    if len(bands) == 1:     # one band: the first channel's gradient becomes the result, in place
        band = [gradient(np.ascontiguousarray(image[:, :, c])) for c in range(channels)]
        _merged(band, *band[0], lead_fraction, sign_fraction)
        return band[0]
    gx, gy = np.empty((height, width), np.float32), np.empty((height, width), np.float32)
    for rows in bands:
        source, inner = _with_halo(rows, halo, height)
        band = [tuple(g[inner] for g in gradient(np.ascontiguousarray(image[source, :, c]))) for c in range(channels)]
        _merged(band, gx[rows], gy[rows], lead_fraction, sign_fraction)
    return gx, gy


def _with_halo(rows: slice, halo: int, height: int) -> tuple[slice, slice]:
    """The rows of the image a band of ``rows`` is computed from (``halo`` more either side,
    within its ``height``), and where the band's own rows are among them."""
    above, below = max(0, rows.start - halo), min(height, rows.stop + halo)
    return slice(above, below), slice(rows.start - above, rows.stop - above)


#: Bands of :func:`gradient_in_bands` hold about this many pixels (2 MB of float32: under the 4 MB
#: from which numpy asks for huge pages, and small enough for glibc to reuse heap memory for them).
PLANE_BAND_PIXELS = 1 << 19


def gradient_in_bands(plane: np.ndarray, gradient, halo: int,
                      band_pixels: int = PLANE_BAND_PIXELS) -> tuple[np.ndarray, np.ndarray]:
    """The gradient (gx, gy) of an (H, W) float32 plane, as ``gradient`` gives it, band by band.

    ``gradient(band, buffers)`` gives a contiguous (h, w) band's (d/dx, d/dy), writing them
    and any intermediate image into ``buffers`` (three float32 arrays of the band's shape);
    ``halo`` is how many rows of the plane around a row that depends on, so each band's rows
    are what the whole plane gives, to the bit.

    Examples
    --------
    >>> def diff(band, buffers):
    ...     buffers[1][:], buffers[2][:] = np.gradient(band, axis=1), np.gradient(band, axis=0)
    ...     return buffers[1], buffers[2]
    >>> plane = (np.arange(48, dtype=np.float32).reshape(6, 8) % 7) ** 2
    >>> gx, gy = gradient_in_bands(plane, diff, 1, band_pixels=16)
    >>> bool(np.all(gx == np.gradient(plane, axis=1)) and np.all(gy == np.gradient(plane, axis=0)))
    True
    """
    height, width = plane.shape
    gx, gy = np.empty((height, width), np.float32), np.empty((height, width), np.float32)
    bands = row_blocks(height, width, band_pixels)
    step = bands[0].stop
    buffers = [np.empty((min(height, step + 2 * halo), width), np.float32) for _ in range(3)]
    for rows in bands:
        source, inner = _with_halo(rows, halo, height)
        bx, by = gradient(np.ascontiguousarray(plane[source]), [b[:source.stop - source.start] for b in buffers])
        gx[rows], gy[rows] = bx[inner], by[inner]
    return gx, gy


#: :func:`_merged` finds the pixels where the first channel may not lead in blocks of rows of
#: about this many pixels (their intermediates then stay in the cache).
_BLOCK_PIXELS = 1 << 15


def _merged(band, out_x, out_y, lead_fraction, sign_fraction):
    """One band's gradient into ``out_x``, ``out_y`` (contiguous row blocks, or the first
    channel's own arrays): the first channel's, and where that carries less than
    ``lead_fraction`` of the tensor's largest eigenvalue, the principal direction's."""
    (lead_x, lead_y), rest = band[0], band[1:]
    if out_x is not lead_x:
        out_x[:], out_y[:] = lead_x, lead_y
    at = _not_leading(lead_x, lead_y, rest, lead_fraction)
    if at.size:
        vx, vy = principal_gradient([(x.ravel().take(at), y.ravel().take(at)) for x, y in band], sign_fraction)
        lx, ly = lead_x.ravel().take(at), lead_y.ravel().take(at)
        lead = lx * lx
        lead += ly * ly
        other = lead < lead_fraction * (vx * vx + vy * vy)
        np.put(out_x, at[other], vx[other])
        np.put(out_y, at[other], vy[other])


def _not_leading(lead_x, lead_y, rest, lead_fraction) -> np.ndarray:
    """Flat indices of the pixels where the first channel's squared gradient is under
    ``lead_fraction`` of the trace of the structure tensor, block of rows by block."""
    height, width = lead_x.shape
    found = []
    for rows in row_blocks(height, width, _BLOCK_PIXELS):
        lead = lead_x[rows] * lead_x[rows]
        lead += lead_y[rows] * lead_y[rows]
        lead *= 1 - lead_fraction
        others = _squares(rest, rows, lead.shape)
        others *= lead_fraction
        found.append(np.flatnonzero(lead < others) + rows.start * width)
    return np.concatenate(found)


def _squares(channels, rows: slice, shape: tuple) -> np.ndarray:
    """The sum of the squares of the ``channels``' (x, y) gradients on ``rows``, in order
    (:func:`_summed`)."""
    if not channels:
        return np.zeros(shape, np.float32)
    return _summed([g[rows] * g[rows] for pair in channels for g in pair])


def principal_gradient(channels, sign_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """The principal eigenvector (vx, vy) of the structure tensor ``J = sum_c g_c g_c^T`` of
    the channels' gradients ``g_c`` (a list of (gx, gy) pairs of 1-D float32 arrays), of length
    ``sqrt(lambda_max)``: the root sum of squares of the channels' gradients projected on its
    direction. Its sign is that of the first channel's projection on it where that is at
    least ``sign_fraction`` of the length, else of the next channel's that is, else +1.

    Examples
    --------
    >>> x, y = np.float32([3.0]), np.float32([0.0])
    >>> vx, vy = principal_gradient([(-x, y), (x, y)], 0.25)     # opposite steps: the first decides
    >>> round(float(vx[0]), 3), abs(float(vy[0]))
    (-4.243, 0.0)
    """
    gxx, gyy = _summed([x * x for x, _ in channels]), _summed([y * y for _, y in channels])
    gxy = _summed([x * y for x, y in channels], signed=True)
    half = 0.5 * (gxx - gyy)
    root = np.sqrt(half * half + gxy * gxy)
    ahead = half >= 0
    vx = np.where(ahead, half + root, gxy)       # the better conditioned of the eigenvector's two forms
    vy = np.where(ahead, gxy, root - half)
    norm = np.sqrt(vx * vx + vy * vy)
    scale = np.sqrt(np.maximum(0.5 * (gxx + gyy) + root, 0)) / np.where(norm > 0, norm, 1)
    vx *= scale
    vy *= scale
    length = scale * norm
    sign, undecided = np.ones_like(vx), np.arange(len(vx))
    bar = sign_fraction * length * length
    for c, (x, y) in enumerate(channels):     # each channel at the pixels no earlier one decided
        at = slice(None) if c == 0 else undecided
        p = x[at] * vx[at] + y[at] * vy[at]
        decided = np.abs(p) >= bar[at]
        sign[undecided[decided]] = np.sign(p[decided])
        undecided = undecided[~decided]
        if len(undecided) == 0:
            break
    return vx * sign, vy * sign


def _summed(terms: list, signed: bool = False) -> np.ndarray:
    """``sum(terms)`` (Python's: ``0 + terms[0]`` first, then the others in order), added up in the
    first term's array; ``signed``: terms may hold negative zeros, which ``0 +`` makes positive
    (squares hold none)."""
    total = terms[0]
    if signed:
        total += 0
    for term in terms[1:]:
        total += term
    return total
