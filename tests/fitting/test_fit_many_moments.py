"""The moment algebra behind batched taubin and hyper: sums of monomials, polynomial leverage
terms, the blocked solve and its fallbacks give the per-point definitions and the single fit."""

import math

import numpy as np
import pytest

from tests.fitting.test_fit_many_hyper import _unit, _varied_sets
from visionfit import fit, fit_many
from visionfit.fitting import statistical
from visionfit.fitting.many import StackedFitResult, moments, scatter
from visionfit.fitting.statistical import XI_TO_COEFFS, monomial_index


def _padded_stack(rng, sizes, width):
    Q = np.zeros((len(sizes), width, 2))
    mask = np.zeros((len(sizes), width), bool)
    for k, n in enumerate(sizes):
        Q[k, :n] = rng.normal(0, 3, (n, 2)) + rng.uniform(-20, 20, 2)
        mask[k, :n] = True
    return Q, mask


def test_monomial_index_orders_by_degree_then_power_of_y():
    order = [(d - b, b) for d in range(7) for b in range(d + 1)]
    assert [monomial_index(p, q) for p, q in order] == list(range(len(order)))


@pytest.mark.parametrize("padded", [False, True])
def test_the_sums_hold_every_monomial_sum_to_degree_six(padded):
    rng = np.random.default_rng(4)
    sizes = [7, 12, 30, 30] if padded else [30] * 4
    Q, mask = _padded_stack(rng, sizes, 30)
    centroid = np.array([Q[k, :n].mean(axis=0) for k, n in enumerate(sizes)])
    sums = moments.centred_moments(Q, mask if padded else None, 6)[1]
    powers = [(d - b, b) for d in range(7) for b in range(d + 1)]
    for k, n in enumerate(sizes):
        x, y = (Q[k, :n] - centroid[k]).T
        direct = np.array([np.sum(x**p * y**q) for p, q in powers])
        assert [monomial_index(p, q) for p, q in powers] == list(range(len(powers)))
        np.testing.assert_allclose(sums[:, k], direct, rtol=1e-12, atol=1e-12 * np.abs(direct).max())
    # the centroids they are centred on, and the scatter matrix the other methods factor
    found, sums = moments.centred_moments(Q, mask if padded else None, 4)
    np.testing.assert_allclose(found, centroid, rtol=1e-14, atol=1e-14)
    entries = moments.scatter_entries(sums)
    for k, n in enumerate(sizes):
        x, y = (Q[k, :n] - centroid[k]).T
        d = np.array([x, y, np.ones_like(x), x * x, x * y, y * y])
        S = d @ d.T
        np.testing.assert_allclose([[e[k] for e in row] for row in entries], S, rtol=1e-12,
                                   atol=1e-12 * np.abs(S).max())


def test_leverage_terms_are_the_per_point_sums():
    """sum lev xi and sum V0[xi] M5 xi xi^T, read from moments, against the sums over
    points of their definitions, for any symmetric M5."""
    rng = np.random.default_rng(5)
    r = math.sqrt(2)
    pts = [rng.normal(0, 1, (n, 2)) for n in (6, 25, 40)]
    M5 = rng.normal(size=(len(pts), 6, 6))
    M5 = M5 + np.swapaxes(M5, 1, 2)
    mom = np.array([[np.sum(x ** (d - b) * y**b) for d in range(7) for b in range(d + 1)] for x, y in (p.T for p in pts)])
    upper = M5.reshape(len(M5), 36)[:, statistical._UPPER]
    cross = statistical._leverage_sums(mom, upper) * statistical.XI_TO_COEFFS
    weighted = cross[:, 5].copy()
    cross[:, 5] = 0.0
    for k, p in enumerate(pts):
        want_w, want_c = np.zeros(6), np.zeros((6, 6))
        for x, y in p:
            xi = np.array([x * x, r * x * y, y * y, r * x, r * y, 1.0])
            dx = np.array([2 * x, r * y, 0, r, 0, 0])
            dy = np.array([0, r * x, 2 * y, 0, r, 0])
            m = M5[k] @ xi
            want_w += (xi @ m) * xi
            want_c += np.outer(np.outer(dx, dx) @ m + np.outer(dy, dy) @ m, xi)
        scale = np.abs(want_c).max()
        np.testing.assert_allclose(weighted[k], want_w, rtol=0, atol=1e-11 * np.abs(want_w).max())
        np.testing.assert_allclose(cross[k], want_c, rtol=0, atol=1e-11 * scale)


def test_moment_matrix_is_the_mean_of_xi_xi_t():
    rng = np.random.default_rng(6)
    x, y = rng.normal(0, 1, (2, 33))
    mom = np.array([np.sum(x ** (d - b) * y**b) for d in range(5) for b in range(d + 1)])
    xi = np.array([x * x, x * y, y * y, x, y, np.ones_like(x)]) * XI_TO_COEFFS[:, None]
    M = statistical.moment_matrix(mom[None], np.array([33.0]))[0]
    np.testing.assert_allclose(M, xi @ xi.T / 33, rtol=1e-13, atol=1e-15)


