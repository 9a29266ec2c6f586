"""Colour edges: ellipses that differ from their background in colour but not in gray level."""

from __future__ import annotations

import math

import numpy as np
import pytest

from visionfit import Ellipse, detect
from visionfit.bench.scenes import paint
from visionfit.detection.color import edge_image
from visionfit.detection.edges import LEAD_FRACTION, SIGN_FRACTION, color_gradient, gradient
from visionfit.detection.structure_tensor import banded_gradient
from visionfit.io.images import RGB_WEIGHTS

BACKGROUND = np.array([60.0, 120.0, 60.0])
TRUTH = [Ellipse((70.3, 60.6), (40, 26), 0.4), Ellipse((175.2, 110.1), (35, 35), 0.0)]


def colour_only(noise=2.0, seed=0, colours=((180.0, 60.0), (20.0, 200.0))):
    """Two ellipses whose luma equals the background's (R and B given, G solved), uint8 with noise."""
    luma = float(BACKGROUND @ RGB_WEIGHTS.astype(np.float64))
    img = np.zeros((180, 240, 3)) + BACKGROUND
    for e, (red, blue) in zip(TRUTH, colours):
        green = (luma - RGB_WEIGHTS[0] * red - RGB_WEIGHTS[2] * blue) / RGB_WEIGHTS[1]
        for c, value in enumerate((red, green, blue)):
            paint(img[:, :, c], e, value)   # anti-aliased, channel by channel
    noisy = img + np.random.default_rng(seed).normal(0, noise, img.shape)
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)


def best(found, truth):
    return max(found, key=lambda d: d.ellipse.iou(truth))


def test_colour_only_ellipses_are_found_by_default_and_not_with_gray_edges():
    img = colour_only()
    assert detect(img, color=False) == []
    found = detect(img)                                          # colour edges are the default
    assert [d.to_dict() for d in found] == [d.to_dict() for d in detect(img, color=True)]
    assert len(found) == 2
    for truth in TRUTH:
        d = best(found, truth)
        # 2 gray levels of noise on steps of 120: sub-pixel like gray edges of that contrast
        assert math.dist(d.ellipse.center, truth.center) < 0.1
        assert np.allclose(d.ellipse.semi_axes, truth.semi_axes, atol=0.15)
        assert d.coverage == 1.0 and d.score > 0.95


def test_a_colour_only_ellipse_has_one_polarity_all_round():
    # the colour alone decides the sign: one detection, not pieces of either polarity
    found = detect(colour_only(), color=True, min_score=0.3)
    for truth in TRUTH:
        near = [d for d in found if d.ellipse.iou(truth) > 0.5]
        assert len(near) == 1 and near[0].score > 0.95


def test_gray_pictures_are_unchanged_by_colour_edges():
    picture = np.full((120, 160), 40.0)
    paint(picture, Ellipse((80.4, 60.2), (40, 25), 0.3), 200.0)
    gray = np.rint(picture).astype(np.uint8)
    reference = [d.to_dict() for d in detect(gray)]
    assert reference
    assert [d.to_dict() for d in detect(gray, color=True)] == reference
    as_rgb = np.repeat(gray[:, :, None], 3, axis=2)        # gray stored as RGB(A): the gray path
    assert [d.to_dict() for d in detect(as_rgb, color=True)] == reference
    rgba = np.concatenate([as_rgb, np.full_like(gray, 255)[:, :, None]], axis=2)
    assert [d.to_dict() for d in detect(rgba, color=True)] == reference


def test_colour_edges_keep_the_gain_offset_and_dtype_invariance():
    img = colour_only()
    reference = detect(img, color=True)
    for other in (img.astype(np.uint16) * 257 + 1000, img.astype(np.float64) * 0.001 - 3.0):
        found = detect(other, color=True)
        assert len(found) == len(reference)
        for d, r in zip(found, reference):
            assert math.dist(d.ellipse.center, r.ellipse.center) < 1e-3
            assert np.allclose(d.ellipse.semi_axes, r.ellipse.semi_axes, atol=1e-3)


