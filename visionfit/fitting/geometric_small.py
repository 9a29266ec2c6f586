"""The lean per-call path of the geometric fit for small point sets.

The same Levenberg-Marquardt iteration as :class:`.geometric.Run` (the same
damping, acceptance, stopping rules and messages, variable projection onto
the feet of the points), arranged for tens of points, where each numpy call
costs more than its arithmetic:

- the start is the lean fitzgibbon fit on the points' :func:`.lean.clear_frame`
  (its normalised coordinates are the iteration's);
- the step is solved in the ellipse's own frame (the centre's two unknowns
  rotated with it; the Marquardt damping is the same there): every row of the
  reduced problem is a sum of products ``n_k v_i`` of the unit normal and the
  per-point values ``(1, cos t, sin t, x', y', r0, r1)``, so all twelve rows come
  from one outer product and one constant matrix, their Gram matrix from one
  product, and the 5 x 5 normal equations are solved by a Cholesky factor written
  out on Python floats;
- the feet are refined from the step's warm start by Newton's method on the
  orthogonality condition, f and f' of all points from one product, until a
  pass moves them by less than 1e-6 (the step of the joint problem already
  moves them to second order, so one pass is usually enough); the feet of the
  answer are checked to the general solver's tolerance at the end;
- the Gram matrix of a step is kept for the next when the step is rejected
  (only the damping changes), and each thread keeps the arrays of its last few
  set sizes.

The rounding differs from the general path's, so where the iteration stops
(decided by cost differences of a unit in the last place) can differ by a few
iterations; the minimum is the same. Anything unusual (no clear start, a poorly
conditioned step, a foot Newton cannot settle, a status other than
"converged", an answer the runaway rule would restart) returns None, and the
caller takes the general path.
"""

from __future__ import annotations

import math
import threading
from functools import partial

import numpy as np

from ..geometry.conic_algebra import _central_geometry, classify
from . import lean
from .geometric import GeometricSolution, _check_iterate, _no_descent
from .runaway import SUSPECT_EXTENTS

#: Most points of a set this path takes: its 16 x N Gram product stays well under OpenBLAS's
#: threading size (the general path's blocked kernels take larger sets). Measured: it takes
#: 1/3 of the general path's time at 100 points, 1/2.5 at 512, 1/2 at 1,000 to 2,000.
SMALL_N = 512

#: The general path's defaults, which this path implements (no options).
_XTOL, _FTOL, _MAX_ITER, _MAX_AXIS_RATIO = 1e-10, 1e-14, 200, 1e3

#: A step's Cholesky factor must have a diagonal ratio below this (the general path turns
#: to QR at 1e4): a clear margin, else the general path answers.
_COND = 1e3

#: Newton passes on the feet from the start's arg(x'/a + i y'/b).
_START_PASSES = 12

#: A Newton pass on the feet that moves them by less than this (radians, in the 2-norm)
#: leaves them within about its square (quadratic convergence): the cost is then exact to
#: rounding (it is stationary in the feet), and the decisions on it are the general path's.
_FOOT_SETTLED = 1e-6

#: Most Newton passes on the feet after a step (the general path's Halley iteration takes up
#: to eight, then a bracketed solver: a set that needs more goes there).
_FOOT_PASSES = 6

#: The general solver's convergence test of a foot, relative to |u1| + |u2| + |a^2 - b^2|.
_FOOT_TOL = 1e-13

#: cos(t - pi/2) = sin t: one cos call gives both rows.
_QUARTER = np.array([[0.0], [math.pi / 2]])

#: The rows of the step from ``B`` (21, N): its products ``P[7 k + i] = n_k v_i`` (rows
#: 0-13; n = (n1, n2) the unit normal) and v = (1, cos t, sin t, x', y', r0, r1) (rows 14-20):
#: the normal rows A_i of the unknowns i = 0..4 and the residual (i = 5), the tangent rows
#: T_i likewise, then cos t, sin t, x', y' (their sums of squares damp the step).
_ROWS = np.zeros((16, 21))
for _i, (_a, _t) in enumerate([({0: -1}, {7: -1}), ({7: -1}, {0: 1}), ({1: -1}, {8: -1}), ({9: -1}, {2: 1}),
                               ({4: 1, 10: -1}, {11: 1, 3: 1}), ({5: 1, 13: 1}, {12: 1, 6: -1})]):
    for _col, _v in _a.items():
        _ROWS[_i, _col] = _v
    for _col, _v in _t.items():
        _ROWS[6 + _i, _col] = _v
