"""The KCR bound against a dense numerical Fisher matrix, and fit standard errors against Monte Carlo."""

import math

import numpy as np
import pytest

import visionfit
from visionfit import Ellipse, FitError, kcr_bound


def _model(params, t):
    cx, cy, a, b, alpha = params
    c, s = math.cos(alpha), math.sin(alpha)
    x, y = a * np.cos(t), b * np.sin(t)
    return np.column_stack([cx + c * x - s * y, cy + s * x + c * y]).ravel()


def _dense_bound(e, t, sigma, h=1e-6):
    """Fisher matrix of (p, t_1..t_N) by central differences, then the Schur complement."""
    theta = np.concatenate([[*e.center, *e.semi_axes, e.angle], t])
    J = np.empty((2 * len(t), len(theta)))
    for k in range(len(theta)):
        up, down = theta.copy(), theta.copy()
        up[k] += h
        down[k] -= h
        J[:, k] = (_model(up[:5], up[5:]) - _model(down[:5], down[5:])) / (2 * h)
    F = J.T @ J / sigma**2
    Fpp, Fpt, Ftt = F[:5, :5], F[:5, 5:], F[5:, 5:]
    return np.linalg.inv(Fpp - Fpt @ np.linalg.solve(Ftt, Fpt.T))


@pytest.mark.parametrize("arc", [2 * math.pi, math.pi / 2])
def test_bound_matches_the_dense_numerical_computation(arc):
    e = Ellipse((4.0, -3.0), (100.0, 50.0), 0.7)
    t = np.linspace(0.2, 0.2 + arc, 40)
    np.testing.assert_allclose(kcr_bound(e, t, 0.5), _dense_bound(e, t, 0.5), rtol=1e-6)


def test_bound_scales_with_sigma_squared_and_rejects_nonsense():
    e = Ellipse((0, 0), (10, 5), 0.2)
    t = np.linspace(0, 6, 30)
    np.testing.assert_allclose(kcr_bound(e, t, 2.0), 4 * kcr_bound(e, t, 1.0))
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(FitError):
            kcr_bound(e, t, bad)
    with pytest.raises(FitError):
        kcr_bound(e, t[:4], 1.0)
    with pytest.raises(FitError, match="singular"):
        kcr_bound(Ellipse((0, 0), (5, 5), 0.0), t, 1.0)     # a circle has no angle


@pytest.mark.parametrize("method", ["geometric", "sampson"])
def test_reported_standard_errors_match_the_monte_carlo_spread(method):
    e = Ellipse((20.0, 10.0), (100.0, 50.0), 0.4)
    t = np.linspace(0, math.pi, 80)
    clean = e.point_at(t)
    rng = np.random.default_rng(3)
    estimates, reported, sigmas = [], [], []
    for _ in range(150):
        r = visionfit.fit(clean + rng.normal(0, 0.8, clean.shape), method)
        estimates.append([*r.ellipse.center, *r.ellipse.semi_axes, r.ellipse.angle])
        reported.append(list(r.std_errors.values()))
        sigmas.append(r.sigma)
    observed = np.std(estimates, axis=0, ddof=1)
    # 150 trials: the observed spread itself is uncertain by about 6%, so 20% is a real test
    np.testing.assert_allclose(np.mean(reported, axis=0), observed, rtol=0.2)
    assert np.mean(sigmas) == pytest.approx(0.8, rel=0.03)


def test_covariance_travels_in_to_dict():
    pts = visionfit.perturb(Ellipse((0, 0), (10, 4), 0.3).sample(50), 0.1, seed=1)
    d = visionfit.fit(pts, "geometric").to_dict()
    assert set(d["std_errors"]) == set(visionfit.PARAMETERS)
    assert len(d["covariance"]) == 5 and d["sigma"] == pytest.approx(0.1, rel=0.3)
    assert "covariance" not in visionfit.fit(pts, "fitzgibbon").to_dict()


def test_geometric_covariance_read_later_is_the_fit_covariance():
    """Computed when first read: the bound at the fit, also after a copy or a pickle."""
    import copy
    import pickle

    from visionfit.fitting.uncertainty import fit_covariance

    pts = visionfit.perturb(Ellipse((3, -2), (12, 5), 0.7).sample(40), 0.05, seed=4)
    r = visionfit.fit(pts, "geometric")
    again, _, _ = fit_covariance(r.ellipse, pts)          # feet from the closed-form solver
    for later in (copy.copy(r), pickle.loads(pickle.dumps(r)), r):
        assert later.covariance is not None
        assert np.allclose(later.covariance, again, rtol=1e-6, atol=1e-6 * np.abs(again).max())
    assert r.covariance is r.covariance                   # computed once


@pytest.mark.parametrize("ellipse, t, sigma, words", [
    (None, np.linspace(0, 6, 10), 0.1, "the true Ellipse"), ((0, 0, 2, 1, 0), np.linspace(0, 6, 10), 0.1, "Ellipse"),
    (Ellipse((0, 0), (2, 1), 0), "abcde", 0.1, "must be numbers"),
    (Ellipse((0, 0), (2, 1), 0), np.linspace(0, 6, 10), "x", "sigma must be"),
    (Ellipse((0, 0), (2, 1), 0), np.linspace(0, 6, 10), True, "sigma must be")])
def test_the_bound_of_what_is_no_ellipse_positions_or_sigma_is_a_fit_error(ellipse, t, sigma, words):
    # these were AttributeError, ValueError and TypeError of numpy and math
    with pytest.raises(FitError, match=words):
        kcr_bound(ellipse, t, sigma)
