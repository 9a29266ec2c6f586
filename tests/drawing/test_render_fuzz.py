"""Fuzz: whatever image and things render is given, only VisionfitErrors escape."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import visionfit as vf
from visionfit.drawing.render import render

# Most draws are valid, so that drawing itself is exercised, not only the refusals.
DTYPES = st.one_of(st.sampled_from([np.bool_, np.uint8, np.uint16, np.int8, np.int32, np.int64, np.float16,
                                    np.float32, np.float64]),
                   st.sampled_from([np.uint8, np.float64]),
                   st.sampled_from([np.complex64, np.dtype("U3"), np.dtype("O")]))
VALID_SIDE = st.integers(1, 24)
SHAPES = st.one_of(st.tuples(VALID_SIDE, VALID_SIDE), st.tuples(VALID_SIDE, VALID_SIDE, st.sampled_from([1, 3, 4])),
                   st.tuples(st.integers(0, 24), st.integers(0, 24), st.integers(0, 5)),
                   hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=4))


@st.composite
def images(draw):
    dtype = np.dtype(draw(DTYPES))
    shape = draw(SHAPES)
    if dtype.kind in "OU":
        return np.full(shape, "a", dtype=dtype)
    if dtype.kind == "f":
        elements = st.floats(allow_nan=True, allow_infinity=True, width=8 * min(dtype.itemsize, 4) if dtype.itemsize < 8 else 64)
        return draw(hnp.arrays(dtype, shape, elements=elements))
    return draw(hnp.arrays(dtype, shape))


FLOATS = st.floats(allow_nan=True, allow_infinity=True)
BIG = st.floats(-1e15, 1e15)


@st.composite
def ellipses(draw):
    try:
        return vf.Ellipse((draw(BIG), draw(BIG)), (draw(st.floats(1e-9, 1e12)), draw(st.floats(1e-9, 1e12))),
                          draw(st.floats(-10, 10)))
    except vf.VisionfitError:
        return vf.Ellipse((10, 10), (5, 3), 0.0)


def _fixed_things():
    pts = vf.Ellipse((12, 10), (8, 4), 0.4).sample(20, 0, 4)
    hyperbola = vf.load_points(__import__("tests.conftest", fromlist=["SAMPLES"]).SAMPLES / "points" / "ptsesp1.txt")
    return [vf.fit(pts, "fitzgibbon"), vf.fit(hyperbola, "paton"), vf.crosscheck(pts)]


FIXED = _fixed_things()
THING = st.one_of(ellipses(), st.sampled_from(FIXED), st.none(), st.integers(), FLOATS, st.text(max_size=3))
THINGS = st.one_of(THING, st.lists(THING, max_size=4), st.tuples(THING, THING))
OPTIONS = st.fixed_dictionaries({}, optional={
    "labels": st.booleans(), "centers": st.booleans(), "axes": st.booleans(), "points": st.booleans(),
    "legend": st.one_of(st.none(), st.booleans(), st.sampled_from(["outside", "left"])),
    "thickness": st.one_of(st.integers(1, 100), st.integers(-5, 10**7), FLOATS, st.booleans()),
    "font_scale": st.one_of(st.floats(0.05, 20), FLOATS, st.integers(-2, 100)),
    "color": st.one_of(st.sampled_from(["red", "#0f0", "#00ff00", (1, 2, 3)]), st.text(max_size=8),
                       st.tuples(st.integers(-10, 300), st.integers(-10, 300), st.integers(-10, 300)),
                       st.lists(FLOATS, max_size=4)),
})


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(image=st.one_of(images(), st.none(), st.just([[1, 2], [3]]), st.just("missing.png")), things=THINGS,
       options=OPTIONS)
def test_only_visionfit_errors_escape(image, things, options):
    with np.errstate(over="raise", divide="raise", invalid="raise"):   # handled, not just warned about
        try:
            out = render(image, things, **options)
        except vf.VisionfitError:
            return
    assert out.dtype == np.uint8 and out.ndim == 3 and out.shape[2] == 3
    assert math.prod(out.shape[:2]) > 0


@pytest.mark.filterwarnings("error")
def test_huge_and_tiny_ellipses_draw_without_warnings():
    img = np.zeros((50, 60), np.uint8)
    for e in (vf.Ellipse((1e14, -1e14), (1e12, 1e11), 0.3), vf.Ellipse((30, 25), (1e-9, 1e-10), 1.0),
              vf.Ellipse((30, 25), (1e9, 3), 0.1)):
        assert render(img, e, centers=True, axes=True).shape == (50, 60, 3)
