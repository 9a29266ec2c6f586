"""Taubin and HyperLS: exact on exact points, invariant, registered after the study's six."""

import math

import numpy as np
import pytest

import visionfit
from visionfit import Ellipse, FitError

TRUE = Ellipse((3.0, -2.0), (7.0, 3.0), 0.6)


def test_registry_keeps_the_study_first():
    assert visionfit.METHODS[:6] == ("paton", "rosin", "gander", "bookstein", "fitzgibbon", "geometric")
    assert visionfit.METHODS[:6] == visionfit.STUDY_METHODS
    assert {"taubin", "hyper", "sampson", "jeffreys"} <= set(visionfit.METHODS)
    assert visionfit.RECOMMENDED_METHOD in visionfit.METHODS


@pytest.mark.parametrize("method", ["taubin", "hyper"])
def test_exact_points_give_the_ellipse(method):
    r = visionfit.fit(TRUE.sample(9, 0.2, 2.5), method)
    assert r.kind == "ellipse" and r.normalized
    np.testing.assert_allclose(r.ellipse.center, TRUE.center, atol=1e-9)
    np.testing.assert_allclose(r.ellipse.semi_axes, TRUE.semi_axes, rtol=1e-9)
    assert r.ellipse.angle == pytest.approx(TRUE.angle, abs=1e-9)


@pytest.mark.parametrize("method", ["taubin", "hyper"])
def test_invariant_under_rigid_motion_and_scale(method):
    pts = visionfit.perturb(TRUE.sample(40, 0.0, 4.0), 0.1, seed=3)
    moved = visionfit.rotate(pts, 1.1) * 1e3 + [5e4, -2e4]
    a, b = visionfit.fit(pts, method).ellipse, visionfit.fit(moved, method).ellipse
    np.testing.assert_allclose(np.array(b.semi_axes) / 1e3, a.semi_axes, rtol=1e-8)
    # normalize does not matter: these fits always work in normalised coordinates
    c = visionfit.fit(pts, method, normalize=False).ellipse
    np.testing.assert_allclose(c.semi_axes, a.semi_axes, rtol=1e-12)


def _hyper_by_the_formula(q, basis):
    """HyperLS straight from Kanatani & Rangarajan (2011), point by point, in a given xi basis."""
    n = len(q)
    xis, v0s = [], []
    for x, y in q:
        d = np.array([x * x, x * y, y * y, x, y, 1.0]) * basis
        gx = np.array([2 * x, y, 0, 1, 0, 0]) * basis
        gy = np.array([0, x, 2 * y, 0, 1, 0]) * basis
        xis.append(d)
        v0s.append(np.outer(gx, gx) + np.outer(gy, gy))
    M = sum(np.outer(v, v) for v in xis) / n
    w, V = np.linalg.eigh(M)
    M5 = V[:, 1:] @ np.diag(1 / w[1:]) @ V[:, 1:].T           # rank-5 truncated pseudo-inverse
    e = np.array([1.0, 0, 1, 0, 0, 0])
    N = sum(v0 + (np.outer(v, e) + np.outer(e, v)) for v, v0 in zip(xis, v0s)) / n
    N -= sum(float(v @ M5 @ v) * v0 + (v0 @ M5 @ np.outer(v, v) + np.outer(v, v) @ M5 @ v0)
             for v, v0 in zip(xis, v0s)) / n**2
    mu, W = np.linalg.eig(np.linalg.solve(M, N))                # N theta = (1/lambda) M theta
    theta = np.real(W[:, np.argmax(np.abs(mu))])
    a = theta * basis
    return a / np.linalg.norm(a)


def test_hyper_matches_the_published_formula():
    pts = visionfit.perturb(TRUE.sample(30, 0.0, 3.0), 0.2, seed=5)
    q = (pts - pts.mean(axis=0)) / np.sqrt(np.mean(np.sum((pts - pts.mean(axis=0)) ** 2, axis=1)))
    from visionfit.fitting.statistical import fit_hyper

    ours = fit_hyper(q)
    ours /= np.linalg.norm(ours) * np.sign(ours[0])
    ref = _hyper_by_the_formula(q, np.array([1, math.sqrt(2), 1, math.sqrt(2), math.sqrt(2), 1]))
    np.testing.assert_allclose(ours, ref * np.sign(ref[0]), atol=1e-10)
    # Kanatani's own basis (2xy, 2x, 2y) differs only through the truncation: to high order
    kanatani = _hyper_by_the_formula(q, np.array([1.0, 2, 1, 2, 2, 1]))
    np.testing.assert_allclose(ours, kanatani * np.sign(kanatani[0]), atol=1e-4)


@pytest.mark.parametrize("method", ["taubin", "hyper"])
def test_five_points_and_bad_input(method):
    pts = TRUE.sample(5, 0.0, 5.0)
    assert visionfit.fit(pts, method).ellipse.a == pytest.approx(7.0)
    with pytest.raises(FitError):
        visionfit.fit(pts[:4], method)
    with pytest.raises(FitError):
        visionfit.fit(pts, method, init="fitzgibbon")
