"""The lean per-call path gives the answers the earlier implementation gave, to 1e-10.

``data/fit_reference.json`` holds what ``visionfit.fit`` returned, before the lean path,
for every method on varied point sets (``reference_cases.py``). Scales: a length is
compared relative to the set's size (its largest semi-axis or centre coordinate), a
coefficient vector relative to its norm and up to its sign (the same conic: the earlier
fitzgibbon took the sign LAPACK's eigenvector happened to have, the lean path makes
A > 0), a covariance relative to its largest entry. A residual (rms_algebraic,
rms_orthogonal, sigma) is a difference of larger terms, so it is compared to 1e-10 of
itself plus a thousand roundings of those terms (the monomials times the unit
coefficients; the coordinates), the most its earlier value itself was worth.

The geometric fits that :mod:`visionfit.fitting.geometric_small` takes (no options, small
sets) are compared as the earlier path's own rounding allows: moving its start by one
rounding moves its answers on these sets by up to 5.4e-11 of their size and its
covariances by up to 7.3e-9 (the circle), and changes its iteration count on 6 of these
13 sets (by up to 7) and which converged message it gives on some. So for them: 1e-9
(covariance 1e-8; rms_algebraic, not stationary at the minimum, 1e-9 of its terms), or on a
flat minimum what :func:`_small_tolerance` allows, the status exactly, any converged
message, and iterations within 10 (``test_geometric_small`` checks them against the general
path on random sets).
"""

import json
import math

import numpy as np
import pytest

import visionfit
from tests.fitting.reference_cases import REFERENCE, record

REL = 1e-10
DATA = json.loads(REFERENCE.read_text())
CASES = [(f["set"], f["method"], f["kwargs"], f["result"]) for f in DATA["fits"]]


def _close(got, want, scale, what):
    got, want = np.array(got, dtype=float), np.array(want, dtype=float)
    assert got.shape == want.shape, what
    assert np.array_equal(np.isnan(got), np.isnan(want)), what
    ok = ~np.isnan(want)
    assert np.all(np.abs(got[ok] - want[ok]) <= REL * scale), (what, got, want)


EPS = np.finfo(float).eps


def _algebraic_terms(points, coeffs) -> float:
    """RMS over the points of sum_j |d_ij a_j|, a the unit coefficients: what cancels in D a."""
    if coeffs is None:
        return 0.0
    x, y = points[:, 0], points[:, 1]
    D = np.column_stack([x * x, x * y, y * y, x, y, np.ones_like(x)])
    a = np.array(coeffs) / np.linalg.norm(coeffs)
    return float(np.sqrt(np.mean(np.sum(np.abs(D * a), axis=1) ** 2)))


def _none_as_nan(values):
    return [math.nan if v is None else v for v in values]


#: The messages of a converged geometric fit.
_CONVERGED = ("step below xtol=1e-10", "relative cost decrease below ftol=1e-14",
              "no step lowers the cost further (at a minimum)")


def _small_geometric(points, method, kwargs) -> bool:
    """Whether the lean small-set geometric path answers this fit."""
    from visionfit.fitting import geometric_small, lean

    if method != "geometric" or kwargs or len(points) > geometric_small.SMALL_N:
        return False
    framed = lean.clear_frame(points, True)
    return framed is not None and geometric_small.fit_small(framed) is not None


@pytest.mark.parametrize(("name", "method", "kwargs", "want"), CASES,
                         ids=[f"{s}-{m}-{k}" for s, m, k, _ in CASES])
def test_same_answer_as_before(name, method, kwargs, want):
    global REL
    got = record(np.array(DATA["points"][name]), method, kwargs)
    if "error" in want:
        assert got == want
        return
    small = _small_geometric(np.array(DATA["points"][name]), method, kwargs)
    exact_keys = ("kind", "status", "converged", "normalized", "n_points")
    if small:
        assert got["status"] == "converged" and got["message"] in _CONVERGED
        assert abs(got["iterations"] - want["iterations"]) <= 10
    else:
        exact_keys += ("iterations", "message")
    for key in exact_keys:
        assert got[key] == want[key], key
    REL = _small_tolerance(np.array(DATA["points"][name]), got, want) if small else 1e-10
    try:
        _compare(name, got, want, small)
    finally:
        REL = 1e-10


