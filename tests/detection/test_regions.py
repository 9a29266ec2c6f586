"""detect(source="regions"): thresholded regions, their outlines, robust fits."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from visionfit import Detection, Ellipse, ParameterError, detect
from visionfit.bench.blobs import ragged_blobs
from visionfit.bench.scenes import paint, paint_ring
from visionfit.detection.summary import detection_summary


def matched(found, truth, threshold=0.8):
    iou = np.array([[f.ellipse.iou(t) for t in truth] for f in found]) if found else np.zeros((0, len(truth)))
    rows, cols = linear_sum_assignment(-iou)
    return [(found[r], truth[c]) for r, c in zip(rows, cols) if iou[r, c] >= threshold]


@pytest.mark.parametrize("bright", [True, False])
def test_ragged_blobs_are_found_accurately_and_the_square_and_star_are_not(bright):
    errors, axes = [], []
    for seed in (1, 2):
        img, truth, _ = ragged_blobs(seed, ragged=1.0, bright=bright)
        found = detect(img, source="regions")
        pairs = matched(found, truth)
        assert len(pairs) == len(truth) == 6 and len(found) == 6     # nothing for the square or the star
        for d, t in pairs:
            assert d.source == "region" and d.polarity == (-1 if bright else +1)
            errors.append(math.dist(d.ellipse.center, t.center))
            axes += [abs(d.ellipse.a - t.a), abs(d.ellipse.b - t.b)]
            assert d.fit.status == "converged" and d.method == "geometric"
    # outlines ragged by 1 px RMS, 80-450 points each: the fit averages the raggedness away
    # to about 1 / sqrt(N); median errors measured 0.06 px (scripts/bench_regions.py)
    assert np.median(errors) < 0.15 and np.median(axes) < 0.15
    assert max(errors) < 0.5


def test_a_ring_gives_its_two_outlines_with_their_polarities():
    img = np.full((160, 200), 50.0)
    outer, inner = Ellipse((100.3, 80.2), (60, 45), 0.3), Ellipse((100.3, 80.2), (35, 24), 0.3)
    paint_ring(img, outer, inner, 200.0)
    found = detect(img, source="regions")
    assert len(found) == 2
    by_size = sorted(found, key=lambda d: d.ellipse.a)
    assert by_size[0].ellipse.iou(inner) > 0.995 and by_size[0].polarity == +1     # the hole: darker inside
    assert by_size[1].ellipse.iou(outer) > 0.995 and by_size[1].polarity == -1
    for d in found:
        assert d.score > 0.99 and d.coverage == 1.0
        assert 0.5 < d.contrast <= 1.0          # a step of 150 of the 0..150 range, a little blurred


def test_noiseless_discs_are_sub_pixel_accurate():
    img = np.full((200, 260), 30.0)
    truth = [Ellipse((80.4, 90.7), (50, 30), 0.6), Ellipse((190.2, 110.3), (40, 40), 0.0)]
    for e in truth:
        paint(img, e, 220.0)
    found = detect(img, source="regions")
    for d, t in matched(found, truth, 0.99):
        assert math.dist(d.ellipse.center, t.center) < 0.01
        assert np.allclose(d.ellipse.semi_axes, t.semi_axes, atol=0.05)
    assert len(found) == 2


def test_a_region_cut_by_the_border_keeps_its_own_outline_and_is_judged_on_its_visible_part():
    img = np.full((150, 200), 40.0)
    e = Ellipse((20.0, 75.3), (50, 35), 0.0)       # its left part is outside the image
    paint(img, e, 200.0)
    (d,) = detect(img, source="regions")
    # the frame hides the rest: the score is the supported share of the perimeter inside the
    # image, the coverage (two thirds of the sectors here) still that of the whole ellipse
    assert d.ellipse.iou(e) > 0.99 and d.score > 0.97 and 0.6 < d.coverage < 0.8
    assert d.points[:, 0].min() > 0.4                # no point along the image's border


def test_regions_cut_by_the_border_need_half_their_ellipse_and_an_elliptical_visible_part():
    half = Ellipse((-8.0, 75.3), (50, 35), 0.0)             # 45% of its perimeter visible
    img = np.full((150, 200), 40.0)
    paint(img, half, 200.0)
    (d,) = detect(img, source="regions")                     # 12 of the 24 sectors a third supported
    assert d.coverage == 0.5 and math.dist(d.ellipse.center, half.center) < 0.2
    img = np.full((150, 200), 40.0)
    paint(img, Ellipse((-20.0, 75.3), (50, 35), 0.0), 200.0)  # 37% visible: under half the sectors
    assert detect(img, source="regions") == []
    img = np.full((150, 200), 40.0)
    img[40:110, :50] = 200.0                                      # a rectangle cut by the border
    img[:45, 150:] = 200.0                                        # and a corner
    assert detect(img, source="regions") == []


def test_given_and_adaptive_thresholds():
    img, truth, _ = ragged_blobs(3, ragged=0.5)
    for threshold in (125.0, "adaptive"):
        found = detect(img, source="regions", threshold=threshold)
        assert len(matched(found, truth)) == 6, threshold
    # a level outside both gray levels finds no region
    assert detect(img, source="regions", threshold=250.0) == []


def test_adaptive_threshold_finds_blobs_under_uneven_light():
    img = np.zeros((200, 300))
    truth = [Ellipse((60.2, 100.4), (30, 22), 0.4), Ellipse((240.7, 100.1), (28, 20), 1.1)]
    for e in truth:
        paint(img, e, 60.0)
    img += np.linspace(20, 190, 300)[None, :]       # the right blob is brighter than the left background
    found = detect(img, source="regions", threshold="adaptive")
    assert len(matched(found, truth, 0.9)) == 2


def test_region_detections_round_trip_through_json():
    img, _, _ = ragged_blobs(4)
    found = detect(img, source="regions")
    assert found
    back = [Detection.from_dict(json.loads(json.dumps(d.to_dict()))) for d in found]
    assert [b.to_dict() for b in back] == [d.to_dict() for d in found]
    summary = detection_summary(found[0], 0)
    assert summary["source"] == "region" and summary["n_points"] == len(found[0].points)


def test_regions_of_blank_tiny_or_noise_images_are_empty():
    assert detect(np.zeros((50, 50)), source="regions") == []
    assert detect(np.ones((5, 5)), source="regions") == []
    noise = np.random.default_rng(0).normal(128, 30, (120, 160))
    assert detect(noise, source="regions") == []


@pytest.mark.parametrize("params, name", [({"source": "blobs"}, "source"), ({"threshold": math.nan}, "threshold"),
                                          ({"threshold": 300}, "threshold"), ({"threshold": "mean"}, "threshold"),
                                          ({"threshold": [1]}, "threshold")])
def test_bad_region_parameters_are_parameter_errors(params, name):
    with pytest.raises(ParameterError, match=name):
        detect(np.zeros((20, 20)), **{"source": "regions", **params})


def test_the_command_line_detects_regions(tmp_path):
    from tests.conftest import run_cli
    from visionfit import save_image

    img, truth, _ = ragged_blobs(5, ragged=0.5)
    path = tmp_path / "blobs.png"
    save_image(path, img)
    out = run_cli("detect", path, "--regions", "--json")
    assert out.returncode == 0, out.stderr
    found = json.loads(out.stdout)["detections"]
    assert len(found) == 6 and {d["source"] for d in found} == {"region"}
    for d in found:
        e = Ellipse(d["center"], d["semi_axes"], d["angle"])
        assert max(e.iou(t) for t in truth) > 0.97
    assert len(json.loads(run_cli("detect", path, "--regions", "--threshold", "adaptive", "--json").stdout)
               ["detections"]) == 6
    edges = json.loads(run_cli("detect", path, "--json").stdout)["detections"]
    assert {d["source"] for d in edges} <= {"arc", "arc pair"}
    for bad in ("300", "-1", "nan", "median"):
        out = run_cli("detect", path, "--regions", "--threshold", bad)
        assert out.returncode == 2 and out.stdout == ""
        assert len(out.stderr.strip().splitlines()) == 1 and "--threshold" in out.stderr



def test_the_glass_rim_is_a_ring_region_only_at_a_level_between_the_glass_and_the_rim():
    from visionfit import read_image, sample_path

    image = read_image(sample_path("images/glass_rim.png"))
    truth = {k: Ellipse.from_dict(v) for k, v in
             json.loads(sample_path("images/glass_rim.json").read_text())["ellipses"].items()}
    # Otsu's two classes put the bright rim with the bright glass and background: no ring
    assert detect(image, source="regions") == []
    # at 200 (glass about 160, rim about 230) the rim is a ring: its outline and its hole's
    outer, inner = sorted(detect(image, source="regions", threshold=200.0), key=lambda d: -d.ellipse.a)
    assert outer.ellipse.iou(truth["rim_outer"]) > 0.98 and outer.polarity == -1     # brighter inside
    assert inner.ellipse.iou(truth["rim_inner"]) > 0.96 and inner.polarity == +1     # the dark interior


@pytest.mark.parametrize("fitter", ["geometric", "hyper"])
def test_each_region_detection_carries_the_fit_of_its_own_points(fitter):
    img, truth, _ = ragged_blobs(3, ragged=0.5)
    found = detect(img, source="regions", fitter=fitter, correct_blur=False)
    assert len(found) == len(truth)
    for d in found:
        assert d.fit.method == fitter and d.fit.n_points == min(len(d.points), 160)
        assert np.allclose([*d.fit.ellipse.center, *d.fit.ellipse.semi_axes], [*d.ellipse.center, *d.ellipse.semi_axes],
                           atol=1e-9)
        assert d.fit.rms_orthogonal < 1.0


def _speckled_lumpy_blob(seed: int):
    """(image, ellipse): a picture like OpenCV's own fitEllipse sample picture: one bright,
    speckled blob on black (a = 120, b = 68 px) whose outline is pushed along its normal
    by bumps 20-100 px long (orders 6-30 of its perimeter of 600 px), 4.6 px (0.068 b) RMS."""
    rng = np.random.default_rng(seed)
    e = Ellipse((169.3, 113.6), (120.0, 68.0), 0.05)
    ys, xs = np.mgrid[0:240, 0:340] + 0.0
    c, s = math.cos(e.angle), math.sin(e.angle)
    u, v = (xs - e.center[0]) * c + (ys - e.center[1]) * s, (ys - e.center[1]) * c - (xs - e.center[0]) * s
    t = np.arctan2(v / e.b, u / e.a)
    orders = np.arange(6, 31)
    amplitude, phase = rng.normal(0, 1, orders.size), rng.uniform(0, 2 * math.pi, orders.size)
    amplitude *= 0.068 * e.b / math.sqrt(0.5 * np.sum(amplitude ** 2))
    bumps = np.sum(amplitude[:, None, None] * np.cos(orders[:, None, None] * t + phase[:, None, None]), axis=0)
    rho = np.hypot(u / e.a, v / e.b)
    distance = (rho - 1) / np.maximum(np.hypot(u / e.a ** 2, v / e.b ** 2) / np.maximum(rho, 1e-12), 1e-12)
    inside = distance <= bumps
    speckle = rng.uniform(0.3, 1.0, inside.shape)          # grains from dark gray to white
    img = 10 + 200 * inside * speckle + rng.normal(0, 5, inside.shape)
    return np.clip(img, 0, 255).astype(np.uint8), e


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_speckled_blob_lumpy_at_a_tenth_of_its_size_is_found(seed):
    # its shape is judged at its own scale: distances averaged over a tenth of the outline
    # (averaged over 15 points, about 9 px, its bumps of 20-100 px were left as they are)
    img, e = _speckled_lumpy_blob(seed)
    found = detect(img, source="regions")
    assert len(found) == 1 and found[0].ellipse.iou(e) > 0.95
    # about 30 independent bumps of 4.6 px RMS: the fit is good to about a pixel
    assert math.dist(found[0].ellipse.center, e.center) < 2.0
    assert np.allclose(found[0].ellipse.semi_axes, e.semi_axes, atol=3.0)


@pytest.mark.parametrize("seed", [1, 2])
def test_lumpy_blobs_are_found_and_lumpy_squares_stars_rounded_rectangles_and_eggs_are_not(seed):
    from visionfit.bench.blobs import OTHERS

    img, truth, others = ragged_blobs(seed, shape=(480, 640), lumpy=0.06, others=OTHERS, ragged_others=True)
    assert len(others) == 4
    found = detect(img, source="regions")
    assert len(matched(found, truth)) == 6 and len(found) == 6


@pytest.mark.parametrize("b", [15.0, 60.0])
def test_a_bump_or_a_notch_of_a_third_of_b_is_not_an_ellipse_at_any_size(b):
    e = Ellipse((200.3, 150.2), (1.4 * b, b), 0.3)
    on_outline = e.point_at(np.array([1.2]))[0]
    rng = np.random.default_rng(int(b))
    for extra in (None, 190.0, 60.0):          # none, a bump, a notch (a disc on its outline)
        img = np.full((300, 400), 60.0)
        paint(img, e, 190.0)
        if extra is not None:
            paint(img, Ellipse(tuple(on_outline), (b / 3, b / 3), 0.0), extra)
        img = np.clip(img + rng.normal(0, 6, img.shape), 0, 255)
        assert len(detect(img, source="regions")) == (1 if extra is None else 0), extra