_ROWS[12, 15] = _ROWS[13, 16] = _ROWS[14, 17] = _ROWS[15, 18] = 1.0


def small_start(framed):
    """The lean fitzgibbon start (zx, zy, a, b, alpha) in the frame's normalised
    coordinates, a >= b, or None."""
    ref = lean.direct_fit(framed, raw=False)
    if ref is None:
        return None
    norm = math.sqrt(sum(v * v for v in ref))
    if not norm > 0 or not math.isfinite(norm):
        return None
    unit = [v / norm for v in ref]
    if classify(unit) != "ellipse":
        return None
    (zx, zy), (a, b), alpha = _central_geometry(unit, "ellipse")
    return [zx, zy, a, b, alpha]


class _State:
    """The points' values at one ellipse, and views of them for the calls that fill them.

    ``V = B[14:]`` holds v = (1, cos t, sin t, x', y', r0, r1) (rows 0-13 of ``B`` are
    the step's products); ``angles`` (2, N) the rows t and t - pi/2 (their cosines are
    cos t and sin t); ``cost`` the sum of r0^2 + r1^2; ``rows`` (16, N) the step's rows
    (:data:`_ROWS`) and ``gram`` their Gram matrix (rows of floats), once a step is taken
    from here; ``jn`` the lengths of the curve's tangents at the feet.
    """

    __slots__ = ("B", "V", "angles", "cost", "cs", "flat", "gram", "jn", "left", "lines", "local",
                 "products", "residual", "right", "rows", "values")

    def __init__(self, n):
        self.B = np.empty((21, n))
        V = self.V = self.B[14:]
        V[0] = 1.0
        self.angles = np.empty((2, n))
        self.cost, self.gram = math.nan, None
        self.cs, self.lines, self.local, self.residual = V[1:3], V[1:5], V[3:5], V[5:7]
        self.flat = self.residual.reshape(-1)
        self.left, self.right = V[1:5, None, :], V[None, 1:3, :]         # the feet's products
        self.values, self.products = V[None, :7, :], self.B[:14].reshape(2, 7, n)
        self.rows = np.empty((16, n))
        self.jn = np.empty(n)

    @property
    def t(self) -> np.ndarray:
        return self.angles[0]


