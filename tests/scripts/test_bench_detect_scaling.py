"""The scaling script runs end to end on small sizes and reports every row."""

import subprocess
import sys
from pathlib import Path

import numpy as np

import visionfit

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"


def test_quick_run_writes_both_series(tmp_path):
    out = tmp_path / "scaling.md"
    done = subprocess.run([sys.executable, str(SCRIPTS / "bench_detect_scaling.py"), "--counts", "20", "40",
                           "--side", "320", "--factors", "1", "2", "--repeat", "1", "--out", str(out)],
                          check=False, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    text = out.read_text()
    assert "Ellipses on a 320x320 canvas" in text
    assert "| 20 | 102,400 |" in text and "| 40 | 102,400 |" in text
    for how in ("resized (bilinear)", "tiled"):
        assert f"One scene at several sizes, {how}" in text
    assert text.count("| 960x720 | 691,200 |") == 2
    # the pixels series also gives the first run and the later ones apart, user and system time
    assert text.count("| image (W x H) | found | first run: time (s) | user ms / MP | system ms / MP |") == 2
    assert text.count("| 960x720 | ") == 4


def test_the_grid_holds_the_ellipses_it_says():
    sys.path.insert(0, str(SCRIPTS))
    try:
        from bench_detect_scaling import ellipse_grid
    finally:
        sys.path.remove(str(SCRIPTS))
    image = ellipse_grid(30, 320)
    assert image.dtype == np.uint8 and image.shape == (320, 320)
    assert len(visionfit.detect(image)) == 30
