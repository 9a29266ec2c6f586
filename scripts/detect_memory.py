"""Peak memory of ``detect`` per image pixel, measured in child processes.

For each image size, a child process runs ``visionfit.detect`` once on a small image (lazy
imports), loads a synthetic 8-bit gray image (anti-aliased ellipses, light noise), notes
its peak resident set size, runs ``visionfit.detect`` once and notes the peak again
(``VmHWM`` in ``/proc/self/status``, Linux; a fresh count per process, unlike
``getrusage``'s ``ru_maxrss``, which a child inherits from its parent). The
difference, divided by the number of pixels, is the detector's peak working memory per
pixel on top of the image itself. ``--color``: the same image as 8-bit RGB, each channel a gain
and offset of the gray one with its own noise, so that detect takes its colour edges (its default
for colour pictures). Prints a Markdown table. Usage::

    python scripts/detect_memory.py [--sizes 600x800 1500x2000 3000x4000 6000x8000] [--color]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import sys, time
import numpy as np
import visionfit

def peak_rss():
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmHWM:"))

visionfit.detect(np.load(sys.argv[2]))       # warm-up: lazy imports and caches
image = np.load(sys.argv[1])
before = peak_rss()
start = time.perf_counter()
found = visionfit.detect(image)
seconds = time.perf_counter() - start
print(before, peak_rss(), len(found), seconds)
"""


def synthetic_image(height: int, width: int, seed: int = 0) -> np.ndarray:
    """An 8-bit gray image of anti-aliased filled ellipses on a noisy background."""
    rng = np.random.default_rng(seed)
    image = np.full((height, width), 90, np.uint8)
    scale = min(height, width)
    for _ in range(max(4, height * width // 400_000)):
        centre = (int(rng.uniform(0, width) * 16), int(rng.uniform(0, height) * 16))
        axes = (int(rng.uniform(0.02, 0.1) * scale * 16), int(rng.uniform(0.01, 0.05) * scale * 16))
        cv2.ellipse(image, centre, axes, float(rng.uniform(0, 180)), 0, 360, int(rng.integers(150, 250)), -1,
                    cv2.LINE_AA, shift=4)
    noise = rng.normal(0, 3, (height, width))
    return np.clip(image + noise, 0, 255).astype(np.uint8)


def in_colour(gray: np.ndarray, seed: int = 0) -> np.ndarray:
    """The gray image as 8-bit RGB: channel gains 1, 0.85, 0.7, offsets 0, 20, 40, noise of 1.5 each."""
    noise = np.random.default_rng(seed).normal(0, 1.5, gray.shape + (3,)).astype(np.float32)
    rgb = gray[:, :, None] * np.float32([1.0, 0.85, 0.7]) + np.float32([0, 20, 40]) + noise
    return np.clip(np.rint(rgb), 0, 255).astype(np.uint8)


def measure(height: int, width: int, colour: bool = False) -> dict:
    """Peak RSS before and after one ``detect`` in a fresh process, and the detections."""
    made = in_colour if colour else (lambda gray: gray)
    with tempfile.TemporaryDirectory() as folder:
        path, small = Path(folder) / "image.npy", Path(folder) / "small.npy"
        np.save(path, made(synthetic_image(height, width)))
        np.save(small, made(synthetic_image(120, 160)))
        done = subprocess.run([sys.executable, "-c", CHILD, str(path), str(small)], capture_output=True, text=True,
                              check=True, cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    before, after, found, seconds = done.stdout.split()
    pixels = height * width
    return {"size": f"{width}x{height}", "pixels": pixels, "before": int(before), "after": int(after),
            "found": int(found), "seconds": float(seconds),
            "per_pixel": (int(after) - int(before)) / pixels}


def table(rows: list[dict]) -> str:
    lines = [("| image (W x H) | pixels | peak RSS before detect (MB) | peak RSS after (MB) | "
              "detect's peak (bytes / pixel) | detections | time (s) |"),
             "|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['size']} | {r['pixels']:,} | {r['before'] / 1e6:.0f} | {r['after'] / 1e6:.0f} | "
                     f"{r['per_pixel']:.1f} | {r['found']} | {r['seconds']:.1f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", default=["600x800", "1500x2000", "3000x4000", "6000x8000"],
                        help="image sizes as HEIGHTxWIDTH")
    parser.add_argument("--color", action="store_true", help="RGB images (colour edges) instead of gray ones")
    args = parser.parse_args()
    rows = []
    for size in args.sizes:
        height, width = (int(v) for v in size.lower().split("x"))
        rows.append(measure(height, width, args.color))
        print(f"measured {size}", file=sys.stderr)
    print(table(rows))


if __name__ == "__main__":
    main()