class SmallRun:
    """One lean LM run on the frame's points (``X`` (3, N): rows x, y, 1, normalised), with
    the small constant-shaped arrays it refills (a numpy array from a list costs more)."""

    def __init__(self, n):
        self.n, self.X, self.extent = n, None, math.nan
        self.F = np.empty((8, n))
        self.F4 = self.F.reshape(4, 2, n)
        self.E = np.empty((2, n))
        self.E0, self.E1, self.normals = self.E[0], self.E[1], self.E[:, None, :]
        self.rotation = np.empty((2, 3))
        self.foot_map = np.zeros((2, 8))
        self.residual_map = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
        self.axes = np.empty((2, 1))
        self.combination = np.zeros((2, 16))
        self.combination[0, 5] = self.combination[1, 11] = 1.0

    def reset(self, X):
        """Start on the points X (3, N)."""
        self.X = X
        self.extent = float(np.hypot(X[0], X[1]).max())

    def frame(self, p, state):
        """The points in the frame of p into ``state.local``."""
        zx, zy, _, _, alpha = p
        c, s = math.cos(alpha), math.sin(alpha)
        M = self.rotation
        M[0, 0] = M[1, 1] = c
        M[0, 1], M[1, 0] = s, -s
        M[0, 2], M[1, 2] = -(c * zx + s * zy), s * zx - c * zy
        np.matmul(M, self.X, out=state.local)

    def foot_values(self, p, state):
        """(f, f') (2, N) of the orthogonality condition at the feet whose cos and sin are in
        ``state``."""
        _, _, a, b, _ = p
        gap = a * a - b * b
        np.multiply(state.left, state.right, out=self.F4)
        # F: cc, cs, sc, ss, x'c, x's, y'c, y's; f = a x' s - b y' c - gap c s, f' its derivative
        K = self.foot_map
        K[0, 1] = K[1, 0] = -gap
        K[1, 3] = gap
        K[0, 5] = K[1, 4] = a
        K[0, 6], K[1, 7] = -b, b
        return K @ self.F

    def newton(self, p, state):
        """One Newton pass on the feet (cos and sin of the new ones into ``state``); the step,
        or None where some point has f' <= 0 (its Newton step would lead away from its foot)."""
        f, df = self.foot_values(p, state)
        if not df.min() > 0:
            return None
        np.divide(f, df, out=f)
        np.subtract(state.angles, f, out=state.angles)
        np.cos(state.angles, out=state.cs)
        return f

    def residuals(self, p, state):
        """r = (x', y') - (a cos t, b sin t) into ``state.residual``, and the cost."""
        K = self.residual_map
        K[0, 0], K[1, 1] = -p[2], -p[3]
        np.matmul(K, state.lines, out=state.residual)
        state.cost = float(state.flat @ state.flat)
        state.gram = None

    def evaluate(self, p, state) -> bool:
        """The feet of the points on p by Newton passes from ``state.angles`` (see
        :meth:`feet`), and the cost."""
        if not (p[2] > 0 and p[3] > 0):
            return False
        self.frame(p, state)
        np.cos(state.angles, out=state.cs)
        if not self.feet(p, state, _FOOT_PASSES):
            return False
        self.residuals(p, state)
        return True

    def feet(self, p, state, passes) -> bool:
        """Newton passes on the feet until one moves them by less than :data:`_FOOT_SETTLED`
        (in the 2-norm; they are then exact to about its square); False when that takes more
        than ``passes`` or meets a point with f' <= 0."""
        for _ in range(passes):
            step = self.newton(p, state)
            if step is None:
                return False
            if float(step @ step) <= _FOOT_SETTLED * _FOOT_SETTLED:
                return True
        return False

    def gram(self, p, state):
        """The step's rows at ``state`` and their Gram matrix (once per state)."""
        E, ab = self.E, self.axes
        ab[0, 0], ab[1, 0] = p[3], p[2]
        np.multiply(state.cs, ab, out=E)
        np.hypot(self.E0, self.E1, out=state.jn)
        np.divide(E, state.jn, out=E)
        np.multiply(self.normals, state.values, out=state.products)
        rows = state.rows
        np.matmul(_ROWS, state.B, out=rows)
        state.gram = (rows @ rows.T).tolist()

    def step(self, p, state, lam):
        """(dp in the frame's unknowns, dt, predicted cost) of the damped step at p, or None
        when its normal equations are not clearly well conditioned."""
        if state.gram is None:
            self.gram(p, state)
        G, n = state.gram, self.n
        w = lam / (1 + lam)
        dp = _cholesky_solve(G, w, (lam * n, lam * n, lam * G[12][12], lam * G[13][13],
                                    lam * (G[14][14] + G[15][15])))
        if dp is None:
            return None
        v = self.combination
        v[0, :5] = v[1, 6:11] = dp
        normal, tangential = v @ state.rows
        predicted = float(normal @ normal) + float(tangential @ tangential) * (w * w)
        dt = np.divide(tangential, state.jn * (-(1 + lam)), out=tangential)
        return dp, dt, predicted


