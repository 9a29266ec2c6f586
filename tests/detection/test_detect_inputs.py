"""What detect accepts: every parameter checked, any intensity scale, a pixel limit,
reproducible results, and nothing but VisionfitErrors from any array."""

from __future__ import annotations

import math
import warnings

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from visionfit.detection import pipeline
from visionfit import Detection, Ellipse, ImageError, ParameterError, VisionfitError, detect
from visionfit.bench.scenes import make_scene, paint
from visionfit.detection.edges import detect_edges
from visionfit.detection.parameters import DEFAULTS
from visionfit.io.images import to_gray

TRUTH = Ellipse((60.3, 50.7), (30, 18), 0.4)


def picture(inside=200, outside=40) -> np.ndarray:
    """The test disc as integer gray levels (anti-aliased edge rounded to whole levels)."""
    img = np.full((100, 120), float(outside))
    paint(img, TRUTH, float(inside))
    return np.rint(img)


def same_detections(first, second, tolerance):
    assert len(first) == len(second)
    for d, e in zip(first, second):
        assert math.dist(d.ellipse.center, e.ellipse.center) <= tolerance
        assert max(abs(u - v) for u, v in zip(d.ellipse.semi_axes, e.ellipse.semi_axes)) <= tolerance


# --- parameters ---------------------------------------------------------------------------
BAD_PARAMETERS = [
    ("min_axis", [0, -1, "4", None, True, math.nan, math.inf, [4], 10**400]),   # 10**400: float() overflowed
    ("max_axis", [0, -3, "x", math.nan, math.inf, True, (10,), 2.0]),
    ("min_score", [-0.1, 1.5, "0.5", None, math.nan, False, -10**400]),
    ("min_coverage", [-0.1, 2, "a", None, math.nan]),
    ("min_contrast", [-1, "1", None, math.nan, math.inf]),
    ("fitter", ["magic", 3, None, ["geometric"], {"a": 1}]),
    ("sigma", [-1, 21, "1", None, math.nan, math.inf]),
    ("thresholds", [5, (1,), (1, 2, 3), (5, 1), (-1, 2), ("a", "b"), (1, math.nan), (1, math.inf), "12",
                    (True, 2), {1, 2}, np.ones((2, 2)), np.array(2.0), (0, 0), (1, 10**400)]),   # (0, 0): a division by 0
    ("tolerance", [0, -1, "1", None, math.nan, math.inf, 1e300, 10**400]),   # 1e300: the reach overflowed
    ("angle_tolerance", [0, 90, -5, "20", None, math.nan]),
    ("max_rms", [0, -0.5, "0.5", None, math.nan, math.inf]),
    ("duplicate_iou", [-0.5, 1.5, "x", None, math.nan]),
    ("correct_blur", [1, "yes", None, 0.0]),
    ("max_fit_points", [4, 2.5, "160", None, True, math.nan]),
    ("max_pixels", [0, -1, 1.5, "100", None, True]),
    ("source", ["region", "", None, 3, ["edges"]]),
    ("color", [1, "yes", None, 0.0]),
    ("threshold", [math.nan, math.inf, -1, 255.5, "median", "", None, True, [100], (1, 2), 10**400]),
]


def test_the_table_covers_every_parameter():
    assert {name for name, _ in BAD_PARAMETERS} == set(DEFAULTS)


@pytest.mark.parametrize("name, value", [(name, value) for name, values in BAD_PARAMETERS for value in values])
def test_a_bad_parameter_is_a_parameter_error_naming_it(name, value):
    with pytest.raises(ParameterError, match=name):
        detect(picture().astype(np.uint8), **{name: value})


@pytest.mark.parametrize("params", [{"thresholds": [2, 5]}, {"thresholds": np.array([2.0, 5.0])},
                                    {"max_axis": np.float32(80)}, {"max_fit_points": np.int64(50)},
                                    {"correct_blur": np.bool_(False)}, {"min_axis": 3}])
def test_good_parameters_of_numpy_and_plain_types_are_accepted(params):
    assert len(detect(picture().astype(np.uint8), **params)) == 1


