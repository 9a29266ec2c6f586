"""How ``detect``'s time and peak memory grow with the number of ellipses and of pixels.

Two series, each point measured in a fresh child process (so that peak memory, ``VmHWM``
in ``/proc/self/status`` on Linux, is that run's own; the child warms up on a small
image first, for lazy imports and caches):

- **ellipses**: a fixed large canvas (default 3200x3200) with N small filled ellipses
  (semi-axes 7-12 px, random angles and grey levels, light noise) in random cells of
  a 32 px grid, N = 1,000, 2,000, 4,000, 10,000. The pixels stay the same, so the
  growth is the cost of the edge points and ellipses alone.
- **pixels**: one scene, ``visionfit.bench.scenes.make_scene("discs", 0)`` at 480x360,
  made larger by factors 1, 2, 4, 8, 16 each way (to 7680x5760), twice: resized
  (bilinear; its ellipses grow with it, so the edge points grow like the side, the
  pixels like its square) and tiled (the same content repeated, so edge points and
  ellipses grow like the pixels).

Each time is the least of ``--repeat`` runs in the child (the run the other processes
disturbed least), except on images of 20 megapixels and more, run once.

Prints Markdown tables: wall and CPU time (``time.process_time``: the machine is shared,
and CPU time is what other processes disturb least), CPU time per ellipse / per
megapixel, the ratios to the first row, peak resident memory and the detector's peak on top of the image (bytes
per pixel), and the detections found. Usage::

    python scripts/bench_detect_scaling.py
    python scripts/bench_detect_scaling.py --counts 1000 10000 --factors 1 4 --out /tmp/s.md
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import json, sys, time
import numpy as np
import visionfit

def peak_rss():
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmHWM:"))

visionfit.detect(np.load(sys.argv[2]))
image = np.load(sys.argv[1])
before = peak_rss()
wall, cpu = [], []
for _ in range(int(sys.argv[3])):
    start, start_cpu = time.perf_counter(), time.process_time()
    found = visionfit.detect(image)
    wall.append(time.perf_counter() - start)
    cpu.append(time.process_time() - start_cpu)
print(json.dumps({"before": before, "after": peak_rss(), "found": len(found), "seconds": min(wall),
                  "cpu": min(cpu)}))
"""

PITCH = 32


def ellipse_grid(count: int, side: int, seed: int = 0) -> np.ndarray:
    """An 8-bit ``side`` x ``side`` image with ``count`` filled ellipses, one per random grid cell."""
    cells = (side // PITCH) ** 2
    if count > cells:
        raise SystemExit(f"{count} ellipses do not fit in {cells} cells of a {side} px canvas")
    rng = np.random.default_rng(seed)
    image = np.full((side, side), 80, np.uint8)
    per_row = side // PITCH
    for cell in rng.choice(cells, size=count, replace=False):
        cx = (cell % per_row + 0.5) * PITCH + rng.uniform(-2, 2)
        cy = (cell // per_row + 0.5) * PITCH + rng.uniform(-2, 2)
        a = rng.uniform(8, 12)
        b = rng.uniform(0.6, 1.0) * a
        cv2.ellipse(image, (int(cx * 16), int(cy * 16)), (int(a * 16), int(b * 16)), float(rng.uniform(0, 180)),
                    0, 360, int(rng.integers(150, 250)), -1, cv2.LINE_AA, shift=4)
    noise = rng.normal(0, 2, image.shape)
    return np.clip(image + noise, 0, 255).astype(np.uint8)


def scene(factor: int, tiled: bool) -> np.ndarray:
    """The 480x360 discs scene 0 as 8-bit gray, ``factor`` times larger each way: resized
    (bilinear) or tiled ``factor`` x ``factor`` times."""
    from visionfit.bench.scenes import make_scene

    image = np.clip(np.rint(make_scene("discs", 0).image), 0, 255).astype(np.uint8)
    if tiled:
        return np.tile(image, (factor, factor))
    return cv2.resize(image, None, fx=factor, fy=factor, interpolation=cv2.INTER_LINEAR)


def measure(image: np.ndarray, repeat: int) -> dict:
    """Time (the least of ``repeat`` runs), detections and peak memory of ``detect`` on ``image``
    in a fresh process."""
    with tempfile.TemporaryDirectory() as folder:
        path, small = Path(folder) / "image.npy", Path(folder) / "small.npy"
        np.save(path, image)
        np.save(small, ellipse_grid(20, 192))
        env = {**os.environ, "PYTHONPATH": str(ROOT)}     # the user's environment, threads as they are
        done = subprocess.run([sys.executable, "-c", CHILD, str(path), str(small), str(repeat)], capture_output=True,
                              text=True, check=True, cwd=ROOT, env=env)
    row = json.loads(done.stdout)
    row["pixels"] = image.size
    row["per_pixel"] = (row["after"] - row["before"]) / image.size
    return row


def _table(rows: list[dict], label: str, unit_name: str, units) -> str:
    first = rows[0]
    lines = [(f"| {label} | pixels | time (s) | CPU time (s) | CPU {unit_name} | size ratio | time ratio | "
              "CPU time ratio | peak RSS (MB) | detect's peak (bytes / pixel) | detections |"),
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r, u in zip(rows, units):
        lines.append(f"| {r['label']} | {r['pixels']:,} | {r['seconds']:.2f} | {r['cpu']:.2f} | "
                     f"{r['cpu'] / u * 1e3:.3f} | {u / units[0]:.1f} | {r['seconds'] / first['seconds']:.2f} | "
                     f"{r['cpu'] / first['cpu']:.2f} | {r['after'] / 1e6:.0f} | {r['per_pixel']:.1f} | "
                     f"{r['found']} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs="*", default=[1000, 2000, 4000, 10000])
    parser.add_argument("--side", type=int, default=3200, help="canvas side of the ellipses series, px")
    parser.add_argument("--factors", type=int, nargs="*", default=[1, 2, 4, 8, 16])
    parser.add_argument("--repeat", type=int, default=3, help="runs per image under 20 megapixels")
    parser.add_argument("--out", type=Path, help="also write the tables to this Markdown file")
    args = parser.parse_args()
    parts = []
    if args.counts:
        rows = []
        for count in args.counts:
            rows.append(measure(ellipse_grid(count, args.side), args.repeat) | {"label": f"{count:,}"})
            print(f"measured {count} ellipses", file=sys.stderr)
        parts.append(f"Ellipses on a {args.side}x{args.side} canvas:\n\n"
                     + _table(rows, "ellipses", "ms / ellipse", args.counts))
    for tiled in (False, True) if args.factors else ():
        rows = []
        for factor in args.factors:
            image = scene(factor, tiled)
            repeat = args.repeat if image.size < 20e6 else 1
            rows.append(measure(image, repeat) | {"label": f"{image.shape[1]}x{image.shape[0]}"})
            print(f"measured x{factor}{' tiled' if tiled else ''}", file=sys.stderr)
        how = "tiled" if tiled else "resized (bilinear)"
        parts.append(f"One scene at several sizes, {how}:\n\n"
                     + _table(rows, "image (W x H)", "ms / megapixel", [r["pixels"] / 1e6 for r in rows]))
    text = "\n\n".join(parts)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