def _cholesky_solve(G, w, damping):
    """x with ``(H + diag(damping)) x = -g`` by the Cholesky factor, or None unless its diagonal
    ratio is below :data:`_COND`; ``H = GA + w GT`` and ``g = gA + w gT`` from the rows of floats
    G (:meth:`SmallRun.gram`: ``G[i][j]`` for i, j < 6 the normal rows' sums, ``G[6 + i][6 + j]``
    the tangent rows')."""
    r0, r1, r2, r3, r4 = G[:5]
    t0, t1, t2, t3, t4 = G[6:11]
    d0, d1, d2, d3, d4 = damping
    h00, g0 = r0[0] + w * t0[6] + d0, r0[5] + w * t0[11]
    h10, h11, g1 = r1[0] + w * t1[6], r1[1] + w * t1[7] + d1, r1[5] + w * t1[11]
    h20, h21, h22, g2 = r2[0] + w * t2[6], r2[1] + w * t2[7], r2[2] + w * t2[8] + d2, r2[5] + w * t2[11]
    h30, h31, h32 = r3[0] + w * t3[6], r3[1] + w * t3[7], r3[2] + w * t3[8]
    h33, g3 = r3[3] + w * t3[9] + d3, r3[5] + w * t3[11]
    h40, h41, h42, h43 = r4[0] + w * t4[6], r4[1] + w * t4[7], r4[2] + w * t4[8], r4[3] + w * t4[9]
    h44, g4 = r4[4] + w * t4[10] + d4, r4[5] + w * t4[11]
    if not h00 > 0:
        return None
    l00 = math.sqrt(h00)
    l10, l20, l30, l40 = h10 / l00, h20 / l00, h30 / l00, h40 / l00
    d = h11 - l10 * l10
    if not d > 0:
        return None
    l11 = math.sqrt(d)
    l21, l31, l41 = (h21 - l20 * l10) / l11, (h31 - l30 * l10) / l11, (h41 - l40 * l10) / l11
    d = h22 - l20 * l20 - l21 * l21
    if not d > 0:
        return None
    l22 = math.sqrt(d)
    l32, l42 = (h32 - l30 * l20 - l31 * l21) / l22, (h42 - l40 * l20 - l41 * l21) / l22
    d = h33 - l30 * l30 - l31 * l31 - l32 * l32
    if not d > 0:
        return None
    l33 = math.sqrt(d)
    l43 = (h43 - l40 * l30 - l41 * l31 - l42 * l32) / l33
    d = h44 - l40 * l40 - l41 * l41 - l42 * l42 - l43 * l43
    if not d > 0:
        return None
    l44 = math.sqrt(d)
    if not min(l00, l11, l22, l33, l44) * _COND > max(l00, l11, l22, l33, l44):
        return None
    y0 = -g0 / l00
    y1 = (-g1 - l10 * y0) / l11
    y2 = (-g2 - l20 * y0 - l21 * y1) / l22
    y3 = (-g3 - l30 * y0 - l31 * y1 - l32 * y2) / l33
    y4 = (-g4 - l40 * y0 - l41 * y1 - l42 * y2 - l43 * y3) / l44
    x4 = y4 / l44
    x3 = (y3 - l43 * x4) / l33
    x2 = (y2 - l32 * x3 - l42 * x4) / l22
    x1 = (y1 - l21 * x2 - l31 * x3 - l41 * x4) / l11
    x0 = (y0 - l10 * x1 - l20 * x2 - l30 * x3 - l40 * x4) / l00
    return [x0, x1, x2, x3, x4]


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
    run, cur, trial = _workspace(framed.rows.shape[1])
    run.reset(framed.rows[:3])
    V = cur.V
    run.frame(p, cur)
    np.arctan2(V[4] * p[2], V[3] * p[3], out=cur.angles[0])    # arg(x'/a + i y'/b), as the general start
    np.subtract(cur.angles[0], math.pi / 2, out=cur.angles[1])
    np.cos(cur.angles, out=cur.cs)
    run.residuals(p, cur)
    initial_cost = cur.cost
    if not run.feet(p, cur, _START_PASSES):
        return None
    run.residuals(p, cur)
    outcome = _iterate(run, p, cur, trial)
    if outcome is None:
        return None
    p, state, iterations, message = outcome
    if not _settled_feet(run, p, state):
        return None
    run.residuals(p, state)
    if not state.cost < initial_cost * (1 + 1e-12) + 1e-300:
        return None                 # the general path says "stalled"
    if max(p[2], p[3]) > SUSPECT_EXTENTS * run.extent:
        return None                 # the runaway rule restarts it
    (cx, cy), k = framed.centroid, framed.radius
    zx, zy, a, b, alpha = p
    return GeometricSolution(center=(zx * k + cx, zy * k + cy), semi_axes=(a * k, b * k), angle=alpha,
                             t=state.t.copy(), iterations=iterations, status="converged", message=message,
                             cost=state.cost * k * k)


