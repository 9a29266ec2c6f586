"""Many geometric fits at once: the runs of :func:`visionfit.fitting.geometric.fit_geometric_ellipse`
in lockstep.

Each point set keeps its own Levenberg-Marquardt run (:class:`~visionfit.fitting.geometric.Run`:
its damping, its decisions, its stopping rule), so every fit takes the same steps
as it would alone. What is shared is the per-point work of an iteration, done for
the points of all unfinished runs in one array: the frame coordinates, the foot
points (Halley's iteration with each point's own semi-axes), the residuals and the
rows of the reduced step problem. Each run's cost (a sum over its own points) and
small reduced problem are computed on their own, with the operations of a single
fit, so the answers are those of one-at-a-time fits (to the last bit on the tests' sets).
"""

from __future__ import annotations

import inspect
import itertools
import math

import numpy as np

from ...errors import FitError
from ...geometry.conics import Ellipse
from ...geometry.ellipse_distance import TURNED_FROM
from ..geometric import (
    GeometricSolution,
    Run,
    _cost,
    _foot_newton,
    closed_form_feet,
    evaluate,
    fit_geometric_ellipse,
    in_rotated_frame,
    step_rows,
    step_solve,
)
from ..kernels import dot
from ..registry import (
    _checked,
    _iterative_start,
    _numerical_failures_as_fit_errors,
    as_points,
    check_fittable,
    iterative_result,
    settled_fit,
)


def fit_geometric_many(point_sets, starts: list[Ellipse], frames=None, **options) -> list[GeometricSolution]:
    """:func:`~visionfit.fitting.geometric.fit_geometric_ellipse` of each point set from its
    starting ellipse (``options`` as there, shared by all; ``frames``: each set's ``frame``,
    when the caller has them).

    Examples
    --------
    >>> import visionfit
    >>> e = visionfit.Ellipse((3, 2), (5, 2), 0.4)
    >>> pts = [visionfit.perturb(e.sample(30), 0.05, seed=s) for s in (1, 2)]
    >>> sols = fit_geometric_many(pts, [e, e])
    >>> [s.status for s in sols]
    ['converged', 'converged']
    """
    runs = [Run(pts, e.center, e.semi_axes, e.angle, **{**_DEFAULTS, **options, "frame": frame})
            for pts, e, frame in zip(point_sets, starts, frames or [None] * len(point_sets))]
    evaluations, batch = _evaluated_together(runs, [r.p for r in runs], [r.t for r in runs], _cuts(runs),
                                             np.concatenate([r.local for r in runs]))
    for run, (t, cost, evaluated) in zip(runs, evaluations):
        run.start(t, None, None, (cost, evaluated))
    active = [r for r in runs if not r.done]
    while active:
        cut = _cuts(active)
        steps = _steps_many(active, cut, batch)
        new_ps = [r.p + step[0] for r, step in zip(active, steps)]
        evaluations, batch = _evaluate_many(active, new_ps, [r.t + step[1] for r, step in zip(active, steps)], cut)
        for r, (dp, dt, predicted, grad), new_p, ev in zip(active, steps, new_ps, evaluations):
            r.attempt(new_p, dp, dt, predicted, grad, *ev)
        active = [r for r in active if not r.done]
    return [r.solution() for r in runs]


#: The keyword defaults of the single fit (solver, xtol, ftol, max_iter, max_axis_ratio).
_DEFAULTS = {name: p.default for name, p in inspect.signature(fit_geometric_ellipse).parameters.items()
             if p.kind is inspect.Parameter.KEYWORD_ONLY}


def _cuts(runs) -> list[int]:
    """Where each run's points start in the arrays of all runs' points, and their total."""
    out = [0]
    for r in runs:
        out.append(out[-1] + len(r.q))
    return out


def _steps_many(runs, cut, batch) -> list[tuple]:
    """Each run's step (dp, dt, predicted cost, gradient), the rows of all runs computed
    together (:func:`~visionfit.fitting.geometric.step_rows`), each run's reduced problem solved
    on its own (:func:`~visionfit.fitting.geometric.step_solve`, as in a single fit). ``batch``:
    the last evaluation's (runs, their evaluations, the arrays of all of them), reused when
    these runs are those and each still stands at it (no step rejected, none finished)."""
    counts = [hi - lo for lo, hi in itertools.pairwise(cut)]
    par = np.array([(r.p[2], r.p[3], math.cos(r.p[4]), math.sin(r.p[4])) for r in runs])
    a, b, c, s = np.repeat(par, counts, axis=0).T
    if batch is not None and batch[0] == runs and all(r.evaluated is e[2] for r, e in zip(runs, batch[1])):
        evaluated = batch[2]
    else:
        evaluated = tuple(np.concatenate([r.evaluated[j] for r in runs]) for j in range(4))
    A, T, jn = step_rows(a, b, c, s, evaluated)
    return [step_solve((A[:, lo:hi], T[:, lo:hi], jn[lo:hi]),
                       r.evaluated, r.lam) for r, lo, hi in zip(runs, cut[:-1], cut[1:])]


