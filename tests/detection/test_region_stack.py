"""detection.region_stack: the regions source's fits and distances of all outlines at once agree
with the one-set functions they replace."""

from __future__ import annotations

import math

import numpy as np
import pytest

import visionfit as vf
from visionfit import Ellipse
from visionfit.detection.region_fits import shape_support, shape_support_many
from visionfit.detection.region_stack import (
    Stack,
    direct_fits,
    group_medians,
    orthogonal_fits,
    signed_distances,
)
from visionfit.detection.regions import outline_points, outlines_points


def ragged_outlines(seed=0):
    rng = np.random.default_rng(seed)
    truth = [Ellipse((120.3, 80.7), (40, 25), 0.4), Ellipse((300.1, 200.2), (60, 59.5), 2.0),
             Ellipse((50.5, 250.5), (18, 7), 1.2)]
    sets = []
    for e in truth:
        n = int(2 * math.pi * e.a)
        t = np.sort(rng.uniform(0, 2 * math.pi, n))
        sets.append(vf.perturb(e.point_at(t), 0.7, seed=int(rng.integers(1000))))
    return truth, sets


def rows(ellipses):
    return np.array([[*e.center, *e.semi_axes, e.angle] for e in ellipses])


def test_direct_fits_are_fitzgibbons_of_the_kept_points():
    _, sets = ragged_outlines()
    stack = Stack(sets)
    keep = np.random.default_rng(1).random(len(stack.points)) > 0.2
    found, ok = direct_fits(stack, keep)
    assert ok.all()
    for row, pts in zip(found, np.split(stack.points[keep], np.cumsum(np.bincount(stack.group[keep]))[:-1])):
        ref = vf.fit(pts, "fitzgibbon", normalize=True).ellipse
        assert math.dist(row[:2], ref.center) < 1e-6 and np.allclose(row[2:4], ref.semi_axes, atol=1e-6)


def test_collinear_or_too_few_points_give_no_ellipse():
    line = np.column_stack([np.arange(20.0), 2 * np.arange(20.0) + 1])
    _, sets = ragged_outlines()
    _, ok = direct_fits(Stack([line, sets[0], sets[0][:5]]), np.ones(20 + len(sets[0]) + 5, bool))
    assert ok.tolist() == [False, True, False]


def test_signed_distances_are_the_exact_distances_positive_outside():
    truth, sets = ragged_outlines()
    stack = Stack(sets)
    d, _ = signed_distances(rows(truth), stack)
    for e, pts, dk in zip(truth, sets, np.split(d, stack.starts[1:])):
        assert np.allclose(np.abs(dk), e.distance(pts), atol=1e-9)
        u = e.to_local(pts)
        inside = (u[:, 0] / e.a) ** 2 + (u[:, 1] / e.b) ** 2 < 1
        assert 0 < inside.sum() < len(pts) and np.all((dk < 0) == inside)


def test_orthogonal_fits_reach_the_geometric_fits_minimum():
    _, sets = ragged_outlines(2)
    stack = Stack(sets)
    start, _ = direct_fits(stack, np.ones(len(stack.points), bool))
    found, steps, converged, (d, _, _) = orthogonal_fits(start, stack, 1e-8)
    assert converged.all() and (steps >= 1).all()
    for row, pts, dk in zip(found, sets, np.split(d, stack.starts[1:])):
        ref = vf.fit(pts, "geometric", normalize=True, xtol=1e-12)
        assert ref.status == "converged"
        # the same minimiser: the same ellipse (the near-circle's angle is barely defined)
        assert math.dist(row[:2], ref.ellipse.center) < 1e-5
        assert np.allclose(row[2:4], ref.ellipse.semi_axes, atol=1e-5)
        assert math.sqrt(np.mean(dk * dk)) == pytest.approx(ref.rms_orthogonal, rel=1e-8)