#: Each thread's workspaces by number of points (a run and its two states), the most recent few.
_WORKSPACES = threading.local()


def _workspace(n):
    """A run and two states for n points, reused from this thread's last fits (their
    arrays and views cost more to make than a step)."""
    cache = getattr(_WORKSPACES, "by_size", None)
    if cache is None:
        cache = _WORKSPACES.by_size = {}
    work = cache.pop(n, None)
    if work is None:
        work = (SmallRun(n), _State(n), _State(n))
    elif len(cache) >= 8:
        cache.pop(next(iter(cache)))
    cache[n] = work                    # the most recently used last
    return work


def _settled_feet(run, p, state) -> bool:
    """Whether the feet pass the general solver's test (|f| within its tolerance, f' > 0,
    each foot in its point's quadrant), after at most two more Newton passes."""
    _, _, a, b, _ = p
    V = state.V
    for _ in range(3):
        f, df = run.foot_values(p, state)
        if not df.min() > 0:
            return False
        scale = a * np.abs(V[3]) + b * np.abs(V[4]) + abs(a * a - b * b)
        if float((np.abs(f) / scale).max()) <= _FOOT_TOL:
            return float((V[3:5] * V[1:3]).min()) > 0
        run.newton(p, state)
    return False


def _iterate(run, p, cur, trial):
    """Run.attempt's decisions on the lean steps: (p, state, iterations, message) of a
    converged run, or None for any other outcome."""
    lam, nu = 1e-3, 2.0
    xtol, ftol = _XTOL, _FTOL
    for iterations in range(1, _MAX_ITER + 1):
        step = run.step(p, cur, lam)
        if step is None:
            return None
        dq, dt, predicted = step
        c, s = math.cos(p[4]), math.sin(p[4])
        dp = [c * dq[0] - s * dq[1], s * dq[0] + c * dq[1], dq[2], dq[3], dq[4]]
        new_p = [v + d for v, d in zip(p, dp)]
        np.add(cur.angles, dt, out=trial.angles)
        if not run.evaluate(new_p, trial):
            return None
        small = all(abs(d) <= xtol * (1 + abs(v)) for d, v in zip(dp, p)) and float(np.abs(dt).max()) <= xtol
        cost, new_cost = cur.cost, trial.cost
        if not new_cost <= cost:
            lam, nu = lam * nu, nu * 2
            if lam > 1e12 or small:
                status, message = _no_descent(partial(_gradient_norm, cur, c, s))
                return (p, cur, iterations, message) if status == "converged" else None
            continue
        gain = min(1.0, (cost - new_cost) / max(cost - predicted, 1e-300))
        lam, nu = max(lam * max(1 / 3, 1 - (2 * gain - 1) ** 3), 1e-15), 2.0
        relative_drop = (cost - new_cost) / max(cost, 1e-300)
        p, cur, trial = new_p, trial, cur
        if not _bounded(p, run):
            return None
        if small:
            return p, cur, iterations, f"step below xtol={xtol:g}"
        if 0 <= relative_drop < ftol:
            return p, cur, iterations, f"relative cost decrease below ftol={ftol:g}"
    return None


def _bounded(p, run) -> bool:
    """Not "unbounded" or "degenerate" by the general path's per-iterate check."""
    axis = max(abs(p[2]), abs(p[3]))
    return _check_iterate(p, axis, run.extent, _MAX_AXIS_RATIO)[0] == "running"


def _gradient_norm(state, c, s) -> float:
    """The largest entry of the cost's gradient (in the general path's unknowns) at the
    ellipse of ``state``, from its step's Gram matrix and rows."""
    G = state.gram
    g = [G[i][5] + G[i + 6][11] for i in range(5)]
    g[0], g[1] = c * g[0] - s * g[1], s * g[0] + c * g[1]
    return max(max(abs(v) for v in g), float(np.abs(state.rows[11] * state.jn).max()))
