"""scripts/detect_drawn_scenes.py: what counts as visible, and a run of one scene per size."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from visionfit import Ellipse

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"
sys.path.insert(0, str(SCRIPTS))
drawn = pytest.importorskip("detect_drawn_scenes")
sys.path.pop(0)


def test_an_outline_under_a_later_filled_shape_is_hidden_and_one_under_an_earlier_one_is_not():
    small, large = Ellipse((50, 50), (10, 8), 0.2), Ellipse((50, 50), (30, 25), 0.0)
    assert drawn.visible_fractions([small, large], [True, True]) == [0.0, 1.0]
    assert drawn.visible_fractions([large, small], [True, True]) == [1.0, 1.0]
    # a later line crossing an outline hides only where it passes
    crossing = Ellipse((80, 50), (30, 25), 0.0)
    visible = drawn.visible_fractions([large, crossing], [True, False])[0]
    assert 0.5 < visible < 0.95


def test_a_drawn_scene_is_a_jpeg_colour_image_with_its_ellipses_inside():
    image, truth, visible = drawn.drawn_scene(3, (320, 240))
    assert image.shape == (240, 320, 3) and image.dtype == np.uint8
    assert 3 <= len(truth) <= 7 and len(visible) == len(truth)
    assert all(0 <= e.center[0] <= 320 and 0 <= e.center[1] <= 240 for e in truth)
    assert visible[-1] == 1.0                                   # nothing is drawn over the last one


def test_scoring_ignores_detections_of_hidden_ellipses():
    seen, hidden = Ellipse((50, 50), (20, 10), 0.0), Ellipse((150, 50), (20, 10), 0.0)
    found = [seen, hidden, Ellipse((100, 150), (8, 5), 0.0)]
    assert drawn.scored(found, [seen, hidden], [1.0, 0.3]) == (1, 2, 1)


def test_one_scene_per_size_gives_every_row(tmp_path):
    out = tmp_path / "drawn.md"
    done = subprocess.run([sys.executable, str(SCRIPTS / "detect_drawn_scenes.py"), "--scenes", "1", "--out", str(out)],
                          check=False, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rows = [line for line in out.read_text().splitlines() if line.startswith("| ") and "visionfit" in line]
    assert [row.split(" | ")[0] for row in rows] == ["| 320x240", "| 640x480", "| 1600x1200"]


def test_no_scenes_is_an_error_of_one_line():
    done = subprocess.run([sys.executable, str(SCRIPTS / "detect_drawn_scenes.py"), "--scenes", "0"],
                          check=False, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "at least 1" in done.stderr and "Traceback" not in done.stderr


def test_an_output_in_a_missing_folder_is_an_error_of_one_line(tmp_path):
    done = subprocess.run([sys.executable, str(SCRIPTS / "detect_drawn_scenes.py"), "--out", str(tmp_path / "no" / "t.md")],
                          check=False, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "no folder" in done.stderr and "Traceback" not in done.stderr
