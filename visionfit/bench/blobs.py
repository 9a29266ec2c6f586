"""Blobs with ragged outlines, the kind of picture OpenCV's fitEllipse sample thresholds.

Each blob is an ellipse whose outline is pushed in and out along its normal by a
random sum of harmonics of its parameter (orders :data:`ORDERS`: none of orders 0-2,
so the underlying ellipse is still the best fit of the outline), by ``ragged`` pixels
RMS. With ``lumpy`` it is also pushed by broad bumps, harmonics of orders
:data:`LUMP_ORDERS` of equal expected size, ``lumpy`` times its semi-minor axis RMS
(raggedness at the scale of the blob, as the speckled blobs of OpenCV's fitEllipse
sample have it). The scene also holds shapes that are not ellipses (by default a
square and a five-pointed star, see :data:`OTHERS`), which a detector should not
report, and gray noise; with ``ragged_others`` their outlines are pushed (along
their radius) by raggedness and bumps drawn the same way. Rendering is anti-aliased
by supersampling, as :mod:`visionfit.bench.scenes`.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry.conics import Ellipse

#: Orders of the harmonics that make an outline ragged.
ORDERS = range(5, 41)

#: Orders of the broad bumps of a lumpy outline (``lumpy``): from a quarter to a
#: twenty-fourth of the perimeter.
LUMP_ORDERS = range(4, 25)

#: The shapes that are not ellipses: a square, a five-pointed star, a rounded rectangle
#: (a superellipse of exponent 4, sides in ratio 1.5) and an egg (an ellipse whose
#: width grows from two thirds of its minor axis at one end to four thirds at the other).
OTHERS = ("square", "star", "rounded rectangle", "egg")

#: Sub-pixel samples per pixel side.
SUPERSAMPLING = 4


def ragged_blobs(seed: int, shape=(360, 480), count: int = 6, ragged: float = 1.0, noise: float = 6.0,
                 bright: bool = True, distractors: bool = True, lumpy: float = 0.0,
                 others: tuple = OTHERS[:2], ragged_others: bool = False):
    """(uint8 image, true ellipses, the non-ellipse shapes' centres) of a blob scene.

    Blobs (semi-axes 12 to 70 px, axis ratio 0.45 to 1) are at level 190 on 60 when
    ``bright``, 60 on 190 otherwise; distractors (one of each of ``others``, names of
    :data:`OTHERS`) at the same level, ragged as the blobs when ``ragged_others``.
    The defaults draw the same scenes as before ``lumpy`` and ``others`` existed.

    Examples
    --------
    >>> img, truth, others = ragged_blobs(1)
    >>> img.shape, img.dtype, len(truth), len(others)
    ((360, 480), dtype('uint8'), 6, 2)
    """
    rng = np.random.default_rng(seed)
    h, w = shape
    ss = SUPERSAMPLING
    sub = (np.arange(ss) + 0.5) / ss - 0.5
    ys = (np.arange(h)[:, None] + sub).ravel()
    xs = (np.arange(w)[:, None] + sub).ravel()
    xx, yy = np.meshgrid(xs, ys)
    inside = np.zeros(xx.shape, dtype=bool)
    placed: list[tuple[float, float, float]] = []
    truth = []
    for _ in range(200 * count):
        if len(truth) == count:
            break
        a = rng.uniform(12, 70)
        e = Ellipse((rng.uniform(a + 4, w - a - 4), rng.uniform(a + 4, h - a - 4)), (a, a * rng.uniform(0.45, 1.0)),
                    rng.uniform(0, math.pi))
        if _fits(placed, e.center, a, shape):
            box = _box(e.center, a + 3 * ragged + 4 * lumpy * a + 2, ss, xx.shape)
            inside[box] |= _ragged_inside(e, xx[box], yy[box], ragged, rng, lumpy)
            placed.append((*e.center, a))
            truth.append(e)
    centres = []
    for kind in others if distractors else ():
        for _ in range(200):
            size = rng.uniform(20, 45)
            centre = (rng.uniform(size + 4, w - size - 4), rng.uniform(size + 4, h - size - 4))
            if _fits(placed, centre, size * 1.5, shape):
                box = _box(centre, 1.5 * size * (1 + 4 * lumpy) + 3 * ragged + 2, ss, xx.shape)
                angle = rng.uniform(0, math.pi)
                if ragged_others:
                    inside[box] |= _other_inside(kind, centre, size, angle, xx[box], yy[box],
                                                 (ragged, lumpy), rng)
                else:
                    inside[box] |= _polygon_inside(kind, centre, size, angle, xx[box], yy[box])
                placed.append((*centre, size * 1.5))
                centres.append(centre)
                break
    coverage = inside.reshape(h, ss, w, ss).mean(axis=(1, 3))
    fg, bg = (190.0, 60.0) if bright else (60.0, 190.0)
    img = bg + (fg - bg) * coverage + rng.normal(0, noise, shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8), truth, centres


def _box(centre, radius: float, ss: int, shape) -> tuple[slice, slice]:
    """The supersampled samples within ``radius`` pixels of ``centre`` in x and y."""
    x0, x1 = (max(0, int((centre[0] + d) * ss)) for d in (-radius, radius + 1))
    y0, y1 = (max(0, int((centre[1] + d) * ss)) for d in (-radius, radius + 1))
    return slice(y0, min(y1, shape[0])), slice(x0, min(x1, shape[1]))


def _fits(placed, centre, radius, shape) -> bool:
    return all(math.dist(centre, (x, y)) > radius + r + 6 for x, y, r in placed)


def _harmonics(t: np.ndarray, orders, rms: float, rng, falling: bool) -> np.ndarray:
    """A random sum of ``cos(k t + phase)`` over ``orders``, scaled to ``rms``; amplitudes
    drawn as 1 / sqrt(k) (``falling``: rougher at low orders) or all alike."""
    orders = np.array(list(orders))
    amplitude = rng.normal(0, 1, orders.size) / (np.sqrt(orders) if falling else 1.0)
    phase = rng.uniform(0, 2 * math.pi, orders.size)
    amplitude *= rms / math.sqrt(0.5 * np.sum(amplitude ** 2))
    return sum(a * np.cos(k * t + p) for a, k, p in zip(amplitude, orders, phase))


def _ragged_inside(e: Ellipse, xx, yy, ragged: float, rng, lumpy: float = 0.0) -> np.ndarray:
    """Points inside the ellipse whose outline moves by ``delta(t)`` along its normal."""
    c, s = math.cos(e.angle), math.sin(e.angle)
    dx, dy = xx - e.center[0], yy - e.center[1]
    u, v = (dx * c + dy * s), (-dx * s + dy * c)
    t = np.arctan2(v / e.b, u / e.a)
    delta = _harmonics(t, ORDERS, ragged, rng, falling=True)
    if lumpy:
        delta = delta + _harmonics(t, LUMP_ORDERS, lumpy * e.b, rng, falling=True)
    # distance from the ellipse along its normal, to first order: (rho - 1) / |grad rho|
    rho = np.sqrt((u / e.a) ** 2 + (v / e.b) ** 2)
    grad = np.hypot(u / (e.a * e.a), v / (e.b * e.b)) / np.maximum(rho, 1e-12)
    return (rho - 1) / np.maximum(grad, 1e-12) <= delta


def _polygon_inside(kind: str, centre, size: float, angle: float, xx, yy) -> np.ndarray:
    """A square of half-side ``size`` or a five-pointed star of outer radius ``1.4 size``."""
    if kind == "square":
        t = angle + np.arange(4) * math.pi / 2 + math.pi / 4
        radii = np.full(4, size * math.sqrt(2))
    else:
        t = angle + np.arange(10) * math.pi / 5
        radii = np.where(np.arange(10) % 2 == 0, 1.4 * size, 0.55 * size)
    vx, vy = centre[0] + radii * np.cos(t), centre[1] + radii * np.sin(t)
    inside = np.zeros(xx.shape, dtype=bool)
    for i in range(len(vx)):       # even-odd rule
        x0, y0, x1, y1 = vx[i - 1], vy[i - 1], vx[i], vy[i]
        crosses = (y0 > yy) != (y1 > yy)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = x0 + (yy - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (xx < x_at)
    return inside


def _other_inside(kind: str, centre, size: float, angle: float, xx, yy, raggedness, rng) -> np.ndarray:
    """A shape of :data:`OTHERS` of scale ``size`` whose outline moves along its radius by
    raggedness ``(ragged px, lumpy fraction)`` drawn as a blob's (``size`` in place of b)."""
    c, s = math.cos(angle), math.sin(angle)
    dx, dy = xx - centre[0], yy - centre[1]
    u, v = (dx * c + dy * s), (-dx * s + dy * c)
    theta = np.arctan2(v, u)
    radius = _radius(kind, size, theta)
    ragged, lumpy = raggedness
    delta = _harmonics(theta, ORDERS, ragged, rng, falling=True)
    if lumpy:
        delta = delta + _harmonics(theta, LUMP_ORDERS, lumpy * size, rng, falling=True)
    return np.hypot(u, v) <= radius + delta


def _radius(kind: str, size: float, theta: np.ndarray) -> np.ndarray:
    """The distance from a shape's centre to its outline in direction ``theta`` (its own frame)."""
    c, s = np.cos(theta), np.sin(theta)
    if kind == "rounded rectangle":
        return (np.abs(c / (1.5 * size)) ** 4 + np.abs(s / size) ** 4) ** -0.25
    if kind == "egg":
        return _egg_radius(1.4 * size, 0.8 * size, c, s)
    if kind == "square":
        return size / np.maximum(np.abs(c), np.abs(s))
    step = math.pi / 5            # the ten vertices of the star of _polygon_inside
    i = np.floor(np.mod(theta, 2 * math.pi) / step).astype(int)
    r0, r1 = np.where(i % 2 == 0, 1.4 * size, 0.55 * size), np.where(i % 2 == 0, 0.55 * size, 1.4 * size)
    t0, t1 = i * step, (i + 1) * step
    cross = r0 * r1 * np.sin(t1 - t0)
    return cross / (c * (r1 * np.sin(t1) - r0 * np.sin(t0)) - s * (r1 * np.cos(t1) - r0 * np.cos(t0)))


def _egg_radius(a: float, b: float, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The radius of the egg (x / a)^2 + (y / (b (1 + x / (3 a))))^2 <= 1, by bisection (it is
    star-shaped about its centre)."""
    lo, hi = np.zeros_like(c), np.full_like(c, 2 * a)
    for _ in range(40):
        r = 0.5 * (lo + hi)
        x, y = r * c, r * s
        inside = (x / a) ** 2 + (y / (b * (1 + x / (3 * a)))) ** 2 <= 1
        lo, hi = np.where(inside, r, lo), np.where(inside, hi, r)
    return lo
