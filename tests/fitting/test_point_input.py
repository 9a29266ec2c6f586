"""Point input: OpenCV contours are point sets; other shapes are refused by name."""

import cv2
import numpy as np
import pytest

import visionfit as vf


def _contour():
    image = np.zeros((200, 240), np.uint8)
    cv2.ellipse(image, ((120.0, 100.0), (150.0, 90.0), 30.0), 255, -1)
    contours, _ = cv2.findContours(image, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    return max(contours, key=len)


@pytest.mark.parametrize("dtype", [np.int32, np.float32])
def test_opencv_contours_are_fitted_as_their_points(dtype):
    contour = _contour().astype(dtype)
    assert contour.ndim == 3 and contour.shape[1:] == (1, 2)
    flat = contour.reshape(-1, 2)
    single = vf.fit(contour, "fitzgibbon")
    assert single.n_points == len(flat)
    assert np.allclose(single.conic.coeffs, vf.fit(flat, "fitzgibbon").conic.coeffs, rtol=1e-12)
    assert np.allclose(single.ellipse.semi_axes, (75, 45), atol=1.0)
    many = vf.fit_many([contour, flat, contour[:40]], "fitzgibbon")
    assert [r.status for r in many] == ["solved"] * 3
    assert np.allclose(many[0].ellipse.semi_axes, single.ellipse.semi_axes, rtol=1e-8)
    geometric = vf.fit_many([contour], "geometric")[0]
    assert geometric.status == "converged" and geometric.n_points == len(flat)
    cc = vf.crosscheck(contour, reference="fitzgibbon")
    assert cc.row("fitzgibbon").iou > 0.999999


@pytest.mark.parametrize("shape", [(30, 2, 1), (30, 3), (30, 1, 3), (2, 30), (30, 1, 1, 2), (30,)])
def test_other_shapes_are_refused_with_their_shape(shape):
    points = np.arange(np.prod(shape), dtype=float).reshape(shape)
    with pytest.raises(vf.FitError, match=r"shape \(N, 2\).*" + r"\(" + ", ".join(map(str, shape))):
        vf.fit(points)
    [r] = vf.fit_many([points])
    assert r.status == "error" and str(shape[0]) in r.message


@pytest.mark.parametrize("method", ["fitzgibbon", "hyper", "geometric", "jeffreys"])
def test_masked_points_are_refused_rather_than_fitted_as_they_are(method):
    # the mask was dropped: the masked point's value (here far off) was fitted, silently
    pts = vf.Ellipse((40, 30), (20, 8), 0.3).sample(30)
    masked = np.ma.masked_array(pts.copy(), mask=np.zeros(pts.shape, bool))
    masked.data[4], masked.mask[4] = (1e6, 1e6), True
    with pytest.raises(vf.FitError, match="masked"):
        vf.fit(masked, method)
    results = vf.fit_many([masked, pts], method)
    assert results[0].status == "error" and "masked" in results[0].message
    assert results[1].ellipse is not None and np.allclose(results[1].ellipse.semi_axes, (20, 8))
    unmasked = np.ma.masked_array(pts, mask=np.zeros(pts.shape, bool))
    assert np.allclose(vf.fit(unmasked, method).ellipse.semi_axes, (20, 8))
