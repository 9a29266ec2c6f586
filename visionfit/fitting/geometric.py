"""The geometric (orthogonal-distance) ellipse fit, O(N) per iteration.

Model: ``x(t) = z + Q(alpha) (a cos t, b sin t)``, unknowns p = (z1, z2, a, b,
alpha) and one t_i per point. With the residual of point i rotated into the
ellipse frame, ``r_i = Q^T (x_i - z) - (a cos t_i, b sin t_i)``, each t_i enters
only its own two residuals. Every step eliminates the t_i point by point (a
projection orthogonal to each point's t-column, the Givens/Schur step of the
study), solves the small reduced least-squares problem for p by QR, and
back-substitutes the t_i, so a step costs O(N) time and memory.

Computation is done in coordinates centred on the centroid and scaled by the
RMS radius of the points; the orthogonal distance is invariant under that
similarity, so the answer is the same and only rounding improves.

The iteration's state and its decisions on each step are a :class:`Run`, so that
many fits can also go in lockstep (:mod:`visionfit.fitting.many.lockstep`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry.ellipse_distance import foot_angles_newton as _foot_newton
from ..geometry.ellipse_distance import foot_points_local
from .kernels import combine, difference, dot, gram, tall_qr_r, total

try:
    from numpy.linalg import _umath_linalg
except ImportError:      # a numpy without it: the public functions, same numbers
    _umath_linalg = None


def rms_radius(centred: np.ndarray) -> float:
    """sqrt(mean(|p|^2)) without underflow or overflow for tiny or huge coordinates."""
    peak = max(float(centred.max()), -float(centred.min()))
    if peak == 0:
        return 0.0
    scaled = centred / peak
    scaled *= scaled
    return peak * math.sqrt(float(np.mean(scaled[:, 0] + scaled[:, 1])))

SOLVERS = ("lm", "gn")


@dataclass
class GeometricSolution:
    center: tuple[float, float]
    semi_axes: tuple[float, float]
    angle: float
    t: np.ndarray          # foot parameters on (center, semi_axes, angle) as returned
    iterations: int
    status: str
    message: str
    cost: float
    sigma: float | None = None     # the noise level a penalised fit used (jeffreys), caller units
    extent: float | None = None    # the points' largest distance from their centroid, when known

    @property
    def converged(self) -> bool:
        return self.status == "converged"


def _in_frame(points, p):
    """The points in the frame of the ellipse p = (zx, zy, a, b, alpha): ``Q(alpha)^T (x - z)``."""
    zx, zy, _, _, alpha = p
    return in_rotated_frame(points, zx, zy, math.cos(alpha), math.sin(alpha))


#: Points per block of the passes over all points: a block's work arrays stay in a core's cache.
_BLOCK = 16384


def _blocks(n):
    """The slices of :data:`_BLOCK` points that cover n points."""
    return [slice(lo, lo + _BLOCK) for lo in range(0, n, _BLOCK)]


def in_rotated_frame(points, zx, zy, c, s):
    """``Q^T (x - z)`` with Q the rotation by (c, s) = (cos, sin): scalars or one per point."""
    local = np.empty_like(points)
    for part in _blocks(len(points)):
        zx_, zy_, c_, s_ = (v[part] if np.ndim(v) else v for v in (zx, zy, c, s))
        dx, dy = np.subtract(points[part, 0], zx_), np.subtract(points[part, 1], zy_)
        w = np.empty(len(dx))
        total(c_, dx, s_, dy, local[part, 0], w)          # c dx + s dy
        difference(c_, dy, s_, dx, local[part, 1], w)     # c dy - s dx
    return local


def _residuals(points, p, t, trig=None, local=None):
    """Frame residuals, the points in the frame, and cos t, sin t (``trig`` and ``local``,
    when already known)."""
    a, b = p[2], p[3]
    local = _in_frame(points, p) if local is None else local
    ct, st = (np.cos(t), np.sin(t)) if trig is None else trig
    res = np.empty_like(points)
    for part in _blocks(len(points)):
        np.subtract(local[part, 0], np.multiply(a, ct[part]), out=res[part, 0])
        np.subtract(local[part, 1], np.multiply(b, st[part]), out=res[part, 1])
    return res, local, ct, st


def _cost(points, p, t, trig=None, local=None):
    """(cost, (residuals, local, cos t, sin t)): the residuals are reused by the next step."""
    evaluated = _residuals(points, p, t, trig, local)
    res = evaluated[0].reshape(-1)
    return dot(res, res), evaluated


#: Largest diagonal ratio of the Cholesky factor for which it replaces QR in a step.
_CHOLESKY_COND = 1e4


def _cholesky(H: np.ndarray) -> np.ndarray:
    """``np.linalg.cholesky(H)`` for a small matrix, NaN instead of LinAlgError when H is not
    positive definite: LAPACK's gufunc called directly, without numpy.linalg's checks
    (several times the cost of the factorisation of a 5 x 5 matrix)."""
    if _umath_linalg is None:
        try:
            return np.linalg.cholesky(H)
        except np.linalg.LinAlgError:
            return np.full(H.shape, np.nan)
    with np.errstate(invalid="ignore"):
        return _umath_linalg.cholesky_lo(H, signature="d->d")


def _solve(H: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.linalg.solve(H, b)`` for a small positive definite H and a vector b (the same gufunc)."""
    if _umath_linalg is None:
        return np.linalg.solve(H, b)
    return _umath_linalg.solve1(H, b, signature="dd->d")


