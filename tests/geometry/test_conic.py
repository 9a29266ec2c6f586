import math

import numpy as np
import pytest

import visionfit as vf
from visionfit.geometry.conic_algebra import similarity_matrix


def test_axis_aligned_ellipse_geometry():
    c = vf.Conic([1, 0, 4, 0, 0, -4])  # x^2/4 + y^2 = 1
    center, axes, angle = c.geometry
    assert c.kind == "ellipse"
    assert center == pytest.approx((0, 0), abs=1e-15)
    assert axes == pytest.approx((2, 1), rel=1e-15)
    assert angle == pytest.approx(0.0, abs=1e-15)
    assert c.eccentricity == pytest.approx(math.sqrt(3) / 2, rel=1e-15)


def test_major_axis_along_y_turns_the_angle():
    c = vf.Conic([4, 0, 1, 0, 0, -4])  # x^2 + y^2/4 = 1
    _, axes, angle = c.geometry
    assert axes == pytest.approx((2, 1))
    assert angle == pytest.approx(math.pi / 2)


def test_rotated_shifted_ellipse_round_trips_through_its_conic():
    e = vf.Ellipse((3.5, -2.0), (7.0, 2.5), 2.3)
    center, axes, angle = e.to_conic().geometry
    assert center == pytest.approx(e.center, abs=1e-12)
    assert axes == pytest.approx(e.semi_axes, rel=1e-12)
    assert angle == pytest.approx(e.angle, abs=1e-12)


def test_the_conic_vanishes_on_the_ellipse():
    e = vf.Ellipse((1500, 900), (120, 45), 1.1)
    c = e.to_conic()
    assert np.max(np.abs(c.evaluate(e.sample(50)))) < 1e-9
    assert c.evaluate([e.center])[0] == pytest.approx(-1.0)


@pytest.mark.parametrize(
    "coeffs, kind",
    [
        ([1, 0, -1, 0, 0, -1], "hyperbola"),  # x^2 - y^2 = 1
        ([1, 0, 0, 0, -1, 0], "parabola"),  # y = x^2
        ([1, 0, -1, 0, 0, 0], "degenerate"),  # line pair x = +-y
        ([0, 1, 0, 0, 0, 0], "degenerate"),  # xy = 0
        ([1, 0, 1, 0, 0, 1], "degenerate"),  # no real points
        ([1, 0, 1, 0, 0, 0], "degenerate"),  # a single point
        ([1, 0, 1, 0, 0, -1], "ellipse"),
    ],
)
def test_classification(coeffs, kind):
    assert vf.Conic(coeffs).kind == kind


def test_classification_is_scale_aware():
    tiny = vf.Ellipse((1e-6, 2e-6), (3e-7, 1e-7), 0.2).to_conic()
    far = vf.Ellipse((5e5, -3e5), (10.0, 4.0), 0.2).to_conic()
    assert tiny.kind == "ellipse" and far.kind == "ellipse"
    assert far.semi_axes == pytest.approx((10.0, 4.0), rel=1e-9)


def test_hyperbola_geometry_names_the_transverse_axis():
    # rotate x^2/9 - y^2/4 = 1 by 0.5 rad and move it to (2, 1)
    H = similarity_matrix((2, 1), 1.0, 0.5)
    c = vf.Conic([1 / 9, 0, -1 / 4, 0, 0, -1]).transformed(np.linalg.inv(H))
    center, axes, angle = c.geometry
    assert c.kind == "hyperbola"
    assert center == pytest.approx((2, 1))
    assert axes == pytest.approx((3, 2))
    assert angle == pytest.approx(0.5)
    assert c.eccentricity == pytest.approx(math.sqrt(13) / 3)


def test_rotation_invariants():
    c = vf.Ellipse((1, 2), (5, 3), 0.3).to_conic()
    H = similarity_matrix((0, 0), 1.0, 1.1)
    r = c.transformed(H)
    assert r.trace == pytest.approx(c.trace)
    assert r.discriminant == pytest.approx(c.discriminant)
    assert r.bookstein_norm == pytest.approx(c.bookstein_norm)


def test_geometry_of_a_non_central_conic_is_an_error():
    with pytest.raises(vf.ConicError, match="parabola"):
        vf.Conic([1, 0, 0, 0, -1, 0]).geometry
    with pytest.raises(vf.ConicError, match="not an ellipse"):
        vf.Conic([1, 0, -1, 0, 0, -1]).to_ellipse()


@pytest.mark.parametrize("bad", [[1, 2, 3], [0] * 6, [1, 0, 1, 0, 0, float("nan")]])
def test_bad_coefficients(bad):
    with pytest.raises(vf.ConicError):
        vf.Conic(bad)


@pytest.mark.parametrize("coeffs, options, says", [
    ("abcdef", {}, "six real numbers"),
    ([1, 0, 1, 0, 0, "x"], {}, "six real numbers"),
    ([1, 0, 1, 0, 0, 1j], {}, "six real numbers"),
    ([1, 0, 1, 0, 0, object()], {}, "six real numbers"),
    ([1, 2], {}, "6 coefficients"),
    ([1, 0, 1, 0, 0, -1], {"origin": (0,)}, "origin must be two numbers"),
    ([1, 0, 1, 0, 0, -1], {"origin": "ab"}, "origin must be two numbers"),
    ([1, 0, 1, 0, 0, -1], {"scale": "x"}, "scale must be a real number"),
    ([1, 0, 1, 0, 0, -1], {"scale": None}, "scale must be a real number"),
])
def test_malformed_conic_arguments_are_conic_errors(coeffs, options, says):
    with pytest.raises(vf.ConicError, match=says):
        vf.Conic(coeffs, **options)
