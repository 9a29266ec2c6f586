"""The Sampson and Jeffreys fits, and the geometric fit's behaviour on the study's samples."""

import math

import numpy as np
import pytest

import visionfit
from visionfit import Ellipse, FitError
from visionfit.fitting.registry import _ITERATIVE_OPTIONS
from visionfit.io.samples import samples_dir

TRUE = Ellipse((10.0, 5.0), (30.0, 12.0), 2.0)


@pytest.mark.parametrize("method", ["sampson", "jeffreys"])
def test_exact_points(method):
    r = visionfit.fit(TRUE.sample(12, 0.3, 3.0), method)
    assert r.status == "converged" and r.kind == "ellipse"
    np.testing.assert_allclose(r.ellipse.semi_axes, TRUE.semi_axes, rtol=1e-8)
    np.testing.assert_allclose(r.ellipse.center, TRUE.center, atol=1e-7)


@pytest.mark.parametrize("method", ["sampson", "jeffreys"])
def test_close_to_the_geometric_fit_at_small_noise(method):
    """Both are first-order equivalent to maximum likelihood: far inside one standard error."""
    pts = visionfit.perturb(TRUE.sample(80, 0.0, 3.5), 0.05, seed=2)
    g, r = visionfit.fit(pts, "geometric"), visionfit.fit(pts, method)
    se = np.array(list(g.std_errors.values()))
    diff = np.array([*r.ellipse.center, *r.ellipse.semi_axes, r.ellipse.angle]) - \
        np.array([*g.ellipse.center, *g.ellipse.semi_axes, g.ellipse.angle])
    assert np.all(np.abs(diff) < 0.1 * se)
    assert r.rms_orthogonal == pytest.approx(g.rms_orthogonal, rel=1e-3)


@pytest.mark.parametrize("name", ["ptsesp1", "ptsesp2", "ptsexcen1"])
def test_sampson_never_returns_a_hyperbola(name):
    pts = visionfit.load_points(samples_dir() / "points" / f"{name}.txt")
    r = visionfit.fit(pts, "sampson")
    assert r.kind in ("ellipse", "none")
    assert (r.kind == "none") == (r.status in ("unbounded", "degenerate"))


def test_geometric_statuses_on_the_study_samples():
    """The study's expectations: no finite best ellipse for the hyperbola-like sets."""
    want = {"ptsesp1": "unbounded", "ptsesp2": "unbounded", "ptsexcen1": "converged",
            "ptsexcen2": "converged", "ptsinv1": "converged", "ptsruido1a": "converged"}
    for name, status in want.items():
        pts = visionfit.load_points(samples_dir() / "points" / f"{name}.txt")
        assert visionfit.fit(pts, "geometric").status == status, name


def test_jeffreys_pulls_short_noisy_arcs_back():
    """On a short noisy arc the penalised fit is less elongated than maximum likelihood
    when ML overshoots, and never further from the truth on average."""
    e = Ellipse((0, 0), (100, 50), 0.0)
    clean = e.point_at(np.linspace(0, math.pi / 2, 60))
    rng = np.random.default_rng(11)
    err_ml, err_j = [], []
    for _ in range(25):
        pts = clean + rng.normal(0, 0.5, clean.shape)
        err_ml.append(visionfit.fit(pts, "sampson").ellipse.a - 100)
        err_j.append(visionfit.fit(pts, "jeffreys").ellipse.a - 100)
    assert np.sqrt(np.mean(np.square(err_j))) < np.sqrt(np.mean(np.square(err_ml)))


@pytest.mark.parametrize("method", ["sampson", "jeffreys"])
def test_options_are_checked(method):
    pts = TRUE.sample(20)
    with pytest.raises(FitError, match="unexpected options"):
        visionfit.fit(pts, method, solver="gn")
    with pytest.raises(FitError, match="init"):
        visionfit.fit(pts, method, init="nope")
    assert visionfit.fit(pts, method, init="fitzgibbon").details["init"] == "fitzgibbon"


