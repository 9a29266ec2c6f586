"""The lean per-call path gives the answers the earlier implementation gave, to 1e-10.

``data/fit_reference.json`` holds what ``visionfit.fit`` returned, before the lean path,
for every method on varied point sets (``reference_cases.py``). Scales: a length is
compared relative to the set's size (its largest semi-axis or centre coordinate), a
coefficient vector relative to its norm, a covariance relative to its largest entry.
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


def _none_as_nan(values):
    return [math.nan if v is None else v for v in values]


@pytest.mark.parametrize(("name", "method", "kwargs", "want"), CASES,
                         ids=[f"{s}-{m}-{k}" for s, m, k, _ in CASES])
def test_same_answer_as_before(name, method, kwargs, want):
    got = record(np.array(DATA["points"][name]), method, kwargs)
    if "error" in want:
        assert got == want
        return
    for key in ("kind", "status", "iterations", "converged", "normalized", "n_points", "message"):
        assert got[key] == want[key], key
    assert (got["coeffs"] is None) == (want["coeffs"] is None)
    if want["coeffs"] is not None:
        _close(got["coeffs"], want["coeffs"], np.linalg.norm(want["coeffs"]), "coeffs")
    assert (got["ellipse"] is None) == (want["ellipse"] is None)
    if want["ellipse"] is not None:
        cx, cy, a, b, angle = want["ellipse"]
        size = max(abs(cx), abs(cy), a)
        _close(got["ellipse"][:4], want["ellipse"][:4], size, "ellipse")
        turn = (got["ellipse"][4] - angle + math.pi / 2) % math.pi - math.pi / 2
        assert abs(turn) <= REL * max(1.0, a / max(a - b, 1e-300)), "angle"
    for key in ("rms_algebraic", "rms_orthogonal", "sigma"):
        w = _none_as_nan([want[key]])
        _close(_none_as_nan([got[key]]), w, max(abs(w[0]), 1e-300) if not math.isnan(w[0]) else 1.0, key)
    assert (got["covariance"] is None) == (want["covariance"] is None)
    if want["covariance"] is not None:
        _close(got["covariance"], want["covariance"], np.max(np.abs(want["covariance"])), "covariance")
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
