"""Draw visionfit.detect's results on scikit-image's coins() and coffee() for the README,
and report how well they match the shipped ground truth (samples/*_ground_truth.json).

    python scripts/detect_examples.py   # writes scripts/results/detect_coins.png, detect_coffee.png
"""

import json
from pathlib import Path

from skimage import data

import visionfit

RESULTS = Path(__file__).resolve().parent / "results"
SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def ground_truth_report(name, found) -> str:
    truth = json.loads((SAMPLES / f"{name}_ground_truth.json").read_text())["ellipses"]
    truth = [visionfit.Ellipse.from_dict(e) for e in truth]
    best = [max((d.ellipse.iou(t) for d in found), default=0.0) for t in truth]
    hits = sum(b >= 0.8 for b in best)
    return (f"{hits} of {len(truth)} ground-truth ellipses found at IoU >= 0.8 "
            f"(lowest best IoU {min(best):.4f}), {len(found)} detections")


def main():
    RESULTS.mkdir(parents=True, exist_ok=True)
    for name, image in (("coins", data.coins()), ("coffee", data.coffee())):
        found = visionfit.detect(image)
        visionfit.save_image(RESULTS / f"detect_{name}.png", visionfit.render(image, found))
        print(f"{name}: {ground_truth_report(name, found)} -> {RESULTS / f'detect_{name}.png'}")


if __name__ == "__main__":
    main()
