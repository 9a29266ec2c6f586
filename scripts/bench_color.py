"""Colour edges against gray edges on scikit-image's colour photographs and on colour-only discs.

For each picture: detections with ``color=False`` (the BT.601 gray image) and ``color=True``
(the Di Zenzo gradient of R, G and B), the best IoU with the shipped ground truth where there is
one (coffee's rim), and the median time of each (interleaved, same run: compare the ratio).
The colour-only scene has ellipses whose colour differs from the background's but whose gray
level does not (plus noise).

    python scripts/bench_color.py     # writes scripts/results/bench_color.md
"""

import json
import sys
from pathlib import Path

import numpy as np
from skimage import data

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import interleaved_medians

import visionfit

RESULTS = Path(__file__).resolve().parent / "results"
SAMPLES = Path(__file__).resolve().parent.parent / "samples"
PHOTOS = ("astronaut", "coffee", "chelsea", "rocket", "immunohistochemistry")


def colour_only_scene(seed: int = 0):
    """Four ellipses in colours of the background's gray level (luma 0.299 R + 0.587 G + 0.114 B),
    with Gaussian noise of 2 levels per channel, as uint8; and the true ellipses."""
    rng = np.random.default_rng(seed)
    h, w = 360, 480
    yy, xx = np.mgrid[0:h, 0:w]
    background = np.array([60.0, 120.0, 60.0])
    luma = background @ np.array([0.299, 0.587, 0.114])
    truth = [visionfit.Ellipse((130.3, 110.6), (70, 45), 0.4), visionfit.Ellipse((350.2, 120.1), (50, 50), 0.0),
             visionfit.Ellipse((150.7, 270.4), (60, 30), 2.0), visionfit.Ellipse((360.4, 270.8), (80, 55), 1.2)]
    img = np.zeros((h, w, 3)) + background
    for k, e in enumerate(truth):
        red, blue = (180.0, 60.0) if k % 2 == 0 else (20.0, 200.0)
        green = (luma - 0.299 * red - 0.114 * blue) / 0.587
        inside = e.contains(np.column_stack([xx.ravel(), yy.ravel()])).reshape(h, w)
        img[inside] = (red, green, blue)
    return np.clip(np.rint(img + rng.normal(0, 2, img.shape)), 0, 255).astype(np.uint8), truth


def best_ious(found, truth) -> list[float]:
    return [max((d.ellipse.iou(t) for d in found), default=0.0) for t in truth]


def main(repeat: int = 5) -> str:
    coffee_truth = [visionfit.Ellipse.from_dict(e)
                    for e in json.loads((SAMPLES / "coffee_ground_truth.json").read_text())["ellipses"]]
    scene, scene_truth = colour_only_scene()
    pictures = [(name, getattr(data, name)(), coffee_truth if name == "coffee" else None) for name in PHOTOS]
    for name, file in (("smarties", "smarties.png"), ("stuff", "stuff.jpg")):     # OpenCV's sample data
        truth = [visionfit.Ellipse.from_dict(e)
                 for e in json.loads((SAMPLES / "photos" / f"{name}.json").read_text())["ellipses"]]
        pictures.append((name, visionfit.read_image(SAMPLES / "photos" / file), truth))
    pictures.append(("colour-only ellipses (4)", scene, scene_truth))
    rows = [("| image | size | gray: found | colour: found | of them also gray's | gray: best IoU | "
             "colour: best IoU | gray ms | colour ms | colour / gray |"), "|---|---|---|---|---|---|---|---|---|---|"]
    for name, image, truth in pictures:
        gray, colour = visionfit.detect(image, color=False), visionfit.detect(image, color=True)
        t_gray, t_colour = interleaved_medians([lambda img=image: visionfit.detect(img, color=False),
                                                lambda img=image: visionfit.detect(img, color=True)], repeat)
        ious = ("-", "-") if truth is None else tuple(
            ", ".join(f"{v:.3f}" for v in best_ious(found, truth)) for found in (gray, colour))
        shared = sum(any(d.ellipse.iou(g.ellipse) >= 0.95 for g in gray) for d in colour)
        rows.append(f"| {name} | {image.shape[1]}x{image.shape[0]} | {len(gray)} | {len(colour)} | {shared} | "
                    f"{ious[0]} | {ious[1]} | {1000 * t_gray:.0f} | {1000 * t_colour:.0f} | {t_colour / t_gray:.2f} |")
    table = "\n".join(rows)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "bench_color.md").write_text(f"`python scripts/bench_color.py` (median of {repeat})\n\n{table}\n")
    return table


if __name__ == "__main__":
    print(main())
