"""The demo from a wheel of the project, not from the checkout: the sample image must be package data."""

import importlib.util
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: What a wheel is built from (the checkout's other files, tests and scripts, are not installed).
SOURCES = ("pyproject.toml", "README.md", "visionfit", "samples")


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    if importlib.util.find_spec("wheel") is None:
        pytest.skip("building a wheel without build isolation needs the 'wheel' package")
    base = tmp_path_factory.mktemp("wheel")
    source = base / "source"
    for name in SOURCES:      # a copy, so that the build leaves no build/ or egg-info in the checkout
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, source / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
        else:
            source.mkdir(exist_ok=True)
            shutil.copy(src, source / name)
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                        "-w", str(base / "dist"), str(source)], capture_output=True, text=True, timeout=600, check=False)
    assert r.returncode == 0, r.stderr
    (wheel,) = (base / "dist").glob("visionfit-*.whl")
    site = base / "site"
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(site)
    return site


def run_installed(site, *args, cwd):
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=300, cwd=cwd, env=env, check=False)


def test_the_demo_runs_from_the_installed_copy(installed, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    where = run_installed(installed, "-c", "import visionfit; print(visionfit.__file__)", cwd=elsewhere)
    assert Path(where.stdout.strip()).is_relative_to(installed), where.stdout   # not the checkout
    r = run_installed(installed, "-m", "visionfit", "demo", "-o", "out", cwd=elsewhere)
    assert r.returncode == 0, r.stderr
    for name in ("detections.png", "compare.png", "report.json"):
        assert (elsewhere / "out" / name).stat().st_size > 0
    assert str(installed) in (elsewhere / "out" / "report.json").read_text()   # the image came from the wheel