def _small_tolerance(points, got, want) -> float:
    """The relative tolerance for a fit of the small geometric path: 1e-9, or on a flat
    minimum (the ellipse moved by more) ten times the ellipse's move, once the costs agree to
    1e-12 (and the distances' rounding) and the move is within 1e-5 of the standard errors:
    the stopping rule fixes such a minimum only to about sqrt(1e-14 (N - 5)) of them."""
    (cx, cy, a, b, angle), (gx, gy, ga, gb, gangle) = want["ellipse"], got["ellipse"]
    size = max(abs(cx), abs(cy), a)
    turn = (gangle - angle + math.pi / 2) % math.pi - math.pi / 2
    moves = np.abs([gx - cx, gy - cy, ga - a, gb - b, turn])
    cost, cost0 = got["details"]["cost"], want["details"]["cost"]
    floor = 2 * math.sqrt(cost0 * len(points)) * 1e3 * EPS * np.max(np.abs(points))
    assert abs(cost - cost0) <= 1e-12 * cost0 + floor, ("cost", cost, cost0)
    diff = max(np.max(moves[:4]) / size, moves[4] * (a - b) / a)
    if diff <= 1e-9:
        return 1e-9
    se = np.sqrt(np.diag(np.array(want["covariance"], dtype=float).reshape(5, 5)))
    assert np.max(moves / se) <= 1e-5, ("flat minimum", moves / se)
    return 10 * diff


def _compare(name, got, want, small):
    assert (got["coeffs"] is None) == (want["coeffs"] is None)
    if want["coeffs"] is not None:
        sign = 1.0 if np.dot(got["coeffs"], want["coeffs"]) >= 0 else -1.0
        _close(sign * np.array(got["coeffs"]), want["coeffs"], np.linalg.norm(want["coeffs"]), "coeffs")
    assert (got["ellipse"] is None) == (want["ellipse"] is None)
    if want["ellipse"] is not None:
        cx, cy, a, b, angle = want["ellipse"]
        size = max(abs(cx), abs(cy), a)
        _close(got["ellipse"][:4], want["ellipse"][:4], size, "ellipse")
        turn = (got["ellipse"][4] - angle + math.pi / 2) % math.pi - math.pi / 2
        assert abs(turn) <= REL * max(1.0, a / max(a - b, 1e-300)), "angle"
    points = np.array(DATA["points"][name])
    floors = {"rms_algebraic": _algebraic_terms(points, want["coeffs"]),
              "rms_orthogonal": np.max(np.abs(points)), "sigma": np.max(np.abs(points))}
    for key, floor in floors.items():
        w, g = _none_as_nan([want[key]])[0], _none_as_nan([got[key]])[0]
        assert math.isnan(w) == math.isnan(g), key
        if not math.isnan(w):
            # the small path's coefficients may move by REL of their norm: D a by REL of its terms
            roundings = REL if small and key == "rms_algebraic" else 1e3 * EPS
            assert abs(g - w) <= REL * abs(w) + roundings * floor, (key, g, w)
    assert (got["covariance"] is None) == (want["covariance"] is None)
    if want["covariance"] is not None:
        scale = np.max(np.abs(want["covariance"])) * (10 if small else 1)
        _close(got["covariance"], want["covariance"], scale, "covariance")
    assert got["details"].keys() == want["details"].keys()
    for key, value in want["details"].items():
        if isinstance(value, float):
            _close([got["details"][key]], [value], max(abs(value), 1e-300), key)
        else:
            assert got["details"][key] == value, key


def test_the_reference_covers_every_method_and_outcome():
    methods = {m for _, m, _, _ in CASES}
    assert methods == set(visionfit.METHODS)
    kinds = {w.get("kind", "error") for _, _, _, w in CASES}
    assert {"ellipse", "hyperbola", "none", "error"} <= kinds


@pytest.mark.parametrize("method", ["paton", "rosin", "gander", "bookstein", "fitzgibbon", "taubin", "hyper"])
def test_the_lean_path_answers_most_closed_form_fits_of_the_reference(method):
    """So the comparison above covers it: it declines only near a tolerance or an error."""
    from visionfit.fitting import lean
    from visionfit.fitting.lean_methods import LEAN_METHODS, lean_fit

    def taken_by_lean_path(points, normalize):
        framed = lean.clear_frame(points)
        return framed is not None and lean_fit(points, framed, method, normalize) is not None

    taken = [taken_by_lean_path(np.array(DATA["points"][name]), bool(kwargs.get("normalize")))
             for name, m, kwargs, _ in CASES if m == method]
    assert method in LEAN_METHODS
    assert sum(taken) >= 0.6 * len(taken)


def test_residuals_are_computed_when_first_read_and_from_the_points_as_given():
    pts = visionfit.Ellipse((3, 2), (50, 20), 0.4).sample(20) + np.random.default_rng(1).normal(0, 0.5, (20, 2))
    r = visionfit.fit(pts, "fitzgibbon")
    read = visionfit.fit(pts, "fitzgibbon")
    before = (read.rms_orthogonal, read.rms_algebraic)
    pts += 100.0                       # the caller changes its array afterwards
    assert (r.rms_orthogonal, r.rms_algebraic) == before and before[0] > 0
