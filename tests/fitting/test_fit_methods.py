"""The six methods: exact recovery, agreement with OpenCV/scikit-image, the dense reference, errors."""

import math

import cv2
import numpy as np
import pytest
from scipy.optimize import least_squares
from skimage.measure import EllipseModel

import visionfit as vf
from visionfit.fitting.geometric import _residuals, _start


def ellipse_error(fitted: vf.Ellipse, true: vf.Ellipse) -> float:
    """Largest error of centre, semi-axes (relative to a) and angle."""
    a = true.a
    d = [abs(fitted.center[0] - true.center[0]) / a, abs(fitted.center[1] - true.center[1]) / a,
         abs(fitted.a - true.a) / a, abs(fitted.b - true.b) / a,
         abs(math.remainder(fitted.angle - true.angle, math.pi))]
    return max(d)


SMALL = vf.Ellipse((3.0, 2.0), (5.0, 2.0), 0.4)
PIXEL = vf.Ellipse((1500.0, 900.0), (120.0, 45.0), 1.1)
ARCS = [(0.0, 2 * math.pi), (0.2, 3.0), (0.3, 1.9)]


@pytest.mark.parametrize("method", vf.METHODS)
@pytest.mark.parametrize("true", [SMALL, PIXEL], ids=["small", "pixel"])
@pytest.mark.parametrize("arc", ARCS, ids=["full", "half", "third"])
def test_exact_points_are_recovered(method, true, arc):
    result = vf.fit(true.sample(30, *arc), method)
    assert result.kind == "ellipse"
    assert ellipse_error(result.ellipse, true) < 1e-6
    assert result.rms_orthogonal < 1e-6 * true.a
    assert result.converged


@pytest.mark.parametrize("method", vf.METHODS)
def test_normalize_option_recovers_far_from_the_origin(method):
    true = vf.Ellipse((4e6, -3e6), (12.0, 5.0), 0.8)
    result = vf.fit(true.sample(20), method, normalize=True)
    assert ellipse_error(result.ellipse, true) < 1e-6


@pytest.mark.parametrize("method", ["paton", "rosin", "gander", "bookstein", "fitzgibbon"])
def test_raw_fit_far_from_the_origin_says_to_normalize(method):
    pts = vf.Ellipse((4e6, -3e6), (12.0, 5.0), 0.8).sample(20)
    with pytest.raises(vf.FitError, match="normalize=True"):
        vf.fit(pts, method)


def test_constraints_hold_on_noisy_data(rng):
    pts = SMALL.sample(25) + rng.normal(0, 0.05, (25, 2))
    A, B, C, D, E, F = vf.fit(pts, "paton").conic.coeffs
    assert A * A + B * B + C * C + D * D + E * E + F * F == pytest.approx(1)
    assert vf.fit(pts, "rosin").conic.coeffs[5] == pytest.approx(1)
    assert vf.fit(pts, "gander").conic.trace == pytest.approx(1)
    assert vf.fit(pts, "bookstein").conic.bookstein_norm == pytest.approx(1)
    assert -vf.fit(pts, "fitzgibbon").conic.discriminant == pytest.approx(1)


@pytest.mark.parametrize("method", ["paton", "rosin", "gander", "bookstein", "fitzgibbon"])
def test_algebraic_fits_minimise_the_algebraic_distance_under_their_constraint(method, rng):
    """No other conic meeting the same constraint has a smaller ||D a||."""
    from visionfit.fitting.algebraic import design_matrix

    pts = SMALL.sample(25, 0, 3) + rng.normal(0, 0.1, (25, 2))
    D = design_matrix(pts)
    a = vf.fit(pts, method).conic.coeffs
    constraint = {
        "paton": lambda v: np.linalg.norm(v),
        "rosin": lambda v: v[5],
        "gander": lambda v: v[0] + v[2],
        "bookstein": lambda v: math.sqrt(v[0] ** 2 + v[1] ** 2 / 2 + v[2] ** 2),
        "fitzgibbon": lambda v: math.sqrt(4 * v[0] * v[2] - v[1] ** 2),
    }[method]
    best = np.linalg.norm(D @ a) / abs(constraint(a))
    for _ in range(200):
        v = a + rng.normal(0, 1e-3, 6) * np.abs(a).max()
        k = constraint(v)
        if method == "fitzgibbon" and not (4 * v[0] * v[2] - v[1] ** 2) > 0:
            continue
        assert np.linalg.norm(D @ v) / abs(k) >= best * (1 - 1e-12)


def _noisy_arcs(rng, count=20):
    for _ in range(count):
        true = vf.Ellipse(rng.uniform(100, 600, 2), rng.uniform([40, 10], [120, 40]), rng.uniform(0, math.pi))
        t0 = rng.uniform(0, 2 * math.pi)
        span = rng.uniform(1.5, 2 * math.pi)
        n = int(rng.integers(15, 80))
        yield true.sample(n, t0, t0 + span) + rng.normal(0, rng.uniform(0.1, 2.0), (n, 2))


def test_fitzgibbon_agrees_with_opencv_direct_and_skimage(rng):
    for pts in _noisy_arcs(rng):
        pts32 = pts.astype(np.float32).astype(np.float64)
        ours = vf.fit(pts32, "fitzgibbon").ellipse
        cv = vf.Ellipse.from_opencv(cv2.fitEllipseDirect(pts32.astype(np.float32)))
        sk = vf.Ellipse.from_skimage(EllipseModel.from_estimate(pts32))
        # OpenCV returns a float32 RotatedRect: ~1e-7 relative to coordinates near 600
        assert ellipse_error(cv, ours) < 1e-5
        assert ellipse_error(sk, ours) < 1e-9


