"""The lean small-set geometric fit gives the general path's answers, and hands back the rest.

``fit(pts, "geometric")`` without options takes :mod:`visionfit.fitting.geometric_small`
for up to ``SMALL_N`` points; any option takes the general path, which is how these tests
reach it. The lean path is another algorithm for the same minimum (Levenberg-Marquardt over
the ellipse and the feet jointly, with Newton terms, and MINPACK's convergence test besides
the general path's), so the iterations and which of the converged messages is given may
differ; the minimum may not. Tolerances: the costs to 1e-12 (and the rounding of the
distances); parameters to 1e-9 of the ellipse's size where the minimum is well determined;
on flat minima (short arcs) the stopping rule (relative cost decrease below 1e-14) leaves
them determined only to about sqrt(1e-14 (N - 5)) standard errors, so there they must agree
to 1e-5 of the fit's standard errors.
The covariance (the KCR bound at the fitted ellipse) moves with the ellipse times its
condition: to 1e-5 of its largest entry (up to 1e-6 on 3,000 random sets).
"""

import math

import numpy as np
import pytest

import visionfit
from visionfit.fitting import geometric_small, lean
from visionfit.io.samples import samples_dir

CONVERGED = ("step below xtol=1e-10", "relative cost decrease below ftol=1e-14",
             "no step lowers the cost further (at a minimum)")


def general(pts):
    return visionfit.fit(pts, "geometric", solver="lm")       # an option: the general path


def taken(pts) -> bool:
    framed = lean.clear_frame(pts, True)
    return framed is not None and len(pts) <= geometric_small.SMALL_N and \
        geometric_small.fit_small(framed) is not None


def _params(e):
    return np.array([*e.center, *e.semi_axes])


def assert_same_fit(got, want, points):
    assert (got.kind, got.status, got.converged, got.n_points) == (want.kind, want.status, want.converged,
                                                                   want.n_points)
    assert got.message in CONVERGED and want.message in CONVERGED
    assert got.details.keys() == want.details.keys()
    assert (got.details["init"], got.details["solver"]) == (want.details["init"], want.details["solver"])
    e, w = got.ellipse, want.ellipse
    size = max(abs(w.center[0]), abs(w.center[1]), w.a)
    turn = (e.angle - w.angle + math.pi / 2) % math.pi - math.pi / 2
    diff = max(np.max(np.abs(_params(e) - _params(w))) / size, abs(turn) * (w.a - w.b) / w.a)
    # a distance is rounded to about 1e3 eps of the coordinates: the cost to 2 sqrt(cost n) of that
    floor = 2 * math.sqrt(want.details["cost"] * len(points)) * 1e3 * np.finfo(float).eps * np.max(np.abs(points))
    cost, cost0 = got.details["cost"], want.details["cost"]
    assert abs(cost - cost0) <= 1e-12 * cost0 + floor, (cost, cost0)
    if diff > 1e-9:      # a flat minimum: the same to a small fraction of the standard errors
        se = np.array(list(want.std_errors.values()))
        steps = np.abs(np.array([*_params(e), turn + w.angle]) - np.array([*_params(w), w.angle])) / se
        assert np.max(steps) <= 1e-5, (diff, steps)
    assert got.rms_orthogonal == pytest.approx(want.rms_orthogonal, rel=1e-9, abs=floor / len(points))
    assert got.sigma == pytest.approx(want.sigma, rel=1e-9, abs=floor / len(points))
    cov, cov0 = got.covariance, want.covariance
    assert (cov is None) == (cov0 is None)
    if cov0 is not None:        # the KCR bound at the fit: it moves with the ellipse, by its condition
        assert np.max(np.abs(cov - cov0)) <= 1e-5 * np.max(np.abs(cov0))


