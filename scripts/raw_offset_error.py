"""How much precision the raw-coordinate algebraic fits lose far from the origin.

For each of the study's algebraic methods fitted in raw coordinates (``normalize=False``)
and each ratio of the points' distance from the origin to their spread (RMS radius), the
largest error of the fitted centre and semi-axes relative to the major semi-axis:

- noise-free points on an ellipse, against the ellipse itself (every method recovers it
  exactly in exact arithmetic, so all of the error is rounding);
- noisy points, for the invariant methods (gander, bookstein, fitzgibbon), against the same
  method in normalised coordinates (the same answer in exact arithmetic), where that is an
  ellipse.

The raw fits run without the guard ``visionfit.fitting.registry.MAX_RAW_OFFSET_RATIO``, so
the table also shows what the guard keeps out. Usage::

    python scripts/raw_offset_error.py
"""

from __future__ import annotations

import math

import numpy as np

import visionfit as vf
from visionfit.fitting.algebraic import ALGEBRAIC_FITTERS
from visionfit.fitting.geometric import rms_radius

RATIOS = (1.0, 10.0, 100.0, 300.0, 1e3, 2e3, 3e3, 1e4, 3e4, 1e5)
INVARIANT = ("gander", "bookstein", "fitzgibbon")
DIRECTION = np.array([0.8, 0.6])

#: (ellipse, arc): a moderate ellipse all round and on a quarter arc, a thin one likewise.
SHAPES = [(vf.Ellipse((0.0, 0.0), (50.0, 20.0), 0.4), 2 * math.pi),
          (vf.Ellipse((0.0, 0.0), (50.0, 20.0), 0.4), math.pi / 2),
          (vf.Ellipse((0.0, 0.0), (50.0, 5.0), 0.4), 2 * math.pi),
          (vf.Ellipse((0.0, 0.0), (50.0, 5.0), 0.4), math.pi / 2)]


def raw_fit(points: np.ndarray, method: str):
    """The method's ellipse fitted in raw coordinates, with no guard; None if it is none."""
    centroid = points.mean(axis=0)
    try:
        conic = vf.Conic(ALGEBRAIC_FITTERS[method](points), origin=centroid, scale=rms_radius(points - centroid))
        return conic.to_ellipse() if conic.kind == "ellipse" else None
    except (vf.VisionfitError, np.linalg.LinAlgError):
        return None


def relative_error(e: vf.Ellipse | None, reference: vf.Ellipse) -> float:
    """Largest error of the centre and semi-axes over the reference's major semi-axis."""
    if e is None:
        return math.inf
    gaps = [math.dist(e.center, reference.center), *np.abs(np.subtract(e.semi_axes, reference.semi_axes))]
    return max(gaps) / reference.a


def errors(ratio: float, shape, seed: int = 0) -> dict[str, tuple[float, float]]:
    """{method: (noise-free error, noisy error against the normalised fit or NaN)} at one
    ratio of the centroid's distance from the origin to the RMS radius."""
    ellipse, arc = shape
    clean = ellipse.sample(40, 0.0, arc)
    noisy = vf.perturb(clean, 0.2, seed=seed)
    shift = ratio * rms_radius(clean - clean.mean(axis=0)) * DIRECTION - clean.mean(axis=0)
    truth = vf.Ellipse(tuple(np.add(ellipse.center, shift)), ellipse.semi_axes, ellipse.angle)
    out = {}
    for method in ALGEBRAIC_FITTERS:
        exact = relative_error(raw_fit(clean + shift, method), truth)
        moved = math.nan
        reference = vf.fit(noisy + shift, method, normalize=True).ellipse if method in INVARIANT else None
        if reference is not None:           # noisy thin arcs may give hyperbolas
            moved = relative_error(raw_fit(noisy + shift, method), reference)
        out[method] = (exact, moved)
    return out


def worst(ratio: float, seeds=range(3)) -> dict[str, tuple[float, float]]:
    """The largest errors over the shapes and several noise seeds."""
    rows = [errors(ratio, shape, seed) for shape in SHAPES for seed in seeds]
    return {m: tuple(float(np.nanmax([r[m][k] for r in rows])) if not all(
        math.isnan(r[m][k]) for r in rows) else math.nan for k in range(2)) for m in ALGEBRAIC_FITTERS}


def table() -> str:
    head = "| offset / spread | " + " | ".join(ALGEBRAIC_FITTERS) + " |\n|---|" + "---|" * len(ALGEBRAIC_FITTERS)
    lines = [head]
    for ratio in RATIOS:
        cells = []
        for exact, moved in worst(ratio).values():
            cells.append(f"{exact:.1e}" + ("" if math.isnan(moved) else f" / {moved:.1e}"))
        lines.append(f"| {ratio:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + ("\n\nCells: error on noise-free points (against the ellipse) / on noisy "
                               "points (against the normalised fit), relative to the major semi-axis, "
                               "worst of the four shapes and 3 seeds; inf: no ellipse.")


if __name__ == "__main__":
    print(table())
