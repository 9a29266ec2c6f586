import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import visionfit as vf

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "samples"


def run_cli(*args, cwd=None, timeout=300):
    """Run ``python -m visionfit`` on this checkout's package, from any folder."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "visionfit", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd, env=env)


def sample_points(name: str) -> np.ndarray:
    return vf.load_points(SAMPLES / "points" / f"{name}.txt")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
