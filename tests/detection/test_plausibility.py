"""Local contrast: faint ellipses kept where they stand out of their own surroundings."""

import cv2
import numpy as np

from visionfit import Ellipse, detect
from visionfit.detection.edges import gradient, magnitude
from visionfit.detection.plausibility import LOCAL_CONTRAST, local_contrast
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