def test_group_medians_match_numpy_per_set():
    rng = np.random.default_rng(3)
    sets = [np.zeros((n, 2)) for n in (1, 2, 7, 10)]
    stack = Stack(sets)
    values = rng.normal(size=len(stack.points))
    keep = rng.random(len(values)) > 0.3
    keep[0] = True
    med = group_medians(stack, values, keep)
    for k, (v, m) in enumerate(zip(np.split(values, stack.starts[1:]), np.split(keep, stack.starts[1:]))):
        assert med[k] == (np.median(v[m]) if m.any() else pytest.approx(np.nan, nan_ok=True))


def test_shape_support_of_many_is_that_of_each():
    truth, sets = ragged_outlines(4)
    many = shape_support_many(rows(truth), Stack(sets), 1.0)
    for k, (e, pts) in enumerate(zip(truth, sets)):
        one = shape_support(e, pts, 1.0)
        assert one == pytest.approx(tuple(m[k] for m in many), abs=1e-12)


def test_outline_points_of_many_outlines_in_one_pass_are_each_ones():
    img = np.zeros((60, 80), np.float32)
    img[10:40, 20:70] = 200
    img[45:, :] = 120                               # a flat outline of no gradient gives no points
    outlines = [np.array([[20, 15], [20, 16], [45, 10]]), np.array([[5, 50], [6, 50]]), np.array([[30, 52]])]
    together = outlines_points(img, 100.0, outlines)
    assert [len(p) for p in together] == [len(outline_points(img, 100.0, o)) for o in outlines]
    for p, o in zip(together, outlines):
        assert np.array_equal(p, outline_points(img, 100.0, o))
    flat = np.full((20, 20), 50.0, np.float32)
    assert outline_points(flat, 100.0, np.array([[5, 5], [6, 6]])).shape == (0, 2)


def test_stacked_covariances_are_the_kcr_bound_at_each_fit():
    from visionfit.detection.region_stack import covariances
    from visionfit.fitting.uncertainty import fit_covariance

    _, sets = ragged_outlines(5)
    stack = Stack(sets)
    start, _ = direct_fits(stack, np.ones(len(stack.points), bool))
    found, _, _, (d, _, jac) = orthogonal_fits(start, stack, 1e-10)
    rss = stack.sums(d * d)
    cov, decided = covariances(jac, rss, stack)
    assert decided.all()
    for k, pts in enumerate(sets):
        e = Ellipse(found[k, :2], found[k, 2:4], found[k, 4])
        ref, _, _ = fit_covariance(e, pts)
        assert np.allclose(cov[k], ref, rtol=1e-6, atol=1e-14)
    # an exact circle has no angle: left to the one-fit rule (which gives no covariance)
    circle = Ellipse((10, 10), (20, 20), 0.0).sample(80)
    one = Stack([circle])
    row = np.array([[10.0, 10.0, 20.0, 20.0, 0.0]])
    _, _, _, (d, _, jac) = orthogonal_fits(row, one, 1e-10)
    assert not covariances(jac, np.array([1.0]), one)[1][0]


def test_outline_points_find_crossings_up_to_two_pixels_away():
    img = np.tile(np.clip(100 + 20 * (np.arange(40) - 19.5), 0, 255), (20, 1)).astype(np.float32)  # a ramp
    pixels = np.array([[20, 5], [18, 5], [21, 6], [17, 5], [22, 5]])   # 0.5, 1.5, 1.5, 2.5 and 2.5 from 19.5
    assert outline_points(img, 100.0, pixels).round(6).tolist() == [[19.5, 5.0], [19.5, 5.0], [19.5, 6.0]]


def test_outline_points_of_more_pixels_than_opencv_maps_take_at_once():
    img = np.zeros((300, 300), np.float32)
    img[:, 150:] = 200
    ys = np.repeat(np.arange(1, 299), 120)
    pixels = np.column_stack([np.full(len(ys), 150), ys])        # 35,760 pixels: over remap's 32,767 rows
    pts = outline_points(img, 100.0, pixels)
    assert len(pts) == len(pixels) and np.allclose(pts[:, 0], 149.5)
