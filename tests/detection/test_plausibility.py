"""Local contrast: faint ellipses kept where they stand out of their own surroundings."""

import cv2
import numpy as np

from visionfit import Ellipse, detect
from visionfit.detection.edges import gradient, magnitude
from visionfit.detection.plausibility import (
    INSIDE_CONTRAST,
    LOCAL_CONTRAST,
    inside_contrast,
    local_contrast,
)
from visionfit.io.images import to_gray

DISC = Ellipse((300.3, 120.6), (30.0, 22.0), 0.4)


def _textured_with_faint_disc(seed=0, step=14.0):
    """Strong texture on the left half (it sets the global Canny thresholds), and on the
    smooth right half a disc about ``step`` gray levels darker than its surroundings (less on
    its left, more on its right, as under uneven light)."""
    rng = np.random.default_rng(seed)
    img = np.full((240, 400), 150.0, np.float32)
    noise = cv2.GaussianBlur(rng.normal(0, 60, (240, 200)).astype(np.float32), (0, 0), 1.2)
    img[:, :200] += noise
    yy, xx = np.mgrid[0:240, 0:400]
    dx, dy = xx - DISC.center[0], yy - DISC.center[1]
    c, s = np.cos(DISC.angle), np.sin(DISC.angle)
    inside = ((c * dx + s * dy) / DISC.a) ** 2 + ((-s * dx + c * dy) / DISC.b) ** 2 <= 1
    img[inside] -= (step * (0.3 + 1.4 * (xx - DISC.center[0] + DISC.a) / (2 * DISC.a)))[inside]
    return cv2.GaussianBlur(np.clip(img, 0, 255), (0, 0), 0.7)


def test_faint_disc_beside_strong_texture_is_found_and_measured_as_faint():
    img = _textured_with_faint_disc()
    found = detect(img)
    assert len(found) == 1 and found[0].ellipse.iou(DISC) > 0.97   # the ramp shifts the edge a little
    assert found[0].contrast < 1.0       # under min_contrast: kept by its local contrast


def test_an_ellipse_under_half_of_min_contrast_is_not_found():
    img = _textured_with_faint_disc()
    assert detect(img, min_contrast=1.0)
    assert not detect(img, min_contrast=2.0)      # 0.86 < half of 2


def test_local_contrast_separates_an_edge_from_texture():
    img = to_gray(_textured_with_faint_disc())
    mag = magnitude(*gradient(img, 1.0))
    assert local_contrast(DISC, mag) > 2 * LOCAL_CONTRAST
    on_texture = [Ellipse((100.0 + 7 * k, 120.0), (20.0 + k, 15.0), 0.3 * k) for k in range(5)]
    assert max(local_contrast(e, mag) for e in on_texture) < LOCAL_CONTRAST



def _disc_on_texture(seed=0):
    """A flat bright disc on strong fine texture: texture outside its edge only."""
    rng = np.random.default_rng(seed)
    img = 120 + cv2.GaussianBlur(rng.normal(0, 50, (240, 400)).astype(np.float32), (0, 0), 1.0)
    yy, xx = np.mgrid[0:240, 0:400]
    dx, dy = xx - DISC.center[0], yy - DISC.center[1]
    c, s = np.cos(DISC.angle), np.sin(DISC.angle)
    img[((c * dx + s * dy) / DISC.a) ** 2 + ((-s * dx + c * dy) / DISC.b) ** 2 <= 1] = 200.0
    return img


def test_a_quiet_inside_keeps_a_disc_whose_outside_is_textured():
    mag = magnitude(*gradient(to_gray(_disc_on_texture()), 1.0))
    # pooled over both sides the texture outside pulls the band's median up ...
    assert inside_contrast(DISC, mag) > 2 * local_contrast(DISC, mag)
    assert inside_contrast(DISC, mag) >= INSIDE_CONTRAST
    # ... while ellipses drawn on the texture alone have texture inside too
    on_texture = [Ellipse((100.0 + 7 * k, 120.0), (20.0 + k, 15.0), 0.3 * k) for k in range(5)]
    assert max(inside_contrast(e, mag) for e in on_texture) < INSIDE_CONTRAST / 2


def test_discs_on_gravel_with_a_low_local_contrast_are_found():
    from visionfit.bench.scenes import make_scene
    scene = make_scene("texture", 14)    # gravel; two discs measure local contrasts 4.0 and 4.7
    found = detect(scene.image)
    matched = [t for t in scene.ellipses if any(d.ellipse.iou(t) >= 0.8 for d in found)]
    assert len(matched) >= 5 and len(found) <= len(matched)
