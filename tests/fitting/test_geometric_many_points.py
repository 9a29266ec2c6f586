"""The geometric fit on many points: blocks, turned cos/sin of the feet and the frame's own
fitzgibbon start are speed only, and the answer is the orthogonal-distance minimum."""

import math

import numpy as np
import pytest

import visionfit as vf
from visionfit.errors import ConicError
from visionfit.fitting import geometric, registry
from visionfit.fitting.geometric import GeometricSolution
from visionfit.geometry import ellipse_distance
from visionfit.geometry.ellipse_distance import foot_angles_newton, foot_points_local

TRUE = vf.Ellipse((40.0, -25.0), (120.0, 45.0), 0.7)


def _arc(n, sigma, arc=2 * math.pi, seed=0):
    t = np.linspace(0.3, 0.3 + arc, n)
    return TRUE.point_at(t) + np.random.default_rng(seed).normal(0.0, sigma, (n, 2))


def _params(r):
    e = r.ellipse
    return np.array([*e.center, *e.semi_axes, e.angle])


@pytest.mark.parametrize("near", [False, True])
def test_blocked_halley_feet_are_the_exact_feet(near):
    """Over many points (several blocks, small steps turned instead of recomputed) the
    converged feet are the closed-form-bracketed solver's to rounding."""
    rng = np.random.default_rng(4)
    local = rng.normal(0.0, 1.0, (40_000, 2)) * [2.0, 1.0]
    a, b = 1.7, 0.9
    foot = foot_points_local(local, a, b)
    exact = np.arctan2(foot[:, 1] / b, foot[:, 0] / a)
    before = exact + rng.normal(0.0, 1e-4, len(exact))
    start = before + rng.normal(0.0, 1e-4, len(exact))
    hint = (np.cos(before), np.sin(before), start - before) if near else None
    t, ok, c, s = foot_angles_newton(local, a, b, start, hint)
    assert ok.mean() > 0.99                      # the rest go to the bracketed solver
    moved = np.hypot(a * np.cos(t[ok]) - foot[ok, 0], b * np.sin(t[ok]) - foot[ok, 1])
    assert np.max(moved) < 1e-11                 # ellipse semi-axes 1.7 and 0.9
    assert np.max(np.abs(c[ok] - np.cos(t[ok]))) < 1e-15
    assert np.max(np.abs(s[ok] - np.sin(t[ok]))) < 1e-15


def test_blocks_do_not_change_the_answer(monkeypatch):
    pts = _arc(30_000, 1.0, arc=4.0)
    blocked = vf.fit(pts, "geometric")
    monkeypatch.setattr(geometric, "_BLOCK", 10**9)
    monkeypatch.setattr(ellipse_distance, "_FOOT_BLOCK", 10**9)
    monkeypatch.setattr(ellipse_distance, "_TURN", 0.0)          # cos and sin computed every time
    monkeypatch.setattr(registry, "_FRAMED_START", 10**9)        # the general path's fitzgibbon start
    whole = vf.fit(pts, "geometric")
    assert blocked.status == whole.status == "converged"
    scale = np.abs(_params(whole)[:4]).max()
    np.testing.assert_allclose(_params(blocked)[:4], _params(whole)[:4], rtol=0, atol=1e-9 * scale)
    assert abs(_params(blocked)[4] - _params(whole)[4]) < 1e-9
    assert blocked.details["init"] == whole.details["init"] == "fitzgibbon"


def test_many_points_reach_the_orthogonal_distance_minimum():
    """The sum of squared exact distances is lowest at the answer: moving any parameter by
    a tenth of its standard error raises it."""
    pts = _arc(20_000, 2.0, arc=5.0, seed=3)
    r = vf.fit(pts, "geometric")
    assert r.status == "converged"
    best = _params(r)

    def cost(p):
        e = vf.Ellipse(p[:2], p[2:4], p[4])
        return float(np.sum(e.distance(pts) ** 2))

    at = cost(best)
    assert at == pytest.approx(r.details["cost"], rel=1e-9)
    for k, se in enumerate(r.std_errors.values()):
        for sign in (-1, 1):
            moved = best.copy()
            moved[k] += sign * 0.1 * se
            assert cost(moved) > at


def _solution(status, semi_axes):
    return GeometricSolution(center=(0.0, 0.0), semi_axes=semi_axes, angle=0.0, t=np.zeros(5), iterations=3,
                             status=status, message="m", cost=1.0)


def test_a_result_with_non_finite_semi_axes_is_a_conic_error():
    pts = TRUE.sample(5)
    with pytest.raises(ConicError):
        registry.iterative_result("geometric", pts, True, {}, _solution("max_iterations", (math.nan, 1.0)))
    none = registry.iterative_result("geometric", pts, True, {}, _solution("unbounded", (math.inf, 1.0)))
    assert none.ellipse is None and none.kind == "none"
    r = registry.iterative_result("geometric", pts, True, {}, _solution("converged", (3.0, 2.0)))
    assert r.ellipse.semi_axes == (3.0, 2.0) and r.conic.kind == "ellipse"


def test_fit_many_gives_the_single_fits_of_small_and_large_sets():
    """Lockstep runs turn no cos or sin, so together they are bit for bit the single fits of
    the general path (an option takes ``fit`` there; without one a small set takes the lean
    path, the same minimum to 1e-9); a set of many points is fitted alone, as its single fit."""
    rng = np.random.default_rng(5)
    sets = [_arc(int(n), 0.5, arc=float(rng.uniform(2, 6)), seed=int(k)) for k, n in
            enumerate(rng.integers(30, 200, 40))]
    sets.insert(7, _arc(6000, 1.0, seed=99))
    assert sum(map(len, sets)) > 4 * ellipse_distance.TURNED_FROM
    many = vf.fit_many(sets, "geometric")
    for r, pts in zip(many, sets):
        assert r.to_dict() == vf.fit(pts, "geometric", solver="lm").to_dict()