def random_sets(count, seed):
    """Full and partial arcs, random or even spacing, 6 to 200 points, noise from 1e-3 to 20% of
    the minor semi-axis, ellipses from nearly circles to 1:30, anywhere up to 1e4 from the origin."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        a = rng.uniform(1, 100)
        e = visionfit.Ellipse(rng.uniform(-1e4, 1e4, 2) * rng.choice([0, 1e-3, 1]), (a, a * rng.uniform(0.03, 1)),
                              rng.uniform(0, math.pi))
        n = int(rng.integers(6, 200))
        arc = rng.uniform(1.0, 2 * math.pi)
        t = rng.uniform(0, 7) + (rng.uniform(0, arc, n) if rng.random() < 0.5 else np.linspace(0, arc, n))
        sigma = e.b * 10 ** rng.uniform(-3, math.log10(0.2))
        yield e.point_at(t) + rng.normal(0, sigma, (n, 2))


def test_same_answers_as_the_general_path_on_random_sets():
    lean_count = 0
    for pts in random_sets(600, seed=20):
        if not taken(pts):
            continue
        lean_count += 1
        want = general(pts)
        assert want.status == "converged"           # the lean path answers only converged fits
        assert_same_fit(visionfit.fit(pts, "geometric"), want, pts)
    assert lean_count >= 400                        # most such sets are taken


@pytest.mark.parametrize("name", sorted(p.stem for p in (samples_dir() / "points").glob("*.txt")))
def test_the_study_samples_get_the_general_paths_answer(name):
    pts = visionfit.load_points(samples_dir() / "points" / f"{name}.txt")
    got, want = visionfit.fit(pts, "geometric"), general(pts)
    if want.status != "converged":                  # handed back: the general path's answer itself
        assert not taken(pts)
        assert (got.status, got.message, got.iterations) == (want.status, want.message, want.iterations)
        return
    assert_same_fit(got, want, pts)


def test_the_benchmark_set_is_taken_and_takes_fewer_iterations():
    """The speed benchmark's set (``scripts/bench_fit.py``): its minimum in 3 iterations, where
    the general path takes 5 (its steps are held back by the damping, and it confirms the
    minimum by steps that change the cost by rounding)."""
    t = np.linspace(0.0, 2 * math.pi, 20, endpoint=False)
    pts = visionfit.Ellipse((0, 0), (100, 50), 0.0).point_at(t) + np.random.default_rng(1).normal(0, 1, (20, 2))
    assert taken(pts)
    got, want = visionfit.fit(pts, "geometric"), general(pts)
    assert_same_fit(got, want, pts)
    assert got.iterations <= 3 < want.iterations


def test_fewer_iterations_than_the_general_path_on_most_sets():
    """On random sets the joint Newton-type steps take fewer iterations than the general path's
    Gauss-Newton ones (a few more on some short arcs, where both walk a long valley)."""
    differences = [visionfit.fit(pts, "geometric").iterations - general(pts).iterations
                   for pts in random_sets(150, seed=21) if taken(pts)]
    assert len(differences) >= 100
    assert np.median(differences) < 0 and np.mean(np.array(differences) <= 0) >= 0.8


@pytest.mark.parametrize("case", ["hyperbola", "line", "exact", "too many", "integer"])
def test_unusual_sets_are_handed_to_the_general_path(case):
    """No finite best ellipse, a near-line, points exactly on an ellipse (no clear frame),
    more than SMALL_N points, a non-float array: the general path answers, bit for bit."""
    rng = np.random.default_rng(3)
    if case == "hyperbola":
        s = np.linspace(-1.5, 1.5, 15)
        pts = np.column_stack([np.cosh(s), np.sinh(s)]) * [3, 2] + rng.normal(0, 0.01, (15, 2))
    elif case == "line":
        x = np.linspace(0, 10, 20)
        pts = np.column_stack([x, 0.5 * x + 1e-3 * (x - 5) ** 2]) + rng.normal(0, 1e-5, (20, 2))
    elif case == "exact":
        pts = visionfit.Ellipse((3, 2), (5, 2), 0.4).sample(20)
    elif case == "too many":
        pts = visionfit.perturb(visionfit.Ellipse((3, 2), (5, 2), 0.4).sample(geometric_small.SMALL_N + 1), 0.05,
                                seed=2)
    else:
        pts = np.round(visionfit.Ellipse((30, 20), (50, 20), 0.4).sample(40)).astype(int)
    if case != "integer":
        assert not taken(pts)
    got, want = visionfit.fit(pts, "geometric"), general(pts)
    assert (got.status, got.message, got.iterations) == (want.status, want.message, want.iterations)
    if want.ellipse is not None:
        assert got.ellipse == want.ellipse


def test_the_result_is_a_full_geometric_result():
    pts = visionfit.perturb(visionfit.Ellipse((3, 2), (5, 2), 0.4).sample(25), 0.05, seed=4)
    r = visionfit.fit(pts, "geometric")
    assert taken(pts)
    assert r.method == "geometric" and r.normalized and r.kind == "ellipse" and r.conic.kind == "ellipse"
    assert r.details["init"] == "fitzgibbon" and r.details["solver"] == "lm"
    assert set(r.std_errors) == {"cx", "cy", "a", "b", "angle"}
    assert r.rms_orthogonal == pytest.approx(math.sqrt(r.details["cost"] / 25), rel=1e-12)
    kept = pts.copy()
    pts += 100.0                                    # the caller changes its array afterwards
    assert r.rms_algebraic == visionfit.fit(kept, "geometric").rms_algebraic


def test_foot_parameters_are_the_exact_feet():
    """The solution's t are the feet of the points on its ellipse, to the general solver's tolerance."""
    from visionfit.geometry.ellipse_distance import foot_points_local

    pts = visionfit.perturb(visionfit.Ellipse((3, 2), (8, 2), 1.0).sample(30, 0.5, 4.0), 0.1, seed=5)
    sol = geometric_small.fit_small(lean.clear_frame(pts, True))
    e = visionfit.Ellipse(sol.center, sol.semi_axes, sol.angle)
    a, b = sol.semi_axes
    c, s = math.cos(sol.angle), math.sin(sol.angle)
    x, y = a * np.cos(sol.t), b * np.sin(sol.t)
    model = np.column_stack([c * x - s * y + sol.center[0], s * x + c * y + sol.center[1]])
    exact = e.to_local(pts)
    feet = foot_points_local(exact, e.a, e.b)
    np.testing.assert_allclose(e.to_local(model), feet, atol=1e-9 * e.a)
