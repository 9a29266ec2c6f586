"""Benchmark ellipse detection on synthetic scene families and real photographs with ground truth.

Runs visionfit.detect and, in the same run and on the same images, the peers available
here (scripts/bench_detect_peers.py): Canny + cv2.findContours + cv2.fitEllipse (always),
cv2.ximgproc EdgeDrawing (detectEllipses) and cv2.ximgproc.findEllipses (when cv2 has the
contrib modules), and skimage.transform.hough_ellipse (on small images only: it takes about
half a minute per 160x120 image).

Sections: every scene family of visionfit.bench.scenes (``--families``), the rescale family
by factor, the stroke family's centre-line check, noiseless geometry, small scenes with
hough_ellipse, scikit-image's coins() rescaled 0.25x-8x, and the annotated photographs of
samples/photos/, as they are and rescaled by 0.5 (pixel areas) and 2 (bilinear).

A detection matches a ground-truth ellipse when their IoU is at least 0.8, one-to-one
(maximum matching, then largest total IoU): a second detection of the same ellipse (both
edges of a thin line, say) is a false one. Reported: precision, recall, F, false detections
per image, median centre and semi-axis errors of the matches, the median time per image and
its ratio to EdgeDrawing's median time on the same images.

The contrib peers need ``cv2.ximgproc``. opencv-contrib-python-headless is a superset
of the opencv-python-headless the project depends on, but the two wheels share the
``cv2`` package (installing both leaves them overwriting each other's files), so in a
benchmark environment replace one with the other (same version):

    pip uninstall -y opencv-python-headless
    pip install opencv-contrib-python-headless==<the same version>

(``pip check`` then reports visionfit's opencv-python-headless requirement as unmet;
everything visionfit uses is present. A later ``pip install -e .`` puts
opencv-python-headless back over the shared files, and the contrib modules are gone
again: reinstall the contrib wheel with ``--no-deps --force-reinstall`` after it.) Small-matrix
linear algebra is much faster with a single BLAS thread on this kind of machine, for every
Python peer alike:

    python scripts/bench_detect.py --gray     # everything, writes scripts/results/bench_detect.md
    python scripts/bench_detect.py --families strokes,thin --scenes 4 --only-families --out /tmp/quick.md
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from bench_detect_peers import PEER, detectors
from scipy.optimize import linear_sum_assignment

from visionfit import Ellipse
from visionfit.bench.families import RESCALES, rescaled
from visionfit.bench.scenes import ALL_FAMILIES, FAMILIES, make_scene

MATCH_IOU = 0.8
ROOT = Path(__file__).resolve().parent.parent
COIN_SCALES = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
PHOTO_SCALES = (0.5, 2.0)


def match(found, truth):
    """One-to-one matches at IoU >= 0.8: list of (detection, ground truth index)."""
    if not found or not truth:
        return []
    iou = np.zeros((len(found), len(truth)))
    for i, f in enumerate(found):
        for j, t in enumerate(truth):
            if math.dist(f.center, t.center) < f.a + t.a:
                iou[i, j] = f.iou(t)
    ok = iou >= MATCH_IOU
    rows, cols = linear_sum_assignment(-(ok + 1e-3 * iou))
    return [(found[r], int(c)) for r, c in zip(rows, cols) if ok[r, c]]


@dataclass
class Result:
    """One detector on one image."""

    group: str
    tag: object
    n_found: int
    n_truth: int
    seconds: float
    pairs: list = field(default_factory=list)       # (detection, truth ellipse, truth attributes)

    @property
    def tp(self):
        return len(self.pairs)


def summarise(results):
    """(precision, recall, F, false per image, median centre error, median semi-axis error, median ms)."""
    tp, found, truth = (sum(getattr(r, k) for r in results) for k in ("tp", "n_found", "n_truth"))
    p = tp / found if found else (1.0 if truth == 0 else 0.0)
    r = tp / truth if truth else float("nan")
    f = 2 * p * r / (p + r) if truth and p + r else (float("nan") if not truth else 0.0)
    centre = [math.dist(d.center, t.center) for res in results for d, t, _ in res.pairs]
    axis = [abs(x - y) for res in results for d, t, _ in res.pairs for x, y in ((d.a, t.a), (d.b, t.b))]
    return p, r, f, (found - tp) / max(1, len(results)), _median(centre), _median(axis), \
        1e3 * _median([res.seconds for res in results])


def _median(values):
    return statistics.median(values) if values else float("nan")


_START = time.perf_counter()


def progress(message):
    print(f"[{time.perf_counter() - _START:6.0f} s] {message}", file=sys.stderr, flush=True)


def run_all(dets, images):
    """images: (group, tag, image, truth ellipses, truth attributes). Returns {detector: [Result]}."""
    out = {name: [] for name in dets}
    last = None
    for group, tag, image, truth, attributes, *ignore in images:
        if group != last:
            progress(f"{group}: {sum(i[0] == group for i in images)} images")
            last = group
        for name, run in dets.items():
            if image.shape[0] * image.shape[1] > getattr(run, "max_pixels", math.inf):
                continue
            t0 = time.perf_counter()
            found = run(image)
            seconds = time.perf_counter() - t0
            found = without_ignored(found, ignore[0], truth) if ignore else found
            attrs = attributes or [{}] * len(truth)
            pairs = [(d, truth[j], attrs[j]) for d, j in match(found, truth)]
            out[name].append(Result(group, tag, len(found), len(truth), seconds, pairs))
    return out


def _fmt(v, digits=3):
    return "–" if isinstance(v, float) and math.isnan(v) else f"{v:.{digits}f}"


def _time_ratio(results, peer_results):
    if not peer_results:
        return "–"
    peer = _median([r.seconds for r in peer_results])
    return f"{_median([r.seconds for r in results]) / peer:.2f}x" if peer > 0 else "–"


HEADER = ("| detector | precision | recall | F | false / image | median centre error (px) "
          "| median semi-axis error (px) | median time / image (ms) | time / EdgeDrawing's |\n"
          "|---|---|---|---|---|---|---|---|---|")


def detector_table(title, by_detector, keep=lambda r: True, note=""):
    lines = [f"### {title}", "", *([note, ""] if note else []), HEADER]
    peer = [r for r in by_detector.get(PEER, []) if keep(r)]
    for name, results in by_detector.items():
        mine = [r for r in results if keep(r)]
        if not mine:
            continue
        p, rec, f, fpi, ce, ae, ms = summarise(mine)
        lines.append(f"| {name} | {_fmt(p)} | {_fmt(rec)} | {_fmt(f)} | {fpi:.2f} | {_fmt(ce, 4)} | {_fmt(ae, 4)} "
                     f"| {ms:.1f} | {_time_ratio(mine, peer)} |")
    return "\n".join(lines) + "\n"


def f_matrix(title, by_detector, groups, note=""):
    """F (or, for a group without ground truth, false detections per image) by group, and overall."""
    head = "| detector | overall F | " + " | ".join(groups) + " |"
    lines = [f"### {title}", "", *([note, ""] if note else []), head, "|---" * (len(groups) + 2) + "|"]
    for name, results in by_detector.items():
        cells = []
        for g in groups:
            mine = [r for r in results if r.group == g]
            _, _, f, fpi, *_ = summarise(mine) if mine else (0, 0, float("nan"), 0.0)
            cells.append(f"{fpi:.2f} false/img" if math.isnan(f) else _fmt(f))
        lines.append(f"| {name} | {_fmt(summarise(results)[2])} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def rescale_table(by_detector):
    head = "| detector | " + " | ".join(f"{s:g}x" for s in RESCALES) + " |"
    lines = ["### Rescale family by factor (F; found / ground truth, false)", "", head,
             "|---" * (len(RESCALES) + 1) + "|"]
    for name, results in by_detector.items():
        cells = []
        for s in RESCALES:
            mine = [r for r in results if r.group == "rescale" and r.tag == s]
            if not mine:
                cells.append("–")
                continue
            tp, n, found = sum(r.tp for r in mine), sum(r.n_truth for r in mine), sum(r.n_found for r in mine)
            cells.append(f"{_fmt(summarise(mine)[2])} ({tp}/{n}, {found - tp})")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def stroke_table(by_detector):
    """How many matched stroke detections lie on the centre line rather than on one of its edges."""
    lines = ["### Strokes: one detection per line, on its centre line", "",
             ("A match is on the centre line when both semi-axes are within a quarter of the line's width "
              "of the centre line's (an edge is half the width away). Duplicates (both edges reported) "
              "are the false detections of the family's row above."), "",
             "| detector | matched | on the centre line | median centre error (px) | median semi-axis error (px) |",
             "|---|---|---|---|---|"]
    for name, results in by_detector.items():
        pairs = [p for r in results if r.group == "strokes" for p in r.pairs]
        if not any(r.group == "strokes" for r in results):
            continue
        on = sum(max(abs(d.a - t.a), abs(d.b - t.b)) < extra["width"] / 4 for d, t, extra in pairs)
        ce = _median([math.dist(d.center, t.center) for d, t, _ in pairs])
        ae = _median([abs(x - y) for d, t, _ in pairs for x, y in ((d.a, t.a), (d.b, t.b))])
        lines.append(f"| {name} | {len(pairs)} | {on} | {_fmt(ce, 4)} | {_fmt(ae, 4)} |")
    return "\n".join(lines) + "\n"


def scene_images(families, n, n_large, n_bases, clean=False, seed0=0):
    out = []
    for fam in families:
        count = n_large if fam == "large" else (n_bases * len(RESCALES) if fam == "rescale" else n)
        for s in range(count):
            scene = make_scene(fam, seed0 + s, clean=clean)
            out.append((fam, scene.conditions.get("scale"), scene.image, scene.ellipses, scene.attributes))
    return out


def coins_images():
    from skimage import data

    coins = data.coins()
    truth = [Ellipse.from_dict(e) for e in json.loads((ROOT / "samples" / "coins_ground_truth.json").read_text())["ellipses"]]
    out = []
    for s in COIN_SCALES:
        image, (mapped,) = resized(coins, s, [truth], cv2.INTER_LINEAR)
        out.append(("coins", s, image, mapped, []))
    return out


def resized(image, s, ellipse_lists, interpolation):
    """``image`` resized by ``s`` (each side rounded) and each list of its ellipses mapped as
    cv2.resize maps pixels."""
    size = (round(image.shape[1] * s), round(image.shape[0] * s))
    sx, sy = size[0] / image.shape[1], size[1] / image.shape[0]
    return (cv2.resize(image, size, interpolation=interpolation),
            [[rescaled(e, sx, sy) for e in ellipses] for ellipses in ellipse_lists])


def coins_table(by_detector):
    head = "| detector | " + " | ".join(f"{s:g}x" for s in COIN_SCALES) + " |"
    lines = ["### scikit-image coins() rescaled (bilinear): coins found of 24, false detections", "",
             "Ground truth: samples/coins_ground_truth.json, mapped as cv2.resize maps pixels.", "",
             head, "|---" * (len(COIN_SCALES) + 1) + "|"]
    for name, results in by_detector.items():
        done = {r.tag: r for r in results}
        cells = [f"{done[s].tp}/24, {done[s].n_found - done[s].tp} false ({1e3 * done[s].seconds:.0f} ms)"
                 if s in done else "not run" for s in COIN_SCALES]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def photo_images():
    """The annotated photographs of samples/photos/ (each <name>.json beside its image, or naming
    the scikit-image loader of a picture that is not copied): (group, name, image, truth, [], ignore)."""
    folder = ROOT / "samples" / "photos"
    out = []
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else []:
        meta = json.loads(path.read_text())
        out.append(("photos", path.stem, _photo(folder, meta), [Ellipse.from_dict(e) for e in meta["ellipses"]], [],
                    [Ellipse.from_dict(e) for e in meta.get("ignore", [])]))
    return out


def _photo(folder, meta):
    if "loader" in meta:
        from skimage import data

        image = getattr(data, meta["loader"].split(":", 1)[1])()
        return image[0] if isinstance(image, tuple) else image     # a stereo pair: its left image
    image = cv2.imread(str(folder / meta["image"]), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise SystemExit(f"bench_detect: cannot read {folder / meta['image']}")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB) if image.ndim == 3 else image


def photo_rescales(photos, scales=PHOTO_SCALES):
    """The photographs rescaled (pixel areas when smaller, bilinear when larger), their ellipses
    mapped as cv2.resize maps pixels: (group, (scale, name), image, truth, [], ignore)."""
    out = []
    for s in scales:
        for _, name, image, truth, _, ignore in photos:
            small, (mapped, ignored) = resized(image, s, [truth, ignore], cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR)
            out.append(("photos rescaled", (s, name), small, mapped, [], ignored))
    return out


def photo_scales_table(by_detector):
    lines = ["### Photographs rescaled: F (found / annotated, false)", "",
             ("samples/photos/ at 0.5x (cv2.INTER_AREA) and 2x (cv2.INTER_LINEAR), the annotations mapped as "
              "cv2.resize maps pixels; 'ignore' as in the table above."), "",
             "| detector | " + " | ".join(f"{s:g}x" for s in PHOTO_SCALES) + " |", "|---" * (len(PHOTO_SCALES) + 1) + "|"]
    for name, results in by_detector.items():
        cells = []
        for s in PHOTO_SCALES:
            mine = [r for r in results if r.tag[0] == s]
            tp, n, found = sum(r.tp for r in mine), sum(r.n_truth for r in mine), sum(r.n_found for r in mine)
            cells.append(f"{_fmt(summarise(mine)[2])} ({tp}/{n}, {found - tp})" if mine else "not run")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def without_ignored(found, ignore, truth=(), min_iou=0.5):
    """Detections of an ignored ellipse (real, but too faint or cut off to annotate) count neither way;
    one that matches an annotated ellipse (IoU >= MATCH_IOU) is never dropped, whatever it overlaps."""
    def ignored(f):
        return (not any(f.iou(t) >= MATCH_IOU for t in truth)
                and any(math.dist(f.center, g.center) < f.a + g.a and f.iou(g) >= min_iou for g in ignore))
    return [f for f in found if not ignored(f)]


def photo_table(by_detector):
    names = sorted({r.tag for rs in by_detector.values() for r in rs})
    lines = ["### Photographs: found / annotated, false detections, time (ms) per photo", "",
             ("samples/photos/ (scripts/annotate_photos.py). Detections of an ellipse marked 'ignore' there (real, "
              "but cut off by the frame or too faint to annotate; IoU >= 0.5) that match no annotated one count "
              "neither way."), "",
             "| detector | overall P | R | F | time / EdgeDrawing's | " + " | ".join(names) + " |",
             "|---" * (len(names) + 5) + "|"]
    peer = by_detector.get(PEER, [])
    for name, results in by_detector.items():
        p, r, f, *_ = summarise(results)
        done = {x.tag: x for x in results}
        cells = [f"{done[n].tp}/{done[n].n_truth}, {done[n].n_found - done[n].tp} ({1e3 * done[n].seconds:.0f})"
                 if n in done else "not run" for n in names]
        lines.append(f"| {name} | {_fmt(p)} | {_fmt(r)} | {_fmt(f)} | {_time_ratio(results, peer)} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def warm_up(dets):
    image = make_scene("discs", 0).image
    for run in dets.values():     # imports, OpenCV's first-call costs
        run(image)


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", default=",".join(ALL_FAMILIES),
                    help=f"comma-separated scene families (default all: {','.join(ALL_FAMILIES)})")
    ap.add_argument("--scenes", type=int, default=16, help="scenes per family (default 16)")
    ap.add_argument("--large", type=int, default=3, help="scenes of the 4000x3000 'large' family (default 3)")
    ap.add_argument("--bases", type=int, default=3, help="base scenes of 'rescale', each at 6 factors (default 3)")
    ap.add_argument("--clean", type=int, default=4, help="noiseless scenes per family (0: skip; default 4)")
    ap.add_argument("--small", type=int, default=1,
                    help="160x120 scenes per classic family for hough_ellipse (0: skip; default 1)")
    ap.add_argument("--only-families", action="store_true", help="skip coins, photographs, clean and small scenes")
    ap.add_argument("--detectors", default="", help="comma-separated (parts of) detector names to run")
    ap.add_argument("--fitzgibbon", action="store_true", help="also run visionfit with fitter='fitzgibbon'")
    ap.add_argument("--gray", action="store_true",
                    help="also run visionfit with color=False (gray edges; the default is colour edges)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_detect.md"))
    args = ap.parse_args(argv)
    args.families = [f for f in args.families.split(",") if f]
    unknown = [f for f in args.families if f not in ALL_FAMILIES]
    if unknown:
        ap.error(f"unknown families {unknown}; choose from {', '.join(ALL_FAMILIES)}")
    return args


def main(argv=None):
    args = parse_args(argv)
    only = [d for d in args.detectors.split(",") if d]
    dets = detectors(with_fitzgibbon=args.fitzgibbon, only=only, with_gray=args.gray)
    warm_up(dets)
    started = time.perf_counter()
    images = scene_images(args.families, args.scenes, args.large, args.bases)
    scenes = run_all(dets, images)
    parts = [(f"{len(images)} scenes ({sum(len(i[3]) for i in images)} ground-truth ellipses) of the families "
              f"{', '.join(args.families)}: {args.scenes} per family, {args.large} of 'large', {args.bases} base "
              f"scenes x {len(RESCALES)} factors of 'rescale'. Match: IoU >= {MATCH_IOU}, one-to-one. Python "
              f"{platform.python_version()}, OpenCV {cv2.__version__}, one process on a shared 2-core machine.\n"),
             f_matrix("F by family", scenes, args.families,
                      "'negatives' has no ground truth: its cell is the false detections per image.")]
    parts += [detector_table(f"Family '{fam}'", scenes, keep=lambda r, fam=fam: r.group == fam) for fam in args.families]
    if "rescale" in args.families:
        parts.append(rescale_table(scenes))
    if "strokes" in args.families:
        parts.append(stroke_table(scenes))
    if not args.only_families:
        parts += extra_sections(args, dets, only)
    parts.append(f"Whole run: {time.perf_counter() - started:.0f} s.\n")
    text = "\n".join(parts)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    print(text)
    return 0


def extra_sections(args, dets, only):
    parts = []
    photos = photo_images()
    if photos:
        parts.append(photo_table(run_all(dets, photos)))
        parts.append(photo_scales_table(run_all(dets, photo_rescales(photos))))
    parts.append(coins_table(run_all(dets, coins_images())))
    if args.clean:
        clean = scene_images(args.families, args.clean, min(args.clean, args.large), 1, clean=True, seed0=1000)
        clean_results = run_all(dets, clean)
        parts.append(f_matrix("Noiseless geometry: F by family", clean_results, args.families,
                              "No blur or noise (the classic families also without texture and clutter); float "
                              "images."))
        parts.append(detector_table("Noiseless geometry: all families together", clean_results))
    if args.small:
        small_dets = detectors(with_hough=True, with_fitzgibbon=args.fitzgibbon, only=only + ["hough"] if only else None)
        small = []
        for fam in FAMILIES:
            for s in range(args.small):
                scene = make_scene(fam, 2000 + s, shape=(120, 160))
                if scene.ellipses:
                    small.append((fam, None, scene.image, scene.ellipses, scene.attributes))
        parts.append(detector_table(f"Small scenes (160x120, {len(small)} images) with skimage's hough_ellipse",
                                    run_all(small_dets, small)))
    return parts


if __name__ == "__main__":
    sys.exit(main())