# --- intensity scale ----------------------------------------------------------------------
SCALES = [
    ("uint8", lambda p: p.astype(np.uint8)),
    ("uint16", lambda p: p.astype(np.uint16)),
    ("uint16 x257", lambda p: (p * 257).astype(np.uint16)),
    ("int32 offset", lambda p: (p * 1000 - 100_000).astype(np.int32)),
    ("int64", lambda p: p.astype(np.int64)),
    ("int64 huge", lambda p: (p * 10**12 - 10**15).astype(np.int64)),
    ("python list", lambda p: p.astype(int).tolist()),
    ("float64 small", lambda p: p * 5e-5),              # 0.002 / 0.01
    ("float64 gain 1e-3 offset", lambda p: p * 1e-3 - 7.0),
    ("float64 gain 1e3 negative", lambda p: p * -1e3 + 5e3),     # negative gain: polarity flips
    ("float32 gain 1e-3", lambda p: (p * 1e-3).astype(np.float32)),
    ("float32 offset", lambda p: (p * 0.5 - 300).astype(np.float32)),
    ("rgb uint16", lambda p: np.dstack([p, p, p]).astype(np.uint16)),
]


@pytest.mark.parametrize("label, convert", SCALES, ids=[s[0] for s in SCALES])
def test_the_same_picture_at_any_scale_gives_the_same_ellipse(label, convert):
    reference = detect(picture().astype(np.uint8))
    assert len(reference) == 1 and reference[0].ellipse.iou(TRUTH) > 0.99
    found = detect(convert(picture()))
    # integer gains are exact; float32 rounding of the scaled levels moves the fit by under 1e-3 px
    same_detections(found, reference, 1e-3 if "float32" in label else 1e-6)
    assert [d.polarity for d in found] == [-1 if "negative" not in label else 1]


@pytest.mark.parametrize("dtype", [np.uint16, np.int32, np.int64])
def test_a_faint_picture_in_a_wide_dtype_is_found(dtype):
    # grey levels 40 / 200 in a 16-, 32- or 64-bit image were far below the dtype's range
    assert len(detect(picture().astype(dtype))) == 1


def test_a_float_image_is_found_whatever_its_range():
    img = picture() * 5e-5                    # 0.002 / 0.01: nothing was found ...
    found = detect(img)
    img[0, 0] = -0.001                        # ... until one pixel went negative
    assert len(found) == 1 and found[0].ellipse.iou(TRUTH) > 0.99


def test_eight_bit_images_spanning_0_to_255_convert_as_before():
    img = np.random.default_rng(3).integers(0, 256, (40, 50), dtype=np.uint8)
    img[0, 0], img[0, 1] = 0, 255
    assert np.array_equal(to_gray(img), img.astype(np.float32))


@pytest.mark.parametrize("image", [np.full((30, 30), 7, np.uint16), np.full((30, 30), -2.5), np.zeros((30, 30), bool),
                                   np.full((30, 30), 1e300), np.full((20, 20, 3), 9, np.int64)])
def test_constant_images_give_no_detections(image):
    assert detect(image) == []


# --- pixel limit --------------------------------------------------------------------------
def test_an_array_over_max_pixels_is_refused_before_any_work(monkeypatch):
    def no_work(*args, **kwargs):
        raise AssertionError("edge detection ran")

    monkeypatch.setattr(pipeline, "detect_edges", no_work)
    with pytest.raises(ImageError, match="120x100 pixels"):
        detect(picture(), max_pixels=100 * 120 - 1)
    with pytest.raises(ImageError, match="100,000,000 pixels"):
        detect(np.broadcast_to(np.uint8(0), (10_001, 10_000)))    # a view: no memory behind it


# --- reproducibility ----------------------------------------------------------------------
def edge_map_and_detections(image):
    edges = detect_edges(to_gray(image))
    return (edges.points, edges.magnitude, edges.nearest), [d.to_dict() for d in detect(image)]


