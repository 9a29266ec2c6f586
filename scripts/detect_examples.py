"""Draw visionfit.detect's results on scikit-image's coins() and coffee() for the README.

    python scripts/detect_examples.py   # writes scripts/results/detect_coins.png, detect_coffee.png
"""

from pathlib import Path

from skimage import data

import visionfit

RESULTS = Path(__file__).resolve().parent / "results"


def main():
    RESULTS.mkdir(parents=True, exist_ok=True)
    for name, image in (("coins", data.coins()), ("coffee", data.coffee())):
        found = visionfit.detect(image)
        visionfit.save_image(RESULTS / f"detect_{name}.png", visionfit.render(image, found))
        print(f"{name}: {len(found)} detections -> {RESULTS / f'detect_{name}.png'}")


if __name__ == "__main__":
    main()