def test_opencv_fitellipse_is_a_different_method_on_partial_data(rng):
    differs = 0
    for pts in _noisy_arcs(rng):
        ours = vf.fit(pts, "fitzgibbon").ellipse
        cv = vf.Ellipse.from_opencv(cv2.fitEllipse(pts.astype(np.float32)))
        differs += ellipse_error(cv, ours) > 1e-3
    assert differs >= 10


def _dense_reference(pts, start: vf.Ellipse):
    p0, t0 = _start(pts, start.center, start.semi_axes, start.angle)

    def fun(x):
        return _residuals(pts, x[:5], x[5:])[0].ravel()

    sol = least_squares(fun, np.concatenate([p0, t0]), method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    zx, zy, a, b, alpha = sol.x[:5]
    return vf.Ellipse((zx, zy), (abs(a), abs(b)), alpha), 2 * sol.cost


@pytest.mark.parametrize("solver", ["lm", "gn"])
def test_geometric_fit_reaches_the_dense_solvers_minimum(solver, rng):
    true = vf.Ellipse((40, 30), (20, 8), 0.6)
    for span in (2 * math.pi, 3.0, 2.0):
        pts = true.sample(25, 0.4, 0.4 + span) + rng.normal(0, 0.3, (25, 2))
        start = vf.fit(pts, "fitzgibbon").ellipse
        ref, ref_cost = _dense_reference(pts, start)
        ours = vf.fit(pts, "geometric", solver=solver)
        assert ours.status == "converged"
        assert ellipse_error(ours.ellipse, ref) < 1e-7
        assert ours.details["cost"] == pytest.approx(ref_cost, rel=1e-9)
        assert ours.rms_orthogonal == pytest.approx(math.sqrt(ref_cost / 25), rel=1e-7)


def test_geometric_fit_is_closest_to_the_points(rng):
    pts = SMALL.sample(30, 0, 2.5) + rng.normal(0, 0.08, (30, 2))
    rms = {m: vf.fit(pts, m).rms_orthogonal for m in vf.METHODS}
    assert all(rms["geometric"] <= v + 1e-12 for v in rms.values() if not math.isnan(v))


def test_geometric_options():
    pts = SMALL.sample(20) + 0.01 * np.cos(np.arange(20))[:, None]
    r = vf.fit(pts, "geometric", init="bookstein", solver="gn", xtol=1e-12, max_iter=50)
    assert r.status == "converged" and r.details["init"] == "bookstein" and r.details["solver"] == "gn"
    one = vf.fit(pts, "geometric", max_iter=1, xtol=1e-15, ftol=0)
    assert one.status == "max_iterations" and not one.converged and one.ellipse is not None
    with pytest.raises(vf.FitError, match="solver"):
        vf.fit(pts, "geometric", solver="newton")
    with pytest.raises(vf.FitError, match="init"):
        vf.fit(pts, "geometric", init="geometric")
    with pytest.raises(vf.FitError, match="unexpected options"):
        vf.fit(pts, "geometric", tolerance=1)
    with pytest.raises(vf.FitError, match="unexpected options"):
        vf.fit(pts, "paton", solver="lm")


def test_geometric_start_that_is_not_an_ellipse_is_reported(rng):
    from tests.conftest import sample_points

    with pytest.raises(vf.FitError, match="not an ellipse"):
        vf.fit(sample_points("ptsesp1"), "geometric", init="paton")


def test_result_serialises_to_json():
    import json

    for m in vf.METHODS:
        d = vf.fit(SMALL.sample(12), m).to_dict()
        assert json.loads(json.dumps(d))["method"] == m
        assert d["semi_axes"] == pytest.approx([5, 2])


BAD_INPUTS = {
    "empty": np.zeros((0, 2)),
    "one column": np.ones((6, 1)),
    "three columns": np.ones((6, 3)),
    "ragged": [[1, 2], [3]],
    "text": [["a", "b"]] * 6,
    "nan": [[0, 0], [1, 0], [0, 1], [1, 1], [2, 3], [np.nan, 1]],
    "inf": [[0, 0], [1, 0], [0, 1], [1, 1], [2, 3], [np.inf, 1]],
    "four points": [[0, 0], [1, 0], [0, 1], [1, 1]],
    "repeated": [[0, 0], [1, 0], [0, 1], [1, 1]] * 5,
    "collinear": np.c_[np.arange(10.0), 3 * np.arange(10.0) - 2],
    "huge": [[1e60, 0], [0, 1e60], [1e60, 1e60], [2e60, 3e60], [5e60, 1e60]],
    "complex": SMALL.sample(12) + 0.5j,
}


@pytest.mark.parametrize("method", vf.METHODS)
@pytest.mark.parametrize("name", sorted(BAD_INPUTS))
def test_bad_input_is_a_fit_error(method, name):
    with pytest.raises(vf.FitError):
        vf.fit(BAD_INPUTS[name], method)


def test_unknown_method():
    with pytest.raises(vf.FitError, match="unknown method"):
        vf.fit(SMALL.sample(10), "ransac")


def test_collinear_subsets_never_give_a_fake_ellipse():
    pts = [[0, 0], [1, 0], [2, 0], [3, 0], [0, 1]]  # four collinear, one off the line
    for method in vf.METHODS:
        try:
            r = vf.fit(pts, method)
        except vf.FitError:
            continue
        assert r.kind == "degenerate"
