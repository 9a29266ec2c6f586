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

The child runs ``detect`` ``--repeat`` times on the image. The ellipses series reports the
least of the runs (the run the other processes disturbed least). The pixels series reports
the first run (the first ``detect`` of an image this size in the process: its memory is
touched for the first time) and the least of the later ones apart, with the CPU time split
into user and system time and the minor page faults (``getrusage``), because on large images
the first run's time is mostly the kernel's, handing out fresh memory. With ``--peer-python``
(a Python whose OpenCV has the contrib modules) or an OpenCV with them here, EdgeDrawing
(``detectEdges`` + ``detectEllipses``) runs on the same images in the same way, in its own
fresh processes. ``detect`` turns numpy's transparent huge pages off while it runs
(``visionfit._pages``); ``--huge-pages`` runs the children with ``NUMPY_MADVISE_HUGEPAGE=1``,
which ``detect`` leaves as the user set it: huge pages on, as before, to show what they cost
in the first run on this machine.

Prints Markdown tables: wall and CPU time (``time.process_time``: the machine is shared,
and CPU time is what other processes disturb least), CPU time per ellipse / per
megapixel, the ratios to the first row, peak resident memory and the detector's peak on top of the image (bytes
per pixel), and the detections found. Usage::

    python scripts/bench_detect_scaling.py
    python scripts/bench_detect_scaling.py --counts 1000 10000 --factors 1 4 --out /tmp/s.md
    python scripts/bench_detect_scaling.py --counts --peer-python /path/to/contrib/python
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
import json, resource, sys, time
import numpy as np

def peak_rss():
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmHWM:"))

if sys.argv[4] == "visionfit":
    import visionfit
    run = lambda image: len(visionfit.detect(image))
else:
    import cv2
    drawing = cv2.ximgproc.createEdgeDrawing()
    drawing.setParams(cv2.ximgproc_EdgeDrawing_Params())
    def run(image):
        drawing.detectEdges(image)
        found = drawing.detectEllipses()
        return 0 if found is None else len(found)

def usage():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return time.perf_counter(), time.process_time(), r.ru_utime, r.ru_stime, r.ru_minflt

run(np.load(sys.argv[2]))
image = np.load(sys.argv[1])
before = peak_rss()
runs = []
for _ in range(int(sys.argv[3])):
    start = usage()
    found = run(image)
    runs.append(dict(zip(("seconds", "cpu", "user", "system", "faults"), (b - a for a, b in zip(start, usage())))))
print(json.dumps({"before": before, "after": peak_rss(), "found": found, "runs": runs}))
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


def measure(image: np.ndarray, repeat: int, detector: str = "visionfit", python: str = sys.executable,
            huge_pages: bool = False) -> dict:
    """``repeat`` runs of ``detect`` (or of EdgeDrawing, ``detector="EdgeDrawing"``, in the
    interpreter ``python``) on ``image`` in a fresh process: the runs' times and page faults,
    the least time of all of them, the detections and peak memory."""
    with tempfile.TemporaryDirectory() as folder:
        path, small = Path(folder) / "image.npy", Path(folder) / "small.npy"
        np.save(path, image)
        np.save(small, ellipse_grid(20, 192))
        env = {**os.environ, "PYTHONPATH": str(ROOT)}     # the user's environment, threads as they are
        if huge_pages:
            env["NUMPY_MADVISE_HUGEPAGE"] = "1"
        done = subprocess.run([python, "-c", CHILD, str(path), str(small), str(repeat), detector], capture_output=True,
                              text=True, check=True, cwd=ROOT, env=env)
    row = json.loads(done.stdout)
    row["seconds"], row["cpu"] = min(r["seconds"] for r in row["runs"]), min(r["cpu"] for r in row["runs"])
    row["pixels"] = image.size
    row["per_pixel"] = (row["after"] - row["before"]) / image.size
    return row


def peer_python(given: str | None) -> str | None:
    """The interpreter to run EdgeDrawing with: ``given``, or this one when its OpenCV has it."""
    if given:
        return given
    return sys.executable if hasattr(cv2, "ximgproc") else None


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


