"""Canny's thresholds lowered next to quiet regions: discs on texture whose edge is weaker
than the texture's threshold all round."""

import numpy as np
from skimage import data

from visionfit import Ellipse, detect
from visionfit.bench.render import paint
from visionfit.detection.edges import (
    _thresholds_and_median,
    detect_edges,
    gradient,
    magnitude,
)
from visionfit.detection.local_thresholds import LOWEST, canny_gain
from visionfit.detection.plausibility import FAINT_FRACTION

DISC = Ellipse((256.0, 256.0), (90.0, 60.0), 0.4)
OTHERS = ((Ellipse((130.0, 380.0), (40.0, 40.0), 0.0), 220.0), (Ellipse((380.0, 120.0), (30.0, 18.0), 1.0), 30.0))


def _gravel_with_disc(name="gravel"):
    """Three flat discs on a texture photograph; the others raise the global thresholds."""
    img = getattr(data, name)().astype(np.float32)
    for e, value in ((DISC, 40.0), *OTHERS):
        paint(img, e, value)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def _gain_of(img):
    gx, gy = gradient(img.astype(np.float32), 1.0)
    sample = magnitude(gx[::2, ::2], gy[::2, ::2])
    _, high, median = _thresholds_and_median(sample, 0.4)
    return canny_gain(sample, 2, img.shape, median, high, 2.0), high, gx, gy


def test_the_lowest_local_threshold_is_the_detectors_faint_range():
    assert LOWEST == FAINT_FRACTION


def test_a_disc_on_gravel_whose_edge_is_under_the_texture_threshold_is_found():
    img = _gravel_with_disc()
    gain, high, gx, gy = _gain_of(img)
    on = np.rint(DISC.sample(360)).astype(int)
    edge = magnitude(gx, gy)[on[:, 1], on[:, 0]]
    assert np.median(edge) < high          # the texture's threshold is above the disc's edge
    assert np.median(gain[on[:, 1], on[:, 0]]) > 1.5
    found = [d for d in detect(img) if d.ellipse.iou(DISC) > 0.95]
    assert len(found) == 1 and found[0].contrast < 1.0   # faint, kept by its local contrast


def test_discs_on_grass_are_all_found():
    found = detect(_gravel_with_disc("grass"))
    assert all(any(d.ellipse.iou(e) > 0.95 for d in found) for e in (DISC, *(e for e, _ in OTHERS)))
    assert len(found) == 3


def test_noise_alone_keeps_the_global_thresholds_and_texture_alone_gives_no_ellipse():
    assert all(detect(getattr(data, name)()) == [] for name in ("brick", "grass", "gravel"))
    rng = np.random.default_rng(1)
    noisy = np.clip(128 + rng.normal(0, 8, (240, 320)), 0, 255).astype(np.uint8)
    assert _gain_of(noisy)[0] is None


def test_the_gain_is_between_one_and_one_over_lowest_and_edge_positions_are_unchanged():
    img = _gravel_with_disc()
    gain = _gain_of(img)[0]
    assert gain.shape == img.shape and gain.min() >= 1.0 and gain.max() <= 1.0 / LOWEST + 1e-6
    gained = detect_edges(img.astype(np.float32))
    fixed = detect_edges(img.astype(np.float32), thresholds=gained.thresholds)
    assert len(gained) > len(fixed)
    # every edge pixel the global thresholds find is found, refined to the same point
    common = gained.index[fixed.pixels[:, 1], fixed.pixels[:, 0]]
    assert np.all(common >= 0)
    assert np.array_equal(gained.points[common], fixed.points)


def test_the_gain_is_resized_into_the_image_sized_map_as_into_its_own_then_padded():
    # resized in place and padded by repeating the last row and column: what resizing alone and
    # replicating the border give, for image sizes at, above and below the blocks' size
    import cv2

    from visionfit.detection.local_thresholds import _upsampled

    rng = np.random.default_rng(2)
    for hb, wb, size, shape in ((3, 4, 8, (24, 32)), (3, 4, 8, (30, 37)), (5, 2, 7, (33, 13)), (1, 1, 5, (9, 4))):
        gain = rng.uniform(1, 4, (hb, wb)).astype(np.float32)
        full = cv2.resize(gain, (wb * size, hb * size), interpolation=cv2.INTER_LINEAR)
        full = cv2.copyMakeBorder(full, 0, max(0, shape[0] - hb * size), 0, max(0, shape[1] - wb * size),
                                  cv2.BORDER_REPLICATE)[:shape[0], :shape[1]]
        got = _upsampled(gain, size, shape)
        assert got.shape == shape and got.flags.c_contiguous and np.array_equal(got, full)
