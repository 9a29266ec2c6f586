"""Every documented start of the geometric fit (``init``: each closed-form method, or an Ellipse)
and both solvers reach the default's minimum on the README's sample, a short arc and the study's
samples where the default converges, and say so honestly.

Tolerances: the minimum's cost is sharply defined (starts agree on it to 1e-14), so costs must
agree to 1e-12. The ellipse is not: on a flat minimum (a short arc) the stopping rules fix it
only to about sqrt(1e-14 N) standard errors, and different starts stop 5e-8 of the major
semi-axis apart on ``SHORT_ARC``; 1e-6 of the major semi-axis (centre, semi-axes; the angle
weighted by (a - b) / a, its effect on the points) leaves a margin of 20 over that and is far
below any other minimum.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import visionfit as vf
from tests.conftest import sample_points

INITS = ("fitzgibbon", "paton", "rosin", "gander", "bookstein", "taubin", "hyper")

#: The README's Fitting sample.
README = vf.ellipse_points(center=(320, 240), semi_axes=(120, 45), angle=0.5, n=60,
                           t_range=(0.0, 2.5), noise=0.5, seed=1)
#: A short arc (one radian) with a flat minimum: plain Gauss-Newton reached it and then took
#: rounding-sized steps for ever (status "max_iterations" from fitzgibbon, bookstein, taubin).
SHORT_ARC = vf.ellipse_points(center=(0, 0), semi_axes=(60, 36), angle=0.1, n=60,
                              t_range=(3.0, 4.0), noise=0.2, seed=6)
#: The study's samples whose default geometric fit converges (ptsesp1 and 2 have no finite best ellipse).
STUDY = ("ptsexcen1", "ptsexcen2", "ptsfig2_2", "ptsinv1", "ptsinv2", "ptsruido1a", "ptsruido2a")
SETS = {"readme": README, "short arc": SHORT_ARC, **{name: sample_points(name) for name in STUDY}}

CONVERGED = ("step below xtol", "relative cost decrease below ftol", "no step lowers the cost further",
             "the cost stopped falling")


def _rough(e: vf.Ellipse) -> vf.Ellipse:
    """A start a little off ``e``: the centre by a tenth of the minor semi-axis, the axes by 5%,
    the angle by 0.05 b / a (its ends move by 5% of b)."""
    return vf.Ellipse((e.center[0] + 0.1 * e.b, e.center[1] - 0.1 * e.b), (1.05 * e.a, 0.95 * e.b),
                      e.angle + 0.05 * e.b / e.a)


def _assert_honestly_converged(r, max_iter=200):
    assert r.status == "converged" and r.converged, (r.status, r.iterations, r.message)
    assert 0 < r.iterations < max_iter
    assert r.message.startswith(CONVERGED), r.message


def _assert_same_minimum(r, default):
    e, d = r.ellipse, default.ellipse
    assert r.details["cost"] == pytest.approx(default.details["cost"], rel=1e-12)
    assert np.max(np.abs(np.subtract(e.center, d.center))) <= 1e-6 * d.a
    assert np.max(np.abs(np.subtract(e.semi_axes, d.semi_axes))) <= 1e-6 * d.a
    turn = (e.angle - d.angle + math.pi / 2) % math.pi - math.pi / 2
    assert abs(turn) * (d.a - d.b) / d.a <= 1e-6


def _starts(pts, default, solver):
    """The documented starts: every closed-form init, fitzgibbon's ellipse given as an Ellipse,
    and (LM, which damps its steps) a rough Ellipse near the default's answer."""
    starts = [*INITS, vf.fit(pts, "fitzgibbon", normalize=True).ellipse]
    return starts + [_rough(default.ellipse)] if solver == "lm" else starts


@pytest.mark.parametrize("solver", ["lm", "gn"])
@pytest.mark.parametrize("name", sorted(SETS))
def test_every_start_reaches_the_defaults_minimum(name, solver):
    pts = SETS[name]
    default = vf.fit(pts, "geometric")
    _assert_honestly_converged(default)
    for init in _starts(pts, default, solver):
        try:
            r = vf.fit(pts, "geometric", init=init, solver=solver)
        except vf.FitError as exc:                 # an explained failure: that start is no ellipse
            assert isinstance(init, str) and init != "fitzgibbon" and "not an ellipse" in str(exc)
            continue
        _assert_honestly_converged(r)
        _assert_same_minimum(r, default)


def test_the_readme_sample_from_each_init_in_fit_many_too():
    default = vf.fit(README, "geometric")
    for init in INITS:
        many = vf.fit_many([README, README[:40]], "geometric", init=init)
        _assert_honestly_converged(many[0])
        _assert_same_minimum(many[0], default)


def test_gauss_newton_stops_at_the_flat_minimum_and_an_early_stop_says_so():
    default = vf.fit(SHORT_ARC, "geometric")
    r = vf.fit(SHORT_ARC, "geometric", init="fitzgibbon", solver="gn")
    _assert_honestly_converged(r, max_iter=50)            # it went on to 200 before
    _assert_same_minimum(r, default)
    early = vf.fit(SHORT_ARC, "geometric", init="fitzgibbon", solver="gn", max_iter=3)
    assert early.status == "max_iterations" and not early.converged and early.iterations == 3
    assert early.details["cost"] > default.details["cost"] * (1 + 1e-9)   # not yet at the minimum
    assert "solver='lm'" in early.message              # what to do about it
    assert "solver" not in vf.fit(SHORT_ARC, "geometric", init="fitzgibbon", max_iter=3).message


def test_an_undamped_gauss_newton_run_off_says_so():
    """From a start 5% off in its angle, plain Gauss-Newton on this thin ellipse (1:11) overshoots
    to a semi-axis thousands of extents out, where LM from the same start finds the minimum."""
    e = vf.Ellipse((0, 0), (55, 5), 0.3)
    pts = vf.perturb(e.sample(40, 0.0, 3.0), 0.1, seed=2)
    start = vf.Ellipse(e.center, e.semi_axes, e.angle + 0.05)
    lm = vf.fit(pts, "geometric", init=start)
    _assert_honestly_converged(lm)
    gn = vf.fit(pts, "geometric", init=start, solver="gn")
    assert gn.status == "unbounded" and not gn.converged and "solver='lm'" in gn.message
    assert "solver" not in vf.fit(sample_points("ptsesp1"), "geometric").message     # LM's own: no hint
