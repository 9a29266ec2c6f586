"""The lean per-call path of the geometric fit for small point sets: joint Newton-type LM.

The general path (:mod:`.geometric`) projects: after every step it solves each point's foot
on the new ellipse. Here, for tens of points, where each numpy call costs more than its
arithmetic, the foot parameters t_i are unknowns beside the ellipse's five (Gander, Golub and
Strebel's parametric problem): the residuals ``r_i = u_i - (a cos t_i, b sin t_i)`` (u_i the
point in the ellipse's frame), whose least-squares minimum is the orthogonal-distance minimum.
Each step's model is Newton's (f'_i for each t_i, its cross terms with a and b, the angle's own
second derivatives), Gauss-Newton's among the centre and the semi-axes; each t_i enters only its
own point's residuals, so the damped normal equations reduce per point (a Schur complement) to
5 x 5. Per iteration, about 14 numpy calls: a trial's values from one cos call (rows t and
t - pi/2) and one product, (u, r, n) = K (x, y, 1, cos t, sin t) with n = (b cos t, a sin t),
and one dot; the step's rows from one outer product of n with those values and one matrix, their
weightings by 1 / |n|^2 and 1 / f' from one division, the two 6 x 6 Gram matrices from one
batched product (kept when a step is rejected), the 5 x 5 system by a Cholesky factor on Python
floats, the t part of the step and its model decrease from one product and a dot.

The decisions are the general path's (acceptance by the cost, Marquardt's damping on the same
scales, the gain-ratio update, the xtol and ftol tests, no descent) on the joint cost, with a
smaller initial damping, plus MINPACK's test: a rejected step whose actual and predicted relative
cost changes are both at most ftol ends the run as converged ("relative cost decrease below
ftol"). From the fifth iteration on, a trial's feet get a Newton pass before its cost is taken.
At the end the feet are put on the answer's exact feet (the general solver's tolerance, each in
its point's quadrant) and the cost is the orthogonal one there. Anything unusual (no clear start,
a step whose system is not clearly positive definite, f' <= 0 at some point, a foot that will not
settle, a status other than "converged", an answer the runaway rule would restart) returns None:
the caller takes the general path.
"""

from __future__ import annotations

import math
import struct
import threading
from functools import partial

import numpy as np

from ..geometry.conic_algebra import ellipse_geometry
from . import lean
from .geometric import GeometricSolution, _check_iterate, _no_descent
from .runaway import SUSPECT_EXTENTS
from .small_cholesky import cholesky_solve

#: Most points of a set this path takes (the general path's blocked kernels take larger sets).
SMALL_N = 512

#: The general path's defaults, which this path implements (no options).
_XTOL, _FTOL, _MAX_ITER, _MAX_AXIS_RATIO = 1e-10, 1e-14, 200, 1e3

#: Bounds of :meth:`SmallRun.bounds` that hold clearly (then the points' extent is not needed).
_CLEAR_BOUND = 0.999 * _MAX_AXIS_RATIO

#: MINPACK's test (a rejected step, both relative changes at most ftol) is taken only at a
#: damping no larger than the initial one, where the damped step's predicted decrease is
#: the Gauss-Newton one's to a small factor.
_LAM0 = 1e-3

#: From this iteration on, the feet of a trial ellipse get a Newton pass before its cost is
#: taken (the joint model, linear in the feet, then limits the steps no more than the general
#: path's: on long valleys of short arcs, steps that move the feet far along the ellipse).
_PROJECT_FROM = 5

#: The initial damping (the general path's is 1e-3). With the Newton terms in the feet and the
#: angle, the model is accurate near the start already; 1e-3 would hold the first steps back
#: to about that fraction of the way (the path only: not the minimum).
_LAM_START = 1e-5

#: Most Newton passes on the feet of the answer.
_FOOT_PASSES = 4

#: The general solver's convergence test of a foot, relative to |u1| a + |u2| b + |a^2 - b^2|.
_FOOT_TOL = 1e-13

#: Rows of a state's values ``Z`` (11, N): the points (x, y, 1), cos t, sin t, the points in the
#: ellipse's frame u, the residual r = u - (a cos t, b sin t) and the normal n = (b cos t, a sin t).
_X, _Y, _ONE, _C, _S, _U0, _U1, _R0, _R1, _NX, _NY = range(11)


