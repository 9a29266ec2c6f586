from pathlib import Path

import numpy as np
import pytest

import visionfit as vf

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def sample_points(name: str) -> np.ndarray:
    return vf.load_points(SAMPLES / "points" / f"{name}.txt")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