def test_a_darker_coloured_disc_keeps_the_gray_polarity():
    img = np.zeros((120, 160, 3)) + (200.0, 180.0, 160.0)
    e = Ellipse((80.3, 60.1), (40, 28), 0.2)
    for c, value in enumerate((40.0, 90.0, 20.0)):      # darker in every channel, and of another hue
        paint(img[:, :, c], e, value)
    for color in (False, True):
        (d,) = detect(img, color=color)
        assert d.polarity == +1 and d.ellipse.iou(e) > 0.99


def test_the_colour_gradient_of_one_varying_channel_is_its_gradient():
    rng = np.random.default_rng(3)
    first = rng.uniform(0, 255, (40, 50)).astype(np.float32)
    stack = np.zeros((40, 50, 3), np.float32)
    stack[:, :, 0] = first
    gx, gy = color_gradient(stack)
    ex, ey = gradient(first)
    assert np.array_equal(gx, ex) and np.array_equal(gy, ey)


@pytest.mark.parametrize("image", [np.zeros((8, 8), np.uint8), np.zeros((8, 8, 2), np.uint8),
                                   np.full((8, 8, 3), 7, np.uint8)])
def test_gray_and_constant_pictures_give_the_gray_image(image):
    assert edge_image(image, True, 10_000).ndim == 2


def _dense_di_zenzo(stack, sigma=1.0):
    """The colour gradient computed at every pixel by the 2x2 eigen-decomposition, as
    :func:`color_gradient` describes it (the reference for its shortcut)."""
    g = np.stack([np.stack(gradient(np.ascontiguousarray(stack[:, :, c]), sigma)) for c in range(stack.shape[2])])
    tensor = np.einsum("cihw,cjhw->hwij", g.astype(np.float64), g.astype(np.float64))
    values, vectors = np.linalg.eigh(tensor)
    v = vectors[..., :, 1] * np.sqrt(np.maximum(values[..., 1], 0))[..., None]
    sign = np.ones(v.shape[:2])
    undecided = np.ones(v.shape[:2], bool)
    for c in range(g.shape[0]):
        p = g[c, 0] * v[..., 0] + g[c, 1] * v[..., 1]
        decided = undecided & (np.abs(p) >= 0.25 * values[..., 1])
        sign[decided] = np.sign(p[decided])
        undecided &= ~decided
    v *= sign[..., None]
    lead = g[0, 0] ** 2 + g[0, 1] ** 2 >= 0.5 * values[..., 1]
    return np.where(lead, g[0, 0], v[..., 0]), np.where(lead, g[0, 1], v[..., 1])


def test_the_colour_gradient_is_di_zenzos_at_every_pixel():
    # the eigenvector is computed only where the gray channel may not lead: nowhere else may it differ
    rng = np.random.default_rng(5)
    stack = np.zeros((60, 80, 3), np.float32)
    stack[:, :, 0] = rng.uniform(0, 255, (60, 80))
    stack[:, :, 1:] = rng.normal(0, 40, (60, 80, 2))
    stack[:, 40:, 1] += 150.0                                  # a colour edge beside gray texture
    gx, gy = color_gradient(stack)
    ex, ey = _dense_di_zenzo(stack)
    scale = float(np.hypot(ex, ey).max())
    # float32 against float64 eigenvectors: agreement to a few float32 units of the largest gradient
    assert np.abs(gx - ex).max() < 1e-5 * scale and np.abs(gy - ey).max() < 1e-5 * scale


@pytest.mark.parametrize("sigma", [0.0, 1.0, 2.5])
def test_the_colour_gradient_in_bands_of_rows_is_the_whole_images_to_the_bit(sigma):
    # each band's gradients see `halo` rows of image beyond it: its rows are those of one pass
    rng = np.random.default_rng(7)
    stack = rng.uniform(0, 255, (70, 50, 3)).astype(np.float32)
    stack[:, :, 1:] *= 0.4
    whole = color_gradient(stack, sigma)
    halo = math.ceil(4 * sigma) + 3
    for band_pixels in (50, 50 * 9, 50 * 64):
        banded = banded_gradient(stack, lambda plane: gradient(plane, sigma), halo, LEAD_FRACTION, SIGN_FRACTION,
                                 band_pixels=band_pixels)
        assert np.array_equal(banded[0], whole[0]) and np.array_equal(banded[1], whole[1])