def _evaluate_many(runs, ps, ts, cut) -> tuple[list, tuple | None]:
    """:func:`~visionfit.fitting.geometric.evaluate` of each run's points on its ellipse p from t,
    and the batch of :func:`_evaluated_together` (None when some ellipse is degenerate)."""
    if all(min(abs(p[2]), abs(p[3])) > 0 for p in ps):
        return _evaluated_together(runs, ps, ts, cut)
    out = [None] * len(runs)
    regular = [k for k, p in enumerate(ps) if min(abs(p[2]), abs(p[3])) > 0]
    for k in set(range(len(runs))) - set(regular):
        out[k] = evaluate(runs[k].q, ps[k], ts[k])
    chosen = [runs[k] for k in regular]
    for k, run, (t, trig, local) in zip(regular, chosen, _feet_many(chosen, [ps[k] for k in regular],
                                                                   [ts[k] for k in regular])):
        out[k] = (t, *_cost(run.q, ps[k], t, trig, local))
    return out, None


def _evaluated_together(runs, ps, ts, cut, local=None) -> tuple[list, tuple]:
    """Per run, ``evaluate(run.q, p, t)``'s (t, cost, evaluated) (``cut``: :func:`_cuts`), the
    feet and residuals of all runs computed together (elementwise: the same numbers) and each
    run's cost summed on its own; and the batch (runs, those, the arrays of all runs'
    evaluations) that :func:`_steps_many` may reuse; ``local``: the points in their frames, when known."""
    t, (ct, st), local, (a, b) = _feet_together(runs, ps, ts, cut, local)
    res = np.empty_like(local)
    np.subtract(local[:, 0], np.multiply(a, ct), out=res[:, 0])
    np.subtract(local[:, 1], np.multiply(b, st), out=res[:, 1])
    out = []
    for lo, hi in itertools.pairwise(cut):
        r = res[lo:hi]
        flat = r.reshape(-1)
        out.append((t[lo:hi], dot(flat, flat), (r, local[lo:hi], ct[lo:hi], st[lo:hi])))
    return out, (runs, out, (res, local, ct, st))


def _feet_many(runs, ps, ts) -> list[tuple]:
    """Per run, ``_feet(run.q, p, t)``: (t, (cos t, sin t), local), for all runs together."""
    if not runs:
        return []
    cut = _cuts(runs)
    t, (ct, st), local, _ = _feet_together(runs, ps, ts, cut)
    return [(t[lo:hi], (ct[lo:hi], st[lo:hi]), local[lo:hi]) for lo, hi in itertools.pairwise(cut)]


def _feet_together(runs, ps, ts, cut, local=None) -> tuple:
    """:func:`_feet_many` as the arrays of all runs: t, (cos t, sin t), local (given, when
    known), and the semi-axes (a, b) of each point's ellipse."""
    par = np.array([(p[0], p[1], p[2], p[3], math.cos(p[4]), math.sin(p[4])) for p in ps])
    zx, zy, a, b, c, s = np.repeat(par, [hi - lo for lo, hi in itertools.pairwise(cut)], axis=0).T
    if local is None:
        local = in_rotated_frame(np.concatenate([r.q for r in runs]), zx, zy, c, s)
    t, done, ct, st = _foot_newton(local, a, b, np.concatenate(ts))
    if not done.all():          # the points Halley's method left, run by run (usually none)
        for p, lo, hi in zip(ps, cut[:-1], cut[1:]):
            closed_form_feet(local[lo:hi], p[2], p[3], ~done[lo:hi], t[lo:hi], ct[lo:hi], st[lo:hi])
    return t, (ct, st), local, (a, b)


def geometric_in_lockstep(sets, normalize: bool, options: list[dict]) -> list:
    """The geometric fits of the point sets (options[k] for set k: they may differ only in
    ``init``), their LM runs in lockstep (:func:`fit_geometric_many`). Per set a
    FitResult equal to ``fit(set, "geometric", ...)`` with options (the general path; without
    any, a small set takes :mod:`visionfit.fitting.geometric_small`, which reaches the same local
    minimum to 1e-9 of the ellipse's size except on rare noisy short arcs; see its docstring),
    or None where that set must be fitted alone (it is invalid, or its start failed: the
    single fit gives its error; or it has more than
    :data:`~visionfit.geometry.ellipse_distance.TURNED_FROM` points, whose single fit differs
    from the lockstep's by rounding, and gains nothing from company)."""
    results, ready = [None] * len(sets), []
    for i, (points, opts) in enumerate(zip(sets, options)):
        try:
            with _numerical_failures_as_fit_errors("geometric"):
                pts = as_points(points)
                if len(pts) > TURNED_FROM:
                    continue              # alone: the single fit's start and feet are many points' own
                centroid, radius = check_fittable(pts)
                opts = _checked("geometric", opts)
                ready.append((i, pts, *_iterative_start("geometric", pts, centroid, radius, opts["init"], normalize,
                                                        opts.get("solver", "lm")), (centroid, radius)))
        except FitError:
            continue
    if not ready:
        return results
    shared = {k: v for k, v in options[ready[0][0]].items() if k != "init"}
    try:
        with _numerical_failures_as_fit_errors("geometric"):
            solutions = fit_geometric_many([r[1] for r in ready], [r[2] for r in ready], [r[4] for r in ready],
                                           **shared)
            for (i, pts, _, details, _), sol in zip(ready, solutions):
                sol = settled_fit("geometric", pts, sol, shared)
                results[i] = iterative_result("geometric", pts, normalize, details, sol)
    except FitError:
        return [None] * len(sets)
    return results
