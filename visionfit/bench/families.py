"""The harder benchmark families: strokes, rings, texture, large, rescale, colour, thin, negatives.

Each maker takes ``(rng, shape, clean, seed)`` and returns ``(image, ellipses,
attributes, conditions)``; :func:`visionfit.bench.scenes.make_scene` wraps them in a
``Scene``. Sizes are given for a 360-pixel-high image and scale with the image
unless said otherwise. ``clean`` drops blur and noise (and clutter), never the
family's defining difficulty (the texture of ``"texture"``, the hue of ``"colour"``).
"""

from __future__ import annotations

import math
from functools import cache
from itertools import pairwise

import cv2
import numpy as np

from ..errors import ConicError
from ..geometry.conics import Ellipse
from .render import (
    clutter,
    contrasting,
    fill_quad,
    finish,
    grid_ellipses,
    homography,
    inside_image,
    paint,
    paint_stroke,
    place,
    smooth_texture,
)

HARD_FAMILIES = ("strokes", "rings", "texture", "large", "rescale", "colour", "thin", "negatives")

#: Image shapes (rows, columns) of the families that are not 360 x 480 by default.
DEFAULT_SHAPES = {"large": (3000, 4000), "thin": (480, 640)}

#: The stroke widths (px) of the ``"strokes"`` family.
STROKE_WIDTHS = (1.5, 2.0, 2.5, 3.0)

#: The rescale factors of the ``"rescale"`` family: seed ``s`` is base scene ``s // 6``
#: at ``RESCALES[s % 6]``.
RESCALES = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)

#: BT.601 luma weights of R, G, B (the gray level visionfit and OpenCV compute).
LUMA = np.array([0.299, 0.587, 0.114])


def _conditions(rng, clean, blurs=(0.0, 0.6, 1.0, 1.5), noises=(0.0, 2.0, 4.0, 8.0)):
    blur = 0.0 if clean else float(rng.choice(blurs))
    noise = 0.0 if clean else float(rng.choice(noises))
    return blur, noise


def _background(rng, shape, clean, amplitude=(3, 12)):
    base = float(rng.uniform(90, 170))
    img = np.full(shape, base, np.float32)
    if not clean:
        img += smooth_texture(rng, shape, rng.uniform(*amplitude))
        clutter(rng, img)
    return img, base


def _strokes(rng, shape, clean, seed):
    """Ellipses drawn as lines 1.5-3 px wide; some as concentric targets (centre lines >= 7 px apart)."""
    blur, noise = _conditions(rng, clean, (0.0, 0.5, 0.8), (0.0, 2.0, 4.0))
    img, base = _background(rng, shape, clean)
    truth, attributes = [], []
    for e in place(rng, shape, int(rng.integers(3, 7)), (15, 70), gap=8):
        group = [e]
        if rng.random() < 0.35:
            for s in np.sort(rng.uniform(0.35, 0.85, int(rng.integers(1, 4))))[::-1]:
                # 7 px apart at least, and unlike enough (IoU < 0.6) that an edge of one line
                # cannot pass for the next line's centre line at the benchmark's IoU of 0.8
                if e.b * s >= 8 and group[-1].b - e.b * s >= 7 and s * s < 0.6 * (group[-1].b / e.b) ** 2:
                    group.append(Ellipse(e.center, (e.a * s, e.b * s), e.angle))
        value = contrasting(rng, base, 60, 120)
        for g in group:
            width = float(rng.choice(STROKE_WIDTHS))
            paint_stroke(img, g, width, value)
            truth.append(g)
            attributes.append({"width": width})
    return finish(rng, img, blur, noise, clean), truth, attributes, {"blur": blur, "noise": noise}


