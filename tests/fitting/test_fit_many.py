"""fit_many: the same answers as fit, set by set; bad sets reported, never fatal."""

import json
import math

import numpy as np
import pytest

import visionfit as vf
from visionfit import Ellipse, FitError, FitResult, fit, fit_many

CLOSED_FORM = ["paton", "rosin", "gander", "bookstein", "fitzgibbon", "taubin", "hyper"]


def _sets(count=120, seed=4):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        e = Ellipse(rng.uniform(-60, 160, 2), rng.uniform(5, 100, 2), rng.uniform(0, math.pi))
        n = int(rng.integers(5, 200))
        t0 = rng.uniform(0, 2 * math.pi)
        t = np.linspace(t0, t0 + rng.uniform(0.8, 2 * math.pi), n)
        out.append(e.point_at(t) + rng.normal(0, rng.uniform(0, 1.5), (n, 2)))
    out.append(Ellipse((3, 4), (9, 2), 1.0).sample(30))          # exact points
    return out


def _params(r):
    if r.ellipse is not None:
        e = r.ellipse
        return np.array([*e.center, *e.semi_axes]), e.semi_axes[0]
    c, axes, _ = r.conic.geometry if r.kind == "hyperbola" else ((0, 0), (0, 0), 0)
    return np.array([*c, *axes]), max(1.0, axes[0])


@pytest.mark.parametrize("normalize", [None, True])
@pytest.mark.parametrize("method", CLOSED_FORM)
def test_identical_to_fit_one_by_one(method, normalize):
    sets = _sets()
    many = fit_many(sets, method, normalize=normalize)
    for pts, r in zip(sets, many):
        single = fit(pts, method, normalize=normalize)
        assert (r.kind, r.status, r.normalized, r.n_points) == \
            (single.kind, single.status, single.normalized, single.n_points)
        a = r.conic.coeffs / np.linalg.norm(r.conic.coeffs)
        b = single.conic.coeffs / np.linalg.norm(single.conic.coeffs)
        assert min(np.abs(a - b).max(), np.abs(a + b).max()) < 1e-8
        p, scale = _params(r)
        q, _ = _params(single)
        np.testing.assert_allclose(p, q, atol=1e-7 * scale)
        if r.ellipse is not None:
            assert r.ellipse.angle == pytest.approx(single.ellipse.angle, abs=1e-7)
        spread = single.rms_orthogonal + 1e-9 * scale
        assert abs(r.rms_orthogonal - single.rms_orthogonal) <= 1e-7 * spread
        assert r.rms_algebraic == pytest.approx(single.rms_algebraic, rel=1e-6, abs=1e-12)


def _error_of(pts, method):
    try:
        fit(pts, method)
    except FitError as exc:
        return str(exc)
    return None


def test_bad_sets_are_reported_in_place_and_do_not_sink_the_others():
    good = Ellipse((1, 2), (6, 3), 0.5).sample(20)
    bad = {
        "too few": good[:4],
        "nan": np.vstack([good[:10], [[np.nan, 1.0]]]),
        "inf": np.vstack([good[:10], [[np.inf, 1.0]]]),
        "shape": np.zeros((10, 3)),
        "ragged": [[1, 2], [3]],
        "text": "points",
        "collinear": np.column_stack([np.arange(10.0), 2 * np.arange(10.0)]),
        "repeated": np.repeat(good[:4], 5, axis=0),
        "far": good + 1e9,                      # raw fit refuses huge offsets
        "huge": good * 1e60,
        "complex": good + 1j,
    }
    sets = [good] + list(bad.values()) + [good]
    for method in ["fitzgibbon", "rosin", "hyper", "geometric", "sampson"]:
        results = fit_many(sets, method)
        assert len(results) == len(sets)
        assert results[0].status == results[-1].status == fit(good, method).status
        for (name, pts), r in zip(bad.items(), results[1:-1]):
            message = _error_of(pts, method)
            if message is None:             # e.g. sampson copes with a huge offset
                assert r.status != "error", (method, name)
                continue
            assert (r.status, r.kind, r.conic, r.converged) == ("error", "none", None, False)
            assert r.message == message, (method, name)
            json.dumps(r.to_dict())