def _pixels_table(rows: list[dict], peers: list[dict] | None) -> str:
    """The pixels series: first run and least of the later runs, user and system time, faults."""
    head = ("| image (W x H) | found | first run: time (s) | user ms / MP | system ms / MP | faults / MP | "
            "later runs: time (s) | CPU ms / MP | system ms / MP | detect's peak (bytes / pixel) |")
    rule = "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    if peers:
        head += " EdgeDrawing first run: CPU ms / MP | faults / MP | later runs: CPU ms / MP |"
        rule += "---:|---:|---:|"
    lines = [head, rule]
    for k, r in enumerate(rows):
        mp, first, later = r["pixels"] / 1e6, r["runs"][0], r["runs"][1:]
        line = (f"| {r['label']} | {r['found']:,} | {first['seconds']:.2f} | {first['user'] / mp * 1e3:.0f} | "
                f"{first['system'] / mp * 1e3:.0f} | {first['faults'] / mp:,.0f} | "
                + (f"{min(x['seconds'] for x in later):.2f} | {min(x['cpu'] for x in later) / mp * 1e3:.0f} | "
                   f"{min(x['system'] for x in later) / mp * 1e3:.0f} | " if later else "- | - | - | ")
                + f"{r['per_pixel']:.1f} |")
        if peers:
            pfirst, plater = peers[k]["runs"][0], peers[k]["runs"][1:]
            line += (f" {pfirst['cpu'] / mp * 1e3:.0f} | {pfirst['faults'] / mp:,.0f} | "
                     + (f"{min(x['cpu'] for x in plater) / mp * 1e3:.0f} |" if plater else "- |"))
        lines.append(line)
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs="*", default=[1000, 2000, 4000, 10000])
    parser.add_argument("--side", type=int, default=3200, help="canvas side of the ellipses series, px")
    parser.add_argument("--factors", type=int, nargs="*", default=[1, 2, 4, 8, 16])
    parser.add_argument("--repeat", type=int, default=3, help="runs per image")
    parser.add_argument("--peer-python", help="a Python with OpenCV's contrib modules, for EdgeDrawing")
    parser.add_argument("--huge-pages", action="store_true",
                        help="children run with NUMPY_MADVISE_HUGEPAGE=1 (numpy's huge pages on, kept so by detect)")
    parser.add_argument("--out", type=Path, help="also write the tables to this Markdown file")
    args = parser.parse_args()
    parts = []
    if args.counts:
        rows = []
        for count in args.counts:
            rows.append(measure(ellipse_grid(count, args.side), args.repeat, huge_pages=args.huge_pages)
                        | {"label": f"{count:,}"})
            print(f"measured {count} ellipses", file=sys.stderr)
        parts.append(f"Ellipses on a {args.side}x{args.side} canvas:\n\n"
                     + _table(rows, "ellipses", "ms / ellipse", args.counts))
    peer = peer_python(args.peer_python)
    for tiled in (False, True) if args.factors else ():
        rows, peers = [], []
        for factor in args.factors:
            image = scene(factor, tiled)
            rows.append(measure(image, args.repeat, huge_pages=args.huge_pages)
                        | {"label": f"{image.shape[1]}x{image.shape[0]}"})
            if peer:
                peers.append(measure(image, args.repeat, "EdgeDrawing", peer, args.huge_pages))
            print(f"measured x{factor}{' tiled' if tiled else ''}", file=sys.stderr)
        how = "tiled" if tiled else "resized (bilinear)"
        pages = ", numpy's huge pages on (NUMPY_MADVISE_HUGEPAGE=1)" if args.huge_pages else ""
        parts.append(f"One scene at several sizes, {how}{pages}:\n\n"
                     + _table(rows, "image (W x H)", "ms / megapixel", [r["pixels"] / 1e6 for r in rows])
                     + "\n\nThe same runs, first and later:\n\n" + _pixels_table(rows, peers or None))
    text = "\n\n".join(parts)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
