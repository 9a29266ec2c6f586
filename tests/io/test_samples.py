"""The shipped samples: found by name from any folder, and all of them in the package data."""

from __future__ import annotations

import fnmatch
import os
import subprocess
import sys
import tomllib

import pytest

from tests.conftest import ROOT, SAMPLES
from visionfit.errors import ImageError, PointFileError, VisionfitError
from visionfit.io.samples import sample_names, sample_path


@pytest.mark.parametrize("name", ["points/ptsesp1.txt", "images/glass_rim.png", "images/glass_rim.json",
                                  "coins_ground_truth.json"])
def test_sample_path_finds_a_shipped_sample(name):
    path = sample_path(name)
    assert path.is_file() and path == SAMPLES / name


def test_sample_path_works_from_any_folder(tmp_path):
    code = ("import visionfit.io as io\n"
            "print(io.sample_path('images/glass_rim.png'))\n"
            "print(io.sample_path('points/ptsesp1.txt'))\n")
    done = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True, cwd=tmp_path,
                          timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert done.returncode == 0, done.stderr
    for line in done.stdout.split():
        assert os.path.isfile(line) and os.path.isabs(line)


@pytest.mark.parametrize("name, error", [
    ("images/missing.png", ImageError), ("points/ptsesp9.txt", PointFileError), ("nothing.txt", VisionfitError),
    ("points/../../pyproject.toml", PointFileError), ("/etc/passwd", VisionfitError), ("points", PointFileError),
    ("", VisionfitError), (None, VisionfitError),
])
def test_an_unknown_sample_is_a_clear_error(name, error):
    with pytest.raises(error) as info:
        sample_path(name)
    assert "points/ptsesp1.txt" in str(info.value) or "sample name" in str(info.value)


def test_every_shipped_sample_is_in_the_package_data():
    # a non-editable install (pip install .) carries only the files these patterns match
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["visionfit.samples"]
    names = sample_names()
    assert "images/glass_rim.png" in names
    missing = [n for n in names if not any(fnmatch.fnmatch(n, p) and n.count("/") == p.count("/") for p in patterns)]
    assert missing == []
