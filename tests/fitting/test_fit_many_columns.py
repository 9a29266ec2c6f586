"""fit_many's results as a sequence and as columns; to_opencv in OpenCV's own form."""

import math
import pickle

import cv2
import numpy as np
import pytest

from tests.fitting.test_fit_many import _sets as fit_many_sets
from visionfit import Ellipse, FitResult, fit, fit_many


def _sets():
    """Noisy arcs and exact points (refitted one by one), a hyperbola for most methods, an error."""
    t = np.linspace(-1.5, 1.5, 15)
    return [*fit_many_sets(60, seed=7), np.column_stack([np.cosh(t), np.sinh(t)]) * [3, 2], [[0, 0], [1, 1]]]


def _row(r):
    e = r.ellipse
    return [math.nan] * 5 if e is None else [*e.center, *e.semi_axes, e.angle]


@pytest.mark.parametrize("method", ["fitzgibbon", "hyper", "taubin", "paton", "geometric", "sampson"])
def test_columns_hold_every_results_ellipse_and_nan_elsewhere(method):
    sets = _sets()
    results = fit_many(sets, method)
    rows = np.array([_row(r) for r in results])
    np.testing.assert_array_equal(results.centers, rows[:, :2])
    np.testing.assert_array_equal(results.semi_axes, rows[:, 2:4])
    np.testing.assert_array_equal(results.angles, rows[:, 4])
    assert results.status.tolist() == [r.status for r in results]
    assert results.centers.shape == (len(sets), 2) and results.angles.shape == (len(sets),)
    assert results.status[-1] == "error" and np.all(np.isnan(results.centers[-1]))


def test_columns_read_first_match_results_read_later():
    sets = _sets()
    results = fit_many(sets, "fitzgibbon")
    centers = results.centers.copy()           # no result object made yet
    assert np.array_equal(centers, np.array([_row(r)[:2] for r in results]), equal_nan=True)


def test_a_sequence_like_the_list_it_replaces():
    sets = _sets()[-10:]
    results = fit_many(sets, "fitzgibbon")
    assert len(results) == len(sets)
    assert results[-1] is results[len(sets) - 1]
    assert [r.status for r in results[2:5]] == [results[i].status for i in range(2, 5)]
    assert results == list(results) and fit_many([], "hyper") == []
    with pytest.raises(IndexError):
        results[len(sets)]
    again = pickle.loads(pickle.dumps(results))
    assert type(again[0]) is FitResult and again[0].ellipse == results[0].ellipse
    np.testing.assert_array_equal(again.centers, results.centers)


@pytest.mark.parametrize("angle", [0.0, 0.3, 1.2, math.pi / 2, 2.0, 3.0])
def test_to_opencv_is_what_cv2_fit_ellipse_returns(angle):
    """OpenCV's form: width <= height and the angle (degrees, [0, 180)) of the width axis.
    On exact points cv2.fitEllipse, fit and fit_many find the same ellipse."""
    truth = Ellipse((40.5, 30.25), (25.0, 10.0), angle)
    pts = truth.sample(64)
    cv_center, cv_size, cv_angle = cv2.fitEllipse(pts.astype(np.float32))
    [(center, size, deg)] = fit_many([pts], "fitzgibbon").to_opencv()
    assert size[0] <= size[1] and 0 <= deg < 180
    np.testing.assert_allclose(center, cv_center, atol=1e-3)
    np.testing.assert_allclose(size, cv_size, atol=1e-3)
    turn = (deg - cv_angle + 90) % 180 - 90
    assert abs(turn) < 1e-3
    assert fit(pts, "fitzgibbon").ellipse.center == pytest.approx(center, abs=1e-9)


def test_to_opencv_draws_the_same_pixels_as_cv2s_own_box():
    pts = Ellipse((60.0, 40.0), (35.0, 15.0), 2.4).sample(50) + np.random.default_rng(3).normal(0, 0.2, (50, 2))
    ours = fit_many([pts, [[0, 0], [1, 1]]], "fitzgibbon").to_opencv()
    theirs = cv2.fitEllipseDirect(pts.astype(np.float32))
    assert ours[1] is None
    canvas = [np.zeros((90, 120), np.uint8) for _ in range(2)]
    cv2.ellipse(canvas[0], ours[0], 255, -1)
    cv2.ellipse(canvas[1], theirs, 255, -1)
    assert np.count_nonzero(canvas[0] != canvas[1]) <= 2       # float32 rounding at the rim