def _product_rows():
    """The (28, 22) matrix that maps the products ``P[11 k + i] = n_k Z_i`` (n the unnormalised
    normal) to the step's rows, each of N values: the normal and tangent components of the
    Jacobian's columns (centre in the ellipse's frame, a, b, angle) and of the residual,
    interleaved (A_0, T_0, A_1, ...: as (6, 2N), one Gram product sums both); the rows B_i
    (the tangent rows with the Newton cross terms of a and b, whose coefficients depend on a
    and b: :meth:`SmallRun.grams`), each followed by a zero row; then the divisors of the
    two blocks: |n|^2 twice, f' (coefficients set there too) and |n|^2."""
    def at(k, i):
        return 11 * k + i

    normal = [{at(0, _ONE): -1}, {at(1, _ONE): -1}, {at(0, _C): -1}, {at(1, _S): -1},
              {at(0, _U1): 1, at(1, _U0): -1}, {at(0, _R0): 1, at(1, _R1): 1}]
    tangent = [{at(1, _ONE): -1}, {at(0, _ONE): 1}, {at(1, _C): -1}, {at(0, _S): 1},
               {at(1, _U1): 1, at(0, _U0): 1}, {at(1, _R0): 1, at(0, _R1): -1}]
    squared = {at(0, _NX): 1, at(1, _NY): 1}
    rows = [row for pair in zip(normal, tangent) for row in pair] \
        + [row for t in tangent for row in (t, {})] + [squared, squared, {}, squared]
    out = np.zeros((28, 22))
    for r, entries in enumerate(rows):
        for col, v in entries.items():
            out[r, col] = v
    return out


#: The rows of :func:`_product_rows` set per step: B_2 and B_3 (their cross terms r0 sin t and
#: -r1 cos t), f'.
_B2, _B3, _CURVATURE = 16, 18, 26

#: The columns of f' = a u0 cos t + b u1 sin t - (a^2 - b^2)(cos^2 t - sin^2 t) in the products.
_CURVATURE_COLUMNS = (_U0, 11 + _U1, _NX, 11 + _NY)


_ROWS = _product_rows()

def _writer(array: np.ndarray):
    """A function that writes its float arguments into the C-ordered float64 ``array``, in
    order (``struct.pack_into`` on its memory: about half of a slice assignment's cost)."""
    return partial(struct.Struct(f"{array.size}d").pack_into, memoryview(array).cast("B"), 0)


#: ``x.max()`` without ndarray.max's Python wrapper (the same NaN propagation).
_MAX = np.maximum.reduce


def _all_positive(x) -> bool:
    """Whether every entry of the 1-D array x is > 0 (False where one is NaN): its least entry
    by argmin, which returns the first NaN, a third of a minimum reduction's cost."""
    return x[x.argmin()] > 0


def small_start(framed):
    """The lean fitzgibbon start (zx, zy, a, b, alpha) in the frame's normalised
    coordinates, a >= b, or None."""
    ref = lean.direct_fit(framed, raw=False)
    if ref is None:
        return None
    a0, a1, a2, a3, a4, a5 = ref
    norm = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3 + a4 * a4 + a5 * a5)
    if not norm > 0 or not math.isfinite(norm):
        return None
    geometry = ellipse_geometry((a0 / norm, a1 / norm, a2 / norm, a3 / norm, a4 / norm, a5 / norm))
    if geometry is None:
        return None
    (zx, zy), (a, b), alpha = geometry
    return [zx, zy, a, b, alpha]


class _State:
    """One iterate's values: ``Z`` (:data:`_NX` ...), ``angles`` (2, N) the rows t and
    t - pi/2 (their cosines are cos t and sin t), ``cost`` (the joint one), ``grams`` the
    step's two Gram matrices (rows of floats) once a step is taken from here."""

    __slots__ = ("Z", "Z_rows", "angles", "cost", "cs", "feet_left", "feet_right", "flat", "grams", "lines",
                 "local", "normal", "points", "residual", "shifted", "t", "u0", "u1", "values")

    def __init__(self, Z):
        self.Z, self.angles = Z, np.empty((2, Z.shape[1]))
        self.cost, self.grams = math.nan, None
        self.normal, self.values, self.cs = Z[_NX:_NY + 1, None, :], Z[_X:_S + 1], Z[_C:_S + 1]
        self.Z_rows, self.points, self.u0, self.u1 = Z[None, :, :], Z[_X:_ONE + 1], Z[_U0], Z[_U1]
        self.lines, self.local, self.residual = Z[_U0:_NY + 1], Z[_U0:_U1 + 1], Z[_R0:_R1 + 1]
        self.flat = self.residual.reshape(-1)
        self.t, self.shifted = self.angles                 # the feet t, and t - pi/2
        self.feet_left, self.feet_right = Z[_C:_U1 + 1, None, :], Z[None, _C:_S + 1, :]


