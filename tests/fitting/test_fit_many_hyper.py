"""Batched hyper (moments, leverages and a stacked pencil) gives the single fit's answers."""

import math

import numpy as np
import pytest

from visionfit import Ellipse, fit, fit_many
from visionfit.fitting import statistical


def _varied_sets(seed):
    """Sets of 6 to 120 points: full and partial arcs, tiny to heavy noise, any scale and
    offset, so the leverage terms and the truncated pseudo-inverse matter."""
    rng = np.random.default_rng(seed)
    sets = []
    for _ in range(150):
        scale = 10.0 ** rng.uniform(-2, 3)
        e = Ellipse(rng.uniform(-5, 5, 2) * scale, rng.uniform(1, 10, 2) * scale, rng.uniform(0, math.pi))
        n = int(rng.integers(6, 121))
        t0 = rng.uniform(0, 2 * math.pi)
        t = np.sort(rng.uniform(t0, t0 + rng.uniform(math.pi / 2, 2 * math.pi), n))
        noise = rng.choice([1e-4, 0.02, 0.2]) * scale
        sets.append(e.point_at(t) + rng.normal(0, noise, (n, 2)))
    return sets


def _unit(coeffs):
    a = np.asarray(coeffs, float)
    a = a / np.linalg.norm(a)
    return a * np.sign(a[np.argmax(np.abs(a))])


@pytest.mark.parametrize("seed", [0, 1])
def test_batched_hyper_is_the_single_fit(seed):
    sets = _varied_sets(seed)
    results = fit_many(sets, "hyper")
    for points, batched in zip(sets, results):
        single = fit(points, "hyper")
        assert batched.kind == single.kind
        # 1e-9 on unit coefficients: the batch forms M from the scatter matrix (squaring
        # its condition, which the batch's pivot screen bounds), the single fit never does
        np.testing.assert_allclose(_unit(batched.conic.coeffs), _unit(single.conic.coeffs), rtol=0, atol=1e-9)
        if single.kind == "ellipse":
            np.testing.assert_allclose(batched.ellipse.semi_axes, single.ellipse.semi_axes, rtol=1e-8)


def test_dominant_eigenvector_matches_eigh_and_flags_ties():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(200, 6, 6))
    A = A + np.swapaxes(A, 1, 2)
    v, mu, ok = statistical.dominant_eigenvector(A)
    e, V = np.linalg.eigh(A)
    pick = np.argmax(np.abs(e), axis=1)
    gap = np.sort(np.abs(e), axis=1)
    clear = gap[:, -2] < 0.5 * gap[:, -1]       # (1/2)^128 after the squarings
    assert np.all(ok[clear])
    ref = V[np.arange(200), :, pick]
    np.testing.assert_allclose(np.abs(np.sum(v * ref, axis=1))[ok], 1.0, atol=1e-12)
    np.testing.assert_allclose(mu[ok], e[np.arange(200), pick][ok], rtol=1e-12)
    Q = np.linalg.qr(rng.normal(size=(6, 6)))[0]
    tie = (Q * [1.0, -1.0, 0.5, 0.2, 0.1, 0.0]) @ Q.T       # +1 and -1: no dominant one
    tie = tie[None]
    assert not statistical.dominant_eigenvector(tie)[2][0]


def test_dominant_power_is_the_projector_of_eighs_vector_and_flags_ties():
    rng = np.random.default_rng(4)
    Q = np.linalg.qr(rng.normal(size=(300, 6, 6)))[0]
    top = rng.choice([-1.0, 1.0], 300) * rng.uniform(2.0, 1e6, 300)      # at least twice the others
    mu = np.column_stack([top, rng.uniform(-1.0, 1.0, (300, 5))])
    A = np.einsum("kij,kj,klj->kil", Q, mu, Q)
    P, trace, ok = statistical.dominant_power(A)
    assert np.all(ok)                    # (1/4)^32 of the weight is left after the squarings
    np.testing.assert_allclose(P / trace[:, None, None], np.einsum("ki,kj->kij", Q[:, :, 0], Q[:, :, 0]),
                               rtol=0, atol=1e-12)
    tie = (Q[0] * [1.0, -1.0, 0.5, 0.2, 0.1, 0.0]) @ Q[0].T       # +1 and -1: no dominant one
    close = (Q[0] * [1.0, 0.999, 0.5, 0.2, 0.1, 0.0]) @ Q[0].T
    assert not np.any(statistical.dominant_power(np.stack([tie, close]))[2])
