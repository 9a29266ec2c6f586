"""Synthetic scenes with exact ground-truth ellipses, for benchmarking detectors.

Shapes are rendered with anti-aliasing by supersampling (:mod:`visionfit.bench.render`),
so the expected edge position is the true ellipse (pixel centres at integers).
The classic families (``FAMILIES``, 480x360 gray scenes):

- ``"discs"``: filled ellipses on a textured, unevenly lit background;
- ``"outlines"``: rings (the region between two ellipses, both ground truth:
  the two sides of a rim are two ellipses) partly hidden by occluding boxes;
- ``"overlapping"``: translucent overlapping ellipses and concentric targets;
- ``"grid"``: a board of circles seen under a perspective homography; the image
  of a circle ``C`` under ``H`` is the conic ``H^-T C H^-1``, an exact ellipse.

The harder families (``HARD_FAMILIES``, :mod:`visionfit.bench.families`): ``"strokes"``
(thin lines 1.5-3 px wide; the truth is each line's centre line, its width in
``Scene.attributes``), ``"rings"`` (concentric calibration targets under perspective),
``"texture"`` (discs on scikit-image's brick, grass and gravel photographs),
``"large"`` (4000x3000 images, circles up to half the short side), ``"rescale"``
(one scene bilinearly rescaled 0.25x-8x), ``"colour"`` (equal gray level, different
hue; RGB images), ``"thin"`` (semi-minor axes of 3-5 px) and ``"negatives"`` (straight
building edges and text: no ellipse at all). ``ALL_FAMILIES`` is both.

Every scene may add blur, noise and clutter (line segments and polygons).
``clean=True`` renders a scene of the family without blur and noise (and, for the
classic families, texture and clutter): "noiseless geometry", for the accuracy
targets; clean images are float32.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..errors import ConicError
from ..geometry.conics import Ellipse
from .render import (
    SUPERSAMPLING,
    clutter,
    contrasting,
    coverage,
    finish,
    grid_ellipses,
    homography,
    inside_image,
    paint,
    paint_ring,
    paint_stroke,
    place,
    random_ellipse,
    smooth_texture,
    stroke_coverage,
)

FAMILIES = ("discs", "outlines", "overlapping", "grid")


@dataclass
class Scene:
    """An image and the ellipses in it.

    ``attributes`` is empty or holds one dict per ellipse (same order), e.g. a
    stroke's ``{"width": 2.0}``.
    """

    image: np.ndarray
    ellipses: list[Ellipse]
    family: str
    seed: int
    conditions: dict = field(default_factory=dict)
    attributes: list[dict] = field(default_factory=list)


# the names these helpers had when they lived here
_texture, _place, _contrasting = smooth_texture, place, contrasting
_random_ellipse, _homography = random_ellipse, homography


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


def _grid(rng, img, clean):
    h, w = img.shape
    cols, rows = int(rng.integers(4, 8)), int(rng.integers(3, 6))
    pitch = 1.0
    radius = pitch * rng.uniform(0.25, 0.4)
    xs = (np.arange(cols) - (cols - 1) / 2) * pitch
    ys = (np.arange(rows) - (rows - 1) / 2) * pitch
    centers = [(x, y) for y in ys for x in xs]
    for _ in range(50):
        H = homography(rng, (h, w), pitch * max(cols, rows))
        try:
            truth = grid_ellipses(H, centers, radius)
        except ConicError:           # a circle's image is no ellipse under this homography
            continue
        if inside_image(truth, (h, w)):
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


_MAKERS = {"discs": _discs, "outlines": _outlines, "overlapping": _overlapping, "grid": _grid}

from .families import DEFAULT_SHAPES, HARD_FAMILIES
from .families import MAKERS as _HARD_MAKERS

ALL_FAMILIES = FAMILIES + HARD_FAMILIES


def make_scene(family: str, seed: int, shape=None, clean: bool = False) -> Scene:
    """One scene of a family; the same (family, seed, shape) always gives the same scene.

    ``shape`` (rows, columns) defaults to the family's own (360 x 480 for most;
    ``DEFAULT_SHAPES`` lists the others). For the classic families, clutter is drawn
    first (under the shapes), so the ground truth stays visible except where the
    family itself occludes it.

    Examples
    --------
    >>> s = make_scene("grid", 3, shape=(120, 160), clean=True)
    >>> s.image.shape, s.image.dtype.name, len(s.ellipses) >= 12
    ((120, 160), 'float32', True)
    >>> s = make_scene("strokes", 0, shape=(120, 160))
    >>> all(1.5 <= k["width"] <= 3.0 for k in s.attributes)
    True
    """
    if family not in ALL_FAMILIES:
        raise ValueError(f"unknown scene family {family!r}; choose one of {ALL_FAMILIES}")
    rng = np.random.default_rng([ALL_FAMILIES.index(family), seed])
    shape = tuple(DEFAULT_SHAPES.get(family, (360, 480)) if shape is None else shape)
    if family in _HARD_MAKERS:
        image, truth, attributes, conditions = _HARD_MAKERS[family](rng, shape, clean, seed)
        return Scene(image=image, ellipses=truth, family=family, seed=seed,
                     conditions={"clean": clean, **conditions}, attributes=attributes)
    blur = 0.0 if clean else float(rng.choice([0.0, 0.6, 1.0, 1.5]))
    noise = 0.0 if clean else float(rng.choice([0.0, 2.0, 4.0, 8.0]))
    base = float(rng.uniform(90, 170))
    img = np.full(shape, base, np.float32)
    if not clean:
        img += _texture(rng, shape, rng.uniform(3, 12))
        clutter(rng, img)
    truth = _MAKERS[family](rng, img, clean)
    return Scene(image=finish(rng, img, blur, noise, clean), ellipses=truth, family=family, seed=seed,
                 conditions={"blur": blur, "noise": noise, "clean": clean})


__all__ = [
    "ALL_FAMILIES",
    "DEFAULT_SHAPES",
    "FAMILIES",
    "HARD_FAMILIES",
    "SUPERSAMPLING",
    "Scene",
    "coverage",
    "grid_ellipses",
    "make_scene",
    "paint",
    "paint_ring",
    "paint_stroke",
    "stroke_coverage",
]
