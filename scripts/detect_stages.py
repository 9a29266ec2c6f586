"""Where ``detect``'s time goes, stage by stage, beside EdgeDrawing's whole run.

Times (CPU, ``time.process_time``: the machine is shared) the stages that
``visionfit.detection.pipeline.detect`` calls — edges, arcs, candidates (those of arcs and arc
pairs and the thin ones of whole sets of connected edge pixels, fitted in one batch),
verification, duplicate removal, final fits — by wrapping them where ``detect`` looks them
up, on the 480x360 benchmark scenes (``visionfit.bench.scenes``, 12 per family), on
scikit-image's bundled photographs (gray) and on the annotated photographs of ``samples/photos/``
as ``scripts/bench_detect.py`` loads them (colour ones in colour, so ``detect`` works on colour
edges, its default). Each image runs ``--repeat`` times, and each stage's
least time is kept. When ``cv2.ximgproc`` is present (the OpenCV contrib build, see
``scripts/bench_detect.py``) EdgeDrawing's detectEdges + detectEllipses is timed alike on
the same images (on the 8-bit gray image, converted before the clock starts). Prints Markdown
tables (milliseconds). Usage::

    python scripts/detect_stages.py [--scenes 12] [--repeat 3] [--out FILE]
"""

from __future__ import annotations

import argparse
import statistics
import time
from contextlib import contextmanager
from pathlib import Path

import cv2
import numpy as np
from bench_detect import photo_images
from bench_detect_peers import gray_uint8

import visionfit
from visionfit.bench.scenes import FAMILIES, make_scene
from visionfit.detection import pipeline

#: The stages, as the names ``detect`` calls them by in its module.
STAGES = {"edges": "detect_edges", "arcs": "find_arcs", "candidates": "all_candidates",
          "verification": "_verify_all", "duplicates": "without_duplicates", "final fits": "_finals"}

PHOTOS = ("coins", "coffee", "astronaut", "camera", "rocket", "chelsea", "page", "hubble_deep_field",
          "immunohistochemistry", "moon")


@contextmanager
def timed_stages(spent: dict):
    """Within the block, each stage's CPU time is added to ``spent[stage]``."""
    originals = {name: getattr(pipeline, attr) for name, attr in STAGES.items() if hasattr(pipeline, attr)}

    def wrapper(name, func):
        def run(*args, **kwargs):
            start = time.process_time()
            try:
                return func(*args, **kwargs)
            finally:
                spent[name] = spent.get(name, 0.0) + time.process_time() - start
        return run

    for name, func in originals.items():
        setattr(pipeline, STAGES[name], wrapper(name, func))
    try:
        yield
    finally:
        for name, func in originals.items():
            setattr(pipeline, STAGES[name], func)


def edge_drawing():
    """EdgeDrawing's edges and ellipses on an 8-bit image, or None without cv2.ximgproc."""
    if not hasattr(getattr(cv2, "ximgproc", None), "createEdgeDrawing"):
        return None
    ed = cv2.ximgproc.createEdgeDrawing()
    ed.setParams(cv2.ximgproc_EdgeDrawing_Params())

    def run(image):
        ed.detectEdges(image)
        return ed.detectEllipses()

    return run


def photos() -> dict:
    from skimage import color, data

    out = {}
    for name in PHOTOS:
        image = getattr(data, name)()
        out[name] = (color.rgb2gray(image[..., :3]) * 255).astype(np.uint8) if image.ndim == 3 else image
    return out


def measure(image: np.ndarray, repeat: int, peer) -> dict:
    """Least CPU time of each stage and of the whole ``detect`` (and of the peer), ms."""
    best: dict = {}
    gray8 = gray_uint8(image)
    for _ in range(repeat):
        spent: dict = {}
        with timed_stages(spent):
            start = time.process_time()
            visionfit.detect(image)
            spent["detect"] = time.process_time() - start
        if peer is not None:
            start = time.process_time()
            peer(gray8)
            spent["EdgeDrawing"] = time.process_time() - start
        for name, value in spent.items():
            best[name] = min(best.get(name, np.inf), 1e3 * value)
    best["other"] = best["detect"] - sum(best.get(name, 0.0) for name in STAGES)
    return best


def table(title: str, rows: dict) -> str:
    columns = [*STAGES, "other", "detect"] + (["EdgeDrawing", "ratio"] if "EdgeDrawing" in next(iter(rows.values()))
                                               else [])
    lines = [f"### {title}", "", "| image | " + " | ".join(columns) + " |", "|---" * (len(columns) + 1) + "|"]
    for label, r in rows.items():
        if "EdgeDrawing" in r:
            r = r | {"ratio": r["detect"] / r["EdgeDrawing"]}
        lines.append(f"| {label} | " + " | ".join(f"{r.get(c, float('nan')):.1f}" for c in columns) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=12, help="480x360 scenes per family")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    peer = edge_drawing()
    scenes = [make_scene(family, seed) for family in FAMILIES for seed in range(args.scenes)]
    measure(scenes[0].image, 1, peer)     # warm-up: lazy imports, caches
    per_scene = [measure(s.image, args.repeat, peer) for s in scenes]
    medians = {f"median of {len(scenes)} scenes": {k: statistics.median(r[k] for r in per_scene)
                                                   for k in per_scene[0]}}
    by_family = {family: {k: statistics.median(r[k] for r, s in zip(per_scene, scenes) if s.family == family)
                          for k in per_scene[0]} for family in FAMILIES}
    shots = {f"{name} {img.shape[1]}x{img.shape[0]}": measure(img, args.repeat, peer)
             for name, img in photos().items()}
    annotated = {f"{name} {img.shape[1]}x{img.shape[0]}{' colour' if img.ndim == 3 else ''}":
                 measure(img, args.repeat, peer) for _, name, img, *_ in photo_images()}
    text = "\n\n".join([
        ("CPU time per stage (ms, the least of each image's runs; medians over images), each stage summed over "
         "the pyramid's levels. 'other' is detect's time outside the named stages (gray conversion, halvings, "
         "claims, local contrast, thin refits, strokes, the letter rules, the significance test, sorting; colour photographs: "
         "their colour edge image)."),
        table("Benchmark scenes, 480x360", medians | by_family),
        table("scikit-image's photographs", shots),
        table("samples/photos (as scripts/bench_detect.py loads them)", annotated | {
            "median": {k: statistics.median(r[k] for r in annotated.values()) for k in next(iter(annotated.values()))}})])
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
