"""Synthetic scenes with exact ground-truth ellipses, for benchmarking detectors.

Shapes are rendered with anti-aliasing by supersampling: each pixel's value is
the mean over an ``ss x ss`` grid of sub-pixel samples of an exact inside test,
so the expected edge position is the true ellipse (pixel centres at integers).
Families (``FAMILIES``):

- ``"discs"``: filled ellipses on a textured, unevenly lit background;
- ``"outlines"``: rings (the region between two ellipses, both ground truth:
  the two sides of a rim are two ellipses) partly hidden by occluding boxes;
- ``"overlapping"``: translucent overlapping ellipses and concentric targets;
- ``"grid"``: a board of circles seen under a perspective homography; the image
  of a circle ``C`` under ``H`` is the conic ``H^-T C H^-1``, an exact ellipse.

Every scene may add blur, noise and clutter (line segments and polygons).
``clean=True`` renders a scene of the family without blur, noise, texture or clutter
("noiseless geometry", for the accuracy targets); clean images are float32.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..errors import ConicError
from ..geometry.conics import Conic, Ellipse

FAMILIES = ("discs", "outlines", "overlapping", "grid")

#: Sub-pixel samples per pixel side used for anti-aliasing.
SUPERSAMPLING = 8


@dataclass
class Scene:
    """An image and the ellipses in it."""

    image: np.ndarray
    ellipses: list[Ellipse]
    family: str
    seed: int
    conditions: dict = field(default_factory=dict)


def coverage(ellipse: Ellipse, shape, ss: int = SUPERSAMPLING):
    """Fraction of each pixel inside the ellipse, on its bounding box: (slices, values)."""
    h, w = shape
    a = ellipse.a
    x0, x1 = max(0, int(ellipse.center[0] - a) - 1), min(w, int(ellipse.center[0] + a) + 3)
    y0, y1 = max(0, int(ellipse.center[1] - a) - 1), min(h, int(ellipse.center[1] + a) + 3)
    if x1 <= x0 or y1 <= y0:
        return (slice(0, 0), slice(0, 0)), np.zeros((0, 0))
    sub = (np.arange(ss) + 0.5) / ss - 0.5
    xs = (np.arange(x0, x1)[:, None] + sub[None, :]).ravel()
    ys = (np.arange(y0, y1)[:, None] + sub[None, :]).ravel()
    c, s = math.cos(ellipse.angle), math.sin(ellipse.angle)
    dx, dy = xs - ellipse.center[0], ys - ellipse.center[1]
    u = (dx[None, :] * c + dy[:, None] * s) / ellipse.a
    v = (-dx[None, :] * s + dy[:, None] * c) / ellipse.b
    inside = (u * u + v * v <= 1.0).astype(np.float32)
    values = inside.reshape(y1 - y0, ss, x1 - x0, ss).mean(axis=(1, 3))
    return (slice(y0, y1), slice(x0, x1)), values


def paint(img: np.ndarray, ellipse: Ellipse, value: float, alpha: float = 1.0) -> None:
    """Composite a filled ellipse of gray ``value`` over ``img`` in place."""
    sl, cov = coverage(ellipse, img.shape)
    weight = alpha * cov
    img[sl] = img[sl] * (1 - weight) + value * weight


def paint_ring(img, outer: Ellipse, inner: Ellipse, value: float) -> None:
    """Composite the region between two nested ellipses."""
    sl, cov_out = coverage(outer, img.shape)
    cov_in = np.zeros_like(cov_out)
    sl_in, c_in = coverage(inner, img.shape)
    cov_in[sl_in[0].start - sl[0].start: sl_in[0].stop - sl[0].start,
           sl_in[1].start - sl[1].start: sl_in[1].stop - sl[1].start] = c_in
    weight = np.clip(cov_out - cov_in, 0, 1)
    img[sl] = img[sl] * (1 - weight) + value * weight


def _texture(rng, shape, amplitude):
    noise = rng.normal(0, 1, shape).astype(np.float32)
    smooth = cv2.GaussianBlur(noise, (0, 0), 3.0)
    smooth *= amplitude / max(float(smooth.std()), 1e-9)
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    light = 30 * (xx / shape[1] - 0.5) + 20 * (yy / shape[0] - 0.5)
    return smooth + light.astype(np.float32)


def _random_ellipse(rng, shape, a_range=(10, 60), min_ratio=0.45, margin=4):
    """Sizes are given for a 360-pixel-high image and scale with smaller ones (never below 6 px)."""
    scale = min(1.0, min(shape) / 360)
    a = max(6.0, rng.uniform(*a_range) * scale)
    b = a * rng.uniform(min_ratio, 1.0)
    h, w = shape
    cx = rng.uniform(a + margin, w - a - margin)
    cy = rng.uniform(a + margin, h - a - margin)
    return Ellipse((cx, cy), (a, b), rng.uniform(0, math.pi))


def _place(rng, shape, n, a_range, min_ratio=0.45, gap=4.0, tries=400, existing=()):
    """Up to n random ellipses whose bounding circles do not overlap (nor ``existing``)."""
    placed = list(existing)
    out = []
    for _ in range(tries):
        if len(out) == n:
            break
        e = _random_ellipse(rng, shape, a_range, min_ratio)
        if all(math.dist(e.center, o.center) > e.a + o.a + gap for o in placed):
            placed.append(e)
            out.append(e)
    return out


def _contrasting(rng, level, low=45.0, high=100.0, up=None):
    """A gray level at least ``low`` away from ``level`` (above it if ``up``), within 0..255."""
    step = rng.uniform(low, high)
    if up is None or not (0 <= level + (step if up else -step) <= 255):
        up = level + step <= 255 and (level - step < 0 or rng.random() < 0.5)
    return float(level + step if up else level - step)


def _discs(rng, img, clean):
    ellipses = _place(rng, img.shape, int(rng.integers(4, 9)), (8, 60))
    base = float(np.median(img))
    for e in ellipses:
        paint(img, e, _contrasting(rng, base))
    return ellipses


def _outlines(rng, img, clean):
    truth = []
    for e in _place(rng, img.shape, int(rng.integers(3, 6)), (14, 60), gap=10):
        width = rng.uniform(3.0, 6.0)
        outer = Ellipse(e.center, (e.a + width / 2, e.b + width / 2), e.angle)
        inner = Ellipse(e.center, (e.a - width / 2, e.b - width / 2), e.angle)
        paint_ring(img, outer, inner, _contrasting(rng, float(np.median(img)), 50, 90))
        truth += [outer, inner]
    _occluders(rng, img, truth[::2], clean)
    return truth


def _occluders(rng, img, shapes, clean):
    """Opaque boxes each hiding a part of one shape's outline (at most about a quarter)."""
    for e in shapes:
        if rng.random() < 0.3:
            continue
        t = rng.uniform(0, 2 * math.pi)
        p = e.point_at(t)
        half = rng.uniform(0.2, 0.45) * e.b
        x0, y0 = int(p[0] - half), int(p[1] - half)
        x1, y1 = int(p[0] + half), int(p[1] + half)
        img[max(0, y0):max(0, y1), max(0, x0):max(0, x1)] = rng.uniform(120, 240)