def solve_step(G: np.ndarray, blocks) -> np.ndarray:
    """dp minimising ``||A [dp; 1]||`` for the reduced step problem ``A = [J | r]``, A the
    row blocks stacked (``blocks()`` builds them) and ``G = A^T A``.

    From the normal equations of G when the Cholesky factor of its 5x5 part
    is well conditioned (diagonal ratio below ``_CHOLESKY_COND``: the step's
    relative error is then below about eps * 1e8, ample for a step that is
    accepted on the exact cost); from the Householder QR factor of A
    (:func:`tall_qr_r`) otherwise, so nearly singular problems (ellipses
    running off to infinity) keep QR's accuracy.
    """
    H, g = G[:5, :5], G[:5, 5]
    d = [abs(v) for v in _cholesky(H).diagonal().tolist()]      # NaN where H is not positive definite
    if min(d) > max(d) / _CHOLESKY_COND:
        return _solve(H, -g)
    R = tall_qr_r(np.vstack(blocks()))
    return np.linalg.lstsq(R[:5, :5], -R[:5, 5], rcond=None)[0]


def _step(points, p, t, lam, evaluated, out=None):
    """One damped Gauss-Newton step (lam = 0: plain Gauss-Newton).

    Per point, the rows ``[J_p | j_t]`` of its two residuals (and, when damped,
    the row ``[0 | mu_i]``) are projected orthogonally to the t-column
    ``c_i = (j1, j2, mu_i)``, which eliminates dt_i exactly. In the orthonormal
    basis of that complement the projection is two rows per point: along the
    curve normal ``(-j2, j1, 0) / |j|`` (the only one when undamped) and along
    ``(j1 mu, j2 mu, -|j|^2) / (|j| |c|)``. These rows (built directly from the
    derivatives ``J0 = (-c, -s, -cos t, 0, l1)``, ``J1 = (s, -c, 0, -sin t, -l0)``
    of the frame residual ``r = Q^T (x - z) - (a cos t, b sin t)``, l its
    ``Q^T (x - z)``, and ``j = (a sin t, -b cos t)``), with the Marquardt
    damping rows of p, form the reduced least-squares problem for dp, solved
    by :func:`solve_step`. Returns (dp, dt, predicted cost of the linear
    model, gradient: a function that computes it, read only when no step lowers the cost).
    ``out``: arrays for the rows (see :func:`step_rows`), valid until the next step.
    """
    _, _, a, b, alpha = p
    rows = step_rows(a, b, math.cos(alpha), math.sin(alpha), evaluated, out)
    return step_solve(rows, evaluated, lam)


