"""Rendering primitives for the benchmark scenes: anti-aliased filled ellipses, rings and strokes.

A pixel's value is the mean over an ``ss x ss`` grid of sub-pixel samples of an
exact inside test (pixel centres at integers), so the expected edge position is
the true curve. Only the pixels the curve can cross are supersampled: a pixel
whose centre is farther than :data:`_MIXED` from the curve is wholly inside or
outside, which gives the same values as supersampling every pixel, at a cost
that grows with the curve's length instead of its area.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ..geometry.conics import Conic, Ellipse

#: Sub-pixel samples per pixel side used for anti-aliasing.
SUPERSAMPLING = 8

#: A sub-pixel sample is at most 0.62 px from its pixel's centre (for ss = 8; 0.71 for any ss):
#: a pixel whose centre is farther than this from the curve is not crossed by it.
_MIXED = 0.75


def _offsets(ss):
    return (np.arange(ss) + 0.5) / ss - 0.5


def _box(center, reach, shape):
    h, w = shape[:2]
    x0, x1 = max(0, int(center[0] - reach) - 1), min(w, int(center[0] + reach) + 3)
    y0, y1 = max(0, int(center[1] - reach) - 1), min(h, int(center[1] + reach) + 3)
    return x0, x1, y0, y1


def _radius(ellipse: Ellipse, x, y):
    """The normalised radius rho (1 on the ellipse) at points x, y (broadcast)."""
    c, s = math.cos(ellipse.angle), math.sin(ellipse.angle)
    dx, dy = x - ellipse.center[0], y - ellipse.center[1]
    u = (dx * c + dy * s) / ellipse.a
    v = (-dx * s + dy * c) / ellipse.b
    return np.sqrt(u * u + v * v)


def _supersampled(inside, px, py, ss):
    """Mean of ``inside(x, y)`` over each pixel's ss x ss sub-samples (pixel centres px, py)."""
    sub = _offsets(ss)
    sx = (px[:, None, None] + sub[None, None, :]).repeat(ss, axis=1)
    sy = (py[:, None, None] + sub[None, :, None]).repeat(ss, axis=2)
    return inside(sx.ravel(), sy.ravel()).reshape(len(px), ss * ss).mean(axis=1, dtype=np.float32)


def coverage(ellipse: Ellipse, shape, ss: int = SUPERSAMPLING):
    """Fraction of each pixel inside the ellipse, on its bounding box: (slices, values).

    The distance from a point of normalised radius rho to the ellipse is at least
    ``|rho - 1| * b`` (the ellipse scaled by rho contains the ellipse grown by a disc
    of that radius), so only pixels with ``|rho - 1| * b <= 0.75`` are supersampled.

    Examples
    --------
    >>> sl, cov = coverage(Ellipse((10, 10), (5, 3), 0.2), (20, 20))
    >>> round(float(cov.sum()), 1), round(math.pi * 5 * 3, 1)
    (47.1, 47.1)
    """
    x0, x1, y0, y1 = _box(ellipse.center, ellipse.a, shape)
    if x1 <= x0 or y1 <= y0:
        return (slice(0, 0), slice(0, 0)), np.zeros((0, 0), np.float32)
    xs, ys = np.arange(x0, x1, dtype=float), np.arange(y0, y1, dtype=float)
    rho = _radius(ellipse, xs[None, :], ys[:, None])
    values = (rho < 1.0).astype(np.float32)
    rows, cols = np.nonzero(np.abs(rho - 1.0) * ellipse.b <= _MIXED)
    if len(rows):
        values[rows, cols] = _supersampled(lambda x, y: _radius(ellipse, x, y) <= 1.0,
                                           xs[cols], ys[rows], ss)
    return (slice(y0, y1), slice(x0, x1)), values


