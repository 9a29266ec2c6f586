import json
import math
import re
import warnings

import numpy as np
import pytest

import visionfit as vf
from visionfit.cross_check import PEERS, crosscheck, crosscheck_table


def test_known_relations_on_noisy_partial_data(rng):
    for _ in range(10):
        true = vf.Ellipse(rng.uniform(100, 500, 2), rng.uniform([50, 15], [150, 45]), rng.uniform(0, math.pi))
        t0 = rng.uniform(0, 6)
        pts = true.sample(60, t0, t0 + rng.uniform(2, 5)) + rng.normal(0, 1.0, (60, 2))
        cc = crosscheck(pts.astype(np.float32).astype(float), reference="fitzgibbon")
        # fitzgibbon = cv2.fitEllipseDirect = skimage.EllipseModel (the same direct method)
        for peer in ("cv2.fitEllipseDirect", "skimage.EllipseModel"):
            row = cc.row(peer)
            assert row.center_distance < 1e-4 * true.a
            assert max(abs(d) for d in row.semi_axis_differences) < 1e-4 * true.a
            assert row.iou > 1 - 1e-5
        assert cc.row("fitzgibbon").iou == pytest.approx(1.0)


def test_cv2_fitellipse_differs_on_partial_noisy_data(rng):
    true = vf.Ellipse((300, 200), (120, 40), 0.4)
    pts = true.sample(50, 0, 2.0) + rng.normal(0, 1.5, (50, 2))
    cc = crosscheck(pts, reference="fitzgibbon")
    assert cc.row("cv2.fitEllipse").center_distance > 0.1
    assert cc.row("geometric").rms_distance <= min(r.rms_distance for r in cc.rows if r.rms_distance) + 1e-9


def test_every_row_is_present_and_serialises():
    pts = vf.Ellipse((50, 40), (30, 12), 0.5).sample(40, 0, 3)
    cc = crosscheck(pts)
    assert [r.name for r in cc.rows] == list(vf.METHODS) + list(PEERS)
    d = json.loads(json.dumps(cc.to_dict()))
    assert d["reference"] == "geometric" and len(d["rows"]) == len(cc.rows)
    assert "cv2.fitEllipseAMS" in crosscheck_table(cc)


def test_angle_is_not_compared_for_near_circles():
    pts = vf.Ellipse((10, 10), (5, 4.99), 0.3).sample(30) + 0.001 * np.sin(np.arange(30))[:, None]
    row = crosscheck(pts).row("cv2.fitEllipse")
    assert row.angle_difference is None and "near-circle" in row.note


def test_a_method_without_an_ellipse_gets_a_row_not_an_exception():
    from tests.conftest import sample_points

    cc = crosscheck(sample_points("ptsesp1"), reference="fitzgibbon")
    assert cc.row("paton").kind == "hyperbola" and cc.row("paton").ellipse is None
    geo = cc.row("geometric")
    assert geo.ellipse is None and "unbounded" in geo.note


def test_bad_input():
    with pytest.raises(vf.FitError):
        crosscheck([[0, 0], [1, 1]])
    with pytest.raises(vf.FitError, match="unknown reference"):
        crosscheck(vf.Ellipse((0, 0), (2, 1), 0).sample(10), reference="ransac")


def test_a_reference_without_an_ellipse_falls_back_and_says_so():
    from tests.conftest import sample_points

    cc = crosscheck(sample_points("ptsesp1"))          # the default reference, geometric, is unbounded here
    assert cc.requested_reference == "geometric" and cc.reference == "fitzgibbon"
    assert "geometric gave no ellipse" in cc.reference_note and "unbounded" in cc.reference_note
    # the difference columns are filled, measured from the fallback
    assert cc.row("cv2.fitEllipseDirect").iou > 0.999 and cc.row("cv2.fitEllipse").center_distance > 0.1
    assert "compared with fitzgibbon instead" in crosscheck_table(cc)
    d = cc.to_dict()
    assert d["reference"] == "fitzgibbon" and d["requested_reference"] == "geometric"
    hyperbola = crosscheck(sample_points("ptsesp1"), reference="paton")
    assert hyperbola.reference == "fitzgibbon" and "hyperbola" in hyperbola.reference_note


def test_a_reference_with_an_ellipse_is_kept():
    cc = crosscheck(vf.Ellipse((50, 40), (30, 12), 0.5).sample(40, 0, 3))
    assert cc.reference == "geometric" and cc.requested_reference == "" and "requested_reference" not in cc.to_dict()


def test_a_peer_that_fails_on_near_degenerate_points_gets_a_row_saying_so():
    # scikit-image's EllipseModel raised TypeError (a complex angle) on these, out of crosscheck
    pts = [[0, 0], [1e-10, 0], [2e-10, 0], [3e-10, 0], [1e-10, 5e-10]]
    row = vf.crosscheck(pts).row("skimage.EllipseModel")
    assert row.ellipse is None and row.error.startswith("skimage.EllipseModel failed")


def test_points_beyond_float32_give_opencv_rows_that_say_so_without_warnings():
    # they were cast to float32 infinities: an "overflow in cast" warning on stderr, then NaN rows
    pts = vf.Ellipse((0, 0), (1e40, 5e39), 0.3).sample(40)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check = vf.crosscheck(pts)
    for name in ("cv2.fitEllipse", "cv2.fitEllipseDirect", "cv2.fitEllipseAMS"):
        assert check.row(name).ellipse is None and "beyond its range" in check.row(name).error
    assert np.allclose(check.row("skimage.EllipseModel").ellipse.semi_axes, (1e40, 5e39), rtol=1e-6)


def test_scikit_images_floating_point_warnings_stay_off_stderr():
    # nearly collinear points made EllipseModel warn "divide by zero" and "overflow" (four stderr lines)
    x = np.arange(20.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        row = vf.crosscheck(np.c_[x, 1e-9 * np.sin(x)]).row("skimage.EllipseModel")
    assert row.ellipse is None and row.error


@pytest.mark.parametrize("methods, words", [(["nosuch"], "unknown methods ['nosuch']"), ("paton", "a list of method"),
                                            (3, "a list of method")])
def test_methods_must_be_a_list_of_known_names(methods, words):
    # a string was taken letter by letter, and unknown names became rows (or "unknown reference")
    with pytest.raises(vf.FitError, match=re.escape(words)):
        crosscheck(vf.Ellipse((0, 0), (5, 3), 0).sample(20), methods=methods)
    assert [r.name for r in crosscheck(vf.Ellipse((0, 0), (5, 3), 0).sample(20), reference="taubin",
                                       methods=("taubin",)).rows] == ["taubin", *PEERS]


@pytest.mark.parametrize("bad", [None, {}, "table"])
def test_crosscheck_table_of_something_else_is_a_fit_error(bad):
    with pytest.raises(vf.FitError, match="needs a CrossCheck"):
        crosscheck_table(bad)