BAD_OPTIONS = [("xtol", ["1e-5", None, True, math.nan, math.inf, -1e-9]), ("ftol", ["x", None, math.nan, -1.0]),
               ("max_iter", ["10", None, True, 2.5, math.nan, -1]), ("max_axis_ratio", ["x", None, 0, -1, math.nan]),
               ("sigma", ["x", -1.0, math.nan, math.inf])]


@pytest.mark.parametrize("method, name, value", [(method, name, v) for method in _ITERATIVE_OPTIONS
                                                  for name, values in BAD_OPTIONS if name in _ITERATIVE_OPTIONS[method]
                                                  for v in values])
def test_a_bad_numeric_option_is_a_fit_error_naming_it(method, name, value):
    # strings and None were TypeErrors deep in the solvers; NaN, negative or fractional values were
    # taken (max_iter=nan "converged" without a test, 2.5 ran 3 steps, sigma=-1 was sigma=1)
    pts = TRUE.sample(20)
    with pytest.raises(FitError, match=f"{method}: {name} must be"):
        visionfit.fit(pts, method, **{name: value})
    with pytest.raises(FitError, match=f"{name} must be"):
        visionfit.fit_many([pts, pts], method, **{name: value})


@pytest.mark.parametrize("method, options", [("geometric", {"xtol": 0, "ftol": 0, "max_iter": np.int64(3)}),
                                             ("geometric", {"max_iter": 0, "max_axis_ratio": np.float32(50)}),
                                             ("sampson", {"xtol": 1e-12, "max_iter": 1}),
                                             ("jeffreys", {"sigma": 0, "max_iter": 10**30}),
                                             ("jeffreys", {"sigma": None, "xtol": np.float64(1e-6)})])
def test_numeric_options_in_range_are_taken(method, options):
    assert visionfit.fit(TRUE.sample(20), method, **options).ellipse is not None


@pytest.mark.parametrize("value", ["no", "yes", 1, 0.0, math.nan, [True]])
def test_normalize_is_true_false_or_none(value):
    # normalize="no" was truthy: the fit ran normalised
    with pytest.raises(FitError, match="normalize must be"):
        visionfit.fit(TRUE.sample(20), "paton", normalize=value)
    with pytest.raises(FitError, match="normalize must be"):
        visionfit.fit_many([TRUE.sample(20)], "paton", normalize=value)
    assert visionfit.fit(TRUE.sample(20), "paton", normalize=np.bool_(False)).normalized is False


@pytest.mark.parametrize("method", ["geometric", "sampson", "jeffreys"])
def test_start_from_a_given_ellipse(method):
    """A given starting ellipse leads to the same minimum as the default algebraic start."""
    rng = np.random.default_rng(5)
    t = np.linspace(0.3, 3.5, 60)
    pts = TRUE.point_at(t) + rng.normal(0, 0.3, (60, 2))
    default = visionfit.fit(pts, method)
    rough = visionfit.Ellipse(np.add(TRUE.center, 2.0), (TRUE.a * 0.9, TRUE.b * 1.1), TRUE.angle + 0.1)
    given = visionfit.fit(pts, method, init=rough)
    assert given.details["init"] == "given" and given.converged
    np.testing.assert_allclose(given.ellipse.center, default.ellipse.center, atol=1e-5)
    np.testing.assert_allclose(given.ellipse.semi_axes, default.ellipse.semi_axes, atol=1e-5)


def test_a_far_given_start_that_runs_off_says_so():
    e = Ellipse((0, 0), (10, 5), 0.3)
    pts = visionfit.perturb(e.sample(40), 0.05, seed=1)
    far = Ellipse((60, 0), (5, 5), 0.0)
    assert visionfit.fit(pts, "geometric", init=far).converged            # LM recovers
    r = visionfit.fit(pts, "geometric", init=far, solver="gn")           # plain Gauss-Newton does not
    assert r.status == "unbounded" and "given starting ellipse is too far" in r.message
    assert "given starting" not in visionfit.fit(pts[:12], "geometric", solver="gn").message
