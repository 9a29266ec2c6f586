"""Conic classification is scale-aware: pixel-space ellipses from any source are ellipses."""

import math

import cv2
import numpy as np
import pytest

import visionfit as vf
from visionfit.geometry.conic_algebra import classify
from visionfit.geometry.conic_arrays import (
    central_geometry_stack,
    classify_stack,
    ellipse_rows_geometry,
)


def _coefficients(center, semi_axes, angle):
    """A peer's expansion of ((x - c) rotated)^2 / axes^2 - 1 into A..F, in pixel coordinates."""
    (cx, cy), (a, b) = center, semi_axes
    c, s = math.cos(angle), math.sin(angle)
    A = c * c / a**2 + s * s / b**2
    B = 2 * c * s * (1 / a**2 - 1 / b**2)
    C = s * s / a**2 + c * c / b**2
    D = -2 * A * cx - B * cy
    E = -B * cx - 2 * C * cy
    F = A * cx * cx + B * cx * cy + C * cy * cy - 1
    return np.array([A, B, C, D, E, F])


def _same(e1, e2, tol):
    scale = max(e2.semi_axes)
    angle_gap = abs((e1.angle - e2.angle + math.pi / 2) % math.pi - math.pi / 2)
    return (math.dist(e1.center, e2.center) <= tol * scale
            and np.allclose(e1.semi_axes, e2.semi_axes, rtol=tol)
            and (angle_gap <= 1e-6 or math.isclose(*e2.semi_axes, rel_tol=1e-6)))


def test_pixel_ellipse_coefficients_are_an_ellipse():
    # 252 x 87 px centred at (265, 452): its unit-norm determinant is about 1e-13
    coeffs = _coefficients((265.0, 452.0), (126.0, 43.5), 1.87)
    for scaled in (coeffs, coeffs / np.linalg.norm(coeffs), -1e6 * coeffs):
        conic = vf.Conic(scaled)
        assert conic.kind == "ellipse"
        assert _same(conic.to_ellipse(), vf.Ellipse((265.0, 452.0), (126.0, 43.5), 1.87), 1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_cv2_fit_ellipse_converted_to_coefficients_classifies_as_its_ellipse(seed):
    rng = np.random.default_rng(seed)
    truth = vf.Ellipse(tuple(rng.uniform(100, 2000, 2)), tuple(rng.uniform(20, 300, 2)), rng.uniform(0, 3))
    pts = vf.perturb(truth.sample(60), 0.3, seed=seed).astype(np.float32)
    peer = vf.Ellipse.from_opencv(cv2.fitEllipse(pts))
    conic = vf.Conic(_coefficients(peer.center, peer.semi_axes, peer.angle))
    assert conic.kind == "ellipse"
    assert _same(conic.to_ellipse(), peer, 1e-7)


@pytest.mark.parametrize("method", ["fitzgibbon", "geometric", "paton"])
def test_fitted_coefficients_reclassify_as_the_fit(method):
    pts = vf.ellipse_points(center=(265, 452), semi_axes=(126, 43.5), angle=1.87, n=80, noise=0.5, seed=3)
    r = vf.fit(pts, method)
    again = vf.Conic(r.conic.coeffs)
    assert again.kind == "ellipse"
    assert _same(again.to_ellipse(), r.ellipse, 1e-6)


def test_line_pairs_and_points_stay_degenerate():
    line_pair = np.array([1.0, 0, -1, 0, 0, 0])                      # x^2 = y^2
    moved = vf.Conic(line_pair).transformed(np.array([[1, 0, 300.0], [0, 1, -200], [0, 0, 1]]))
    point = _coefficients((500.0, 400.0), (1.0, 1.0), 0)
    point[5] += 1                                                    # (x-500)^2 + (y-400)^2 = 0
    for coeffs in (line_pair, moved.coeffs, point):
        assert vf.Conic(coeffs).kind == "degenerate"


def test_stacked_classification_matches_the_single_one():
    rng = np.random.default_rng(7)
    rows = [_coefficients(tuple(rng.uniform(-1e4, 1e4, 2)), tuple(10 ** rng.uniform(-7, 3, 2)),
                          rng.uniform(0, 3)) for _ in range(300)]
    rows += list(rng.normal(size=(300, 6)))
    rows += [np.array([1.0, 0, -1, 0, 0, 0]), np.array([1.0, 2, 1, 0, 0, 0]), np.array([0.0, 0, 0, 1, 1, 0])]
    unit = np.array(rows) / np.linalg.norm(rows, axis=1, keepdims=True)
    assert list(classify_stack(unit)) == [classify(a) for a in unit]
    assert set(classify_stack(unit)) == {"ellipse", "hyperbola", "degenerate"}


def test_the_ellipse_rows_geometry_is_the_stacked_one_on_every_ellipse_row():
    rng = np.random.default_rng(11)
    rows = [_coefficients(tuple(rng.uniform(-1e3, 1e3, 2)), tuple(10 ** rng.uniform(-3, 3, 2)),
                          rng.uniform(0, 3)) * 10 ** rng.uniform(-6, 6) for _ in range(300)]
    rows += list(rng.normal(size=(300, 6)))
    rows += [np.array([1.0, 0, -1, 0, 0, 0]), np.array([1.0, 2, 1, 0, 0, 0]), np.array([0.0, 0, 0, 1, 1, 0])]
    coeffs = np.array(rows)
    center, axes, angle, ok = ellipse_rows_geometry(coeffs)
    unit = coeffs / np.linalg.norm(coeffs, axis=1)[:, None]
    kinds = classify_stack(unit)
    assert ok.tolist() == (kinds == "ellipse").tolist() and 300 < ok.sum() < len(rows)
    reference = central_geometry_stack(unit, kinds)
    for got, want in zip((center, axes, angle), reference):
        assert np.array_equal(got[ok], want[ok])          # the same bits