def step_rows(a, b, c, s, evaluated, out=None):
    """The rows (A, T, |j|) of :func:`_step` for the evaluated points; a, b, c = cos alpha and
    s = sin alpha are scalars or one value per point (many fits at once). ``out``: arrays
    of shapes (6, N), (6, N) and (N,) to write them into (a fit's steps reuse them: fresh
    arrays of many points cost a page fault per 4 kB each time)."""
    res, local, ct, st = evaluated
    n = len(ct)
    A, T, jn = (np.empty((6, n)), np.empty((6, n)), np.empty(n)) if out is None else out
    for part in _blocks(n):
        a_, b_, c_, s_ = (v[part] if np.ndim(v) else v for v in (a, b, c, s))
        _rows_block(a_, b_, c_, s_, res[part], local[part], ct[part], st[part], A[:, part], T[:, part], jn[part])
    return A, T, jn


def _rows_block(a, b, c, s, res, local, ct, st, A, T, jn):
    """:func:`step_rows` of one block, written into A, T and jn."""
    # normal rows n1 J0 + n2 J1 and tangent rows (j1 J0 + j2 J1) / |j| = n2 J0 - n1 J1, with
    # J0 = (-c, -s, -cos t, 0, l1), J1 = (s, -c, 0, -sin t, -l0); last column: the residual
    # (j1, j2) = (a sin t, -b cos t); n1 = -j2 / |j| and |j|^2 as -j2 = b cos t gives them
    j1, n1 = np.multiply(a, st), np.multiply(b, ct)
    np.multiply(j1, j1, out=jn)
    w = np.multiply(n1, n1)
    jn += w
    np.sqrt(jn, out=jn)
    n1 /= jn
    n2 = np.divide(j1, jn, out=j1)                    # unit normal, frame coordinates
    l0, l1 = local[:, 0], local[:, 1]
    r0, r1 = res[:, 0], res[:, 1]
    minus_ct = np.negative(ct)
    difference(n2, s, n1, c, A[0], w)               # n2 s - n1 c
    difference(n1, -s, n2, c, A[1], w)              # -n1 s - n2 c
    np.multiply(n1, minus_ct, out=A[2])
    np.multiply(n2, -st, out=A[3])
    difference(n1, l1, n2, l0, A[4], w)             # n1 l1 - n2 l0
    total(n1, r0, n2, r1, A[5], w)                   # n1 r0 + n2 r1
    T[0] = A[1]
    np.negative(A[0], out=T[1])
    np.multiply(n2, minus_ct, out=T[2])
    np.multiply(n1, st, out=T[3])
    total(n2, l1, n1, l0, T[4], w)                   # n2 l1 + n1 l0
    difference(n2, r0, n1, r1, T[5], w)             # n2 r0 - n1 r1


def step_solve(rows, evaluated, lam):
    """(dp, dt, predicted cost, gradient) of :func:`_step` from its rows (one fit's)."""
    A, T, jn = rows
    _, local, ct, st = evaluated
    n = len(ct)
    GA, GT = gram(A), gram(T)
    w = lam / (1 + lam)
    G = GA
    if lam > 0:
        l0, l1 = local[:, 0], local[:, 1]
        col = [math.sqrt(v) for v in (n, n, dot(ct, ct), dot(st, st), dot(l0, l0) + dot(l1, l1))]
        G = GA + w * GT
        G.ravel()[0:29:7] += [lam * (v * v) for v in col]          # the 5x5 block's diagonal

    def blocks():
        out = [A.T]
        if lam > 0:
            out += [T.T * math.sqrt(w), np.column_stack([np.diag(math.sqrt(lam) * np.array(col)), np.zeros(5)])]
        return out

    dp = solve_step(G, blocks)
    tangential = combine(dp, T[:5]) + T[5]
    dt = -tangential / (jn * (1 + lam))
    normal = combine(dp, A[:5]) + A[5]
    predicted = dot(normal, normal) + dot(tangential, tangential) * w**2
    return dp, dt, predicted, lambda: np.concatenate([GA[:5, 5] + GT[:5, 5], T[5] * jn])


def _start(points, center, semi_axes, angle):
    """Initial parameters, and t_i = arg(x'_i / a + i y'_i / b) as in the study."""
    return _start_frame(points, center, semi_axes, angle)[:2]


