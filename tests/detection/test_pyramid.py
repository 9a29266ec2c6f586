"""Scale-free detection: the pyramid, edge widths, and the same picture found at any scale."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from visionfit import Ellipse, detect
from visionfit.bench.scenes import paint
from visionfit.detection.edges import detect_edges
from visionfit.detection.pyramid import (
    BLUR_RATIO,
    MIN_LEVEL_SIDE,
    blob_of_blur,
    halvings,
    merged,
    overlap,
    scaled_ellipse,
    scaled_points,
)
from visionfit.io.samples import samples_dir

from .test_detect import matches


def coins_truth(scale: float) -> list[Ellipse]:
    """The annotated coins in the pixels of ``data.coins()`` resized by ``scale`` (centre scaling)."""
    with open(samples_dir() / "coins_ground_truth.json") as f:
        rows = json.load(f)["ellipses"]
    return [scaled_ellipse(Ellipse(r["center"], r["semi_axes"], r["angle"]), scale) for r in rows]


BLURRED_DISC = Ellipse((200.3, 199.6), (120, 90), 0.4)


def blurred_disc(blur: float, shape=(400, 400), ellipse=BLURRED_DISC):
    img = np.full(shape, 60, np.float32)
    paint(img, ellipse, 200)
    img = cv2.GaussianBlur(img, (0, 0), blur)
    return img + np.random.default_rng(0).normal(0, 2, shape).astype(np.float32), ellipse


def test_halvings_are_2x2_means_down_to_the_smallest_side():
    img = np.random.default_rng(0).uniform(0, 255, (600, 513)).astype(np.float32)
    levels = halvings(img)
    assert [g.shape for g in levels] == [(600, 513), (300, 256), (150, 128)]
    assert min(levels[-1].shape) >= MIN_LEVEL_SIDE > min(levels[-1].shape) // 2
    assert np.allclose(levels[1], img[:600, :512].reshape(300, 2, 256, 2).mean(axis=(1, 3)))


def test_scaling_keeps_pixel_centres_consistent_with_2x2_means():
    # a disc halved by 2x2 means is the same disc in the half-size pixels (x = (x' + 0.5) / 2 - 0.5)
    e = Ellipse((61.3, 40.8), (30, 20), 0.3)
    img = np.zeros((100, 130), np.float32)
    paint(img, e, 255)
    half = cv2.resize(img, (65, 50), interpolation=cv2.INTER_AREA)     # what halvings() does
    (found,) = [d.ellipse for d in detect(half)]
    back = scaled_ellipse(found, 2)
    assert math.dist(back.center, e.center) < 0.05
    assert np.allclose(scaled_points(np.array([[1.0, 2.0]]), 2), [[2.5, 4.5]])


def test_overlap_from_rays_matches_the_exact_iou():
    rng = np.random.default_rng(1)
    e = Ellipse((50, 40), (20, 9), 0.7)
    for _ in range(20):
        f = Ellipse((50 + rng.uniform(-3, 3), 40 + rng.uniform(-3, 3)), (20 * rng.uniform(0.85, 1.15), 9 * rng.uniform(0.85, 1.15)),
                    0.7 + rng.uniform(-0.3, 0.3))
        assert abs(overlap(e, f) - e.iou(f)) < 2e-3


def test_merged_keeps_the_finest_level_of_one_ellipse_and_both_polarities():
    class D:
        def __init__(self, e, score, polarity=1):
            self.ellipse, self.score, self.polarity = e, score, polarity

    e = Ellipse((50, 50), (20, 15), 0.2)
    near = Ellipse((50.1, 50), (20.1, 15), 0.2)
    entries = [(2, D(near, 0.99), 0.0), (0, D(e, 0.7), 0.0), (0, D(e, 0.9, -1), 0.0)]
    kept = merged(entries, 0.9)
    assert [(rank, d.polarity) for rank, d, _ in kept] == [(0, -1), (0, 1)]


def test_edge_width_is_the_blur_of_the_step():
    # a step blurred by s has edges of width sqrt(s^2 + sigma^2 + the gradient's own 0.47 px^2)
    for s in (0.0, 1.5, 3.0):
        img = np.zeros((60, 80), np.float32)
        img[:, 40:] = 255
        if s:
            img = cv2.GaussianBlur(img, (0, 0), s)
        widths = detect_edges(img).blur
        assert np.median(widths) == pytest.approx(math.sqrt(s * s + 1.0 + 0.47), rel=0.1)


def test_a_blob_of_blur_is_no_ellipse():
    assert blob_of_blur(Ellipse((0, 0), (10, 4), 0), 2.0)
    assert not blob_of_blur(Ellipse((0, 0), (10, BLUR_RATIO * 2.0), 0), 2.0)


@pytest.mark.parametrize("blur", [2.0, 4.0, 8.0])
def test_blurred_edges_are_found_at_the_default_sigma(blur):
    img, truth = blurred_disc(blur)
    found = [d.ellipse for d in detect(img)]
    assert len(matches(found, [truth], 0.95)) == 1
    assert len(found) == 1


def test_the_same_ellipses_in_an_upscaled_scene_are_found():
    # edges 8x wider and ellipses 8x larger than the detector's pixel scale: found on a coarse
    # level and refined down as far as the edges allow
    img = np.full((90, 120), 50, np.float32)
    truth = [Ellipse((35.2, 40.6), (20, 12), 0.3), Ellipse((85.5, 45.1), (18, 16), 1.2)]
    for e in truth:
        paint(img, e, 190)
    big = cv2.resize(img, None, fx=8, fy=8, interpolation=cv2.INTER_LINEAR)
    found = [d.ellipse for d in detect(big)]
    assert len(matches(found, [scaled_ellipse(e, 8) for e in truth], 0.95)) == 2
    assert len(found) == 2


@pytest.mark.parametrize("scale", [0.25, 0.5, 2, 4])
def test_coins_at_any_scale_with_default_parameters(scale):
    skimage_data = pytest.importorskip("skimage.data")
    img = cv2.resize(skimage_data.coins(), None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
    found = [d.ellipse for d in detect(img)]
    n = len(matches(found, coins_truth(scale)))
    assert n >= (20 if scale < 0.5 else 24)
    assert len(found) - n <= 1


def test_a_circle_of_half_the_short_side_of_a_large_image():
    # anti-aliased by the distance to the circle (exact to ~1e-4 of a pixel's area at this radius)
    truth = Ellipse((1000.3, 749.6), (749, 749), 0.0)
    yy, xx = np.mgrid[0:1500, 0:2000].astype(np.float32)
    inside = np.clip(749 - np.hypot(xx - 1000.3, yy - 749.6) + 0.5, 0, 1)
    found = [d.ellipse for d in detect(60 + 140 * inside)]
    assert len(matches(found, [truth], 0.99)) == 1
    assert len(found) == 1


def test_the_axis_range_holds_in_the_image_pixels_at_every_level():
    skimage_data = pytest.importorskip("skimage.data")
    img = cv2.resize(skimage_data.coins(), None, fx=4, fy=4, interpolation=cv2.INTER_LINEAR)
    found = detect(img, min_axis=60, max_axis=90)
    assert found
    assert all(d.ellipse.b >= 60 and d.ellipse.a <= 90 for d in found)
