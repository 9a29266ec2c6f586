"""The gradient of large images, worked out in bands of rows, is the one-pass gradient to the bit."""

from __future__ import annotations

import functools

import cv2
import numpy as np
import pytest

from visionfit.detection import edges
from visionfit.detection.structure_tensor import PLANE_BAND_PIXELS, gradient_in_bands


def one_pass(image: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian, then Sobel / 8, on the whole image at once (what ``gradient`` did before bands)."""
    smooth = cv2.GaussianBlur(image, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE) if sigma > 0 else image
    return tuple(cv2.Sobel(smooth, cv2.CV_32F, dx, 1 - dx, ksize=3, scale=0.125, borderType=cv2.BORDER_REPLICATE)
                 for dx in (1, 0))


@pytest.mark.parametrize("sigma", [0.0, 1.0, 1.3, 2.7])
def test_a_large_images_gradient_is_the_one_pass_gradient_to_the_bit(sigma):
    rng = np.random.default_rng(3)
    # over the banding limit; a width that does not divide the band, so the last band is short
    image = rng.normal(120, 50, (1001, 4 * PLANE_BAND_PIXELS // 1000 + 7)).astype(np.float32)
    assert image.size > 4 * PLANE_BAND_PIXELS
    got, want = edges.gradient(image, sigma), one_pass(image, sigma)
    assert all(np.array_equal(g, w) for g, w in zip(got, want))


@pytest.mark.parametrize("sigma", [0.0, 1.0, 2.5])
def test_bands_of_any_height_give_the_same_gradient(sigma):
    rng = np.random.default_rng(4)
    image = rng.uniform(0, 255, (90, 61)).astype(np.float32)
    image[30:60, 20:40] += 80      # a step inside, across band boundaries
    want = one_pass(image, sigma)
    for rows in (1, 2, 7, 16, 89, 200):      # down to one row per band; more than the image
        got = gradient_in_bands(image, functools.partial(edges._smoothed_gradient, sigma=sigma), edges._halo(sigma),
                                band_pixels=rows * image.shape[1])
        assert all(np.array_equal(g, w) for g, w in zip(got, want)), rows


def test_a_large_images_edges_are_those_of_its_one_pass_gradient():
    # the whole edge step on the banded gradient: the same points as on the one-pass gradient
    yy, xx = np.mgrid[0:1100, 0:2000]
    image = np.where(((xx - 1000.3) / 700) ** 2 + ((yy - 549.6) / 400) ** 2 <= 1, 200.0, 40.0).astype(np.float32)
    image += np.random.default_rng(5).normal(0, 2, image.shape).astype(np.float32)
    banded = edges.detect_edges(image)
    whole = edges.detect_edges(image, gradient=one_pass(image, edges.DEFAULT_SIGMA))
    assert len(banded) > 3000 and np.array_equal(banded.points, whole.points)
    assert np.array_equal(banded.normals, whole.normals) and banded.thresholds == whole.thresholds