def _start_frame(points, center, semi_axes, angle):
    """:func:`_start`'s (p, t), and the points in the frame of p."""
    p = np.array([center[0], center[1], semi_axes[0], semi_axes[1], angle], dtype=float)
    local = _in_frame(points, p)
    t = np.arctan2(local[:, 1] / p[3], local[:, 0] / p[2])
    return p, t, local


def _foot_parameters(points, p, t0=None):
    """The t_i of the exact nearest points of the ellipse p (variable projection)."""
    return _feet(points, p, t0)[0]


def _feet(points, p, t0=None, local=None, near=None):
    """(t, (cos t, sin t), the points in the ellipse's frame) of the exact nearest points of
    the ellipse p.

    From a warm start t0 (the previous iterate), Newton's method on the
    orthogonality condition ``f(t) = u1 a sin t - u2 b cos t - (a^2 - b^2) sin t cos t``
    converges in a few steps. A point's nearest foot lies in the point's own
    quadrant of the ellipse frame, where f has exactly one root; a Newton
    result that converged there is that foot. The others (and all of them
    without t0) go to the closed-form-bracketed solver of :mod:`visionfit.geometry.ellipse_distance`.
    ``local``: the points in the frame of p, when known; ``near``: see
    :func:`~visionfit.geometry.ellipse_distance.foot_angles_newton`.
    """
    a, b = p[2], p[3]
    local = _in_frame(points, p) if local is None else local
    if t0 is None:
        t, ct, st = np.empty(len(local)), np.empty(len(local)), np.empty(len(local))
        closed_form_feet(local, a, b, np.ones(len(local), bool), t, ct, st)
    else:
        t, done, ct, st = _foot_newton(local, a, b, t0, near)
        if not done.all():
            closed_form_feet(local, a, b, ~done, t, ct, st)
    return t, (ct, st), local


def closed_form_feet(local, a, b, todo, t, ct, st) -> None:
    """Write t, cos t and sin t of the feet of the points ``todo`` from the closed-form-bracketed
    solver (scalar a and b)."""
    if todo.any():
        foot = foot_points_local(local[todo], abs(a), abs(b))
        t[todo] = np.arctan2(foot[:, 1] / b, foot[:, 0] / a)
        ct[todo], st[todo] = np.cos(t[todo]), np.sin(t[todo])


def _no_descent(grad, gtol=1e-6):
    """No damped step lowers the cost: a minimum if the gradient (``grad()``) is (numerically) zero."""
    gnorm = float(np.max(np.abs(grad())))
    if gnorm <= gtol:
        return "converged", "no step lowers the cost further (at a minimum)"
    return "stalled", f"no step lowers the cost (gradient {gnorm:.3g})"


def _check_iterate(p, axis, extent, max_axis_ratio):
    """Stop at once when the ellipse runs off to infinity or collapses to a segment."""
    if axis > max_axis_ratio * extent or math.hypot(p[0], p[1]) > max_axis_ratio * extent:
        return "unbounded", (
            f"no finite best ellipse: a semi-axis grew to {axis / extent:.3g} times the "
            "data's extent (the points follow a hyperbola or a nearly straight line)"
        )
    if min(abs(p[2]), abs(p[3])) < 1e-9 * extent:
        return "degenerate", "the ellipse collapsed to a line segment"
    return "running", ""


