"""Batch runs over a folder: --jobs 1 against --jobs 2 against a Dask LocalCluster, and the batch overhead.

Generates 200 scenes (480x360 PNG, the detection benchmark's families) in a
temporary folder and times, in the same run, with the results written each time
into a fresh output folder:

- ``detect(array)`` over the decoded images, and ``detect(read_image(path))``, in a loop;
- ``visionfit.batch.run(folder, out, jobs=1)`` (the same work plus the batch machinery);
- ``run(..., jobs=2)``: wall time including the start of the worker processes, and the
  steady rate (from the first result to the last);
- ``run(..., client=...)`` on the LocalCluster of ``visionfit.batch.local_client(2)`` (what
  ``--dask local --jobs 2`` starts: 2 single-threaded worker processes), and on a LocalCluster
  of 2 single-threaded workers with Dask's default settings; each cluster is started for its
  run alone (so that no idle cluster takes CPU time from the other runs), and its workers have
  imported visionfit before the clock starts.

and the batch machinery alone: ``run(jobs=1)`` against a ``detect(read_image(path))``
loop on ``--blank`` small blank images, where detection costs next to nothing.

Each is the median of ``--repeat`` rounds (interleaved). Usage::

    python scripts/bench_batch.py [--images 200] [--repeat 3] [--out scripts/results/bench_batch.md]
"""

from __future__ import annotations

import argparse
import importlib
import os
import statistics
import tempfile
import time
from contextlib import contextmanager
from functools import partial
from pathlib import Path

from visionfit.batch import iter_results, local_client, run
from visionfit.batch.inputs import expand_inputs
from visionfit.batch.plan import make_settings
from visionfit.batch.work import DEFAULT_MAX_PIXELS, Task, process_image
from visionfit.bench.scenes import FAMILIES, make_scene
from visionfit.detection import detect
from visionfit.io.images import read_image, save_image


def make_folder(folder: Path, n: int) -> list:
    for i in range(n):
        save_image(folder / f"scene_{i:03d}.png", make_scene(FAMILIES[i % len(FAMILIES)], 1000 + i).image)
    return expand_inputs(str(folder))


def make_blank_folder(folder: Path, n: int) -> list:
    """Small blank images, on which detection costs next to nothing: what is left is the machinery."""
    import numpy as np

    for i in range(n):
        save_image(folder / f"blank_{i:04d}.png", np.full((48, 64), 100 + i % 50, np.uint8))
    return expand_inputs(str(folder))


def overhead_ms(n: int, repeat: int) -> float:
    """Per-image time of ``run(jobs=1)`` minus a ``detect(read_image(path))`` loop, on blank images."""
    folder = Path(tempfile.mkdtemp(prefix="bench-batch-blank-"))
    paths = make_blank_folder(folder, n)
    scratch = Path(tempfile.mkdtemp(prefix="bench-batch-blank-out-"))
    loops, batches = [], []
    for round_ in range(repeat):
        loops.append(timed(lambda: [detect(read_image(p)) for p in paths]))
        batches.append(timed(lambda out=scratch / str(round_): run(str(folder), out, jobs=1)))
    return (statistics.median(batches) - statistics.median(loops)) / n * 1000


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def steady_seconds(folder: str, out: str, **options) -> tuple:
    """Wall time of a run, and the time from its first result to its last (scaled to all images)."""
    start, stamps = time.perf_counter(), []
    for _ in iter_results(folder, out, **options):
        stamps.append(time.perf_counter())
    wall = stamps[-1] - start
    steady = (stamps[-1] - stamps[0]) * len(stamps) / max(len(stamps) - 1, 1)
    return wall, steady


