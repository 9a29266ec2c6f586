"""Render the shipped glass-rim sample: a drinking glass seen at an angle.

The rim of the glass is a clearly eccentric ellipse (a circle seen obliquely); its outer
and inner edges, and the front of the base, are exact ellipses whose parameters are saved
beside the image as ground truth. The scene is rendered at 4x resolution from the exact
implicit shapes and averaged down, so the edges are anti-aliased at their true sub-pixel
positions; then blurred slightly and given sensor noise. Usage::

    python scripts/make_glass_sample.py [--out samples/images] [--seed 7]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import cv2
import numpy as np

import visionfit as vf

WIDTH, HEIGHT, SUPER = 640, 480, 4

RIM_OUTER = vf.Ellipse((322.4, 148.7), (162.3, 58.6), 0.035)
RIM_INNER = vf.Ellipse((322.4, 149.5), (155.1, 53.2), 0.035)
BASE = vf.Ellipse((318.6, 392.2), (104.5, 33.8), 0.035)


def _grid():
    ys, xs = np.mgrid[0:HEIGHT * SUPER, 0:WIDTH * SUPER].astype(np.float64)
    return (xs + 0.5) / SUPER - 0.5, (ys + 0.5) / SUPER - 0.5


def _inside(e: vf.Ellipse, x, y):
    c, s = math.cos(e.angle), math.sin(e.angle)
    u = (x - e.center[0]) * c + (y - e.center[1]) * s
    v = -(x - e.center[0]) * s + (y - e.center[1]) * c
    return (u / e.a) ** 2 + (v / e.b) ** 2 <= 1.0


def _side_walls(x, y):
    """Between the lines joining the rim's and the base's left and right extremes."""
    def extreme(e, sign):
        t = math.atan2(-e.b * math.sin(e.angle), e.a * math.cos(e.angle)) + (0 if sign > 0 else math.pi)
        return e.point_at(t)
    (lx0, ly0), (rx0, ry0) = extreme(RIM_OUTER, -1), extreme(RIM_OUTER, 1)
    (lx1, ly1), (rx1, ry1) = extreme(BASE, -1), extreme(BASE, 1)
    left = (x - lx0) * (ly1 - ly0) - (y - ly0) * (lx1 - lx0) >= 0
    right = (x - rx0) * (ry1 - ry0) - (y - ry0) * (rx1 - rx0) <= 0
    return left & right & (y >= min(ly0, ry0)) & (y <= max(ly1, ry1))


def render(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x, y = _grid()
    wall = 150 + 40 * (y / HEIGHT)
    texture = cv2.GaussianBlur(rng.normal(0, 1, (HEIGHT // 4, WIDTH // 4)), (0, 0), 2.0)
    texture = cv2.resize(texture, (WIDTH * SUPER, HEIGHT * SUPER), interpolation=cv2.INTER_CUBIC)
    table = np.where(y > 300, 115 + 25 * texture, wall + 10 * texture)
    img = np.stack([table * 0.95, table * 0.9, table * 0.8], axis=-1)

    body = _side_walls(x, y) | _inside(BASE, x, y) | _inside(RIM_OUTER, x, y)
    shade = 0.55 + 0.35 * np.cos(np.clip((x - RIM_OUTER.center[0]) / RIM_OUTER.a, -1, 1) * math.pi / 2)
    glass = np.stack([img[..., 0] * 0.8 + 60 * shade, img[..., 1] * 0.82 + 62 * shade, img[..., 2] * 0.85 + 70 * shade], -1)
    img = np.where(body[..., None], glass, img)

    opening = _inside(RIM_INNER, x, y)
    inner_wall = 70 + 50 * ((y - RIM_INNER.center[1]) / RIM_INNER.b + 1) / 2
    img = np.where(opening[..., None], np.stack([inner_wall * 1.0, inner_wall * 1.05, inner_wall * 1.15], -1), img)
    rim = _inside(RIM_OUTER, x, y) & ~opening
    img = np.where(rim[..., None], np.array([235.0, 240.0, 245.0]), img)

    small = cv2.resize(img.astype(np.float32), (WIDTH, HEIGHT), interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small, (0, 0), 0.7)
    small += rng.normal(0, 3.0, small.shape).astype(np.float32)
    return np.clip(np.round(small), 0, 255).astype(np.uint8)


def ground_truth() -> dict:
    return {
        "image": "glass_rim.png",
        "size": [WIDTH, HEIGHT],
        "convention": "x = column, y = row, pixel centres at integers; angle radians from +x towards +y",
        "ellipses": {
            "rim_outer": RIM_OUTER.to_dict(),
            "rim_inner": RIM_INNER.to_dict(),
            "base": BASE.to_dict(),
        },
        "notes": "rim_outer and rim_inner are the two edges of the glass's rim; only the front half of "
                 "the base is visible. Rendered by scripts/make_glass_sample.py.",
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent.parent / "samples" / "images"))
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out / "glass_rim.png"), render(args.seed))
    truth = ground_truth()
    truth["seed"] = args.seed
    (out / "glass_rim.json").write_text(json.dumps(truth, indent=2) + "\n")
    print(f"wrote {out / 'glass_rim.png'} and {out / 'glass_rim.json'}")


if __name__ == "__main__":
    main()
