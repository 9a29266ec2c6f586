"""Make the ground truth shipped in samples/ for scikit-image's coins() and coffee().

Semi-automatic and independent of visionfit's detector (no Canny chains, arcs
or validation of visionfit are used):

1. A rough ellipse per object: for coins, scikit-image's Hough circle transform
   on its Canny edges (24 strongest separated peaks); for the coffee cup's rim,
   two ellipses typed by hand (rounded values read off the image).
2. Refinement: along 240 rays from the rough centre, the smoothed intensity
   profile across the rough boundary (+-7 px) is differentiated and the
   outermost strong step of the expected sign (at least 0.4 of the ray's
   strongest: the boundary against the background, not a step inside the
   object) located to sub-pixel precision (a parabola through three samples).
3. A geometric (orthogonal-distance) ellipse fit to those boundary points,
   repeated with points farther than 3 robust standard deviations (at least
   0.75 px) dropped, three times.

The overlays written next to the JSON files (scripts/results/*_ground_truth.png)
were checked by eye. Run: python scripts/annotate_samples.py
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
from scipy import ndimage
from skimage import data, feature, transform

import visionfit
from visionfit import Ellipse

ROOT = Path(__file__).resolve().parent.parent
RAYS = 240
HALF_WINDOW = 7.0


def boundary_points(gray, rough: Ellipse, sign: int) -> np.ndarray:
    """Sub-pixel boundary points along rays; sign -1: intensity falls outwards."""
    smooth = ndimage.gaussian_filter(gray.astype(float), 1.0)
    theta = np.linspace(0, 2 * math.pi, RAYS, endpoint=False)
    rim = rough.point_at(theta)
    centre = np.asarray(rough.center)
    direction = rim - centre
    r0 = np.hypot(direction[:, 0], direction[:, 1])
    direction /= r0[:, None]
    steps = np.arange(-HALF_WINDOW, HALF_WINDOW + 1e-9, 0.25)
    radii = r0[:, None] + steps[None, :]
    xy = centre + radii[..., None] * direction[:, None, :]
    profile = ndimage.map_coordinates(smooth, [xy[..., 1], xy[..., 0]], order=1, mode="nearest")
    slope = sign * np.gradient(profile, axis=1)
    k = _outermost_strong_peak(slope)
    rows = np.arange(RAYS)
    left, mid, right = slope[rows, k - 1], slope[rows, k], slope[rows, k + 1]
    denom = left - 2 * mid + right
    offset = np.where(denom < 0, 0.5 * (left - right) / np.where(denom < 0, denom, 1), 0.0)
    r = r0 + steps[k] + 0.25 * offset
    return centre + r[:, None] * direction


def _outermost_strong_peak(slope, strong=0.4):
    """Per ray, the outermost local maximum of the slope at least ``strong`` times the ray's largest
    (the object's boundary against the background, not a stronger step inside the object)."""
    inner = slope[:, 1:-1]
    peak = (inner >= slope[:, :-2]) & (inner >= slope[:, 2:]) & (inner >= strong * slope.max(axis=1, keepdims=True))
    last = peak.shape[1] - 1 - np.argmax(peak[:, ::-1], axis=1)
    return last + 1


def robust_fit(points: np.ndarray):
    keep = np.ones(len(points), dtype=bool)
    for _ in range(3):
        result = visionfit.fit(points[keep], "geometric")
        d = result.ellipse.distance(points)
        sigma = 1.4826 * np.median(np.abs(d[keep]))
        keep = d <= max(3 * sigma, 0.75)
    result = visionfit.fit(points[keep], "geometric")
    return result, keep


def rough_coins(gray) -> list[Ellipse]:
    edges = feature.canny(gray, sigma=2.0)
    radii = np.arange(15, 40)
    acc = transform.hough_circle(edges, radii)
    _, cx, cy, r = transform.hough_circle_peaks(acc, radii, min_xdistance=25, min_ydistance=25,
                                                total_num_peaks=24)
    return [Ellipse((x, y), (rr, rr), 0.0) for x, y, rr in zip(cx, cy, r)]


#: Hand-typed rough ellipse of the coffee cup's rim: its outer edge (white rim against the
#: red outside of the cup). The inner edge (rim against the white inner wall) is too faint
#: in places for this procedure and is not shipped.
COFFEE_ROUGH = [("rim outer edge", Ellipse((290, 113), (117, 95), math.radians(6)), -1)]


def annotate(gray, rough_list):
    entries = []
    for name, rough, sign in rough_list:
        result, keep = robust_fit(boundary_points(gray, rough, sign))
        entries.append({"name": name, **result.ellipse.to_dict(),
                        "rms_residual_px": round(float(result.rms_orthogonal), 4),
                        "rays_used": int(keep.sum()), "rays": RAYS})
    return entries


def overlay(rgb, entries, path):
    out = cv2.resize(np.ascontiguousarray(rgb[:, :, ::-1]), None, fx=2, fy=2, interpolation=cv2.INTER_CUBIC)
    for k, e in enumerate(entries):
        ell = Ellipse.from_dict(e)
        (cx, cy), (w, h), ang = ell.to_opencv()
        cv2.ellipse(out, ((2 * cx + 0.5, 2 * cy + 0.5), (2 * w, 2 * h), ang), (0, 255, 0), 1, cv2.LINE_AA)
        cv2.putText(out, str(k), (int(2 * cx) - 6, int(2 * cy) + 5), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 255, 255), 1)
    cv2.imwrite(str(path), out)


def main():
    results = ROOT / "scripts" / "results"
    results.mkdir(parents=True, exist_ok=True)
    coins = data.coins()
    rough = sorted(rough_coins(coins), key=lambda e: (round(e.center[1] / 60), e.center[0]))
    entries = annotate(coins, [(f"coin {k}", e, -1) for k, e in enumerate(rough)])
    note = ("skimage.data.coins() (303 x 384): the 24 coins' outer boundaries. Made by "
            "scripts/annotate_samples.py: Hough-circle starts, sub-pixel outermost-step points on "
            "240 rays, robust geometric ellipse fit; checked by eye on the overlay.")
    write(ROOT / "samples" / "coins_ground_truth.json", note, coins.shape, entries)
    overlay(np.dstack([coins] * 3), entries, results / "coins_ground_truth.png")
    coffee = data.coffee()
    gray = cv2.cvtColor(coffee, cv2.COLOR_RGB2GRAY)
    entries = annotate(gray, COFFEE_ROUGH)
    note = ("skimage.data.coffee() (400 x 600): the outer edge of the cup's rim seen at an angle. "
            "Made by scripts/annotate_samples.py: hand-typed "
            "starts, sub-pixel outermost-step points on 240 rays of the gray image, robust geometric "
            "fit; checked by eye on the overlay.")
    write(ROOT / "samples" / "coffee_ground_truth.json", note, gray.shape, entries)
    overlay(coffee, entries, results / "coffee_ground_truth.png")


def write(path, note, shape, entries):
    path.write_text(json.dumps({"note": note, "image_shape": list(shape), "ellipses": entries}, indent=1) + "\n")
    print(f"wrote {path} ({len(entries)} ellipses)")


if __name__ == "__main__":
    main()