def stroke_coverage(ellipse: Ellipse, width: float, shape, ss: int = SUPERSAMPLING):
    """Fraction of each pixel within ``width / 2`` of the ellipse (a line of constant width
    drawn along it, whose centre line is the ellipse): (slices, values).

    Examples
    --------
    >>> e = Ellipse((30, 30), (20, 12), 0.3)
    >>> sl, cov = stroke_coverage(e, 2.0, (60, 60))
    >>> abs(float(cov.sum()) - 2.0 * e.perimeter) < 0.5
    True
    """
    half = width / 2
    x0, x1, y0, y1 = _box(ellipse.center, ellipse.a + half, shape)
    values = np.zeros((max(0, y1 - y0), max(0, x1 - x0)), np.float32)
    if values.size == 0:
        return (slice(0, 0), slice(0, 0)), values
    xs, ys = np.arange(x0, x1, dtype=float), np.arange(y0, y1, dtype=float)
    rho = _radius(ellipse, xs[None, :], ys[:, None])
    rows, cols = np.nonzero(np.abs(rho - 1.0) * ellipse.b <= half + _MIXED)
    d = ellipse.distance(np.column_stack([xs[cols], ys[rows]]))
    values[rows, cols] = (d < half).astype(np.float32)
    mixed = np.abs(d - half) <= _MIXED
    if mixed.any():
        r, c = rows[mixed], cols[mixed]

        def near(x, y):
            return ellipse.distance(np.column_stack([x, y])) <= half

        values[r, c] = _supersampled(near, xs[c], ys[r], ss)
    return (slice(y0, y1), slice(x0, x1)), values


def _composite(img, sl, weight, value):
    if img.ndim == 3:
        weight = weight[..., None]
    img[sl] = img[sl] * (1 - weight) + np.asarray(value, np.float32) * weight


def paint(img: np.ndarray, ellipse: Ellipse, value, alpha: float = 1.0) -> None:
    """Composite a filled ellipse of gray (or, on an H x W x 3 image, colour) ``value`` in place."""
    sl, cov = coverage(ellipse, img.shape)
    _composite(img, sl, alpha * cov, value)


def paint_ring(img, outer: Ellipse, inner: Ellipse, value) -> None:
    """Composite the region between two nested ellipses."""
    sl, cov_out = coverage(outer, img.shape)
    cov_in = np.zeros_like(cov_out)
    sl_in, c_in = coverage(inner, img.shape)
    cov_in[sl_in[0].start - sl[0].start: sl_in[0].stop - sl[0].start,
           sl_in[1].start - sl[1].start: sl_in[1].stop - sl[1].start] = c_in
    _composite(img, sl, np.clip(cov_out - cov_in, 0, 1), value)


def paint_stroke(img, ellipse: Ellipse, width: float, value) -> None:
    """Composite a line of constant ``width`` whose centre line is ``ellipse``."""
    sl, cov = stroke_coverage(ellipse, width, img.shape)
    _composite(img, sl, cov, value)


def smooth_texture(rng, shape, amplitude):
    """Smooth random texture of about ``amplitude`` gray levels plus a linear lighting ramp."""
    noise = rng.normal(0, 1, shape).astype(np.float32)
    smooth = cv2.GaussianBlur(noise, (0, 0), 3.0)
    smooth *= amplitude / max(float(smooth.std()), 1e-9)
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    light = 30 * (xx / shape[1] - 0.5) + 20 * (yy / shape[0] - 0.5)
    return smooth + light.astype(np.float32)


def random_ellipse(rng, shape, a_range=(10, 60), min_ratio=0.45, margin=4, scale=None):
    """Sizes are given for a 360-pixel-high image and scale with smaller ones (never below 6 px)
    unless ``scale`` says otherwise."""
    scale = min(1.0, min(shape[:2]) / 360) if scale is None else scale
    a = max(6.0, rng.uniform(*a_range) * scale)
    b = a * rng.uniform(min_ratio, 1.0)
    h, w = shape[:2]
    cx = rng.uniform(a + margin, w - a - margin)
    cy = rng.uniform(a + margin, h - a - margin)
    return Ellipse((cx, cy), (a, b), rng.uniform(0, math.pi))


def place(rng, shape, n, a_range, min_ratio=0.45, gap=4.0, tries=400, existing=(), scale=None):
    """Up to n random ellipses whose bounding circles do not overlap (nor ``existing``)."""
    placed = list(existing)
    out = []
    for _ in range(tries):
        if len(out) == n:
            break
        e = random_ellipse(rng, shape, a_range, min_ratio, scale=scale)
        if all(math.dist(e.center, o.center) > e.a + o.a + gap for o in placed):
            placed.append(e)
            out.append(e)
    return out


def contrasting(rng, level, low=45.0, high=100.0, up=None):
    """A gray level at least ``low`` away from ``level`` (above it if ``up``), within 0..255."""
    step = rng.uniform(low, high)
    if up is None or not (0 <= level + (step if up else -step) <= 255):
        up = level + step <= 255 and (level - step < 0 or rng.random() < 0.5)
    return float(level + step if up else level - step)