class SmallRun:
    """One lean joint LM run on ``n`` points, with the arrays it refills (cached per size)."""

    def __init__(self, n):
        self.n, self.extent = n, None
        self.clear_low = 1.001e-9 * math.sqrt(n)
        Zs = np.zeros((2, 11, n))
        self.states = _State(Zs[0]), _State(Zs[1])
        self.points = Zs[:, _X:_ONE + 1]
        self.K = np.zeros((6, 5))                  # (u, r, n) from (x, y, 1, cos t, sin t)
        self.set_K = _writer(self.K)
        self.K_local, self.K_residual, self.mapped = self.K[:2, :3], self.K[2:4], None
        self.P = np.empty((2, 11, n))
        self.products, self.gram_state, self.delta = self.P.reshape(22, n), None, np.empty(n)
        self.rows = _ROWS.copy()
        # the rows of _product_rows over their divisors (24), the rows (24), the divisors (4)
        S = self.S = np.empty((52, n))
        self.weighted, self.plain = S[:24].reshape(2, 6, 2 * n), S[24:48].reshape(2, 6, 2 * n)
        self.plain_t = self.plain.transpose(0, 2, 1)
        self.divisors = S[48:].reshape(2, 1, 2 * n)
        # B_i / f' and B_i: (2, 6, N), rows 12 + 2 i and 36 + 2 i
        self.stepped = np.lib.stride_tricks.as_strided(S[12], (2, 6, n), (24 * S.strides[0], 2 * S.strides[0],
                                                                          S.strides[1]), writeable=False)
        self.G = np.empty((2, 6, 6))
        self.S_last = S[50:].reshape(-1)
        self.signs = np.concatenate([np.ones(n), -np.ones(n)])
        self.combination = np.ones(6)
        self.set_combination = _writer(self.combination)
        self.dt_rows = np.empty((2, n))
        self.dt, self.dt_scaled = self.dt_rows
        self.step_rows, self.curvatures = S[24:], S[50]
        self.F = np.empty((8, n))
        self.F4 = self.F.reshape(4, 2, n)
        self.foot_map, self.foot = np.zeros((2, 8)), np.empty((2, n))
        self.quadrants = np.empty((2, n))
        self.quadrants_flat = self.quadrants.reshape(-1)

    def reset(self, framed):
        """Start on the points of ``framed`` (rows x, y, 1 of its normalised points)."""
        np.copyto(self.points, framed.rows[:3])
        self.extent = None

    def bounds(self, p) -> bool:
        """Not "unbounded" or "degenerate" by the general path's per-iterate check (the points'
        RMS radius is 1, so their extent lies in [1, sqrt(n)]: it is computed only near a bound)."""
        a, b = abs(p[2]), abs(p[3])
        big, low = (a, b) if a >= b else (b, a)
        if big < _CLEAR_BOUND and math.hypot(p[0], p[1]) < _CLEAR_BOUND and low > self.clear_low:
            return True
        return _check_iterate(p, big, self.points_extent(), _MAX_AXIS_RATIO)[0] == "running"

    def points_extent(self) -> float:
        if self.extent is None:
            X = self.points[0]
            self.extent = float(np.hypot(X[0], X[1]).max())
        return self.extent

    def frame_map(self, p):
        """K of p: u = Q(alpha)^T ((x, y) - z), r = u - (a cos t, b sin t), n = (b cos t, a sin t)."""
        zx, zy, a, b, alpha = p
        c, s = math.cos(alpha), math.sin(alpha)
        t0, t1 = -(c * zx + s * zy), s * zx - c * zy
        self.mapped = p
        self.set_K(c, s, t0, 0.0, 0.0, -s, c, t1, 0.0, 0.0, c, s, t0, -a, 0.0, -s, c, t1, 0.0, -b,
                   0.0, 0.0, 0.0, b, 0.0, 0.0, 0.0, 0.0, 0.0, a)

    def start(self, p, state):
        """t = arg(u0 / a + i u1 / b) at the start p, as the general path's, and its cost."""
        self.frame_map(p)
        np.dot(self.K_local, state.points, out=state.local)
        np.arctan2(state.u1, state.u0 * (p[3] / p[2]), out=state.t)
        np.subtract(state.t, math.pi / 2, out=state.shifted)
        np.cos(state.angles, out=state.cs)
        return self.project(p, state)

    def project(self, p, state) -> bool:
        """One Newton pass on the feet of ``state`` at p (K set; cos t and sin t and u there),
        then its values; False where some point has f' <= 0."""
        f, df = self.foot_values(p, state)
        if not _all_positive(df):
            return False
        np.divide(f, df, out=df)
        np.subtract(state.angles, df, out=state.angles)
        self.values(state)
        return True

    def values(self, state):
        """cos t, sin t, u, r and n of ``state`` (K set), and its cost."""
        np.cos(state.angles, out=state.cs)
        np.dot(self.K, state.values, out=state.lines)
        state.cost = float(state.flat.dot(state.flat))
        state.grams = None

    def trial(self, p, cur, trial, project: bool) -> bool:
        """``trial`` at p, its feet t + dt (:meth:`step`), then (``project``) one Newton pass on
        them; False where that meets f' <= 0."""
        np.add(cur.angles, self.dt, out=trial.angles)
        self.frame_map(p)
        self.values(trial)
        return self.project(p, trial) if project else True

    def grams(self, p, state) -> bool:
        """The step's rows at ``state`` and their Gram matrices (once per state); False where
        some point has f' <= 0 (the cost is not convex in its t)."""
        _, _, a, b, _ = p
        np.multiply(state.normal, state.Z_rows, out=self.P)
        self.gram_state = state
        R, (c0, c1, c2, c3), gap, f = self.rows, _CURVATURE_COLUMNS, a * a - b * b, _CURVATURE
        R[f, c0], R[f, c1], R[f, c2], R[f, c3] = a / b, b / a, -gap / (b * b), gap / (a * a)
        R[_B2, 11 + _R0], R[_B3, _R1] = 1 / a, -1 / b
        np.dot(R, self.products, out=self.step_rows)
        if not _all_positive(self.curvatures):
            return False
        np.divide(self.plain, self.divisors, out=self.weighted)
        np.matmul(self.weighted, self.plain_t, out=self.G)
        H, _ = grams = self.G.tolist()
        # the angle's second derivatives the Gauss-Newton terms leave out: with the centre's
        # (sum r1, -sum r0 = the gradient's (-g1, g0)) and its own, -sum r.u = -(cost + sum r.m),
        # m = (a cos t, b sin t) the model point (r.m = f' - |n|^2)
        curvature = float(self.S_last.dot(self.signs))
        grams.append((-H[1][5], H[0][5], -(state.cost + curvature)))
        state.grams = grams
        return True

    def step(self, p, state, lam):
        """(dq, predicted cost) of the damped step at p (dq: the centre's part in the ellipse's
        frame; the t part into ``self.dt``), or None when its normal equations are not clearly
        well conditioned.

        The model: Newton's (the cost's second derivatives), but for Gauss-Newton's in the
        ellipse's unknowns other than the angle, each unknown damped by lam times its J^T J
        diagonal; with the t_i eliminated (per point: the tangent row B_i of their cross terms,
        f'_i their second derivative), its 5 x 5 matrix is ``H - GU / (1 + lam)``, H = J^T J
        (normal and tangent rows over |n|^2) and GU the B rows' Gram matrix over f', and each
        ``dt_i = -B_i . (dq, 1) / (f'_i (1 + lam))``."""
        if state.grams is None and not self.grams(p, state):
            return None
        H, GU, second = state.grams
        k = 1 / (1 + lam)
        solved = cholesky_solve(H, GU, k, lam, second)
        if solved is None:
            return None
        dq, descent = solved
        x0, x1, x2, x3, x4 = dq
        self.set_combination(-k * x0, -k * x1, -k * x2, -k * x3, -k * x4, -k)
        np.matmul(self.combination, self.stepped, out=self.dt_rows)   # dt; -k B . (dq, 1)
        damped = H[0][0] * x0 * x0 + H[1][1] * x1 * x1 + H[2][2] * x2 * x2 + H[3][3] * x3 * x3 + H[4][4] * x4 * x4
        # the model's decrease -g.x + lam x^T D x over (dq, dt): -g.x from the reduced system's
        # Cholesky factor, plus k GU[5][5] for the eliminated t; x^T D x's t part, sum f' dt^2
        reduction = descent + k * GU[5][5] + lam * (damped + float(self.dt_scaled.dot(self.dt)))
        return dq, state.cost - reduction

    def gradient_norm(self, p, state) -> float:
        """The largest entry of the cost's gradient (in the general path's unknowns) at the
        state whose step was last formed."""
        H = state.grams[0]
        g = [H[i][5] for i in range(5)]
        c, s = math.cos(p[4]), math.sin(p[4])
        g[0], g[1] = c * g[0] - s * g[1], s * g[0] + c * g[1]
        return max(max(abs(v) for v in g), float(np.abs(self.S[35]).max()))

    def foot_values(self, p, state):
        """(f, f') (2, N) of the orthogonality condition f = a u0 sin t - b u1 cos t -
        (a^2 - b^2) cos t sin t at the feet of ``state``."""
        _, _, a, b, _ = p
        gap = a * a - b * b
        np.multiply(state.feet_left, state.feet_right, out=self.F4)
        # F: cc, cs, sc, ss, u0 c, u0 s, u1 c, u1 s
        K = self.foot_map
        K[0, 1] = K[1, 0] = -gap
        K[1, 3] = gap
        K[0, 5] = K[1, 4] = a
        K[0, 6], K[1, 7] = -b, b
        return np.dot(K, self.F, out=self.foot)

    def settle(self, p, state) -> bool:
        """Newton passes on the feet of ``state`` (each where f' > 0) until one moves them by
        delta with sum delta^2 <= :data:`_FOOT_TOL`, which leaves |f| <= delta^2 (|a u0| + |b u1|
        + |a^2 - b^2|) (|f''| is at most twice that): the general solver's test; then each foot
        must lie in its point's quadrant, and u, r and the cost are set there. False when that
        takes more than :data:`_FOOT_PASSES`."""
        for passes in range(_FOOT_PASSES):
            if passes == 0 and state.grams is not None and self.gram_state is state:
                # the step's rows hold f (the residual's tangent row) and f' (> 0) here
                delta = np.divide(self.S[35], self.S[50], out=self.delta)
            else:
                f, df = self.foot_values(p, state)
                if not _all_positive(df):
                    return False
                delta = np.divide(f, df, out=df)
            np.subtract(state.angles, delta, out=state.angles)
            np.cos(state.angles, out=state.cs)
            if float(delta.dot(delta)) <= _FOOT_TOL:
                break
        else:
            return False
        np.multiply(state.local, state.cs, out=self.quadrants)
        if not _all_positive(self.quadrants_flat):
            return False
        if self.mapped is not p:
            self.frame_map(p)
        np.dot(self.K_residual, state.values, out=state.residual)
        state.cost = float(state.flat.dot(state.flat))
        return True


