"""Points exactly on a circle, for every method; jeffreys converging within its default budget."""

import math

import numpy as np
import pytest

import visionfit as vf
from visionfit.io.samples import samples_dir


def _circles():
    out = {}
    for n in (5, 6, 8, 12, 50):
        t = np.linspace(0, 2 * math.pi, n, endpoint=False)
        out[f"{n} even"] = ((3.0, 4.0), math.sqrt(20), np.column_stack([3 + math.sqrt(20) * np.cos(t),
                                                                       4 + math.sqrt(20) * np.sin(t)]))
    octagon = np.array([[2, 4], [4, 2], [4, -2], [2, -4], [-2, -4], [-4, -2], [-4, 2], [-2, 4]], float)
    out["octagon"] = ((0.0, 0.0), math.sqrt(20), octagon)
    return out


CIRCLES = _circles()


@pytest.mark.parametrize("method", vf.METHODS)
@pytest.mark.parametrize("name", sorted(CIRCLES))
def test_every_method_returns_the_circle(method, name):
    center, radius, pts = CIRCLES[name]
    r = vf.fit(pts, method)
    assert r.kind == "ellipse" and r.status in ("solved", "converged")
    assert math.dist(r.ellipse.center, center) <= 1e-9 * radius
    np.testing.assert_allclose(r.ellipse.semi_axes, (radius, radius), rtol=1e-9)
    [many] = vf.fit_many([pts], method)
    np.testing.assert_allclose(many.ellipse.semi_axes, (radius, radius), rtol=1e-9)


def _sample_sets():
    return {path.stem: vf.load_points(path) for path in sorted((samples_dir() / "points").glob("*.txt"))}


@pytest.mark.parametrize("name", [n for n in sorted(_sample_sets()) if not n.startswith("ptsesp")])
def test_jeffreys_converges_on_the_shipped_sets_within_its_default_budget(name):
    pts = _sample_sets()[name]
    r = vf.fit(pts, "jeffreys")
    assert r.status == "converged" and r.iterations < 200
    patient = vf.fit(pts, "jeffreys", max_iter=1000)
    assert patient.status == "converged"
    scale = max(patient.ellipse.semi_axes)
    assert math.dist(r.ellipse.center, patient.ellipse.center) <= 1e-5 * scale
    np.testing.assert_allclose(r.ellipse.semi_axes, patient.ellipse.semi_axes, rtol=1e-5, atol=1e-5 * scale)