def _rings(rng, shape, clean, seed):
    """A calibration target: concentric black and white discs on a white sheet, under perspective."""
    blur, noise = _conditions(rng, clean)
    img, _ = _background(rng, shape, clean)
    n = int(rng.integers(3, 7))
    radii = np.linspace(1.0, 1.0 / n, n) * rng.uniform(0.8, 1.0)
    for _ in range(50):
        H = homography(rng, shape, 3.0, max_tilt=0.8)
        try:
            truth = [grid_ellipses(H, [(0.0, 0.0)], r)[0] for r in radii]
        except ConicError:
            continue
        if inside_image(truth, shape) and all(_gap(o, i) >= 5 for o, i in pairwise(truth)):
            break
    else:
        return finish(rng, img, blur, noise, clean), [], [], {"blur": blur, "noise": noise}
    fill_quad(img, H, [(-1.4, -1.4), (1.4, -1.4), (1.4, 1.4), (-1.4, 1.4)], float(rng.uniform(200, 245)))
    dark = float(rng.uniform(0, 60))
    light = dark + float(rng.uniform(120, 190))
    for k, e in enumerate(truth):
        paint(img, e, dark if k % 2 == 0 else light)
    return finish(rng, img, blur, noise, clean), truth, [], {"blur": blur, "noise": noise}


def _gap(outer: Ellipse, inner: Ellipse) -> float:
    """The smallest distance between two nested ellipses (sampled along the inner one)."""
    return float(outer.distance(inner.sample(256)).min())


@cache
def texture_photo(name: str) -> np.ndarray:
    """One of scikit-image's bundled texture photographs (brick, grass, gravel), float32."""
    from skimage import data

    return getattr(data, name)().astype(np.float32)


def _texture(rng, shape, clean, seed):
    """Filled discs on a crop of a real texture photograph (tiled, flipped or turned)."""
    blur, noise = _conditions(rng, clean, (0.0, 0.6, 1.0), (0.0, 2.0, 4.0))
    name = str(rng.choice(["brick", "grass", "gravel"]))
    photo = texture_photo(name)
    photo = np.rot90(photo, int(rng.integers(0, 4)))
    reps = (math.ceil(shape[0] / photo.shape[0]) + 1, math.ceil(shape[1] / photo.shape[1]) + 1)
    tiled = np.tile(photo, reps)
    y0, x0 = int(rng.integers(0, photo.shape[0])), int(rng.integers(0, photo.shape[1]))
    img = np.ascontiguousarray(tiled[y0:y0 + shape[0], x0:x0 + shape[1]])
    mean = float(img.mean())
    img = mean + (img - mean) * float(rng.uniform(0.6, 1.0))
    truth = place(rng, shape, int(rng.integers(3, 8)), (12, 60), gap=6)
    for e in truth:
        paint(img, e, contrasting(rng, _ring_median(img, e), 55, 110))
    return finish(rng, img, blur, noise, clean), truth, [], {"blur": blur, "noise": noise, "texture": name}


def _ring_median(img, e: Ellipse) -> float:
    """Median gray level in a band just outside the ellipse (what the disc must stand out from)."""
    pts = np.vstack([Ellipse(e.center, (e.a + d, e.b + d), e.angle).sample(64) for d in (2.0, 5.0)])
    x = np.clip(np.rint(pts[:, 0]).astype(int), 0, img.shape[1] - 1)
    y = np.clip(np.rint(pts[:, 1]).astype(int), 0, img.shape[0] - 1)
    return float(np.median(img[y, x]))


def _large(rng, shape, clean, seed):
    """A large image: one circle of radius up to about half the short side, and large ellipses."""
    blur, noise = _conditions(rng, clean, (0.0, 1.0, 2.0, 4.0), (0.0, 2.0, 4.0))
    img, base = _background(rng, shape, clean)
    short = min(shape)
    r = float(rng.uniform(0.25, 0.48)) * short
    h, w = shape
    circle = Ellipse((rng.uniform(r + 4, w - r - 4), rng.uniform(r + 4, h - r - 4)), (r, r), 0.0)
    others = place(rng, shape, int(rng.integers(1, 4)), (0.05 * short, 0.3 * short), gap=0.01 * short,
                   existing=[circle], scale=1.0)
    truth = [circle] + others
    for e in truth:
        paint(img, e, contrasting(rng, base, 50, 100))
    return finish(rng, img, blur, noise, clean), truth, [], {"blur": blur, "noise": noise}


def rescaled(ellipse: Ellipse, sx: float, sy: float) -> Ellipse:
    """The image of an ellipse under cv2.resize's pixel mapping x' = (x + 0.5) sx - 0.5 (and y)."""
    if sx == sy:
        return Ellipse(((ellipse.center[0] + 0.5) * sx - 0.5, (ellipse.center[1] + 0.5) * sy - 0.5),
                       (ellipse.a * sx, ellipse.b * sx), ellipse.angle)
    H = np.array([[sx, 0.0, 0.5 * sx - 0.5], [0.0, sy, 0.5 * sy - 0.5], [0.0, 0.0, 1.0]])
    return ellipse.to_conic().transformed(H).to_ellipse()


