"""The lean per-call paths of the closed-form methods (``fitting.lean``, ``fitting.lean_methods``)
against the general path, where the reference fixture has no cases: many points (the blocked
QR), every method, raw and normalised, and results that keep their own points."""

import numpy as np
import pytest

import visionfit
from visionfit import Ellipse
from visionfit.fitting import lean
from visionfit.fitting.lean_methods import LEAN_METHODS, lean_fit


def _noisy(n, seed, arc=2 * np.pi):
    rng = np.random.default_rng(seed)
    e = Ellipse(rng.uniform(-50, 50, 2), rng.uniform(10, 100, 2), rng.uniform(0, np.pi))
    return e.point_at(rng.uniform(0, arc, n)) + rng.normal(0, 0.3, (n, 2))


@pytest.mark.parametrize("n", [lean.QR_BLOCK - 1, 3 * lean.QR_BLOCK, 3 * lean.QR_BLOCK + 4, 3 * lean.QR_BLOCK + 7])
def test_the_blocked_factor_is_the_qr_factor_of_the_whole_design_matrix(n):
    """Up to the signs of its rows, whatever the size of the last block (fewer than six rows too)."""
    rows = np.random.default_rng(n).normal(size=(6, n))
    got = lean.triangular_factor(rows.copy()) * (1 - np.tri(6, k=-1))
    want = np.linalg.qr(rows.T, mode="r")
    signs = np.sign(np.diag(got) * np.diag(want))
    np.testing.assert_allclose(got * signs[:, None], want, rtol=0, atol=1e-12 * np.abs(want).max())


@pytest.mark.parametrize("method", LEAN_METHODS)
@pytest.mark.parametrize("normalize", [False, True])
def test_lean_answers_match_the_general_path_on_many_points(method, normalize):
    """A list of points takes the general path; the same points as an array the lean one."""
    for n, arc in ((3 * lean.QR_BLOCK + 5, 2 * np.pi), (2500, 2.0)):
        pts = _noisy(n, n, arc)
        assert lean_fit(pts, lean.clear_frame(pts), method, normalize) is not None
        lean_result = visionfit.fit(pts, method, normalize=normalize)
        general = visionfit.fit(pts.tolist(), method, normalize=normalize)
        a, b = lean_result.conic.coeffs, general.conic.coeffs
        sign = 1.0 if a @ b >= 0 else -1.0
        assert np.max(np.abs(sign * a - b)) <= 1e-10 * np.linalg.norm(b)
        assert lean_result.kind == general.kind == "ellipse"
        np.testing.assert_allclose([*lean_result.ellipse.center, *lean_result.ellipse.semi_axes],
                                   [*general.ellipse.center, *general.ellipse.semi_axes], rtol=0,
                                   atol=1e-10 * max(general.ellipse.semi_axes))
        assert (lean_result.normalized, lean_result.status, lean_result.n_points) == \
            (general.normalized, general.status, general.n_points)


@pytest.mark.parametrize("method", LEAN_METHODS)
def test_a_lean_result_keeps_its_own_points(method):
    pts = _noisy(30, 3)
    r = visionfit.fit(pts, method)
    want = visionfit.fit(pts.copy(), method).rms_orthogonal
    pts += 1000.0
    assert r.rms_orthogonal == want and want > 0


def test_hyperbola_like_points_give_the_general_paths_kind():
    t = np.linspace(-1.5, 1.5, 15)
    pts = np.column_stack([3 * np.cosh(t), 2 * np.sinh(t)]) + np.random.default_rng(0).normal(0, 0.01, (15, 2))
    for method in ("paton", "taubin", "hyper"):
        assert visionfit.fit(pts, method).kind == visionfit.fit(pts.tolist(), method).kind == "hyperbola"
