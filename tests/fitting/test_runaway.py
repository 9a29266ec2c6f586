"""One rule for a finite best ellipse, shared by every iterative method, and rigid-motion
invariance on short noisy arcs (where the Sampson cost used to stop anywhere along a valley)."""

import math

import numpy as np
import pytest

import visionfit as vf
from visionfit.fitting.runaway import SUSPECT_EXTENTS, data_extent
from visionfit.io.samples import samples_dir

ITERATIVE = ("geometric", "sampson", "jeffreys")


def _crossing_lines():
    rng = np.random.default_rng(0)
    x = rng.uniform(-5, 5, 30)
    s = rng.choice([-1.0, 1.0], 30)
    return np.c_[x, s * 0.7 * x + 1]


@pytest.mark.parametrize("method", ITERATIVE)
def test_two_crossing_lines_have_no_finite_best_ellipse(method):
    r = vf.fit(_crossing_lines(), method)
    assert r.status == "unbounded" and r.kind == "none" and r.ellipse is None
    assert not r.converged and "no finite best ellipse" in r.message


@pytest.mark.parametrize("name", ["ptsesp1", "ptsesp2"])
@pytest.mark.parametrize("method", ITERATIVE)
def test_no_ellipse_far_beyond_the_data_on_the_hyperbola_samples(name, method):
    pts = vf.load_points(samples_dir() / "points" / f"{name}.txt")
    assert vf.fit(pts, "geometric").status == "unbounded"
    r = vf.fit(pts, method)
    if method != "jeffreys":                 # the Jeffreys penalty may hold a finite ellipse
        assert r.status == "unbounded"
    if r.ellipse is not None:
        assert r.ellipse.a <= SUSPECT_EXTENTS * data_extent(pts)


def _short_noisy_arc(seed):
    return vf.ellipse_points(center=(0, 0), semi_axes=(2.64, 1.584), angle=0.3, n=21,
                             t_range=(0, math.pi / 2), noise=0.2, seed=seed)


def _moved(pts, angle, shift):
    return vf.translate(vf.rotate(pts, angle), shift)


def _tolerance(r):
    """How far two answers may differ: a thousandth of the smallest standard error of an
    iterative fit (which stops at a tolerance); for a closed-form fit 1e-7 of the major
    semi-axis (raw fits lose up to 5e-8 to rounding within the offset guard)."""
    if r.std_errors:
        return 1e-3 * min(r.std_errors[k] for k in ("cx", "cy", "a", "b"))
    return 1e-7 * r.ellipse.a


def _agree(r1, r2):
    assert r1.status == r2.status
    if r1.ellipse is None:
        assert r2.ellipse is None
        return None
    e1, e2 = r1.ellipse, r2.ellipse
    np.testing.assert_allclose(e2.semi_axes, e1.semi_axes, rtol=0, atol=_tolerance(r1))
    return e1, e2, _tolerance(r1)


@pytest.mark.parametrize("method", vf.INVARIANT_METHODS)
def test_invariant_methods_are_invariant_on_short_noisy_arcs(method):
    motions = [(1.0, (0.0, 0.0)), (2.5, (300.0, -120.0)), (-0.7, (-45.0, 250.0))]
    for seed in (1, 4, 9, 33, 38):
        pts = _short_noisy_arc(seed)
        base = vf.fit(pts, method)
        for angle, shift in motions:
            moved = vf.fit(_moved(pts, angle, shift), method)
            agreed = _agree(base, moved)
            if agreed:
                e1, e2, tolerance = agreed
                expected = _moved(np.array([e1.center]), angle, shift)[0]
                assert math.dist(e2.center, expected) <= tolerance * math.sqrt(2)


def test_a_sampson_fit_stopped_along_the_valley_is_not_converged():
    """Seed 4: the Sampson cost keeps falling as the ellipse grows; it stopped at a = 152
    or a = 132 depending on the rotation, both 'converged'."""
    pts = _short_noisy_arc(4)
    for angle in (0.0, 1.0):
        assert vf.fit(vf.rotate(pts, angle), "sampson").status == "unbounded"