def _rescale(rng, shape, clean, seed):
    """Base scene ``seed // 6`` (filled discs, a of 20-60 px) bilinearly rescaled by
    ``RESCALES[seed % 6]``; ``shape`` is the base scene's."""
    base_rng = np.random.default_rng([99, seed // len(RESCALES)])
    blur, noise = _conditions(base_rng, clean, (0.0, 0.6, 1.0), (0.0, 2.0, 4.0))
    img, base = _background(base_rng, shape, clean)
    truth = place(base_rng, shape, int(base_rng.integers(4, 8)), (20, 60), gap=6)
    for e in truth:
        paint(img, e, contrasting(base_rng, base))
    image = finish(base_rng, img, blur, noise, clean)
    factor = RESCALES[seed % len(RESCALES)]
    size = (round(shape[1] * factor), round(shape[0] * factor))
    out = cv2.resize(image, size, interpolation=cv2.INTER_LINEAR)
    sx, sy = size[0] / shape[1], size[1] / shape[0]
    truth = [rescaled(e, sx, sy) for e in truth]
    return out, truth, [], {"blur": blur, "noise": noise, "scale": factor}


def _luma_plane():
    """An orthonormal basis of the RGB directions that leave the BT.601 gray level unchanged."""
    e1 = np.array([1.0, -1.0, 0.0]) - LUMA * (LUMA @ [1.0, -1.0, 0.0]) / (LUMA @ LUMA)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(LUMA / np.linalg.norm(LUMA), e1)


def _equal_luma_partner(rng, colour, min_distance=60.0, max_distance=130.0):
    """A colour of the same gray level as ``colour``, 60-130 RGB units away from it (inside 5..250)."""
    e1, e2 = _luma_plane()
    for _ in range(500):
        phi = rng.uniform(0, 2 * math.pi)
        c = colour + rng.uniform(min_distance, max_distance) * (math.cos(phi) * e1 + math.sin(phi) * e2)
        if np.all((c >= 5) & (c <= 250)):
            return c
    raise RuntimeError(f"no colour of the gray level of {colour}")  # pragma: no cover


def equal_luma_colours(rng):
    """Two RGB colours of the same BT.601 gray level, 60-130 RGB units apart.

    Examples
    --------
    >>> c0, c1 = equal_luma_colours(np.random.default_rng(0))
    >>> abs(float(LUMA @ c0 - LUMA @ c1)) < 1e-9, float(np.linalg.norm(c0 - c1)) >= 60
    (True, True)
    """
    c0 = rng.uniform(70, 190, 3)
    return c0, _equal_luma_partner(rng, c0)


def _colour(rng, shape, clean, seed):
    """Discs that differ from the background in hue, not in gray level (RGB images)."""
    blur, noise = _conditions(rng, clean, (0.0, 0.6, 1.0), (0.0, 2.0, 4.0))
    back, _ = equal_luma_colours(rng)
    img = np.empty(shape + (3,), np.float32)
    img[...] = back
    truth = place(rng, shape, int(rng.integers(3, 7)), (10, 60), gap=6)
    for e in truth:
        paint(img, e, _equal_luma_partner(rng, back))
    if not clean:   # shading over discs and background alike: the gray levels stay equal at every edge
        img += smooth_texture(rng, shape, rng.uniform(2, 6))[..., None]
    return finish(rng, img, blur, noise, clean), truth, [], {"blur": blur, "noise": noise}


def _thin(rng, shape, clean, seed):
    """Filled ellipses with semi-minor axes of 3-5 px and semi-major axes up to 200 px."""
    blur, noise = _conditions(rng, clean, (0.0, 0.6, 1.0), (0.0, 2.0, 4.0))
    img, base = _background(rng, shape, clean)
    truth = _place_thin(rng, shape, int(rng.integers(3, 7)))
    for e in truth:
        paint(img, e, contrasting(rng, base, 60, 110))
    return finish(rng, img, blur, noise, clean), truth, [], {"blur": blur, "noise": noise}


def _place_thin(rng, shape, n, gap=6, tries=300):
    """Up to n thin ellipses (b 3-5 px, a 30-200 px) whose grown outlines do not touch."""
    h, w = shape
    taken = np.zeros(shape, np.uint8)
    out = []
    for _ in range(tries):
        if len(out) == n:
            break
        a, b = rng.uniform(30, min(200.0, 0.45 * min(h, w))), rng.uniform(3, 5)
        angle = rng.uniform(0, math.pi)
        half_w = abs(a * math.cos(angle)) + b
        half_h = abs(a * math.sin(angle)) + b
        if 2 * half_w + 8 >= w or 2 * half_h + 8 >= h:
            continue
        e = Ellipse((rng.uniform(half_w + 4, w - half_w - 4), rng.uniform(half_h + 4, h - half_h - 4)), (a, b), angle)
        mask = np.zeros(shape, np.uint8)
        (cx, cy), (dw, dh), deg = e.to_opencv()
        cv2.ellipse(mask, ((cx, cy), (dw + 2 * gap, dh + 2 * gap), deg), 1, -1)
        if not (mask & taken).any():
            taken |= mask
            out.append(e)
    return out


#: Words for the text of the negatives: no round letters (o, O, 0, Q), which are ellipses.
WORDS = ("the", "paper", "detects", "ellipse", "image", "fitted", "line", "with", "scale", "width",
         "edges", "map", "by", "visual", "sharp", "strength", "each", "fine", "print", "text", "a",
         "level", "gray", "thin", "market", "street", "bank", "shelf", "grid", "rank", "best", "page")


def _negatives(rng, shape, clean, seed):
    """No ellipse: a building facade (straight edges, windows) under perspective, or a text page."""
    blur, noise = _conditions(rng, clean, (0.0, 0.6, 1.0), (0.0, 2.0, 4.0))
    kind = "text" if rng.random() < 0.5 else "building"
    if kind == "text":
        img = np.full(shape, float(rng.uniform(200, 250)), np.float32)
        _text(rng, img)
    else:
        img, _ = _background(rng, shape, clean)
        _facade(rng, img)
    return finish(rng, img, blur, noise, clean), [], [], {"blur": blur, "noise": noise, "kind": kind}


def _text(rng, img):
    h, w = img.shape
    font = int(rng.choice([cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_DUPLEX, cv2.FONT_HERSHEY_COMPLEX,
                           cv2.FONT_HERSHEY_TRIPLEX]))
    size = float(rng.uniform(0.5, 1.1)) * min(h, w) / 360
    thick = max(1, round(size * 1.6))
    step = int(32 * size) + 4
    ink = float(rng.uniform(0, 60))
    page = np.clip(np.rint(img), 0, 255).astype(np.uint8)   # cv2.putText draws on 8-bit images only
    for y in range(step, h - 6, step):
        words = " ".join(rng.choice(WORDS, 12))
        cv2.putText(page, words, (int(rng.integers(4, 20)), y), font, size, ink, thick, cv2.LINE_AA)
    img[...] = page


def _facade(rng, img):
    """A wall with rows of windows and a roof line, seen under a mild perspective."""
    H = homography(rng, img.shape, 2.2, max_tilt=0.6)
    wall = contrasting(rng, float(np.median(img)), 40, 90)
    fill_quad(img, H, [(-1.0, -0.9), (1.0, -0.9), (1.0, 0.9), (-1.0, 0.9)], wall)
    glass = contrasting(rng, wall, 50, 100)
    cols, rows = int(rng.integers(3, 7)), int(rng.integers(2, 5))
    wx, wy = 1.6 / cols, 1.5 / rows
    for i in range(cols):
        for j in range(rows):
            x0, y0 = -0.8 + i * wx + 0.15 * wx, -0.75 + j * wy + 0.15 * wy
            fill_quad(img, H, [(x0, y0), (x0 + 0.7 * wx, y0), (x0 + 0.7 * wx, y0 + 0.6 * wy), (x0, y0 + 0.6 * wy)],
                      glass)


MAKERS = {"strokes": _strokes, "rings": _rings, "texture": _texture, "large": _large, "rescale": _rescale,
          "colour": _colour, "thin": _thin, "negatives": _negatives}
