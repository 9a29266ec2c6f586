"""How paton's raw-coordinate answer depends on the points' scale.

paton's constraint ||a|| = 1 weighs the coefficients of x^2, x and 1 alike, so unlike the
offset guard's ratio, the points' absolute scale matters. For each RMS radius and each ratio
of the centroid's distance from the origin to that radius (up to the offset guard's 1,000),
the largest error of paton's centre and semi-axes relative to the major semi-axis, over
noise-free arcs of 6 to 40 points (axis ratios 0.025 to 1, arcs from 1 radian to all round),
fitted in raw coordinates without the guard
``visionfit.fitting.validation.PATON_RAW_RADIUS``; ``inf`` where paton gives no ellipse.
Usage::

    python scripts/paton_scale_error.py
"""

from __future__ import annotations

import math

import numpy as np

import visionfit as vf
from visionfit.fitting.algebraic import ALGEBRAIC_FITTERS
from visionfit.fitting.geometric import rms_radius

RADII = (1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1.0, 1e4, 1e8, 1e10, 1e11, 1e12, 1e13, 1e14)
RATIOS = (0.0, 10.0, 100.0, 900.0)


def shapes(count: int = 40, seed: int = 1):
    """Noise-free arcs centred on the origin, scaled to unit RMS radius."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        e = vf.Ellipse((0.0, 0.0), (2.0, rng.uniform(0.05, 2.0)), rng.uniform(0, math.pi))
        p = e.sample(int(rng.choice([6, 10, 40])), 0.0, rng.uniform(1.0, 2 * math.pi))
        p = p - p.mean(axis=0)
        yield p / rms_radius(p), rng.uniform(0, 2 * math.pi)


def error(unit: np.ndarray, direction: float, radius: float, ratio: float) -> float:
    """paton's relative error at one scale and offset (against the scale-free taubin fit)."""
    reference = vf.fit(unit, "taubin").ellipse
    shift = ratio * radius * np.array([math.cos(direction), math.sin(direction)])
    pts = unit * radius + shift
    conic = vf.Conic(ALGEBRAIC_FITTERS["paton"](pts), origin=pts.mean(axis=0), scale=radius)
    if conic.kind != "ellipse":
        return math.inf
    e = conic.to_ellipse()
    gaps = [*np.abs((np.subtract(e.center, shift)) / radius - reference.center),
            *np.abs(np.divide(e.semi_axes, radius) - reference.semi_axes)]
    return max(gaps) / reference.a


def main() -> None:
    print("RMS radius | " + " | ".join(f"offset {r:g} radii" for r in RATIOS))
    cases = list(shapes())
    for radius in RADII:
        worst = [max(error(u, d, radius, ratio) for u, d in cases) for ratio in RATIOS]
        print(f"{radius:g} | " + " | ".join(f"{w:.1e}" for w in worst))


if __name__ == "__main__":
    main()