def test_errors_raise_mode_and_argument_checks():
    sets = [Ellipse((0, 0), (3, 1), 0).sample(10), [[0, 0]] * 3]
    with pytest.raises(FitError, match="point set 1"):
        fit_many(sets, "fitzgibbon", errors="raise")
    with pytest.raises(FitError):
        fit_many(sets, "nope")
    with pytest.raises(FitError):
        fit_many(sets, "fitzgibbon", errors="ignore")
    with pytest.raises(FitError):
        fit_many(sets, "fitzgibbon", max_iter=3)
    assert fit_many([], "hyper") == []


def test_iterative_methods_and_residuals_flag():
    sets = _sets(6)
    for r, pts in zip(fit_many(sets, "geometric", max_iter=50), sets):
        assert r.ellipse == fit(pts, "geometric", max_iter=50).ellipse
    fast = fit_many(sets[:-1], "fitzgibbon", residuals=False)   # noisy sets: all vectorised
    assert all(math.isnan(r.rms_orthogonal) for r in fast)
    sets = sets[:-1]
    assert [r.ellipse for r in fast] == [r.ellipse for r in fit_many(sets, "fitzgibbon")]
    json.dumps([r.to_dict() for r in fast])


@pytest.mark.parametrize("solver", ["lm", "gn"])
def test_geometric_fits_in_lockstep_are_the_single_fits(solver):
    rng = np.random.default_rng(8)
    sets = []
    for _ in range(25):       # partial arcs, noisy: some converge slowly, some run off to infinity
        e = Ellipse(tuple(rng.uniform(-50, 50, 2)), (rng.uniform(5, 80), rng.uniform(1, 40)), rng.uniform(0, 3))
        n = int(rng.integers(6, 150))
        t = rng.uniform(0, 6.3) + np.linspace(0, rng.uniform(0.5, 6.3), n)
        sets.append(e.point_at(t) + rng.normal(0, rng.choice([0.05, 0.5, 2.0]), (n, 2)))
    sets.insert(3, [[0, 0], [1, 1], [2, 2], [3, 3], [4, 4]])         # collinear: an error in place
    starts = [None if k == 3 else fit(s, "fitzgibbon", normalize=True).ellipse for k, s in enumerate(sets)]
    starts = [e if e is not None else "fitzgibbon" for e in starts]
    for init in ("fitzgibbon", starts):
        many = fit_many(sets, "geometric", init=init, solver=solver, max_iter=60)
        for k, (r, pts) in enumerate(zip(many, sets)):
            if k == 3:
                assert r.status == "error" and "collinear" in r.message
                continue
            one = fit(pts, "geometric", init=init if isinstance(init, str) else init[k], solver=solver, max_iter=60)
            assert r.to_dict() == one.to_dict()
    assert {r.status for r in many} >= {"converged", "unbounded"}
    with pytest.raises(FitError, match="init has 2 entries for 26 point sets"):
        fit_many(sets, "geometric", init=starts[:2])


def test_sets_that_concatenate_still_get_their_own_errors():
    good = Ellipse((1, 2), (6, 3), 0.5).sample(20)
    nan = good.copy()
    nan[3] = np.nan
    sets = [good, good[:4], nan, good.astype(np.float32), good.round().astype(int).tolist(), good]
    results = fit_many(sets, "fitzgibbon")
    assert [r.status for r in results] == ["solved", "error", "error", "solved", "solved", "solved"]
    assert results[1].message == _error_of(good[:4], "fitzgibbon")
    assert results[2].message == _error_of(nan, "fitzgibbon")
    for pts, r in zip(sets[3:5], results[3:5]):
        np.testing.assert_allclose(r.ellipse.center, fit(pts, "fitzgibbon").ellipse.center, atol=1e-9)


def test_batch_results_are_read_only_and_copy_to_plain_results():
    import copy
    import pickle
    sets = _sets(8)[:-1]
    for r in fit_many(sets, "hyper"):
        assert type(r) is not FitResult and isinstance(r, FitResult)
        with pytest.raises(AttributeError):
            r.status = "changed"
        for twin in (pickle.loads(pickle.dumps(r)), copy.copy(r)):
            assert type(twin) is FitResult
            assert (twin.ellipse, twin.kind, twin.rms_orthogonal, twin.rms_algebraic, twin.n_points) == \
                (r.ellipse, r.kind, r.rms_orthogonal, r.rms_algebraic, r.n_points)
            assert twin.to_dict() == r.to_dict()