def _overlapping(rng, img, clean):
    truth = []
    h, w = img.shape
    base = float(np.median(img))
    for seed_e in _place(rng, img.shape, 2, (30, 70), gap=20):
        if rng.random() < 0.5:
            group = [seed_e]
            for _ in range(int(rng.integers(1, 3))):
                shift = rng.normal(0, 0.6 * seed_e.b, 2)
                a = seed_e.a * rng.uniform(0.5, 0.9)
                e = Ellipse(tuple(np.add(seed_e.center, shift)), (a, a * rng.uniform(0.5, 1)),
                            rng.uniform(0, math.pi))
                if 2 < e.center[0] - e.a and e.center[0] + e.a < w - 2 and 2 < e.center[1] - e.a \
                        and e.center[1] + e.a < h - 2:
                    group.append(e)
            up = bool(rng.random() < 0.5)
            for e in group:
                # alternate darker and brighter, so that every boundary stays visible
                paint(img, e, _contrasting(rng, base, 80, 130, up), alpha=0.6)
                up = not up
        else:
            group = [seed_e]
            for s in np.sort(rng.uniform(0.3, 0.85, int(rng.integers(1, 3))))[::-1]:
                # rings narrower than 6 px would merge under blur: they are not drawn
                if seed_e.b * s >= 8 and group[-1].b - seed_e.b * s >= 6:
                    group.append(Ellipse(seed_e.center, (seed_e.a * s, seed_e.b * s), seed_e.angle))
            level = base
            for e in group:
                level = _contrasting(rng, level, 50, 110)
                paint(img, e, level)
        truth += group
    return truth