def fit_small(framed) -> GeometricSolution | None:
    """The geometric fit (default options) of the points of ``framed`` (a
    :func:`.lean.clear_frame` kept with its rows), started from the lean fitzgibbon
    fit; None where the general path must answer (see the module docstring).

    Examples
    --------
    >>> import numpy as np, visionfit
    >>> from visionfit.fitting import lean
    >>> pts = visionfit.perturb(visionfit.Ellipse((3, 2), (5, 2), 0.4).sample(20), 0.05, seed=1)
    >>> sol = fit_small(lean.clear_frame(pts))
    >>> sol.status, [round(v, 2) for v in sol.semi_axes]
    ('converged', [5.0, 2.02])
    """
    p = small_start(framed)
    if p is None:
        return None
    run = _workspace(framed.rows.shape[1])
    run.reset(framed)
    cur, trial = run.states
    if not run.start(p, cur):
        return None
    initial_cost = cur.cost
    outcome = _iterate(run, p, cur, trial)
    if outcome is None:
        return None
    p, state, iterations, message = outcome
    if not run.settle(p, state):
        return None
    if not state.cost < initial_cost * (1 + 1e-12) + 1e-300:
        return None                 # the general path says "stalled"
    if max(p[2], p[3]) > 0.999 * SUSPECT_EXTENTS and max(p[2], p[3]) > SUSPECT_EXTENTS * run.points_extent():
        return None                 # the runaway rule restarts it
    (cx, cy), k = framed.centroid, framed.radius
    zx, zy, a, b, alpha = p
    # center, semi_axes, angle, t, iterations, status, message, cost (positional: no keyword matching)
    return GeometricSolution((zx * k + cx, zy * k + cy), (a * k, b * k), alpha, state.t.copy(), iterations,
                             "converged", message, state.cost * k * k)


