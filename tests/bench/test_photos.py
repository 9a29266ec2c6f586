"""samples/photos/: every annotated photograph loads, and its ellipses lie on the picture's edges."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy import ndimage

from visionfit import Ellipse

PHOTOS = Path(__file__).resolve().parents[2] / "samples" / "photos"
NAMES = sorted(p.stem for p in PHOTOS.glob("*.json"))


def load(meta):
    if "loader" in meta:
        from skimage import data

        image = getattr(data, meta["loader"].split(":", 1)[1])()
        return image[0] if isinstance(image, tuple) else image
    image = cv2.imread(str(PHOTOS / meta["image"]), cv2.IMREAD_COLOR)
    assert image is not None, meta["image"]
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def test_the_set_has_photographs_with_and_without_ellipses():
    counts = {n: len(json.loads((PHOTOS / f"{n}.json").read_text())["ellipses"]) for n in NAMES}
    assert len(counts) >= 6 and sum(counts.values()) >= 40
    assert any(c == 0 for c in counts.values()) and sum(c > 0 for c in counts.values()) >= 4


@pytest.mark.parametrize("name", NAMES)
def test_annotations_sit_on_the_outline_of_the_picture(name):
    meta = json.loads((PHOTOS / f"{name}.json").read_text())
    image = load(meta)
    assert list(image.shape[:2]) == meta["image_shape"]
    assert meta["licence"] and meta["source"]
    gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
    smooth = ndimage.gaussian_filter(gray.astype(float), 1.5)
    magnitude = np.hypot(ndimage.sobel(smooth, 1), ndimage.sobel(smooth, 0))
    h, w = gray.shape
    for entry in meta["ellipses"]:
        e = Ellipse.from_dict(entry)
        assert 0 <= e.center[0] < w and 0 <= e.center[1] < h and e.b >= 3
        assert entry["rms_residual_px"] < 1.0 and entry["edge_points"] >= 20
        t = np.linspace(0, 2 * math.pi, 360, endpoint=False)
        on = e.point_at(t)
        grow = 2.5 / e.b     # 2.5 px or so inside and outside
        off = [Ellipse(e.center, (e.a * (1 + s * grow), e.b * (1 + s * grow)), e.angle).point_at(t) for s in (-1, 1)]

        def strength(p):
            return ndimage.map_coordinates(magnitude, [p[:, 1], p[:, 0]], order=1)

        # an outline: the gradient is stronger on the ellipse than 2.5 px to either side, on most of it
        # (occluded or faint stretches are why this is a median and not every point); less so than
        # outside against the inside, where an object's own pattern can come close to its outline
        # (the football's panels)
        inside, outside = (np.median(strength(p)) for p in off)
        assert np.median(strength(on)) > max(1.1 * inside, 1.4 * outside), entry["name"]