@contextmanager
def plain_client(workers: int):
    """A LocalCluster with Dask's own settings, as a user may start one (``local_client`` quietens its workers)."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        yield client


def on_cluster(start, folder: str, out: str) -> tuple:
    """``steady_seconds`` on a cluster started for this run alone, its workers' import of visionfit done first
    (so that no idle cluster takes CPU time from the other runs)."""
    with start() as client:
        client.run(importlib.import_module, "visionfit.batch.work")
        return steady_seconds(folder, out, client=client)


def measure(folder: Path, paths: list, repeat: int) -> dict:
    arrays = [read_image(p) for p in paths]
    times = {k: [] for k in ("detect", "read_detect", "lines", "jobs1", "jobs2", "jobs2_steady", "dask",
                             "dask_steady", "plain", "plain_steady")}
    work = partial(process_image, settings=make_settings({}, DEFAULT_MAX_PIXELS, False))
    scratch = Path(tempfile.mkdtemp(prefix="bench-batch-out-"))
    for round_ in range(repeat):
        times["detect"].append(timed(lambda: [detect(a) for a in arrays]))
        times["read_detect"].append(timed(lambda: [detect(read_image(p)) for p in paths]))
        times["lines"].append(timed(lambda: [work(Task(p)) for p in paths]))
        serial_out = scratch / f"j1-{round_}"
        times["jobs1"].append(timed(lambda out=serial_out: run(str(folder), out, jobs=1)))
        runs = {"jobs2": lambda out: steady_seconds(str(folder), out, jobs=2),
                "dask": lambda out: on_cluster(lambda: local_client(2), str(folder), out),
                "plain": lambda out: on_cluster(lambda: plain_client(2), str(folder), out)}
        for name, go in runs.items():
            wall, steady = go(str(scratch / f"{name}-{round_}"))
            times[name].append(wall)
            times[f"{name}_steady"].append(steady)
    return {k: statistics.median(v) for k, v in times.items()}


def table(t: dict, n: int) -> str:
    rate = {k: n / v for k, v in t.items()}
    rows = [
        ("detect(array) loop, 1 process", t["detect"], rate["detect"], ""),
        ("detect(read_image(path)) loop, 1 process", t["read_detect"], rate["read_detect"], ""),
        ("the same and each image's JSON line (process_image) loop", t["lines"], rate["lines"], ""),
        ("batch --jobs 1", t["jobs1"], rate["jobs1"], "1.00x"),
        ("batch --jobs 2 (wall, with worker start)", t["jobs2"], rate["jobs2"], f"{t['jobs1'] / t['jobs2']:.2f}x"),
        ("batch --jobs 2 (steady rate)", t["jobs2_steady"], rate["jobs2_steady"],
         f"{t['jobs1'] / t['jobs2_steady']:.2f}x"),
        ("batch on Dask, local_client(2) (wall)", t["dask"], rate["dask"], f"{t['jobs1'] / t['dask']:.2f}x"),
        ("batch on Dask, local_client(2) (steady rate)", t["dask_steady"], rate["dask_steady"],
         f"{t['jobs1'] / t['dask_steady']:.2f}x"),
        ("batch on a LocalCluster with Dask's default settings, 2 workers (wall)", t["plain"], rate["plain"],
         f"{t['jobs1'] / t['plain']:.2f}x"),
    ]
    lines = [f"{n} images of 480x360\n", "| run | time (s) | images/s | speed-up over --jobs 1 |",
             "|---|---:|---:|---:|"]
    lines += [f"| {name} | {secs:.2f} | {r:.1f} | {ratio} |" for name, secs, r, ratio in rows]
    overhead = (t["jobs1"] - t["detect"]) / n * 1000
    line_ms = (t["lines"] - t["read_detect"]) / n * 1000
    journal_ms = (t["jobs1"] - t["lines"]) / n * 1000
    lines += ["",
              (f"- --jobs 2 over --jobs 1: {t['jobs1'] / t['jobs2']:.2f}x wall, "
               f"{t['jobs1'] / t['jobs2_steady']:.2f}x steady (target: at least 1.7x)"),
              (f"- Dask (local_client) over --jobs 2: {t['dask'] / t['jobs2']:.2f}x the time, wall; "
               f"{t['dask_steady'] / t['jobs2_steady']:.2f}x steady (target: within 1.3x)"),
              (f"- a LocalCluster with Dask's default settings over --jobs 2: {t['plain'] / t['jobs2']:.2f}x the "
               f"time, wall; {t['plain_steady'] / t['jobs2_steady']:.2f}x steady"),
              (f"- batch --jobs 1 minus the detect(array) loop: {overhead:.2f} ms per image, of which building "
               f"the JSON line (process_image loop minus detect(read_image) loop) {line_ms:.2f} ms and the "
               f"journal and bookkeeping (batch --jobs 1 minus process_image loop) {journal_ms:.2f} ms")]
    return "\n".join(lines)


def overhead_line(ms: float, n: int) -> str:
    return (f"- batch machinery alone ({n} blank 64x48 images, batch --jobs 1 minus the detect(read_image) "
            f"loop): {ms:.2f} ms per image (target: under 5 ms)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--images", type=int, default=200)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--blank", type=int, default=500, help="blank images for the overhead measurement")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_batch.md"))
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="bench-batch-in-"))
    paths = make_folder(folder, args.images)
    load_before = os.getloadavg()[0]
    result = table(measure(folder, paths, args.repeat), len(paths))
    result += "\n" + overhead_line(overhead_ms(args.blank, args.repeat), args.blank)
    result += f"\n- load average of the machine before and after (1 min): {load_before:.1f}, {os.getloadavg()[0]:.1f}"
    print(result)
    Path(args.out).write_text("# Batch runs (scripts/bench_batch.py)\n\n" + result + "\n")


if __name__ == "__main__":
    main()
