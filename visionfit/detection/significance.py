"""Significance: the bar a small faint ellipse must pass grows with the image (a-contrario).

A textured background makes blobs, and a few of them are round enough to pass every test of
a single detection: a large image holds many more of them than a small one (a 4000 x 3000
picture has 70 times the places of a 480 x 360 one), so the support and contrast that make a
small ellipse credible on a small image are met by chance somewhere on a large one. The
test here asks how often chance would produce an ellipse this contrasted, *in this image*:

- **Statistic**: the ellipse's *flux*, the mean over :data:`SAMPLES` points of its outline of
  the gradient's component along the outward normal, signed by its polarity (positive when
  the gray level changes across the outline the way the detection says). A true outline has
  it all round; a blob of texture has it where its edge happens to run along the ellipse.
- **Chance model**, measured on the image's own background: the same ellipse (axes and
  angle) placed at :data:`PLACEMENTS` positions around it, from 2 ``a`` (clear of itself) to
  :data:`REACH` ``a`` away (its surroundings, at least :data:`MIN_REACH` px), inside the
  image, and with at most :data:`MAX_EXPLAINED` of its outline within :data:`EXPLAINED_BAND`
  px of a detection's outline, those points left out of its flux: the neighbours' edges are
  explained, not chance (a crowd of equal coins must not make each coin look ordinary).
  Where fewer than :data:`MIN_PLACEMENTS` placements fit, the ring widens (its outer radius
  doubled), at most :data:`WIDENINGS` (one) time: below. Their
  fluxes have a median ``m`` and a Laplace scale ``s = MAD / ln 2``, and the chance of a
  flux of at least ``F`` is taken as the Laplace tail ``exp(-(F - m) / s) / 2``. Measured
  on the benchmark's backgrounds (smooth texture, grass, gravel, brick, clutter), the tails
  of the fluxes of placements anywhere in the image lie between the Gaussian's and this one
  (beyond 4 Gaussian-equivalent deviations, 1.48 MAD: 6e-4 to 4.4e-3 of the placements on
  the texture family, against the Laplace model's 1.6e-2 and the Gaussian's 6e-5), so the
  model errs on the side of calling a flux chance.
- **Number of tests**: the places an ellipse of that size has in the image,
  ``N = W H / (pi a b)``. The expected number of chance ellipses as contrasted as this one
  is ``NFA = N P``; the detection is kept when ``NFA`` is at most :data:`EPSILON` (one).

So the flux a detection needs, in units of its surroundings' scale ``s``, is about
``ln(N / 2)``: 5.8 for an ellipse of 10 x 8 px on a 480 x 360 image, 10.1 for the same
ellipse on a 4000 x 3000 one, and nothing for one that fills the image. A thin line's
centre line has no flux of its own (its two edges cancel): a stroke is tested by its two
edges, and either suffices. Measured before this test, in Gaussian-equivalent deviations
(1.48 MAD) of the surroundings, on the benchmark's scenes (``large`` seeds 0-10, ``outlines``
and ``texture`` seeds 0-15): the true ellipses of the 4000 x 3000 scenes 56 and more (NFA
under e^-54), the blobs of texture the detector found there 1.6 to 6.1 (NFA e^4.2 to e^8.0:
all removed), the true faint outlines of the 480 x 360 scenes 8.4 and more (NFA under
e^-3.7), the discs on real textures 10.6 and more (under e^-6).

An ellipse with fewer than :data:`MIN_PLACEMENTS` placements clear of the border and of
the other outlines within that reach has no chance model and is kept: one too large to be
placed anywhere clear of itself is one of very few possible ones on an image that size, and
one in a crowd (21 of the 24 coins of ``data.coins()``) has no background around it to be
measured on. The reach is bounded (twice ``max(REACH a, MIN_REACH)``) so that the test's cost
per detection is bounded too, however crowded the image: two lookups of the placed outlines on
the explained mask at most. It used to widen until the ring held the whole image: in a crowd
of 10,000 ellipses filling a 3200 x 3200 image, eight lookups per detection, each over a
larger ring, and no ring was ever clear (seven tenths of ``detect``'s time, for no chance
model). On 135 of the benchmark's scenes and its eight photographs every chance model (773
of 960 searches) came from the first ring or the once-widened one; the 45 searches that went
on to a third ring or more found none.

It imports only the detection room's own edges module and the package's array helpers.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .._arrays import median
from .edges import image_gradient

__all__ = ["EPSILON", "EXPLAINED_BAND", "MAX_EXPLAINED", "MIN_PLACEMENTS", "MIN_REACH", "PLACEMENTS", "REACH",
           "SAMPLES", "WIDENINGS", "explained_mask", "flux", "log_nfa", "significant"]

#: Largest expected number of chance detections (NFA) of a kept ellipse.
EPSILON = 1.0

#: Random placements of the ellipse that measure its surroundings.
PLACEMENTS = 256

#: Fewest placements that make a chance model.
MIN_PLACEMENTS = 64

#: Times the placements' annulus is widened (its outer radius doubled) at most, where too few
#: placements of it are clear of the image's border and of the other detections' outlines.
WIDENINGS = 1

#: Farthest placement from the ellipse, in semi-major axes.
REACH = 6.0

#: Farthest placement from a small ellipse, pixels.
MIN_REACH = 40.0

#: Points of the outline at which the flux is sampled.
SAMPLES = 64

#: Half-width (pixels) of the band around the detections' outlines that the chance model
#: leaves out: the edges there are explained, and belong to no background.
EXPLAINED_BAND = 4

#: Largest fraction of a placement's outline points in that band: its flux is the mean over
#: the others.
MAX_EXPLAINED = 0.25

_T = np.linspace(0.0, 2.0 * math.pi, SAMPLES, endpoint=False)
_COS, _SIN = np.cos(_T), np.sin(_T)

#: The sunflower spiral of the placements: per placement, its share of the annulus's area
#: (from the inside) and the direction of its centre (golden-angle steps).
_K = (np.arange(PLACEMENTS) + 0.5) / PLACEMENTS
_TURN = (np.arange(PLACEMENTS) + 0.5) * math.pi * (3.0 - math.sqrt(5.0))
_DIRECTION = np.cos(_TURN), np.sin(_TURN)


def significant(detections: list, gray: np.ndarray, sigma: float, grad=None) -> list:
    """The detections whose :func:`log_nfa` is at most ``ln`` :data:`EPSILON`, in order.

    The chance model of each is measured where no detection's outline (within
    :data:`EXPLAINED_BAND` px) passes: on the background, not on its neighbours.

    Parameters
    ----------
    detections : list of Detection
        The detections (``ellipse``, ``polarity``; a stroke's ``edges``).
    gray : ndarray
        The image the detector ran on (gray, or the colour edge image of
        :mod:`~visionfit.detection.color`).
    sigma : float
        The gradient's smoothing, as the detector's.
    grad : callable, optional
        Returns the image's gradient (gx, gy) at ``sigma`` when the caller holds it
        (:class:`~visionfit.detection.shared_gradient.SharedGradient`).

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit import detect
    >>> yy, xx = np.mgrid[0:120, 0:160]
    >>> img = np.where(np.hypot(xx - 80.3, yy - 59.6) <= 12, 170.0, 90.0)
    >>> img += np.random.default_rng(1).normal(0, 4, img.shape)
    >>> [round(d.ellipse.a) for d in detect(img)]
    [12]
    """
    if not detections:
        return detections
    gx, gy = grad() if grad is not None else image_gradient(gray, sigma)
    tested = [_tested(d) for d in detections]
    flat = [part for parts in tested for part in parts]
    explained = explained_mask([e for e, _ in flat], gx.shape)
    shapes = _shapes([e for e, _ in flat])
    rings = _rings(shapes, gx.shape)
    limit, first, kept = math.log(EPSILON), 0, []
    for d, parts in zip(detections, tested):
        tests = range(first, first + len(parts))
        first += len(parts)
        if any(_log_nfa(shapes[k], flat[k][1], gx, gy, explained, rings[k]) <= limit for k in tests):
            kept.append(d)
    return kept


def _tested(detection) -> list[tuple]:
    """(ellipse, polarity) of what carries a detection's evidence: its own outline, or a
    stroke's two edges (the inner one of the opposite polarity), either of which suffices."""
    if detection.edges is None:
        return [(detection.ellipse, detection.polarity)]
    inner, outer = detection.edges
    return [(inner, -detection.polarity), (outer, detection.polarity)]


def explained_mask(ellipses, shape: tuple[int, int]) -> np.ndarray:
    """The pixels (uint8, 1) within :data:`EXPLAINED_BAND` px of an outline of ``ellipses``.

    Examples
    --------
    >>> from visionfit import Ellipse
    >>> m = explained_mask([Ellipse((20, 20), (10, 10), 0.0)], (40, 40))
    >>> int(m[20, 30]), int(m[20, 20])
    (1, 0)
    """
    mask = np.zeros(shape, np.uint8)
    for e in ellipses:
        centre = (round(e.center[0] * 16), round(e.center[1] * 16))
        axes = (round(e.a * 16), round(e.b * 16))
        cv2.ellipse(mask, centre, axes, math.degrees(e.angle), 0, 360, 1,
                    thickness=2 * EXPLAINED_BAND + 1, lineType=cv2.LINE_8, shift=4)
    return mask


def log_nfa(ellipse, polarity: int, gx: np.ndarray, gy: np.ndarray, explained: np.ndarray | None = None) -> float:
    """Natural logarithm of the expected number of ellipses of this size in the image whose
    chance :func:`flux` is at least this one's (see the module docstring); ``-inf`` for an
    ellipse with no room for a chance model. Placements whose outline meets ``explained``
    (a uint8 mask, see :func:`explained_mask`) are left out of it.

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit import Ellipse
    >>> from visionfit.detection.edges import gradient
    >>> rng = np.random.default_rng(0)
    >>> yy, xx = np.mgrid[0:200, 0:200]
    >>> img = rng.normal(100, 5, (200, 200)).astype(np.float32)
    >>> img[np.hypot(xx - 100, yy - 100) <= 10] += 30
    >>> gx, gy = gradient(img, 1.0)
    >>> log_nfa(Ellipse((100, 100), (10, 10), 0.0), -1, gx, gy) < -10
    True
    >>> log_nfa(Ellipse((50, 50), (10, 10), 0.0), -1, gx, gy) > 0
    True
    """
    shape = _shapes([ellipse])[0]
    return _log_nfa(shape, polarity, gx, gy, explained, _rings([shape], gx.shape)[0])


def _log_nfa(shape: _Shape, polarity: int, gx: np.ndarray, gy: np.ndarray, explained, ring: tuple) -> float:
    """:func:`log_nfa` of ``shape``'s ellipse, given its first annulus of placements (:func:`_rings`)."""
    h, w = gx.shape
    ellipse = shape.ellipse
    centres, clean, placed = _placements(shape, (h, w), explained, ring)
    if len(centres) < MIN_PLACEMENTS:
        return -math.inf
    placed = _outline(shape, _and_itself(shape, centres)) if placed is None else placed
    normal = _normal_at(shape, *placed, gx, gy)      # the placements, then itself
    chance = _mean(normal[:-1], clean)
    middle = median(chance)
    scale = max(median(np.abs(chance - middle)) / math.log(2.0), 1e-9)
    excess = (polarity * float(normal[-1].mean()) - middle) / scale
    log_p = math.log(0.5) - excess if excess >= 0 else math.log1p(-0.5 * math.exp(excess))
    return math.log(w * h / (math.pi * ellipse.a * ellipse.b)) + log_p


def flux(ellipse, centres: np.ndarray, gx: np.ndarray, gy: np.ndarray, clean: np.ndarray | None = None) -> np.ndarray:
    """Per centre (rows of ``centres``, x y), the mean outward-normal component of the gradient
    (``gx``, ``gy``) over :data:`SAMPLES` points of the ellipse (axes and angle of
    ``ellipse``) moved there, or over those of them that ``clean`` (a boolean array, rows per
    centre) marks; bilinear, the border replicated.

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit import Ellipse
    >>> ramp = np.ones((40, 40), np.float32)         # d/dx = 1 everywhere
    >>> float(flux(Ellipse((20, 20), (8, 8), 0.0), np.array([[20.0, 20.0]]), ramp, 0 * ramp)[0]) < 1e-6
    True
    """
    shape = _shapes([ellipse])[0]
    return _mean(_normal_at(shape, *_outline(shape, centres), gx, gy), clean)


class _Shape:
    """What the placed outlines of one ellipse need (:func:`_shapes`): the ellipse, the offsets
    (``dx``, ``dy``) of its :data:`SAMPLES` outline points from its centre, its unit outward
    normals (``nx``, ``ny``) there, and its half extents along x and y."""

    __slots__ = ("dx", "dy", "ellipse", "half_x", "half_y", "nx", "ny")

    def __init__(self, ellipse, dx, dy, nx, ny):
        self.ellipse, self.dx, self.dy, self.nx, self.ny = ellipse, dx, dy, nx, ny
        a, b, angle = ellipse.a, ellipse.b, ellipse.angle
        self.half_x = math.hypot(a * math.cos(angle), b * math.sin(angle))
        self.half_y = math.hypot(a * math.sin(angle), b * math.cos(angle))


def _shapes(ellipses: list) -> list[_Shape]:
    """The :class:`_Shape` of each ellipse, their rows of :data:`SAMPLES` computed together (the
    same elementwise operations as one ellipse at a time: the same numbers)."""
    if not ellipses:
        return []
    a, b, ca, sa = (np.array(column).reshape(-1, 1) for column in
                    zip(*[(e.a, e.b, math.cos(e.angle), math.sin(e.angle)) for e in ellipses]))
    ux, uy = a * _COS, b * _SIN
    nx, ny = b * _COS, a * _SIN
    norm = np.hypot(nx, ny)
    rows = (ca * ux - sa * uy, sa * ux + ca * uy, (ca * nx - sa * ny) / norm, (sa * nx + ca * ny) / norm)
    return [_Shape(e, *(r[k] for r in rows)) for k, e in enumerate(ellipses)]


def _normal_at(shape: _Shape, x: np.ndarray, y: np.ndarray, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """The gradient's outward-normal component at the outline points ``x``, ``y`` of ``shape``'s
    ellipse (:func:`_outline` of some centres); bilinear, the border replicated."""
    vx = cv2.remap(gx, x, y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    vy = cv2.remap(gy, x, y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return vx * shape.nx + vy * shape.ny


def _mean(normal: np.ndarray, clean: np.ndarray | None) -> np.ndarray:
    """Per row of ``normal``, its mean, or the mean of the entries ``clean`` marks."""
    if clean is None:
        return normal.mean(axis=1)
    return np.where(clean, normal, 0.0).sum(axis=1) / np.count_nonzero(clean, axis=1)


def _outline(shape: _Shape, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x and y (float32, rows per centre) of the :data:`SAMPLES` outline points of ``shape``'s
    ellipse moved to each centre."""
    return (centres[:, :1] + shape.dx).astype(np.float32), (centres[:, 1:2] + shape.dy).astype(np.float32)


def _rings(shapes: list, image_shape: tuple[int, int], outers: list | None = None) -> list[tuple]:
    """Per shape, its :data:`PLACEMENTS` placements' centres (x, y) spread evenly (a sunflower
    spiral) over the annulus 2 ``a`` to its ``outers`` entry (default ``max(REACH a, MIN_REACH)``)
    around the ellipse's centre, and which of them keep the ellipse inside the image; all shapes'
    rows computed together (elementwise: the same numbers as one at a time)."""
    if not shapes:
        return []
    h, w = image_shape
    inner2 = [(2.0 * s.ellipse.a) ** 2 for s in shapes]
    outers = [max(REACH * s.ellipse.a, MIN_REACH) for s in shapes] if outers is None else outers
    span = np.array([outer ** 2 - i2 for outer, i2 in zip(outers, inner2)]).reshape(-1, 1)
    radius = np.sqrt(np.array(inner2).reshape(-1, 1) + _K * span)
    cx, cy, half_x, half_y, right, bottom = (np.array(column).reshape(-1, 1) for column in zip(*[
        (s.ellipse.center[0], s.ellipse.center[1], s.half_x, s.half_y, w - 1 - s.half_x, h - 1 - s.half_y)
        for s in shapes]))
    x, y = cx + radius * _DIRECTION[0], cy + radius * _DIRECTION[1]
    inside = (x >= half_x) & (x <= right) & (y >= half_y) & (y <= bottom)
    return list(zip(x, y, inside))


def _placements(shape: _Shape, image_shape: tuple[int, int], explained: np.ndarray | None, ring: tuple) -> tuple:
    """Centres (x, y) of the placements of ``shape``'s ellipse on its first annulus (``ring``,
    see :func:`_rings`) inside the image, less those that would put more than
    :data:`MAX_EXPLAINED` of its outline points on ``explained``, per placement which of its
    points are off it, and the placed outlines' points then the ellipse's own (:func:`_outline`;
    both None without ``explained``); where fewer than :data:`MIN_PLACEMENTS` remain, the annulus
    is widened (doubled) at most :data:`WIDENINGS` times, and not past the whole image."""
    h, w = image_shape
    outer = max(REACH * shape.ellipse.a, MIN_REACH)
    for widened in range(WIDENINGS + 1):
        x, y, inside = _rings([shape], image_shape, [outer])[0] if widened else ring
        centres, clean, placed = np.column_stack([x[inside], y[inside]]), None, None
        if explained is not None and len(centres):
            centres, clean, placed = _clear_of(shape, centres, explained)
        if len(centres) >= MIN_PLACEMENTS or outer > math.hypot(w, h):
            break
        outer *= 2.0
    return centres, clean, placed


def _clear_of(shape: _Shape, centres: np.ndarray, explained: np.ndarray) -> tuple:
    """The ``centres`` (inside the image) whose placed outline has at most :data:`MAX_EXPLAINED` of
    its points on the ``explained`` mask, per kept centre which of its points are off it (each
    point read at its nearest pixel, halves to even), and the kept outlines' points (x, y)
    followed by the ellipse's own outline (a last row)."""
    ox, oy = _outline(shape, _and_itself(shape, centres))
    on = _nearest(explained, ox[:-1], oy[:-1])
    few = cv2.reduce(on, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S)[:, 0] <= MAX_EXPLAINED * SAMPLES
    rows = np.append(few, True)
    return centres[few], on[few] == 0, (ox[rows], oy[rows])


def _and_itself(shape: _Shape, centres: np.ndarray) -> np.ndarray:
    """The centres (rows x, y) and the ellipse's own centre last."""
    return np.vstack([centres, shape.ellipse.center])


def _nearest(mask: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The uint8 ``mask`` at the pixels nearest the points ``x``, ``y`` (float32, inside it;
    rounded half to even, as ``np.rint``): one remap, where OpenCV's short pixel indices reach."""
    if max(mask.shape) < 32767:
        return cv2.remap(mask, x, y, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
    return mask.reshape(-1).take(np.rint(y).astype(np.intp) * mask.shape[1] + np.rint(x).astype(np.intp))
