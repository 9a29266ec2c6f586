"""Fuzz: whatever point set comes in, only VisionfitErrors escape, and every ellipse is finite.

Point sets of every dtype (bool, ints, float16/32/64, complex, object), sizes 0 to 2000
(mostly small), with NaN and infinity, huge and tiny spreads, huge offsets, repeated and
collinear points, circles, line pairs and other degenerate shapes, through fit, fit_many and
crosscheck for every method. Examples are few and sizes small so that each method takes a
few seconds; there is no deadline (the iterative fits take what they take).
"""

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import visionfit as vf

FUZZ = settings(max_examples=40, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

SHAPES = ("random", "ellipse arc", "circle", "collinear", "repeated", "line pair",
          "four collinear and one", "parallel lines", "grid")
DTYPES = (bool, np.int8, np.uint8, np.int32, np.int64, np.float16, np.float32, np.float64,
          np.complex128, object)


def _base(shape, n, rng):
    t = np.linspace(0, 2 * math.pi, max(n, 1), endpoint=False)[:n]
    if shape == "random":
        return rng.normal(size=(n, 2))
    if shape == "ellipse arc":
        e = vf.Ellipse((0.3, -0.2), (2.0, rng.uniform(0.01, 2.0)), rng.uniform(0, 3))
        return vf.perturb(e.sample(n, 0, rng.uniform(0.1, 2 * math.pi)), rng.choice([0, 1e-3, 0.1]),
                          seed=int(rng.integers(1000))) if n else np.zeros((0, 2))
    if shape == "circle":
        return np.column_stack([np.cos(t), np.sin(t)])
    if shape == "collinear":
        return np.outer(rng.normal(size=n), rng.normal(size=2))
    if shape == "repeated":
        return np.repeat(rng.normal(size=(max(1, n // 4), 2)), 4, axis=0)[:n]
    if shape == "line pair":
        x = rng.normal(size=n)
        return np.column_stack([x, rng.choice([-1.0, 1.0], n) * 0.7 * x])
    if shape == "four collinear and one":
        return np.vstack([np.column_stack([np.arange(4.0), np.zeros(4)]), [[1.0, 5.0]]])[:n]
    if shape == "parallel lines":
        return np.column_stack([rng.normal(size=n), rng.choice([0.0, 1.0], n)])
    return np.stack(np.meshgrid(np.arange(4.0), np.arange(max(1, n // 4))), axis=-1).reshape(-1, 2)[:n]


def _often(common, *rare):
    """A strategy that draws ``common`` about half the time, else one of ``rare``."""
    return st.one_of(st.just(common), st.sampled_from(rare))


@st.composite
def point_sets(draw):
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.one_of(st.integers(0, 12), st.integers(13, 80), st.sampled_from([300, 2000])))
    pts = _base(draw(st.sampled_from(SHAPES)), n, rng)
    pts = pts * draw(_often(1.0, 1e-300, 1e-150, 1e-10, 1e-3, 1e3, 1e6, 1e150, 1e300))
    with np.errstate(all="ignore"):
        pts = pts + draw(_often(0.0, 1e3, 1e6, -1e12, 1e15, 1e200))
        if draw(st.integers(0, 7)) == 0 and len(pts):
            pts[rng.integers(len(pts)), rng.integers(2)] = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
        dtype = draw(_often(np.float64, *DTYPES))
        arr = pts.astype(dtype) if dtype is not object else pts.astype(object)
    form = draw(_often("array", "list", "contour", "wrong shape"))
    if form == "list":
        return arr.tolist()
    if form == "contour":
        return arr.reshape(-1, 1, 2)
    if form == "wrong shape":
        return arr.reshape(-1) if draw(st.booleans()) else np.column_stack([arr, arr[:, :1]])
    return arr


def _finite(ellipse):
    return ellipse is None or all(math.isfinite(v) for v in (*ellipse.center, *ellipse.semi_axes, ellipse.angle))


def _check_result(r):
    assert _finite(r.ellipse)
    if r.ellipse is not None:
        assert r.kind == "ellipse" and r.ellipse.semi_axes[1] > 0


def _fuzz_method(method):
    good = vf.Ellipse((1, 2), (5, 3), 0.3).sample(12)

    @FUZZ
    @given(points=point_sets())
    def run(points):
        try:
            _check_result(vf.fit(points, method))
        except vf.VisionfitError:
            pass
        first, second = vf.fit_many([points, good], method)
        _check_result(first)
        assert second.kind == "ellipse" and _finite(second.ellipse)

    run()


def test_fuzz_paton():
    _fuzz_method("paton")


def test_fuzz_rosin():
    _fuzz_method("rosin")


def test_fuzz_gander():
    _fuzz_method("gander")


def test_fuzz_bookstein():
    _fuzz_method("bookstein")


def test_fuzz_fitzgibbon():
    _fuzz_method("fitzgibbon")


def test_fuzz_geometric():
    _fuzz_method("geometric")


def test_fuzz_taubin():
    _fuzz_method("taubin")


def test_fuzz_hyper():
    _fuzz_method("hyper")


def test_fuzz_sampson():
    _fuzz_method("sampson")


def test_fuzz_jeffreys():
    _fuzz_method("jeffreys")


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(points=point_sets())
def test_fuzz_crosscheck(points):
    try:
        check = vf.crosscheck(points)
    except vf.VisionfitError:
        return
    for row in check.rows:
        assert _finite(row.ellipse)