def test_detections_do_not_depend_on_opencvs_threads():
    # cv2.magnitude's last bit depended on how OpenCV split the image between its threads,
    # which moved edge points (and sometimes detections) by about 1e-8 px between calls
    images = [make_scene(family, seed).image for family, seed in
              (("overlapping", 7), ("overlapping", 11), ("outlines", 11), ("grid", 5))]
    threads = cv2.getNumThreads()
    try:
        cv2.setNumThreads(1)
        single = [edge_map_and_detections(im) for im in images]
        cv2.setNumThreads(4)
        runs = [[edge_map_and_detections(im) for im in images] for _ in range(2)]
    finally:
        cv2.setNumThreads(threads)
    for run in runs:
        for (maps, found), (maps_1, found_1) in zip(run, single):
            assert all(np.array_equal(a, b) for a, b in zip(maps, maps_1))
            assert found and found == found_1


# --- fuzz ---------------------------------------------------------------------------------
any_dtype = st.sampled_from([np.bool_, np.int8, np.uint8, np.int16, np.uint16, np.int32, np.uint32, np.int64,
                             np.uint64, np.float16, np.float32, np.float64, np.complex64, np.complex128, object])
any_shape = st.one_of(hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=24),
                      st.tuples(st.integers(0, 24), st.integers(0, 24), st.integers(0, 7)),
                      st.sampled_from([(1, 1), (0, 0), (1, 30), (30, 1), (9, 9, 2), (12, 12, 5)]))


@st.composite
def images(draw):
    dtype = np.dtype(draw(any_dtype))
    if dtype == object:
        shape = draw(hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=6))
        values = st.one_of(st.none(), st.integers(-5, 5), st.floats(), st.text(max_size=2))
        flat = draw(st.lists(values, min_size=int(np.prod(shape)), max_size=int(np.prod(shape))))
        image = np.empty(shape, dtype=object)
        image.ravel()[:] = flat
        return image
    shape = draw(any_shape)
    image = draw(hnp.arrays(dtype, shape, elements=None))
    if draw(st.booleans()) and dtype.kind in "iuf" and image.size:   # structure as well as noise
        image = image.copy()
        image[tuple(slice(0, max(1, s // 2)) for s in shape)] = image.flat[0]
    return draw(st.sampled_from([image, image.tolist()])) if image.ndim else image


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(images())
def test_any_array_gives_detections_or_a_visionfit_error(image):
    try:
        result = detect(image)
    except VisionfitError:
        return
    assert isinstance(result, list) and all(isinstance(d, Detection) for d in result)


@pytest.mark.parametrize("kw", [{}, {"source": "regions"}])
@pytest.mark.parametrize("dtype", ["m8[s]", "M8[s]"])
def test_time_dtypes_are_an_image_error(kw, dtype):
    # numpy counts timedelta64 as an integer type: it reached float() of a timedelta (a TypeError)
    with pytest.raises(ImageError, match="dtype"):
        detect(picture().astype(np.int64).astype(dtype), **kw)


@pytest.mark.parametrize("kw", [{}, {"source": "regions"}, {"color": False}])
def test_a_masked_array_with_masked_pixels_is_an_image_error(kw):
    # the mask was dropped: the masked pixels' values were detected in, silently
    image = picture().astype(np.uint8)
    masked = np.ma.masked_array(image, mask=image > 100)
    with pytest.raises(ImageError, match="masked"):
        detect(masked, **kw)
    unmasked = np.ma.masked_array(image, mask=np.zeros_like(image, bool))
    assert len(detect(unmasked, **kw)) == len(detect(image, **kw)) == 1


def test_a_huge_tolerance_below_the_limit_is_accepted():
    assert len(detect(picture().astype(np.uint8), tolerance=1e6)) == 1


@pytest.mark.parametrize("channels", [3, 4])
@pytest.mark.parametrize("kw", [{}, {"color": True}, {"source": "regions"}])
def test_opposite_infinities_in_a_colour_pixel_are_an_image_error_without_warnings(channels, kw):
    # +inf in red and -inf in blue made the gray conversion warn "invalid value encountered
    # in matmul" before the clear ImageError (a second line on the command line's stderr)
    image = np.zeros((20, 20, channels))
    image[3, 3, 0], image[3, 3, 2] = np.inf, -np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ImageError, match="NaN or infinite"):
            detect(image, **kw)