def _assert_single(sets, results, method, stacked=None):
    """Each result is the single fit's; with ``stacked``, exactly those sets were answered by
    the batch (a fallback that failed would hand its sets to the single fit instead)."""
    if stacked is not None:
        assert [isinstance(r, StackedFitResult) for r in results] == stacked
    for points, batched in zip(sets, results):
        single = fit(points, method)
        assert batched.kind == single.kind
        np.testing.assert_allclose(_unit(batched.conic.coeffs), _unit(single.conic.coeffs), rtol=0, atol=1e-9)


def test_hyper_blocks_of_any_size_give_the_single_fit(monkeypatch):
    sets = _varied_sets(7)[:60]
    stacked = [isinstance(r, StackedFitResult) for r in fit_many(sets, "hyper")]
    monkeypatch.setattr(scatter, "_SOLVE_BLOCK", 7)        # many blocks, a ragged last one
    _assert_single(sets, fit_many(sets, "hyper"), "hyper", stacked)


def test_hyper_sets_whose_fast_solve_fails_get_the_stacked_qr_fit(monkeypatch):
    fast = scatter.hyper_from_moments

    def failing(*args):
        coeffs, ok = fast(*args)
        ok[::2] = False
        return coeffs, ok

    sets = _varied_sets(8)[:40]
    stacked = [isinstance(r, StackedFitResult) for r in fit_many(sets, "hyper")]
    monkeypatch.setattr(scatter, "hyper_from_moments", failing)
    _assert_single(sets, fit_many(sets, "hyper"), "hyper", stacked)


def test_taubin_falls_back_to_eigh_where_the_dominant_vector_does_not_converge(monkeypatch):
    fast = scatter.dominant_eigenvector

    def failing(A):
        v, mu, ok = fast(A)
        v[1::2] = np.nan                 # must not be used
        ok[1::2] = False
        return v, mu, ok

    sets = _varied_sets(9)[:40]
    stacked = [isinstance(r, StackedFitResult) for r in fit_many(sets, "taubin")]
    monkeypatch.setattr(scatter, "dominant_eigenvector", failing)
    _assert_single(sets, fit_many(sets, "taubin"), "taubin", stacked)


def test_hyper_of_tiny_sets_is_fitted_from_the_points(monkeypatch):
    """The centred sixth powers of a set 1e-50 across reach the underflow range: such sets
    are not solved from their sums of monomials but by the stacked QR fit of their points."""
    redone = []
    stacked_qr = scatter.fit_stack

    def recording(q, mask, method):
        redone.append(len(q))
        return stacked_qr(q, mask, method)

    monkeypatch.setattr(scatter, "fit_stack", recording)
    base = _varied_sets(10)[:6]
    stacked = [isinstance(r, StackedFitResult) for r in fit_many(base, "hyper")]
    redone.clear()
    sets = [p * 1e-50 for p in base]
    _assert_single(sets, fit_many(sets, "hyper"), "hyper", stacked)
    assert sum(redone) == sum(stacked)


def test_cholesky_from_the_sums_is_the_factor_of_the_scatter_matrix():
    """The factor of the normalised scatter matrix, made from rows of numbers, against
    numpy's Cholesky; a set of five points (rank 5) is flagged, not factored."""
    rng = np.random.default_rng(11)
    sizes = [30, 30, 5]
    Q, mask = _padded_stack(rng, sizes, 30)
    centroid, sums = moments.centred_moments(Q, mask, 4)
    radius = np.sqrt((sums[3] + sums[5]) / sums[0])
    norm = moments.normalised(sums, radius)
    r, ok = moments.cholesky_entries(moments.scatter_entries(norm))
    assert ok.tolist() == [True, True, False]
    R = moments.upper_matrix(r)
    for k in (0, 1):
        n = sizes[k]
        x, y = ((Q[k, :n] - centroid[k]) / radius[k]).T
        d = np.array([x, y, np.ones_like(x), x * x, x * y, y * y])
        np.testing.assert_allclose(R[k], np.linalg.cholesky(d @ d.T).T, rtol=0, atol=1e-11)


def test_sets_too_long_for_one_thread_blas_give_the_same_sums(monkeypatch):
    """Sets longer than OpenBLAS's threading size are summed by numpy's own loop, one set
    per block: the same sums (forced here by lowering the threshold)."""
    rng = np.random.default_rng(12)
    Q, mask = _padded_stack(rng, [30, 17, 25], 30)
    want = moments.centred_moments(Q, mask, 6)
    monkeypatch.setattr(moments, "GEMV_THREADED", 8)
    got = moments.centred_moments(Q, mask, 6)
    for a, b in zip(got, want):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13 * np.abs(b).max())
