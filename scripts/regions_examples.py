"""``detect(source="regions")`` on the real photographs, with each threshold, drawn.

For every annotated photograph of ``samples/photos/`` (see its README) and the demo's glass
rim, with ``threshold="otsu"`` (the default), ``"adaptive"`` and, for the glass rim, a gray
level between the glass and its bright rim: how many annotated ellipses are found (IoU >=
0.8, one to one; detections of an ``ignore`` ellipse that match no annotated one count neither
way) and how many detections are false, and the drawing of the detections on the picture, to
check by eye.

    python scripts/regions_examples.py   # writes scripts/results/regions_examples.md and regions/*.png
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import visionfit
from visionfit import Ellipse

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_detect import photo_images, without_ignored
from bench_regions import MATCH_IOU, match

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "scripts" / "results"

#: The glass rim's gray levels: glass and background about 160, rim about 230.
GLASS_LEVEL = 200.0


def pictures():
    """(name, image, truth, ignore, thresholds) of each picture."""
    out = [(name, image, truth, ignore, ("otsu", "adaptive")) for _, name, image, truth, _, ignore in photo_images()]
    glass = json.loads((ROOT / "samples/images/glass_rim.json").read_text())["ellipses"]
    out.append(("glass_rim", visionfit.read_image(ROOT / "samples/images/glass_rim.png"),
                [Ellipse.from_dict(e) for e in glass.values()], [], ("otsu", "adaptive", GLASS_LEVEL)))
    return out


def main() -> str:
    (RESULTS / "regions").mkdir(parents=True, exist_ok=True)
    lines = ["`python scripts/regions_examples.py`", "",
             "| picture | annotated | threshold | found | false | drawing |", "|---|---|---|---|---|---|"]
    for name, image, truth, ignore, thresholds in pictures():
        for threshold in thresholds:
            found = visionfit.detect(image, source="regions", threshold=threshold)
            ellipses = [d.ellipse for d in found]
            true = [f for f in ellipses if any(f.iou(t) >= MATCH_IOU for t in truth)]   # never dropped as ignored
            kept = true + without_ignored([f for f in ellipses if f not in true], ignore)
            hits = len(match(kept, truth))
            label = threshold if isinstance(threshold, str) else f"{threshold:g}"
            drawing = RESULTS / "regions" / f"{name}_{label}.png"
            visionfit.save_image(drawing, visionfit.render(image, found))
            lines.append(f"| {name} | {len(truth)} | {label} | {hits} | {len(kept) - hits} | "
                         f"`{drawing.relative_to(ROOT)}` |")
    text = "\n".join(lines) + "\n"
    (RESULTS / "regions_examples.md").write_text(text)
    return text


if __name__ == "__main__":
    print(main())
