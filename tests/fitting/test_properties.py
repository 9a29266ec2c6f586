"""Hypothesis properties: invariance under rigid motions, and no exception but FitError."""

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import visionfit as vf
from visionfit.geometry.points import rotate, translate

INVARIANT_ALGEBRAIC = ["gander", "bookstein", "fitzgibbon"]


@st.composite
def noisy_ellipse_points(draw):
    a = draw(st.floats(2, 50))
    b = draw(st.floats(0.3, 1.0)) * a
    t0 = draw(st.floats(0, 2 * math.pi))
    span = draw(st.floats(2.5, 2 * math.pi))
    n = draw(st.integers(8, 40))
    seed = draw(st.integers(0, 2**31))
    e = vf.Ellipse((draw(st.floats(-100, 100)), draw(st.floats(-100, 100))), (a, b), draw(st.floats(0, math.pi)))
    return vf.ellipse_points(e.center, e.semi_axes, e.angle, n, (t0, t0 + span), noise=0.02 * b, seed=seed)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(noisy_ellipse_points(), st.floats(0, 2 * math.pi), st.floats(-500, 500), st.floats(-500, 500))
def test_invariant_methods_keep_their_shape_under_rigid_motion(pts, angle, dx, dy):
    moved = translate(rotate(pts, angle), (dx, dy))
    for method in INVARIANT_ALGEBRAIC + ["geometric"]:
        before, after = vf.fit(pts, method), vf.fit(moved, method)
        assert before.kind == after.kind
        if before.conic is None:
            continue
        tol = 1e-6 if method == "geometric" else 1e-8
        p, q = before.conic.semi_axes
        np.testing.assert_allclose(after.conic.semi_axes, (p, q), rtol=tol, atol=tol * p)


finite_or_not = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e3, 1e3),
    st.sampled_from([0.0, 1.0, -1.0, 1e-300, 1e300, 5e-324]),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(arrays(np.float64, st.tuples(st.integers(0, 12), st.integers(1, 3)), elements=finite_or_not),
       st.sampled_from(vf.METHODS), st.booleans())
def test_no_input_raises_anything_but_fit_error(points, method, normalize):
    try:
        result = vf.fit(points, method, normalize=normalize)
    except vf.FitError:
        return
    assert result.kind in ("ellipse", "hyperbola", "parabola", "degenerate", "none")
    if result.ellipse is not None:
        assert all(math.isfinite(v) for v in (*result.ellipse.center, *result.ellipse.semi_axes))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(-3, 3), st.integers(-3, 3)), min_size=5, max_size=9),
       st.sampled_from(vf.METHODS))
def test_small_integer_grids_never_crash(points, method):
    """Repeated, collinear and nearly degenerate lattice points."""
    try:
        vf.fit(points, method)
    except vf.FitError:
        pass
