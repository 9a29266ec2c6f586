"""visionfit.detect: input handling, pipeline steps, accuracy on synthetic scenes, real photographs."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.optimize import linear_sum_assignment

import visionfit
from visionfit import Detection, Ellipse, ImageError, ParameterError, VisionfitError, detect
from visionfit.bench.scenes import FAMILIES, coverage, grid_ellipses, make_scene, paint, paint_ring
from visionfit.detection.arcs import find_arcs
from visionfit.detection.edges import detect_edges
from visionfit.io.images import to_gray
from visionfit.io.samples import samples_dir


def disc_image(ellipse=Ellipse((60.3, 50.7), (30, 18), 0.4), shape=(100, 120), inside=200.0, outside=40.0):
    img = np.full(shape, outside, np.float32)
    paint(img, ellipse, inside)
    return img


def matches(found, truth, threshold=0.8):
    """One-to-one matches at IoU >= threshold (as in scripts/bench_detect.py)."""
    if not found or not truth:
        return []
    iou = np.array([[f.iou(t) if math.dist(f.center, t.center) < f.a + t.a else 0.0 for t in truth]
                    for f in found])
    ok = iou >= threshold
    rows, cols = linear_sum_assignment(-(ok + 1e-3 * iou))
    return [(found[r], truth[c]) for r, c in zip(rows, cols) if ok[r, c]]


# --- input ------------------------------------------------------------------------------
@pytest.mark.parametrize("convert", [
    lambda g: g.astype(np.uint8),
    lambda g: (g.astype(np.uint16) * 257),
    lambda g: g / 255.0,
    lambda g: g * 1000.0 - 5e4,
    lambda g: np.dstack([g, g, g]).astype(np.uint8),
    lambda g: np.dstack([g, g, g, np.full_like(g, 255)]).astype(np.uint8),
    lambda g: g[:, :, None].astype(np.float32),
])
def test_accepts_gray_rgb_rgba_and_any_numeric_range(convert):
    truth = Ellipse((60.3, 50.7), (30, 18), 0.4)
    found = detect(convert(disc_image(truth)))
    assert len(found) == 1
    assert found[0].ellipse.iou(truth) > 0.99


def test_bool_image_and_path(tmp_path):
    truth = Ellipse((60.3, 50.7), (30, 18), 0.4)
    mask = disc_image(truth) > 120
    assert detect(mask)[0].ellipse.iou(truth) > 0.97
    path = tmp_path / "disc.png"
    rgb = np.dstack([disc_image(truth)] * 3).astype(np.uint8)
    rgb[..., 0] = 0      # colour image: cv2 reads it as BGR, visionfit must convert
    cv2.imwrite(str(path), rgb[:, :, ::-1])
    assert detect(path)[0].ellipse.iou(truth) > 0.99
    assert detect(str(path))[0].ellipse.iou(truth) > 0.99


def test_rgb_arrays_are_read_as_rgb():
    img = np.zeros((2, 2, 3), np.uint8)
    img[0, 0, 0] = 255     # red
    img[0, 1, 2] = 255     # blue; the rest black
    gray = to_gray(img)    # stretched: black 0, the brightest (red, luma weight 0.299) 255
    assert gray[0, 0] == 255 and gray[1, 1] == 0
    assert gray[0, 1] == pytest.approx(255 * 0.114 / 0.299, rel=1e-5)


@pytest.mark.parametrize("image, message", [
    (np.zeros((0, 10)), "empty"),
    (np.zeros((10, 0, 3)), "empty"),
    (np.zeros(10), "shape"),
    (np.zeros((4, 4, 4, 4)), "shape"),
    (np.zeros((10, 10, 5)), "channels"),
    (np.full((20, 20), np.nan), "no finite"),
    (np.where(np.eye(20) > 0, np.nan, 1.0), "NaN"),
    (np.full((20, 20), np.inf), "no finite"),
    (np.array([["a", "b"], ["c", "d"]]), "dtype"),
    (np.ones((10, 10), dtype=complex), "dtype"),
    (np.array([[None, 1], [2, 3]], dtype=object), "dtype"),
    ([[1, 2], [3]], "not an array"),
    (b"\x89PNG", "bytes"),
])
def test_bad_arrays_raise_image_error(image, message):
    with pytest.raises(ImageError, match=message):
        detect(image)


def test_bad_files_raise_image_error(tmp_path):
    with pytest.raises(ImageError, match="not found"):
        detect(tmp_path / "missing.png")
    with pytest.raises(ImageError, match="not a file"):
        detect(tmp_path)
    text = tmp_path / "notes.png"
    text.write_text("this is not an image")
    with pytest.raises(ImageError, match="cannot read"):
        detect(text)
    empty = tmp_path / "empty.jpg"
    empty.write_bytes(b"")
    with pytest.raises(ImageError, match="cannot read"):
        detect(empty)


@pytest.mark.parametrize("image", [np.zeros((50, 50)), np.full((30, 40, 3), 7, np.uint8),
                                   np.ones((5, 5)), np.array([[0, 255]], np.uint8), np.ones((1, 1))])
def test_constant_and_tiny_images_give_no_detections(image):
    assert detect(image) == []


@pytest.mark.parametrize("params, message", [
    ({"min_axis": -1}, "positive"), ({"min_score": 2}, "min_score"), ({"fitter": "magic"}, "fitter"),
    ({"max_axis": 2}, "smaller"), ({"sigma": "x"}, "number"), ({"colour": 1}, "unknown"),
    ({"thresholds": (5, 1)}, "thresholds"), ({"angle_tolerance": 95}, "angle"),
    ({"max_fit_points": 2}, "max_fit_points"), ({"tolerance": float("nan")}, "finite"),
])
def test_bad_parameters_raise_parameter_error(params, message):
    with pytest.raises(ParameterError, match=message):
        detect(disc_image(), **params)


odd_dtypes = st.sampled_from([np.uint8, np.int8, np.uint16, np.int16, np.int32, np.int64, np.uint64,
                              np.float16, np.float32, np.float64, np.bool_])
odd_shapes = st.one_of(hnp.array_shapes(min_dims=1, max_dims=4, min_side=0, max_side=40),
                       st.tuples(st.integers(0, 40), st.integers(0, 40), st.integers(1, 6)))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(hnp.arrays(odd_dtypes, odd_shapes, elements=None))
def test_random_arrays_never_raise_anything_but_visionfit_errors(image):
    try:
        result = detect(image)
    except VisionfitError:
        return
    assert isinstance(result, list)
    assert all(isinstance(d, Detection) for d in result)


# --- pipeline steps --------------------------------------------------------------------
def test_sub_pixel_edges_of_a_straight_step_and_a_disc():
    errors = []
    for covered in np.linspace(0.05, 0.95, 10):
        img = np.zeros((40, 60), np.float32)
        img[:, 30:] = 255
        img[:, 29] = 255 * covered      # the edge is at x = 29.5 - covered
        em = detect_edges(img)
        assert np.ptp(em.points[:, 0]) < 1e-5
        errors.append(em.points[0, 0] - (29.5 - covered))
    # a small sub-pixel phase error ("pixel locking") that averages out along a curve
    assert np.max(np.abs(errors)) < 0.035 and abs(np.mean(errors)) < 0.002
    disc = disc_image(Ellipse((60.3, 50.7), (25, 25), 0))
    em = detect_edges(disc)
    r = np.hypot(em.points[:, 0] - 60.3, em.points[:, 1] - 50.7)
    assert abs(np.median(r) - 25) < 0.06            # before the blur correction (about -0.03)
    assert np.std(r) < 0.03


@pytest.mark.parametrize("reach", [3, 5])
def test_nearest_edge_map_is_the_exact_nearest_within_its_reach(reach):
    from scipy import ndimage
    em = detect_edges(make_scene("outlines", 2).image, reach=reach)
    distance, (iy, ix) = ndimage.distance_transform_edt(em.index < 0, return_indices=True)
    within = distance <= reach
    assert np.all(em.nearest[~within] == -1)
    found = em.pixels[em.nearest[within]]
    yy, xx = np.nonzero(within)
    # the edge pixel it names is a nearest one (ties may name another at the same distance)
    assert np.allclose(np.hypot(found[:, 0] - xx, found[:, 1] - yy), distance[within])
    assert np.array_equal(em.nearest[em.index >= 0], em.index[em.index >= 0])


def test_far_reaching_nearest_edge_map_comes_from_a_distance_transform():
    from scipy import ndimage

    from visionfit.detection.edges import DISC_REACH
    reach = DISC_REACH + 4
    em = detect_edges(make_scene("outlines", 2).image, reach=reach)
    distance = ndimage.distance_transform_edt(em.index < 0)
    yy, xx = np.nonzero(distance <= 0.9 * reach)
    found = em.pixels[em.nearest[yy, xx]]
    # chamfer distances are within a few per cent of the Euclidean ones
    assert np.all(em.nearest[yy, xx] >= 0)
    assert np.all(np.hypot(found[:, 0] - xx, found[:, 1] - yy) <= 1.1 * distance[yy, xx] + 1e-9)
    assert np.all(em.nearest[distance > 1.1 * reach] == -1)


@pytest.mark.parametrize("reach", [-1, 2.5, True, "3"])
def test_bad_reach_is_a_parameter_error(reach):
    with pytest.raises(ParameterError, match="reach must be a non-negative integer"):
        detect_edges(disc_image(), reach=reach)


def test_a_huge_tolerance_needs_no_huge_map():
    img = disc_image(Ellipse((60.3, 50.7), (25, 18), 0.3))
    found = detect(img, tolerance=1e6)     # the nearest-edge map is then a distance transform
    assert all(isinstance(d, Detection) for d in found)


def test_reach_covers_every_edge_point_that_can_support_a_sample():
    from visionfit.detection.verification import _probes, reach
    rng = np.random.default_rng(4)
    m = 50000
    for tolerance in (0.5, 1.0, 1.5, 2.0, 3.0):
        probes = np.array(_probes(tolerance))
        # an edge point refined from pixel (0, 0) by up to a pixel along x or y ...
        offset = rng.uniform(-1, 1, (m, 1)) * np.eye(2)[rng.integers(0, 2, m)]
        # ... supporting a sample with any normal: within tolerance across, a pixel along
        theta = rng.uniform(0, 2 * np.pi, m)
        normal = np.column_stack([np.cos(theta), np.sin(theta)])
        tangent = np.column_stack([-normal[:, 1], normal[:, 0]])
        across, along = rng.uniform(-tolerance, tolerance, (m, 1)), rng.uniform(-1, 1, (m, 1))
        sample = offset - across * normal - along * tangent
        closest = probes[np.argmin(np.abs(across - probes[None]), axis=1)][:, None]
        probe_pixel = np.rint(sample + closest * normal)
        assert np.hypot(probe_pixel[:, 0], probe_pixel[:, 1]).max() <= reach(tolerance) + 1e-9, tolerance


def test_arcs_split_at_corners_and_skip_straight_runs():
    img = np.full((120, 160), 30, np.float32)
    img[20:100, 20:70] = 220                         # a rectangle: corners and straight sides only
    paint(img, Ellipse((115, 60), (30, 20), 0.3), 220)
    arcs = find_arcs(detect_edges(img))
    assert len(arcs) == 1                            # only the ellipse makes an arc
    assert arcs[0].polarity == -1                    # bright inside
    assert math.degrees(arcs[0].turn) > 300


def test_occluded_ellipse_found_from_its_pieces():
    truth = Ellipse((80, 60), (45, 30), 0.2)
    img = np.full((120, 160), 200, np.float32)
    paint_ring(img, Ellipse(truth.center, (46.5, 31.5), 0.2), Ellipse(truth.center, (43.5, 28.5), 0.2), 40)
    for x0, y0 in [(30, 35), (110, 70), (70, 10)]:
        img[y0:y0 + 18, x0:x0 + 18] = 120              # three occluders cut the outline into pieces
    found = detect(img)
    outer = Ellipse(truth.center, (46.5, 31.5), 0.2)
    inner = Ellipse(truth.center, (43.5, 28.5), 0.2)
    # a 3 px wide ring is one stroke: its centre line, with both edges
    assert [d.source for d in found] == ["stroke"]
    assert len(matches([d.ellipse for d in found], [truth], 0.98)) == 1
    assert len(matches(list(found[0].edges), [inner, outer], 0.95)) == 2


def test_two_sides_of_a_thick_rim_are_two_ellipses():
    img = np.full((120, 160), 40, np.float32)
    outer, inner = Ellipse((80, 60), (50, 40), 0.5), Ellipse((80, 60), (44, 34), 0.5)
    paint_ring(img, outer, inner, 230)
    found = detect(img)
    assert len(found) == 2
    assert sorted(d.polarity for d in found) == [-1, 1]
    assert len(matches([d.ellipse for d in found], [outer, inner], 0.98)) == 2


def test_detection_round_trips_through_json():
    found = detect(disc_image())
    d = found[0]
    text = json.dumps(d.to_dict())
    back = Detection.from_dict(json.loads(text))
    assert back.ellipse == d.ellipse
    assert back.to_dict() == d.to_dict()
    assert back.fit.status == d.fit.status and back.fit.ellipse == d.fit.ellipse
    assert np.array_equal(back.points, d.points)


def test_fitter_choice_is_reported():
    for method in ("geometric", "fitzgibbon"):
        d = detect(disc_image(), fitter=method)[0]
        assert d.method == method == d.fit.method
        assert d.fit.rms_orthogonal < 0.1


# --- benchmark scenes ------------------------------------------------------------------
def test_grid_ellipses_are_exact_images_of_the_circles():
    rng = np.random.default_rng(0)
    H = np.array([[500, 40, 240], [-30, 480, 180], [0.3, 0.2, 1.0]]) + rng.normal(0, 0.01, (3, 3))
    (e,) = grid_ellipses(H, [(0.1, -0.2)], 0.3)
    t = np.linspace(0, 2 * np.pi, 50)
    circle = np.column_stack([0.1 + 0.3 * np.cos(t), -0.2 + 0.3 * np.sin(t), np.ones_like(t)])
    image = circle @ H.T
    image = image[:, :2] / image[:, 2:]
    assert np.max(e.distance(image)) < 1e-9 * e.a


def test_grid_views_keep_their_field_of_view_in_large_images():
    from visionfit.bench.scenes import _homography
    rng = np.random.default_rng(0)
    centres = [(x, y) for x in np.arange(-2.5, 3) for y in np.arange(-2, 2.5)]
    for shape in ((360, 480), (3000, 4000)):
        for _ in range(30):        # no circle of the board crosses the horizon: all are ellipses
            assert len(grid_ellipses(_homography(rng, shape, 6.0), centres, 0.35)) == len(centres)


def test_rendered_coverage_has_the_exact_area():
    e = Ellipse((40.3, 30.1), (20.5, 11.2), 0.7)
    _, cov = coverage(e, (80, 100))
    assert cov.sum() == pytest.approx(e.area, rel=2e-4)


def scene_matches(scenes):
    tp = n_found = n_truth = 0
    centre, axis = [], []
    for scene in scenes:
        found = [d.ellipse for d in detect(scene.image)]
        pairs = matches(found, scene.ellipses)
        tp, n_found, n_truth = tp + len(pairs), n_found + len(found), n_truth + len(scene.ellipses)
        centre += [math.dist(f.center, t.center) for f, t in pairs]
        axis += [abs(f.a - t.a) for f, t in pairs] + [abs(f.b - t.b) for f, t in pairs]
    return 2 * tp / (n_found + n_truth), float(np.median(centre)), float(np.median(axis))


def test_final_geometric_tolerance_changes_the_ellipses_by_under_1e4_px(monkeypatch):
    import visionfit.detection.pipeline as pipeline
    images = [make_scene("outlines", seed).image for seed in range(4)]
    loose = [detect(im) for im in images]
    monkeypatch.setattr(pipeline, "FINAL_XTOL", 1e-10)      # the geometric fit's own default
    tight = [detect(im) for im in images]
    compared = 0
    for a, b in zip(loose, tight):
        assert [d.method for d in a] == [d.method for d in b]
        for d, e in zip(a, b):
            compared += d.method == "geometric"
            assert math.dist(d.ellipse.center, e.ellipse.center) < 1e-4
            assert max(abs(u - v) for u, v in zip(d.ellipse.semi_axes, e.ellipse.semi_axes)) < 1e-4
    assert compared >= 5


def test_benchmark_scenes_are_found():
    # Two scenes per family with blur, noise and clutter (the benchmark script runs many more).
    f, _, _ = scene_matches([make_scene(fam, seed) for fam in FAMILIES for seed in (0, 1)])
    assert f >= 0.95


def test_accuracy_on_noiseless_geometry():
    f, centre, axis = scene_matches([make_scene(fam, 1000 + seed, clean=True) for fam in FAMILIES
                                     for seed in (0,)])
    assert f >= 0.95
    assert centre <= 0.03 and axis <= 0.05


# --- real photographs ------------------------------------------------------------------
def ground_truth(name):
    data = json.loads((samples_dir() / f"{name}_ground_truth.json").read_text())
    return [Ellipse.from_dict(e) for e in data["ellipses"]]


def test_all_24_coins_are_found_with_at_most_one_extra():
    skimage_data = pytest.importorskip("skimage.data")
    truth = ground_truth("coins")
    assert len(truth) == 24
    found = [d.ellipse for d in detect(skimage_data.coins())]
    assert len(matches(found, truth)) == 24
    assert len(found) <= 25


def test_coffee_cup_rim_seen_at_an_angle_is_found():
    skimage_data = pytest.importorskip("skimage.data")
    (rim,) = ground_truth("coffee")
    assert rim.b / rim.a < 0.85                      # really seen at an angle
    best = max(detect(skimage_data.coffee()), key=lambda d: d.ellipse.iou(rim))
    assert best.ellipse.iou(rim) >= 0.95
    assert visionfit.Ellipse.from_dict(best.ellipse.to_dict()) == best.ellipse