def homography(rng, shape, board_size, max_tilt=0.9):
    """A perspective view of a board of side ``board_size`` centred in the image."""
    h, w = shape[:2]
    tilt, turn, spin = rng.uniform(0, max_tilt), rng.uniform(0, 2 * math.pi), rng.uniform(0, 2 * math.pi)
    f = 600.0 * max(1.0, min(h, w) / 360)       # the same field of view in larger images
    R = cv2.Rodrigues(np.array([tilt * math.cos(turn), tilt * math.sin(turn), 0.0]))[0] @ \
        cv2.Rodrigues(np.array([0.0, 0.0, spin]))[0]
    depth = f * board_size / (0.75 * min(h, w))
    K = np.array([[f, 0, w / 2 + rng.uniform(-20, 20)], [0, f, h / 2 + rng.uniform(-20, 20)], [0, 0, 1]])
    Rt = np.column_stack([R[:, 0], R[:, 1], [0, 0, depth]])
    return K @ Rt


def grid_ellipses(H, centers, radius) -> list[Ellipse]:
    """Exact images under the homography H of circles of a plane (the conic H^-T C H^-1)."""
    out = []
    for cx, cy in centers:
        C = np.array([[1, 0, -cx], [0, 1, -cy], [-cx, -cy, cx * cx + cy * cy - radius * radius]])
        image_centre, image_rim = H @ [cx, cy, 1.0], H @ [cx + radius, cy, 1.0]
        origin = image_centre[:2] / image_centre[2]
        # Work in image coordinates q = (p - origin) / scale, with scale about the ellipse's
        # size, where the conic is well scaled.
        scale = max(1.0, float(np.hypot(*(image_rim[:2] / image_rim[2] - origin))))
        S = np.array([[scale, 0, origin[0]], [0, scale, origin[1]], [0, 0, 1.0]])
        G = np.linalg.solve(H, S)
        M = G.T @ C @ G
        coeffs = [M[0, 0], 2 * M[0, 1], M[1, 1], 2 * M[0, 2], 2 * M[1, 2], M[2, 2]]
        out.append(Conic.from_reference(coeffs, origin, scale).to_ellipse())
    return out


def fill_quad(img, H, corners, value):
    """Fill the image under H of a convex polygon of the plane (anti-aliased edges)."""
    pts = cv2.perspectiveTransform(np.asarray(corners, float).reshape(-1, 1, 2), H).reshape(-1, 2)
    mask = np.zeros(img.shape[:2], np.uint8)
    cv2.fillConvexPoly(mask, np.round(pts * 16).astype(np.int32), 255, cv2.LINE_AA, shift=4)
    _composite(img, (slice(None), slice(None)), mask.astype(np.float32) / 255, value)


def inside_image(ellipses, shape, margin=3.0, min_b=5.0) -> bool:
    h, w = shape[:2]
    return all(e.b >= min_b and margin < e.center[0] - e.a and e.center[0] + e.a < w - margin and
               margin < e.center[1] - e.a and e.center[1] + e.a < h - margin for e in ellipses)


def clutter(rng, img):
    """Straight line segments and polygons of random gray levels, drawn in place."""
    h, w = img.shape[:2]
    for _ in range(int(rng.integers(3, 9))):
        p0 = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        p1 = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        cv2.line(img, p0, p1, float(rng.uniform(0, 255)), int(rng.integers(1, 4)), cv2.LINE_AA)
    for _ in range(int(rng.integers(1, 4))):
        c = rng.uniform([0, 0], [w, h])
        pts = (c + rng.normal(0, 25, (int(rng.integers(3, 6)), 2))).astype(np.int32)
        cv2.fillPoly(img, [pts], float(rng.uniform(0, 255)), cv2.LINE_AA)


def finish(rng, img, blur, noise, clean):
    """Blur, add noise and quantise (clean scenes stay float: 8-bit rounding would add noise)."""
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    if noise > 0:
        img = img + rng.normal(0, noise, img.shape).astype(np.float32)
    return np.clip(img, 0, 255) if clean else np.clip(np.rint(img), 0, 255).astype(np.uint8)


__all__ = [
    "SUPERSAMPLING",
    "clutter",
    "contrasting",
    "coverage",
    "fill_quad",
    "finish",
    "grid_ellipses",
    "homography",
    "inside_image",
    "paint",
    "paint_ring",
    "paint_stroke",
    "place",
    "random_ellipse",
    "smooth_texture",
    "stroke_coverage",
]
