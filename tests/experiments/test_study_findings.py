"""The study's qualitative findings on its own point sets (DESIGN.md section 3)."""

import math

import numpy as np
import pytest

import visionfit as vf
from tests.conftest import sample_points
from visionfit.geometry.points import change_axes, translate

ALGEBRAIC = ["paton", "rosin", "gander", "bookstein", "fitzgibbon"]


def _shape(result):
    return np.array([*result.conic.semi_axes, result.conic.eccentricity])


def _moved(name):
    """The study's second versions: ptsinv1 with (-6, +6) added to every point (as its README
    says); ptsinv2 in axes with the origin at (7, 7), turned by pi/4."""
    pts = sample_points(name)
    return pts, (translate(pts, (-6, 6)) if name == "ptsinv1" else change_axes(pts, (7, 7), math.pi / 4))


@pytest.mark.parametrize("name", ["ptsinv1", "ptsinv2"])
def test_invariance(name):
    pts, moved = _moved(name)
    for method in vf.METHODS:
        before, after = _shape(vf.fit(pts, method)), _shape(vf.fit(moved, method))
        if method in vf.INVARIANT_METHODS:
            # the iterative fits stop once the cost falls by less than ftol = 1e-14 (relative) a
            # step, which pins the parameters of this flat minimum to about sqrt(1e-14) = 1e-7
            tol = 1e-7 if method in ("geometric", "sampson", "jeffreys") else 1e-8
            assert after == pytest.approx(before, rel=tol), method
        else:
            assert np.max(np.abs(after - before) / before) > 1e-3, method


def test_the_invariant_methods_also_keep_the_centre_in_place():
    pts = sample_points("ptsinv2")
    moved = change_axes(pts, (7, 7), math.pi / 4)
    for method in vf.INVARIANT_METHODS:
        c_before = np.array(vf.fit(pts, method).ellipse.center)
        c_after = np.array(vf.fit(moved, method).ellipse.center)
        assert change_axes(c_before[None], (7, 7), math.pi / 4)[0] == pytest.approx(c_after, abs=1e-8)


def test_specificity_hyperbola_shaped_points():
    pts = sample_points("ptsesp1")
    for method in ["paton", "rosin", "gander", "bookstein"]:
        r = vf.fit(pts, method)
        assert r.kind == "hyperbola", method
        assert r.rms_orthogonal < 0.25  # the hyperbola follows the points
    assert vf.fit(pts, "fitzgibbon").kind == "ellipse"
    g = vf.fit(pts, "geometric")
    assert g.status == "unbounded" and not g.converged and g.ellipse is None
    assert vf.fit(pts, "geometric", solver="gn").status == "unbounded"


def test_specificity_very_elongated_points():
    pts = sample_points("ptsesp2")
    assert vf.fit(pts, "fitzgibbon").kind == "ellipse"
    for method in ["paton", "rosin", "gander", "bookstein"]:
        assert vf.fit(pts, method).kind == "hyperbola", method
    for solver in ["lm", "gn"]:
        g = vf.fit(pts, "geometric", solver=solver)
        assert g.status == "unbounded" and not g.converged, solver


def test_eccentricity_thin_ellipse():
    pts = sample_points("ptsexcen1")
    fits = {m: vf.fit(pts, m) for m in vf.METHODS}
    assert fits["rosin"].kind == "hyperbola"
    others = [fits[m].ellipse.a for m in ["paton", "gander", "bookstein", "geometric"]]
    assert fits["fitzgibbon"].ellipse.a < 0.7 * min(others)


def test_eccentricity_high_curvature_end():
    pts = sample_points("ptsexcen2")
    fits = {m: vf.fit(pts, m) for m in vf.METHODS}
    g = fits["geometric"]
    assert g.status == "converged"
    for m in ALGEBRAIC:
        assert g.ellipse.eccentricity > fits[m].ellipse.eccentricity, m
        assert g.rms_orthogonal < fits[m].rms_orthogonal, m


@pytest.mark.parametrize("name, coeffs, axes", [
    ("ptsruido1a", [29, -42, 29, 0, 0, -800], (10, 4)),
    ("ptsruido2a", [74, -140, 74, 0, 0, -576], (12, 2)),
])
def test_noise_reference_sets_lie_on_their_conics(name, coeffs, axes):
    pts = sample_points(name)
    reference = vf.Conic(coeffs)
    assert reference.semi_axes == pytest.approx(axes)
    for method in vf.METHODS:
        assert vf.fit(pts, method).ellipse.semi_axes == pytest.approx(axes, abs=2e-5), method
