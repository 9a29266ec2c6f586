"""The point sets and the record of one fit that ``test_same_answers`` compares.

``python tests/fitting/reference_cases.py`` wrote ``data/fit_reference.json`` from the
implementation of ``visionfit.fit`` that predates the lean per-call path (commit
4f09707), so the test checks that the lean path gives the same answers. Rerunning it
today would only compare the code with itself: do not, unless an answer is meant to change.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

REFERENCE = Path(__file__).parent / "data" / "fit_reference.json"


def point_sets() -> dict[str, np.ndarray]:
    """Varied sets: sizes 5 to 2,000, full and short arcs, noise, thin, far from the
    origin, a circle, integer pixels, and points a closed-form fit calls a hyperbola."""
    from visionfit import Ellipse

    rng = np.random.default_rng(16)
    out = {}
    for n in (5, 6, 7, 12, 20, 50, 100, 1000, 2000):
        e = Ellipse(rng.uniform(-80, 80, 2), rng.uniform(5, 120, 2), rng.uniform(0, math.pi))
        out[f"noisy full n={n}"] = e.sample(n) + rng.normal(0, 0.02 * e.b, (n, 2))
    for arc in (0.6, 1.2, 2.5):
        e = Ellipse((12.5, -7.0), (60.0, 25.0), 0.7)
        t = np.linspace(0.3, 0.3 + arc, 40)
        out[f"arc {arc}"] = e.point_at(t) + rng.normal(0, 0.3, (40, 2))
    out["exact 20"] = Ellipse((3.0, 2.0), (5.0, 2.0), 0.4).sample(20)
    out["thin"] = Ellipse((0.0, 0.0), (100.0, 1.5), 1.1).sample(30) + rng.normal(0, 0.05, (30, 2))
    out["far from origin"] = Ellipse((5e4, -3e4), (40.0, 30.0), 0.2).sample(25) + rng.normal(0, 0.2, (25, 2))
    out["offset"] = Ellipse((8e3, 6e3), (40.0, 30.0), 2.9).sample(25) + rng.normal(0, 0.2, (25, 2))
    out["circle"] = Ellipse((1.0, 1.0), (10.0, 10.0), 0.0).sample(16) + rng.normal(0, 0.01, (16, 2))
    out["pixels"] = np.round(Ellipse((64.0, 48.0), (30.0, 18.0), 0.5).sample(60))
    t = np.linspace(-1.5, 1.5, 15)
    out["hyperbola-like"] = np.column_stack([np.cosh(t), np.sinh(t)]) * [3, 2] + rng.normal(0, 0.01, (15, 2))
    out["tiny"] = Ellipse((0.001, 0.002), (1e-3, 4e-4), 2.0).sample(20) + rng.normal(0, 1e-6, (20, 2))
    return out


def calls() -> list[tuple[str, dict]]:
    """Every method, and the algebraic ones also normalised."""
    from visionfit import METHODS

    out = [(m, {}) for m in METHODS]
    out += [(m, {"normalize": True}) for m in ("paton", "rosin", "gander", "bookstein", "fitzgibbon")]
    out += [("geometric", {"solver": "gn"}), ("geometric", {"init": "hyper"})]
    return out


def _floats(values) -> list | None:
    if values is None:
        return None
    return [None if not math.isfinite(v) else float(v) for v in np.ravel(values)]


def record(points, method, kwargs) -> dict:
    """What a user reads from one fit, or its error's text."""
    import visionfit

    try:
        r = visionfit.fit(points, method, **kwargs)
    except visionfit.FitError as exc:
        return {"error": str(exc)}
    e = r.ellipse
    return {
        "kind": r.kind, "status": r.status, "iterations": r.iterations, "converged": r.converged,
        "normalized": r.normalized, "n_points": r.n_points, "message": r.message,
        "coeffs": None if r.conic is None else _floats(r.conic.coeffs),
        "ellipse": None if e is None else _floats([*e.center, *e.semi_axes, e.angle]),
        "rms_algebraic": _floats([r.rms_algebraic])[0], "rms_orthogonal": _floats([r.rms_orthogonal])[0],
        "sigma": _floats([r.sigma])[0], "covariance": _floats(r.covariance),
        "details": {k: v for k, v in r.details.items() if isinstance(v, (str, int, float))},
    }


def main() -> int:
    sets = point_sets()
    out = {"points": {name: p.tolist() for name, p in sets.items()}, "fits": []}
    for name, pts in sets.items():
        for method, kwargs in calls():
            out["fits"].append({"set": name, "method": method, "kwargs": kwargs,
                                "result": record(pts, method, kwargs)})
    REFERENCE.parent.mkdir(exist_ok=True)
    REFERENCE.write_text(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