#: Each thread's workspaces by number of points, the most recent few.
_WORKSPACES = threading.local()


def _workspace(n) -> SmallRun:
    """A run for n points, reused from this thread's last fits (its arrays and views cost more
    to make than a step)."""
    last = getattr(_WORKSPACES, "last", None)
    if last is not None and last.n == n:
        return last                    # the same size as this thread's last fit
    cache = getattr(_WORKSPACES, "by_size", None)
    if cache is None:
        cache = _WORKSPACES.by_size = {}
    work = cache.pop(n, None)
    if work is None:
        work = SmallRun(n)
    elif len(cache) >= 8:
        cache.pop(next(iter(cache)))
    cache[n] = _WORKSPACES.last = work   # the most recently used last
    return work


def _below_xtol(dp, p) -> bool:
    """Whether every entry of the step dp is at most xtol (1 + |p|)."""
    return abs(dp[0]) <= _XTOL * (1 + abs(p[0])) and abs(dp[1]) <= _XTOL * (1 + abs(p[1])) \
        and abs(dp[2]) <= _XTOL * (1 + abs(p[2])) and abs(dp[3]) <= _XTOL * (1 + abs(p[3])) \
        and abs(dp[4]) <= _XTOL * (1 + abs(p[4]))


def _iterate(run, p, cur, trial):
    """Run.attempt's decisions (and MINPACK's test) on the joint steps: (p, state, iterations,
    message) of a converged run, or None for any other outcome."""
    lam, nu = _LAM_START, 2.0
    xtol, ftol = _XTOL, _FTOL
    for iterations in range(1, _MAX_ITER + 1):
        step = run.step(p, cur, lam)
        if step is None:
            return None
        dq, predicted = step
        c, s = math.cos(p[4]), math.sin(p[4])
        q0, q1, d2, d3, d4 = dq
        dp = d0, d1, d2, d3, d4 = c * q0 - s * q1, s * q0 + c * q1, d2, d3, d4
        new_p = [p[0] + d0, p[1] + d1, p[2] + d2, p[3] + d3, p[4] + d4]
        if not (new_p[2] > 0 and new_p[3] > 0):
            return None
        if not run.trial(new_p, cur, trial, iterations >= _PROJECT_FROM):
            return None
        small = _below_xtol(dp, p) and float(_MAX(np.abs(run.dt))) <= xtol
        cost, new_cost = cur.cost, trial.cost
        if not new_cost <= cost:
            if lam <= _LAM0 and new_cost - cost <= ftol * cost and cost - predicted <= ftol * cost:
                return p, cur, iterations, f"relative cost decrease below ftol={ftol:g}"
            lam, nu = lam * nu, nu * 2
            if lam > 1e12 or small:
                status, message = _no_descent(partial(run.gradient_norm, p, cur))
                return (p, cur, iterations, message) if status == "converged" else None
            continue
        # min and max as the builtins decide them (NaN included), without their calls
        model_drop, drop = cost - predicted, cost - new_cost
        gain = drop / (1e-300 if 1e-300 > model_drop else model_drop)
        gain = gain if gain < 1.0 else 1.0
        shrink = 1 - (2 * gain - 1) ** 3
        lam, nu = lam * (shrink if shrink > 1 / 3 else 1 / 3), 2.0
        lam = 1e-15 if 1e-15 > lam else lam
        relative_drop = drop / (1e-300 if 1e-300 > cost else cost)
        p, cur, trial = new_p, trial, cur
        if not run.bounds(p):
            return None
        if small:
            return p, cur, iterations, f"step below xtol={xtol:g}"
        if 0 <= relative_drop < ftol:
            return p, cur, iterations, f"relative cost decrease below ftol={ftol:g}"
    return None