def test_equal_size_sets_match_fit_one_by_one():
    """Equal-size sets are fitted as views of one concatenation (the common case of many
    contours resampled to one length); a bad set among them is still reported alone."""
    rng = np.random.default_rng(11)
    sets = []
    for _ in range(300):
        e = Ellipse(rng.uniform(-50, 50, 2), rng.uniform(10, 100, 2), rng.uniform(0, math.pi))
        t0 = rng.uniform(0, 2 * math.pi)
        sets.append(e.point_at(np.linspace(t0, t0 + rng.uniform(2, 6), 50)) + rng.normal(0, 0.5, (50, 2)))
    sets[123] = np.full((50, 2), np.nan)
    for method in ("fitzgibbon", "hyper"):
        for k, r in enumerate(fit_many(sets, method)):
            if k == 123:
                assert r.status == "error"
                continue
            single = fit(sets[k], method)
            np.testing.assert_allclose(r.ellipse.center, single.ellipse.center, atol=1e-7 * single.ellipse.a)
            np.testing.assert_allclose(r.ellipse.semi_axes, single.ellipse.semi_axes, atol=1e-7 * single.ellipse.a)
            assert r.rms_orthogonal == pytest.approx(single.rms_orthogonal, rel=1e-7)


def test_a_new_closed_form_method_without_a_stacked_solver_is_fitted_set_by_set(monkeypatch):
    """The README's recipe for a new method (a function and a registry entry) is enough
    for fit_many: a method with no stacked solver is fitted one set at a time."""
    from visionfit.fitting import registry
    from visionfit.fitting.algebraic import fit_fitzgibbon
    from visionfit.fitting.many import dispatch

    methods = registry.METHODS + ("direct_copy",)
    monkeypatch.setattr(registry, "METHODS", methods)
    monkeypatch.setattr(dispatch, "METHODS", methods)
    monkeypatch.setitem(registry.CLOSED_FORM_FITTERS, "direct_copy", fit_fitzgibbon)
    rng = np.random.default_rng(5)
    sets = [Ellipse((3, 4), (6, 2), 0.3).sample(40) + rng.normal(0, 0.05, (40, 2)) for _ in range(5)]
    sets[2] = sets[2][:3]
    results = fit_many(sets, "direct_copy")
    assert results[2].status == "error" and "5" in results[2].message
    for k in (0, 1, 3, 4):
        expected = fit(sets[k], "fitzgibbon")
        assert results[k].method == "direct_copy"
        np.testing.assert_allclose(results[k].ellipse.semi_axes, expected.ellipse.semi_axes, rtol=1e-12)


@pytest.mark.parametrize("method", vf.METHODS)
@pytest.mark.parametrize("scale", [1e301, 1e-301])
def test_a_set_that_cannot_be_fitted_gets_its_own_error(method, scale):
    good = vf.Ellipse((3, 2), (5, 2), 0.4).sample(20)
    results = vf.fit_many([good * scale, good, good + 1.0], method)
    assert results[0].status == "error" and results[0].kind == "none" and results[0].message
    alone = [vf.fit(good, method), vf.fit(good + 1.0, method)]
    for r, single in zip(results[1:], alone):
        assert r.kind == single.kind == "ellipse"
        assert np.allclose(r.ellipse.semi_axes, single.ellipse.semi_axes, rtol=1e-8)
    with pytest.raises(vf.FitError, match="point set 0"):
        vf.fit_many([good * scale, good], method, errors="raise")


@pytest.mark.parametrize("method", ["paton", "taubin", "geometric", "sampson"])
@pytest.mark.parametrize("not_sets", [5, 2.5, np.float64(3), np.array(5), None, "sets.txt", b"sets"])
def test_a_number_or_a_string_instead_of_sets_is_a_fit_error(method, not_sets):
    # a number was a bare TypeError from list(); a string was fitted character by character
    with pytest.raises(FitError, match="point_sets must be an iterable of point sets"):
        fit_many(not_sets, method)
