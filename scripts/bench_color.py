"""Colour edges (the default) against gray edges, on colour photographs and colour-only discs.

For each colour picture: scikit-image's coffee, astronaut, chelsea, rocket and
immunohistochemistry, the colour photographs of samples/photos/ (annotated: ellipses found of
those annotated, and false detections, counted as scripts/bench_detect.py counts them), and
480x360 scenes of the ``colour`` family (discs of the background's gray level, another hue) and of
the ``discs`` and ``outlines`` families tinted (:func:`tinted`: what colour edges cost where gray finds it all):
detections with ``color=False`` (gray edges: the BT.601 luma) and ``color=True`` (colour edges,
the default), how many of the colour ones gray finds too (IoU >= 0.95), the same pictures with
their channels reversed (BGR, as ``cv2.imread`` gives them), and the median CPU time
(``time.process_time``) of each setting, the two timed in turn (same run: compare the ratio).

    python scripts/bench_color.py     # writes scripts/results/bench_color.md
"""

import statistics
import sys
import time
from pathlib import Path

import numpy as np
from skimage import data

sys.path.insert(0, str(Path(__file__).resolve().parent))
import timing
from bench_detect import match, photo_images, without_ignored

import visionfit
from visionfit.bench.scenes import make_scene

RESULTS = Path(__file__).resolve().parent / "results"
PHOTOS = ("coffee", "astronaut", "chelsea", "rocket", "immunohistochemistry")
SHARED_IOU = 0.95


def pictures():
    """(name, RGB image, truth or None, ignored ellipses) of every colour picture."""
    out = [(name, getattr(data, name)(), None, []) for name in PHOTOS if name != "coffee"]
    for _, name, image, truth, _, ignore in photo_images():
        if image.ndim == 3:
            out.append((name, image, truth, ignore))
    return out


def counts(found, truth, ignore):
    """'matched/annotated, false' of the detections against the ground truth ('-' without one)."""
    if truth is None:
        return "-"
    kept = [d.ellipse for d in found]
    kept = without_ignored(kept, ignore, truth) if ignore else kept
    tp = len(match(kept, truth))
    return f"{tp}/{len(truth)}, {len(kept) - tp}"


def times(image, repeat):
    return timing.interleaved_medians([lambda: visionfit.detect(image, color=False),
                                       lambda: visionfit.detect(image, color=True)], repeat)


def picture_row(name, image, truth, ignore, repeat):
    gray, colour = visionfit.detect(image, color=False), visionfit.detect(image, color=True)
    bgr = image[:, :, ::-1]
    gray_bgr, colour_bgr = visionfit.detect(bgr, color=False), visionfit.detect(bgr, color=True)
    shared = sum(any(d.ellipse.iou(g.ellipse) >= SHARED_IOU for g in gray) for d in colour)
    t_gray, t_colour = times(image, repeat)
    cells = [name, f"{image.shape[1]}x{image.shape[0]}", len(gray), len(colour), shared,
             counts(gray, truth, ignore), counts(colour, truth, ignore),
             f"{len(gray_bgr)} ({counts(gray_bgr, truth, ignore)})", f"{len(colour_bgr)} ({counts(colour_bgr, truth, ignore)})",
             f"{1e3 * t_gray:.0f}", f"{1e3 * t_colour:.0f}", f"{t_colour / t_gray:.2f}"]
    return "| " + " | ".join(str(c) for c in cells) + " |"


def tinted(gray, seed):
    """A gray scene as an RGB picture: each channel a gain and offset of it, with its own noise of 1.5
    levels (colour that changes with the gray level only, and chroma noise, as in photographs)."""
    noise = np.random.default_rng(seed).normal(0, 1.5, gray.shape + (3,))
    rgb = gray[:, :, None] * np.array([1.0, 0.85, 0.7]) + np.array([0.0, 20.0, 40.0]) + noise
    return np.clip(np.rint(rgb), 0, 255).astype(np.uint8)


def scenes_row(family, n_scenes, repeat, tint=False):
    """One row for ``n_scenes`` scenes of ``family`` (tinted: :func:`tinted`): totals, and the median
    of their times."""
    tally = {"gray": [0, 0, 0], "colour": [0, 0, 0]}       # found, matched, annotated
    ratios, t_gray, t_colour = [], [], []
    for seed in range(n_scenes):
        scene = make_scene(family, seed)
        image = tinted(scene.image, seed) if tint else scene.image
        for key, flag in (("gray", False), ("colour", True)):
            found = [d.ellipse for d in visionfit.detect(image, color=flag)]
            tally[key] = [tally[key][0] + len(found), tally[key][1] + len(match(found, scene.ellipses)),
                          tally[key][2] + len(scene.ellipses)]
        g, c = times(image, repeat)
        t_gray.append(g)
        t_colour.append(c)
        ratios.append(c / g)
    cell = {k: f"{m}/{n}, {f - m}" for k, (f, m, n) in tally.items()}
    name = f"{family} family{', tinted' if tint else ''} ({n_scenes} scenes)"
    return (f"| {name} | 480x360 | {tally['gray'][0]} | {tally['colour'][0]} | - | "
            f"{cell['gray']} | {cell['colour']} | - | - | {1e3 * statistics.median(t_gray):.0f} | "
            f"{1e3 * statistics.median(t_colour):.0f} | {statistics.median(ratios):.2f} |")


def main(repeat: int = 5, n_scenes: int = 8) -> str:
    timing.clock = time.process_time
    head = ("| image | size | gray: found | colour: found | of them also gray's | gray: matched, false | "
            "colour: matched, false | BGR gray: found (matched, false) | BGR colour: found (matched, false) | "
            "gray CPU ms | colour CPU ms | colour / gray |")
    rows = [head, "|---" * 12 + "|"]
    for name, image, truth, ignore in pictures():
        rows.append(picture_row(name, image, truth, ignore, repeat))
        print(rows[-1], flush=True)
    for family, tint in (("colour", False), ("discs", True), ("outlines", True)):
        rows.append(scenes_row(family, n_scenes, repeat, tint))
        print(rows[-1], flush=True)
    table = "\n".join(rows)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "bench_color.md").write_text(
        f"`python scripts/bench_color.py` (median CPU time of {repeat}, gray and colour timed in turn)\n\n{table}\n")
    return table


if __name__ == "__main__":
    print(main())
