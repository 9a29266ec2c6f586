"""Points on line pairs: every method says what is really wrong, the same in every frame."""

import numpy as np
import pytest

import visionfit as vf

FOUR_COLLINEAR_PLUS_ONE = [
    [[0, 0], [1, 0], [2, 0], [3, 0], [1, 5]],
    [[0, 0], [1, 1], [2, 2], [3, 3], [0, 1]],
    [[10, 10], [11, 10], [12, 10], [13, 10], [11, 15]],
    [[0.9963993522735126, -0.15748314804554892], [1.5734277045168126, -0.9231284699761458],
     [0.5636280880910378, 0.4167508434023987], [0.7078851761518627, 0.22533951291974952],
     [-6.771287926283071, -12.297217974319489]],
]


def _outcome(points, method, normalize):
    try:
        r = vf.fit(points, method, normalize=normalize)
    except vf.FitError as exc:
        return "FitError", str(exc)
    return r.kind, r.message


@pytest.mark.parametrize("points", FOUR_COLLINEAR_PLUS_ONE)
def test_fitzgibbon_refuses_line_pairs_in_every_frame(points):
    for normalize in (False, True):
        with pytest.raises(vf.FitError, match="line pair"):
            vf.fit(points, "fitzgibbon", normalize=normalize)
    [r] = vf.fit_many([points], "fitzgibbon")
    assert r.status == "error" and "line pair" in r.message


@pytest.mark.parametrize("points", FOUR_COLLINEAR_PLUS_ONE)
@pytest.mark.parametrize("method", ["geometric", "sampson", "jeffreys"])
def test_iterative_fits_say_there_is_no_starting_ellipse(points, method):
    with pytest.raises(vf.FitError) as caught:
        vf.fit(points, method)
    message = str(caught.value)
    assert message.startswith(f"{method}: no starting ellipse") and "line pair" in message
    assert "init must be" not in message and "start from fitzgibbon" not in message


@pytest.mark.parametrize("method", vf.METHODS)
def test_every_method_answers_alike_in_raw_and_normalised_coordinates(method):
    for points in FOUR_COLLINEAR_PLUS_ONE:
        raw, normalised = _outcome(points, method, False), _outcome(points, method, True)
        assert raw[0] == normalised[0]


def test_fitzgibbon_is_an_ellipse_or_a_fit_error_the_same_in_both_frames():
    rng = np.random.default_rng(1)
    for _ in range(300):
        direction, origin = rng.normal(size=2), rng.normal(size=2) * rng.choice([1, 10, 100])
        line = origin + np.outer(rng.normal(size=rng.integers(4, 7)), direction)
        points = np.vstack([line, origin + rng.normal(size=(rng.integers(1, 3), 2)) * rng.choice([1, 5])])
        raw, normalised = (_outcome(points, "fitzgibbon", nz)[0] for nz in (False, True))
        assert raw == normalised and raw in ("ellipse", "FitError")


@pytest.mark.parametrize("method", ["geometric", "sampson", "jeffreys"])
def test_an_iterative_result_never_carries_an_ellipse_its_conic_calls_something_else(method):
    from visionfit.fitting.geometric import GeometricSolution
    from visionfit.fitting.registry import iterative_result

    pts = vf.Ellipse((0, 0), (10, 1e-7), 0.2).sample(20)
    t = np.zeros(len(pts))
    needle = GeometricSolution((0.0, 0.0), (10.0, 1e-7), 0.2, t, 5, "converged", "step below xtol", 0.0)
    r = iterative_result(method, pts, True, {}, needle)
    assert r.status == "degenerate" and r.kind == "none" and r.ellipse is None and not r.converged
    thin = GeometricSolution((0.0, 0.0), (10.0, 1e-3), 0.2, t, 5, "converged", "step below xtol", 0.0)
    r = iterative_result(method, pts, True, {}, thin)
    assert r.kind == "ellipse" and r.ellipse.semi_axes == pytest.approx((10.0, 1e-3))