def _homography(rng, shape, board_size):
    """A perspective view of a board of side ``board_size`` centred in the image."""
    h, w = shape
    tilt, turn, spin = rng.uniform(0, 0.9), rng.uniform(0, 2 * math.pi), rng.uniform(0, 2 * math.pi)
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


def _grid(rng, img, clean):
    h, w = img.shape
    cols, rows = int(rng.integers(4, 8)), int(rng.integers(3, 6))
    pitch = 1.0
    radius = pitch * rng.uniform(0.25, 0.4)
    xs = (np.arange(cols) - (cols - 1) / 2) * pitch
    ys = (np.arange(rows) - (rows - 1) / 2) * pitch
    centers = [(x, y) for y in ys for x in xs]
    for _ in range(50):
        H = _homography(rng, (h, w), pitch * max(cols, rows))
        try:
            truth = grid_ellipses(H, centers, radius)
        except ConicError:           # a circle's image is no ellipse under this homography
            continue
        if all(e.b >= 5 and 3 < e.center[0] - e.a and e.center[0] + e.a < w - 3 and
               3 < e.center[1] - e.a and e.center[1] + e.a < h - 3 for e in truth):
            break
    else:
        return []
    _board(img, H, cols, rows, pitch)
    dark = float(rng.uniform(0, 50))
    for e in truth:
        paint(img, e, dark)
    return truth


def _board(img, H, cols, rows, pitch):
    corners = np.array([[-(cols / 2), -(rows / 2)], [cols / 2, -(rows / 2)], [cols / 2, rows / 2],
                        [-(cols / 2), rows / 2]]) * pitch
    pts = cv2.perspectiveTransform(corners.reshape(-1, 1, 2), H).reshape(-1, 2)
    mask = np.zeros(img.shape, np.uint8)
    cv2.fillConvexPoly(mask, np.round(pts * 16).astype(np.int32), 1, cv2.LINE_AA, shift=4)
    img[mask > 0] = 235.0


def _clutter(rng, img):
    h, w = img.shape
    for _ in range(int(rng.integers(3, 9))):
        p0 = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        p1 = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        cv2.line(img, p0, p1, float(rng.uniform(0, 255)), int(rng.integers(1, 4)), cv2.LINE_AA)
    for _ in range(int(rng.integers(1, 4))):
        c = rng.uniform([0, 0], [w, h])
        pts = (c + rng.normal(0, 25, (int(rng.integers(3, 6)), 2))).astype(np.int32)
        cv2.fillPoly(img, [pts], float(rng.uniform(0, 255)), cv2.LINE_AA)


_MAKERS = {"discs": _discs, "outlines": _outlines, "overlapping": _overlapping, "grid": _grid}


def make_scene(family: str, seed: int, shape=(360, 480), clean: bool = False) -> Scene:
    """One scene of a family; the same (family, seed, shape) always gives the same scene.

    Clutter is drawn first (under the shapes), so the ground truth stays visible
    except where the family itself occludes it.

    Examples
    --------
    >>> s = make_scene("grid", 3, shape=(120, 160), clean=True)
    >>> s.image.shape, s.image.dtype.name, len(s.ellipses) >= 12
    ((120, 160), 'float32', True)
    """
    if family not in _MAKERS:
        raise ValueError(f"unknown scene family {family!r}; choose one of {FAMILIES}")
    rng = np.random.default_rng([FAMILIES.index(family), seed])
    blur = 0.0 if clean else float(rng.choice([0.0, 0.6, 1.0, 1.5]))
    noise = 0.0 if clean else float(rng.choice([0.0, 2.0, 4.0, 8.0]))
    base = float(rng.uniform(90, 170))
    img = np.full(shape, base, np.float32)
    if not clean:
        img += _texture(rng, shape, rng.uniform(3, 12))
        _clutter(rng, img)
    truth = _MAKERS[family](rng, img, clean)
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    if noise > 0:
        img = img + rng.normal(0, noise, shape).astype(np.float32)
    # Clean scenes stay float: 8-bit rounding would add a +-0.5 gray-level noise.
    image = np.clip(img, 0, 255) if clean else np.clip(np.rint(img), 0, 255).astype(np.uint8)
    return Scene(image=image, ellipses=truth, family=family, seed=seed,
                 conditions={"blur": blur, "noise": noise, "clean": clean})

