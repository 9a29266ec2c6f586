import math

import cv2
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import minimize_scalar
from skimage.measure import EllipseModel

import visionfit as vf


def test_semi_axes_are_ordered_and_angle_wrapped():
    e = vf.Ellipse((0, 0), (2, 5), -0.25)
    assert e.semi_axes == (5.0, 2.0)
    assert e.angle == pytest.approx(math.pi / 2 - 0.25)
    assert 0 <= vf.Ellipse((0, 0), (5, 2), 7.0).angle < math.pi


@pytest.mark.parametrize("bad", [((0, 0), (0, 1), 0), ((0, 0), (-1, 1), 0), ((float("nan"), 0), (2, 1), 0)])
def test_invalid_ellipse(bad):
    with pytest.raises(vf.ConicError):
        vf.Ellipse(*bad)


def test_area_and_exact_perimeter():
    e = vf.Ellipse((0, 0), (5, 3), 0.4)
    assert e.area == pytest.approx(math.pi * 15)
    arc = quad(lambda t: math.hypot(5 * math.sin(t), 3 * math.cos(t)), 0, 2 * math.pi, epsabs=1e-13)[0]
    assert e.perimeter == pytest.approx(arc, rel=1e-12)
    assert vf.Ellipse((0, 0), (2, 2), 0).perimeter == pytest.approx(4 * math.pi, rel=1e-15)


@pytest.mark.parametrize("angle", [0.0, 0.3, 1.2, math.pi / 2, 2.9])
def test_opencv_round_trip_and_swap(angle):
    e = vf.Ellipse((10.5, -3.25), (8, 3), angle)
    assert _same(vf.Ellipse.from_opencv(e.to_opencv()), e)
    (cx, cy), (w, h), deg = e.to_opencv()
    swapped = vf.Ellipse.from_opencv(((cx, cy), (h, w), deg - 90))  # first axis the minor one
    assert _same(swapped, e)


def test_opencv_fit_converts_to_the_same_ellipse():
    e = vf.Ellipse((200.0, 120.0), (60, 25), 2.0)
    rect = cv2.fitEllipseDirect(e.sample(40).astype(np.float32))
    assert _same(vf.Ellipse.from_opencv(rect), e, tol=1e-4)


def test_skimage_round_trip_and_model():
    e = vf.Ellipse((1, 2), (6, 2), 0.7)
    assert _same(vf.Ellipse.from_skimage(e.to_skimage()), e)
    model = EllipseModel((1, 2), (2, 6), 0.7)  # first axis minor
    assert _same(vf.Ellipse.from_skimage(model), vf.Ellipse((1, 2), (6, 2), 0.7 + math.pi / 2))
    fitted = EllipseModel.from_estimate(e.sample(30))
    assert _same(vf.Ellipse.from_skimage(fitted), e, tol=1e-8)


def test_dict_round_trip():
    e = vf.Ellipse((1, 2), (6, 2), 0.7)
    assert vf.Ellipse.from_dict(e.to_dict()) == e


def test_sample_lies_on_the_ellipse():
    e = vf.Ellipse((1, 2), (6, 2), 0.7)
    assert np.max(e.distance(e.sample(100))) < 1e-12
    arc = e.sample(5, 0.0, 1.0)
    assert len(arc) == 5 and np.allclose(arc[-1], e.point_at(1.0))


def _reference_distance(e, p):
    u = e.to_local(p)[0]
    f = lambda t: math.hypot(e.a * math.cos(t) - u[0], e.b * math.sin(t) - u[1])
    ts = np.linspace(0, 2 * math.pi, 4001)
    t0 = ts[np.argmin(np.hypot(e.a * np.cos(ts) - u[0], e.b * np.sin(ts) - u[1]))]
    r = minimize_scalar(f, bounds=(t0 - 0.01, t0 + 0.01), method="bounded", options={"xatol": 1e-12})
    return min(r.fun, f(t0))


@pytest.mark.parametrize("axes", [(5, 2), (100, 1), (3, 3), (1000, 0.5)])
def test_distance_matches_a_dense_reference(axes, rng):
    e = vf.Ellipse((0.5, -1.0), axes, 0.3)
    pts = np.vstack([rng.normal(0, axes[0], (15, 2)) + e.center,
                     rng.normal(0, 1e-6 * axes[0], (5, 2)) + e.center,  # near the centre
                     e.sample(10) * 1.001 - np.asarray(e.center) * 0.001])
    d = e.distance(pts)
    ref = np.array([_reference_distance(e, p[None]) for p in pts])
    assert np.max(np.abs(d - ref)) <= 1e-8 * axes[0]


def test_distance_near_the_centre_of_a_thin_ellipse():
    e = vf.Ellipse((0, 0), (10, 1), 0)
    d = e.distance([[1e-9, 1e-12], [0, 0], [3, 0]])
    assert d == pytest.approx([1.0, 1.0, math.sqrt(1 - 9 / 99)], rel=1e-12)