def _still_growing(history, extent) -> bool:
    """Over the last quarter of the iterations the major axis grew by more than 10%."""
    if len(history) < 8:
        return False
    recent = history[-max(2, len(history) // 4):]
    return recent[-1] > 3 * extent and recent[-1] > 1.1 * recent[0]


def fit_geometric_ellipse(
    points,
    center,
    semi_axes,
    angle,
    *,
    solver: str = "lm",
    xtol: float = 1e-10,
    ftol: float = 1e-14,
    max_iter: int = 200,
    max_axis_ratio: float = 1e3,
    frame=None,
) -> GeometricSolution:
    """Least-squares orthogonal-distance fit from an initial ellipse.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
    center, semi_axes, angle : the starting ellipse.
    solver : "lm" (Levenberg-Marquardt, default) or "gn" (Gauss-Newton as in the study).
    xtol : stop when every parameter step is below ``xtol`` relative to the
        parameter (lengths in units of the data's RMS radius, angles in radians).
    ftol : LM also stops when an accepted step lowers the cost by less than this fraction;
        Gauss-Newton when two steps in a row raise it by at most this fraction, as predicted.
    max_iter : most iterations.
    max_axis_ratio : a semi-axis (or the centre's distance) beyond this many data
        extents means the best ellipse runs off to infinity: status "unbounded".
    frame : (centroid, RMS radius) of the points when the caller has them
        (``points.mean(axis=0)`` and :func:`rms_radius` of the centred points);
        computed here otherwise.

    Returns
    -------
    GeometricSolution
        ``status`` is "converged", "max_iterations", "unbounded" (no finite best
        ellipse), "degenerate" (the ellipse collapsed to a segment) or "stalled"
        (LM found no step that lowers the cost, away from a stationary point).
    """
    run = Run(points, center, semi_axes, angle, solver=solver, xtol=xtol, ftol=ftol, max_iter=max_iter,
              max_axis_ratio=max_axis_ratio, frame=frame)
    run.start(*_feet(run.q, run.p, run.t, run.local, run.near(None)))
    rows = np.empty((6, len(run.q))), np.empty((6, len(run.q))), np.empty(len(run.q))
    while not run.done:
        dp, dt, predicted, grad = _step(run.q, run.p, run.t, run.lam, run.evaluated, rows)
        new_p = run.p + dp
        run.attempt(new_p, dp, dt, predicted, grad, *evaluate(run.q, new_p, run.t + dt, run.near(dt)))
    return run.solution()


def evaluate(q, p, t, near=None):
    """(t, cost, evaluated) at the feet of q on the ellipse p, from the warm start t (``near``:
    see :func:`_feet`)."""
    if min(abs(p[2]), abs(p[3])) > 0:
        t, trig, local = _feet(q, p, t, near=near)
    else:
        trig, local = None, None
    cost, evaluated = _cost(q, p, t, trig, local)
    return t, cost, evaluated


class Run:
    """One LM (or Gauss-Newton) run of :func:`fit_geometric_ellipse`: the state, and the
    decision on each attempted step. The caller computes the steps and their costs
    (one run at a time, or many runs in lockstep)."""

    def __init__(self, points, center, semi_axes, angle, *, solver, xtol, ftol, max_iter, max_axis_ratio,
                 frame=None):
        pts = np.asarray(points, dtype=float)
        if frame is None:
            self.centroid = pts.sum(axis=0) / len(pts)       # pts.mean(axis=0), bit for bit
            centred = pts - self.centroid
            self.scale = rms_radius(centred)
        else:
            self.centroid, self.scale = frame
            centred = pts - self.centroid
        self.q = centred / self.scale
        self.extent = math.sqrt(float(np.einsum("ij,ij->i", self.q, self.q).max()))
        self.p, self.t, self.local = _start_frame(self.q, (np.asarray(center) - self.centroid) / self.scale,
                                                  np.asarray(semi_axes) / self.scale, angle)
        self.initial_cost, self.evaluated = _cost(self.q, self.p, self.t, None, self.local)
        self.solver, self.xtol, self.ftol = solver, xtol, ftol
        self.max_iter, self.max_axis_ratio = max_iter, max_axis_ratio
        self.lam, self.nu = (1e-3, 2.0) if solver == "lm" else (0.0, 2.0)
        self.status, self.message = "max_iterations", f"stopped after {max_iter} iterations without converging"
        self.iterations = 0
        self.flat = (0, math.inf)    # Gauss-Newton's rounding steps in a row, and the last step
        self.axis_history = []
        self.done = max_iter <= 0

    def start(self, t, trig, local, evaluation=None):
        """Begin from the feet (t, (cos t, sin t), local) of the points on the start (``evaluation``: its (cost, evaluated), when known)."""
        self.t = t
        self.cost, self.evaluated = _cost(self.q, self.p, t, trig, local) if evaluation is None else evaluation

    def near(self, dt):
        """``near`` of :func:`evaluate` for the warm start ``self.t + dt`` (dt None: ``self.t``)."""
        return self.evaluated[2], self.evaluated[3], dt

    def attempt(self, new_p, dp, dt, predicted, grad, new_t, new_cost, new_evaluated) -> None:
        """Accept or reject the step (dp, dt) to new_p, whose feet new_t, cost and evaluation
        are given."""
        self.iterations += 1
        p, cost, xtol = self.p, self.cost, self.xtol
        small = all(abs(d) <= xtol * (1 + abs(v)) for d, v in zip(dp.tolist(), p.tolist())) \
            and np.abs(dt).max() <= xtol
        lm = self.solver == "lm"
        if lm and not new_cost <= cost:
            self.lam, self.nu = self.lam * self.nu, self.nu * 2
            if self.lam > 1e12 or small:
                self._stop(*_no_descent(grad))
            else:
                self.done = self.iterations >= self.max_iter
            return
        if lm:
            gain = min(1.0, (cost - new_cost) / max(cost - predicted, 1e-300))
            self.lam, self.nu = max(self.lam * max(1 / 3, 1 - (2 * gain - 1) ** 3), 1e-15), 2.0
        relative_drop = (cost - new_cost) / max(cost, 1e-300)
        self.p, self.t, self.cost, self.evaluated = new_p, new_t, new_cost, new_evaluated
        axis = max(abs(float(new_p[2])), abs(float(new_p[3])))
        self.axis_history.append(axis)
        status, message = _check_iterate(new_p, axis, self.extent, self.max_axis_ratio)
        if status != "running":
            self._stop(status, message)
        elif small:
            self._stop("converged", f"step below xtol={self.xtol:g}")
        elif lm and 0 <= relative_drop < self.ftol:
            self._stop("converged", f"relative cost decrease below ftol={self.ftol:g}")
        elif not lm and self._flat_twice(relative_drop, (cost - predicted) / max(cost, 1e-300), dp / (1 + abs(p))):
            self._stop("converged", f"the cost stopped falling (two rounding steps within ftol={self.ftol:g}: at a minimum)")
        else:          # the status is still the initial "max_iterations": only _stop changes it
            self.done = self.iterations >= self.max_iter

    def _flat_twice(self, drop, predicted_drop, relative_step) -> bool:
        """This Gauss-Newton step and the last neither lowered the cost nor raised it by over ftol, as predicted,
        nor shrank below half the step before: rounding steps at a minimum (a flat one may never meet xtol)."""
        count, last = self.flat
        step = float(np.abs(relative_step).max())
        flat = -self.ftol <= drop <= 0 and predicted_drop <= self.ftol and step >= last / 2
        self.flat = (count + 1 if flat else 0, step)
        return self.flat[0] >= 2

    def _stop(self, status, message):
        self.status, self.message, self.done = status, message, True

    def solution(self) -> GeometricSolution:
        status, message, t = self.status, self.message, self.t
        if status == "max_iterations" and _still_growing(self.axis_history, self.extent):
            status = "unbounded"
            message = (
                f"no finite best ellipse: after {self.iterations} iterations the major semi-axis is "
                f"{self.axis_history[-1] / self.extent:.3g} data extents and still growing, while the cost "
                "barely falls (the points follow a hyperbola or a nearly straight line)"
            )
        if status == "converged" and not self.cost < self.initial_cost * (1 + 1e-12) + 1e-300:
            status, message = "stalled", "the fit did not lower the cost of its starting ellipse"
        zx, zy, a, b, alpha = self.p
        if a < 0:                       # a cos t = |a| cos(pi - t), sin unchanged
            t = math.pi - t
        if b < 0:                       # b sin t = |b| sin(-t), cos unchanged
            t = -t
        scale, centroid = self.scale, self.centroid
        return GeometricSolution(
            center=(float(zx * scale + centroid[0]), float(zy * scale + centroid[1])),
            semi_axes=(abs(float(a)) * scale, abs(float(b)) * scale),
            angle=float(alpha),
            t=t,
            iterations=self.iterations,
            status=status,
            message=message,
            cost=self.cost * scale * scale,
            extent=self.extent * scale,
        )
