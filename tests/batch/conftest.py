"""A folder of small generated images with some broken files, and one Dask LocalCluster per session."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from visionfit.bench.scenes import FAMILIES, make_scene
from visionfit.io.images import save_image

ROOT = Path(__file__).resolve().parents[2]
GOOD = 46
BROKEN = {"empty.png", "truncated.png", "notes.png"}


def make_folder(folder: Path, n_good: int = GOOD) -> Path:
    """``n_good`` 160x120 scenes in two sub-folders, a zero-byte, a truncated and a text '.png'."""
    for i in range(n_good):
        sub = folder / ("plate_a" if i % 2 else "plate_b")
        sub.mkdir(parents=True, exist_ok=True)
        save_image(sub / f"scene_{i:03d}.png", make_scene(FAMILIES[i % len(FAMILIES)], i, shape=(120, 160)).image)
    (folder / "empty.png").write_bytes(b"")
    good = (folder / "plate_b" / "scene_000.png").read_bytes()
    (folder / "truncated.png").write_bytes(good[: len(good) // 3])
    (folder / "notes.png").write_text("not an image\n")
    (folder / "readme.md").write_text("not an input: wrong extension\n")
    return folder


@pytest.fixture(scope="session")
def image_folder(tmp_path_factory) -> Path:
    return make_folder(tmp_path_factory.mktemp("images"))


@pytest.fixture(scope="session")
def image_paths(image_folder) -> list:
    from visionfit.batch.inputs import expand_inputs

    return expand_inputs(str(image_folder))


def read_lines(out) -> list:
    """The records of ``OUT/results.jsonl``, in file order."""
    return [json.loads(line) for line in (Path(out) / "results.jsonl").read_text().splitlines()]


def comparable(records) -> dict:
    """Records by image, without the time taken (the only field that may differ between runs)."""
    return {r["image"]: {k: v for k, v in r.items() if k != "seconds"} for r in records}


def run_batch_process(*args, timeout=120, **popen):
    """``python -m visionfit.batch ARGS`` in a subprocess on this checkout."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "visionfit.batch", *map(str, args)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


@pytest.fixture(scope="session")
def dask_client():
    """The LocalCluster ``--dask local`` starts, of two worker processes."""
    pytest.importorskip("distributed")
    from visionfit.batch import local_client

    with local_client(2, memory_limit="1GiB") as client:
        yield client


def _children() -> dict:
    """Parent pid -> child pids, from /proc."""
    tree = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            tree.setdefault(int(fields[1]), []).append(int(entry.name))
    return tree


def kill_one_grandchild() -> int:
    """SIGKILL one process forked by a child of this one (a pool worker under the fork server)."""
    import signal

    tree = _children()
    grandchildren = [g for c in tree.get(os.getpid(), []) for g in tree.get(c, [])]
    assert grandchildren, "no worker process found"
    os.kill(grandchildren[0], signal.SIGKILL)
    return grandchildren[0]


@pytest.fixture(scope="session")
def serial_run(image_folder, tmp_path_factory):
    """A serial run over ``image_folder``: its output folder and its report."""
    from visionfit.batch import run

    out = tmp_path_factory.mktemp("serial")
    return out, run(str(image_folder), out, jobs=1)


@pytest.fixture(scope="session")
def serial_records(serial_run) -> dict:
    """The records of the serial run (without the times)."""
    return comparable(read_lines(serial_run[0]))
