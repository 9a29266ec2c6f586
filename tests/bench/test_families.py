"""The benchmark scenes: rendering primitives, and ground truth that matches the painted pixels."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from visionfit import Ellipse
from visionfit.bench.families import (
    LUMA,
    RESCALES,
    STROKE_WIDTHS,
    rescaled,
    texture_photo,
)
from visionfit.bench.render import coverage, stroke_coverage
from visionfit.bench.scenes import ALL_FAMILIES, FAMILIES, HARD_FAMILIES, make_scene

SMALL = {"large": (600, 800)}


def brute_coverage(inside, shape, ss=8):
    """Supersample every pixel of the image (the definition the banded versions must equal)."""
    h, w = shape
    sub = (np.arange(ss) + 0.5) / ss - 0.5
    ys = (np.arange(h)[:, None] + sub).ravel()
    xs = (np.arange(w)[:, None] + sub).ravel()
    X, Y = np.meshgrid(xs, ys)
    return inside(X.ravel(), Y.ravel()).reshape(h, ss, w, ss).mean(axis=(1, 3))


def placed(shape, sl, values):
    out = np.zeros(shape)
    out[sl] = values
    return out


@pytest.mark.parametrize("ellipse", [Ellipse((20.3, 17.8), (12.5, 7.1), 0.7), Ellipse((30, 20), (25, 3), 2.9),
                                     Ellipse((10.5, 10.5), (2.2, 1.1), 0.0), Ellipse((3, 4), (9, 6), 1.2)])
def test_banded_coverage_equals_supersampling_every_pixel(ellipse):
    shape = (40, 60)
    want = brute_coverage(lambda x, y: ellipse.contains(np.column_stack([x, y])), shape)
    got = placed(shape, *coverage(ellipse, shape))
    assert np.abs(got - want).max() <= 1 / 64 + 1e-6       # at most one sub-sample on the boundary itself


@pytest.mark.parametrize("width", [1.5, 3.0])
def test_stroke_coverage_is_the_band_within_half_the_width(width):
    e, shape = Ellipse((30.4, 24.7), (22, 13), 0.5), (50, 62)
    want = brute_coverage(lambda x, y: e.distance(np.column_stack([x, y])) <= width / 2, shape)
    got = placed(shape, *stroke_coverage(e, width, shape))
    assert np.abs(got - want).max() <= 1 / 64 + 1e-6
    assert got.sum() == pytest.approx(width * e.perimeter, rel=0.01)


@pytest.mark.parametrize("family", HARD_FAMILIES)
def test_scenes_are_deterministic_by_seed(family):
    a, b = (make_scene(family, 3, shape=SMALL.get(family)) for _ in range(2))
    c = make_scene(family, 4, shape=SMALL.get(family))
    assert np.array_equal(a.image, b.image)
    assert [e.to_dict() for e in a.ellipses] == [e.to_dict() for e in b.ellipses]
    assert a.attributes == b.attributes and a.conditions == b.conditions
    assert a.image.shape != c.image.shape or not np.array_equal(a.image, c.image)


def sample(image, pts):
    chans = image[..., None] if image.ndim == 2 else image
    return np.stack([ndimage.map_coordinates(chans[..., k].astype(float), [pts[:, 1], pts[:, 0]], order=1)
                     for k in range(chans.shape[2])], axis=1)


def normals(e: Ellipse, t):
    c, s = math.cos(e.angle), math.sin(e.angle)
    nx, ny = e.b * np.cos(t), e.a * np.sin(t)          # the outward normal in the ellipse's frame
    n = np.column_stack([nx * c - ny * s, nx * s + ny * c])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def edge_midpoint_errors(image, e: Ellipse, delta=1.5):
    """At points of the ellipse where it curves gently, how far the image value is from halfway
    between the values ``delta`` inside and outside (as a fraction of that step)."""
    t = np.linspace(0, 2 * math.pi, 180, endpoint=False)
    curvature_radius = (e.a ** 2 * np.sin(t) ** 2 + e.b ** 2 * np.cos(t) ** 2) ** 1.5 / (e.a * e.b)
    t = t[curvature_radius >= 2 * delta]
    p, n = e.point_at(t), normals(e, t)
    inner, outer, mid = sample(image, p - delta * n), sample(image, p + delta * n), sample(image, p)
    step = inner - outer
    return np.sum((mid - (inner + outer) / 2) * step, axis=1) / np.maximum(np.sum(step * step, axis=1), 1e-9), step


@pytest.mark.parametrize("family, seeds", [("rings", range(4)), ("thin", range(3)), ("colour", range(3)),
                                           ("large", range(2)), ("rescale", range(6)), ("texture", range(3))])
def test_filled_ellipses_have_their_edge_where_the_ground_truth_says(family, seeds):
    for seed in seeds:
        scene = make_scene(family, seed, shape=SMALL.get(family), clean=True)
        assert scene.ellipses
        for e in scene.ellipses:
            err, step = edge_midpoint_errors(scene.image, e, delta=1.0 if e.b < 6 else 1.5)
            # texture under the edge and aliasing of downscaled edges scatter single points, and
            # curvature biases them a little; a ground truth 0.1 px off would move them all by
            # about 0.1 (the anti-aliased edge rises over about one pixel)
            assert abs(np.median(err)) < 0.06, (seed, e)
            assert np.median(np.abs(err)) < 0.2, (seed, e)
            assert np.median(np.linalg.norm(step, axis=1)) > 10   # a visible edge (contrasts >= 45, blurred by downscaling)


@pytest.mark.parametrize("seed", range(4))
def test_strokes_are_centred_on_the_ground_truth(seed):
    scene = make_scene("strokes", seed, clean=True)
    assert len(scene.attributes) == len(scene.ellipses) >= 3
    for e, extra in zip(scene.ellipses, scene.attributes):
        w = extra["width"]
        assert w in STROKE_WIDTHS
        t = np.linspace(0, 2 * math.pi, 120, endpoint=False)
        p, n = e.point_at(t), normals(e, t)
        offsets = np.linspace(-(w / 2 + 2.5), w / 2 + 2.5, 61)
        profile = np.stack([sample(scene.image, p + s * n)[:, 0] for s in offsets], axis=1)
        weight = np.abs(profile - 0.5 * (profile[:, :1] + profile[:, -1:]))
        centroid = (weight * offsets).sum(axis=1) / weight.sum(axis=1)
        # the line's profile across it is centred on the ground truth (its centre line)
        assert abs(np.median(centroid)) < 0.03 and np.median(np.abs(centroid)) < 0.1, (e, w)
        assert np.median(np.abs(profile[:, 30] - profile[:, 0])) > 15   # a 1.5 px line of contrast >= 60


def test_colour_scenes_differ_in_hue_not_in_gray_level():
    for seed in range(4):
        scene = make_scene("colour", seed, clean=True)
        assert scene.image.shape[2] == 3
        for e in scene.ellipses:
            t = np.linspace(0, 2 * math.pi, 90, endpoint=False)
            p, n = e.point_at(t), normals(e, t)
            step = sample(scene.image, p - 2 * n) - sample(scene.image, p + 2 * n)
            assert np.median(np.linalg.norm(step, axis=1)) >= 55
            assert np.median(np.abs(step @ LUMA)) < 0.5


def test_rescale_family_is_one_scene_at_six_scales():
    scenes = [make_scene("rescale", s) for s in range(len(RESCALES))]
    base = scenes[RESCALES.index(1.0)]
    for scene, factor in zip(scenes, RESCALES):
        assert scene.conditions["scale"] == factor
        assert scene.image.shape == (round(360 * factor), round(480 * factor))
        for e, b in zip(scene.ellipses, base.ellipses):
            want = rescaled(b, factor, factor)
            assert e.center == pytest.approx(want.center) and e.semi_axes == pytest.approx(want.semi_axes)
    assert make_scene("rescale", 6).ellipses[0].center != base.ellipses[0].center


def test_large_scenes_hold_a_circle_up_to_half_the_short_side():
    scene = make_scene("large", 0)
    assert scene.image.shape == (3000, 4000)
    circle = scene.ellipses[0]
    assert circle.a == circle.b and 0.25 * 3000 <= circle.a <= 0.5 * 3000


def test_negatives_have_no_ellipse_but_edges():
    kinds = set()
    for seed in range(6):
        scene = make_scene("negatives", seed)
        kinds.add(scene.conditions["kind"])
        assert scene.ellipses == [] and scene.image.std() > 10
    assert kinds == {"text", "building"}


def test_textures_ship_with_scikit_image():
    for name in ("brick", "grass", "gravel"):
        assert texture_photo(name).shape == (512, 512)


def test_family_names():
    assert FAMILIES == ("discs", "outlines", "overlapping", "grid")
    assert ALL_FAMILIES == FAMILIES + HARD_FAMILIES
    with pytest.raises(ValueError, match="unknown scene family"):
        make_scene("nope", 0)
