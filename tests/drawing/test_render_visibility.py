"""What a user sees: every detection on coins stands out, labels sit on no curve, marks hide no ellipse."""

import numpy as np
import pytest
import skimage.data

import visionfit as vf
from visionfit.drawing.render import render


@pytest.fixture(scope="module")
def coins():
    image = skimage.data.coins()
    return image, vf.detect(image)


def _curve_pixels(ellipse, n=400):
    return np.round(ellipse.sample(n)).astype(int)


def test_every_detection_stands_out_from_the_photograph(coins):
    image, detections = coins
    out = render(image, detections, labels=False).astype(int)
    for i, d in enumerate(detections):
        p = _curve_pixels(d.ellipse)
        drawn, under = out[p[:, 1], p[:, 0]], image[p[:, 1], p[:, 0]].astype(int)[:, None]
        # the largest channel difference from the gray photograph, along the curve (anti-aliased
        # thin lines included): the old grey gave 16 on detection 13, the saturated colours 96-150
        assert np.median(np.abs(drawn - under).max(axis=1)) > 60, f"detection {i} is hard to see"


def test_the_palette_has_no_white_grey_or_brown():
    from visionfit.drawing.palette import PALETTE

    for rgb in PALETTE:
        saturation = (max(rgb) - min(rgb)) / max(rgb)
        assert saturation > 0.5 and max(rgb) >= 200, rgb


def test_labels_sit_on_no_curve_or_centre_mark(coins):
    image, detections = coins
    bare = render(image, detections, labels=False, centers=True)
    labelled = render(image, detections, labels=True, centers=True)
    curves = np.any(bare != np.stack([image] * 3, axis=-1), axis=-1)
    text = np.any(labelled != bare, axis=-1)
    assert text.sum() > 24 * 20                          # every label was written
    assert (text & curves).sum() < 0.01 * text.sum()     # and almost none of it on a curve or a mark


def test_a_centre_mark_leaves_a_small_ellipse_visible():
    small = vf.Ellipse((100, 100), (6, 4), 0.0)
    out = render(np.zeros((1600, 1600), np.uint8), small, labels=False, centers=True)   # thick default lines
    cross = out[100, 100 - 12:100 + 13].any(axis=-1)
    # the cross stays inside the ellipse: along the major axis, the pixels between its arm
    # (left of the centre) and the curve are not drawn
    assert not cross[12 - 5] or not cross[12 - 3]
    inside = out[96:105, 96:105].any(axis=-1).mean()
    assert inside < 0.9                                   # the inside is not filled in by the mark