def _raster_iou(e1, e2, n=1500):
    lo = np.minimum(np.array(e1.center) - e1.a, np.array(e2.center) - e2.a)
    hi = np.maximum(np.array(e1.center) + e1.a, np.array(e2.center) + e2.a)
    xs = np.linspace(lo[0], hi[0], n)
    ys = np.linspace(lo[1], hi[1], n)
    grid = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
    i1, i2 = e1.contains(grid), e2.contains(grid)
    return np.sum(i1 & i2) / np.sum(i1 | i2)


@pytest.mark.parametrize(
    "e2",
    [
        vf.Ellipse((1, 0.5), (5, 3), 0.2),
        vf.Ellipse((2, 1), (4, 1), 1.3),  # four crossings
        vf.Ellipse((0, 0), (2, 1), 0.0),  # inside
        vf.Ellipse((30, 0), (2, 1), 0.0),  # apart
    ],
)
def test_iou_matches_rasterisation(e2):
    e1 = vf.Ellipse((0, 0), (5, 3), 0.0)
    assert e1.iou(e2) == pytest.approx(_raster_iou(e1, e2), abs=3e-3)
    assert e1.iou(e2) == pytest.approx(e2.iou(e1), abs=1e-12)


def test_iou_exact_cases():
    e = vf.Ellipse((3, 4), (5, 2), 0.5)
    assert e.iou(e) == pytest.approx(1.0)
    inner = vf.Ellipse((3, 4), (2.5, 1), 0.5)
    assert e.iou(inner) == pytest.approx(0.25, abs=1e-12)
    ring = vf.Ellipse((3, 4), (5.5, 2.5), 0.5)
    assert e.iou(ring) == pytest.approx(10 / 13.75, abs=1e-12)


def _same(e1, e2, tol=1e-12):
    scale = max(e1.a, 1.0)
    same_angle = abs(math.remainder(e1.angle - e2.angle, math.pi)) <= tol * 10
    return (np.allclose(e1.center, e2.center, atol=tol * scale)
            and np.allclose(e1.semi_axes, e2.semi_axes, atol=tol * scale) and same_angle)


@pytest.mark.parametrize("args, says", [
    (((0,), (1, 1), 0), "centre must be two numbers"),
    (("ab", (1, 1), 0), "centre must be two numbers"),
    ((None, (1, 1), 0), "centre must be two numbers"),
    (((0, 0), (1, 1, 1), 0), "semi-axes must be two numbers"),
    (((0, 0), ([1], 1), 0), "semi-axes must be two real numbers"),
    (((0, 0), (1, 1j), 0), "semi-axes must be two real numbers"),
    (((0, 0), (2, 1), "x"), "angle must be a real number"),
    (((0, 0), (2, 1), None), "angle must be a real number"),
])
def test_malformed_ellipse_arguments_are_conic_errors(args, says):
    with pytest.raises(vf.ConicError, match=says):
        vf.Ellipse(*args)


@pytest.mark.parametrize("call, says", [
    (lambda: vf.Ellipse.from_opencv(((1, 2), 3)), "RotatedRect"),
    (lambda: vf.Ellipse.from_opencv(((1, 2), (3, "w"), 0)), "RotatedRect size"),
    (lambda: vf.Ellipse.from_opencv(((1, 2), (3, 4), "x")), "RotatedRect angle"),
    (lambda: vf.Ellipse.from_skimage((1, 2)), "axis_lengths"),
    (lambda: vf.Ellipse.from_dict({"center": (0, 0)}), "'center', 'semi_axes' and 'angle'"),
    (lambda: vf.Ellipse.from_dict(None), "'center', 'semi_axes' and 'angle'"),
    (lambda: vf.Ellipse((0, 0), (2, 1), 0).distance("ab"), "points must be real numbers"),
    (lambda: vf.Ellipse((0, 0), (2, 1), 0).contains([[1, 2, 3]]), r"shape \(1, 3\)"),
    (lambda: vf.Ellipse((0, 0), (2, 1), 0).closest_points([[1j, 2]]), "points must be real numbers"),
    (lambda: vf.Ellipse((0, 0), (2, 1), 0).point_at("t"), "parameter values"),
    (lambda: vf.Ellipse((0, 0), (2, 1), 0).iou((0, 0)), "another Ellipse"),
    (lambda: vf.Conic([1, 0, 1, 0, 0, -1]).evaluate([1, 2, 3]), r"shape \(3,\)"),
    (lambda: vf.Conic([1, 0, 1, 0, 0, -1]).transformed(np.eye(2)), "3x3"),
    (lambda: vf.Conic([1, 0, 1, 0, 0, -1]).transformed(np.zeros((3, 3))), "singular"),
])
def test_malformed_method_arguments_are_conic_errors(call, says):
    with pytest.raises(vf.ConicError, match=says):
        call()


def test_contours_and_single_points_still_work():
    e = vf.Ellipse((0, 0), (2, 1), 0)
    assert e.distance(np.array([[[3.0, 0.0]], [[0.0, 3.0]]])) == pytest.approx([1.0, 2.0])
    assert e.distance((3.0, 0.0)) == pytest.approx([1.0])
