"""scripts/bench_detect.py: its matching rule, and a quick run of one family end to end."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import visionfit
from visionfit import Ellipse

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"


@pytest.fixture(scope="module")
def bench():
    sys.path.insert(0, str(SCRIPTS))
    try:
        import bench_detect
        yield bench_detect
    finally:
        sys.path.remove(str(SCRIPTS))


def test_both_edges_of_a_line_are_one_match_and_one_false_detection(bench):
    centre = Ellipse((50, 40), (30, 20), 0.3)
    edges = [Ellipse((50, 40), (30 + d, 20 + d), 0.3) for d in (-1.0, 1.0)]
    assert all(e.iou(centre) >= bench.MATCH_IOU for e in edges)   # either edge alone would count
    pairs = bench.match(edges, [centre])
    assert len(pairs) == 1
    p, r, _, false_per_image, *_ = bench.summarise([bench.Result("strokes", None, 2, 1, 0.01, [(pairs[0][0], centre, {})])])
    assert (p, r, false_per_image) == (0.5, 1.0, 1.0)


def test_a_family_without_ground_truth_scores_its_false_detections(bench):
    p, _, _, false_per_image, *_ = bench.summarise([bench.Result("negatives", None, 3, 0, 0.01)])
    assert p == 0.0 and false_per_image == 3.0


def test_quick_run_of_one_family_writes_its_tables(tmp_path):
    out = tmp_path / "bench.md"
    done = subprocess.run([sys.executable, str(SCRIPTS / "bench_detect.py"), "--families", "strokes,rescale",
                           "--scenes", "1", "--bases", "1", "--only-families", "--detectors", "visionfit,contours",
                           "--out", str(out)], check=False, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    text = out.read_text()
    for heading in ("### F by family", "### Family 'strokes'", "### Rescale family by factor",
                    "### Strokes: one detection per line"):
        assert heading in text
    assert "| visionfit |" in text and "| Canny+findContours+fitEllipse |" in text


def test_unknown_family_is_one_line_and_a_non_zero_exit():
    done = subprocess.run([sys.executable, str(SCRIPTS / "bench_detect.py"), "--families", "nope"],
                          check=False, capture_output=True, text=True, timeout=60)
    assert done.returncode != 0 and "unknown families" in done.stderr and "Traceback" not in done.stderr


def test_rescaled_photographs_keep_their_annotations_on_the_rescaled_ellipses(bench):
    yy, xx = np.mgrid[0:90, 0:120]
    truth = Ellipse((60.3, 44.8), (30.0, 18.0), 0.4)
    c, s = np.cos(truth.angle), np.sin(truth.angle)
    u, v = (xx - 60.3) * c + (yy - 44.8) * s, -(xx - 60.3) * s + (yy - 44.8) * c
    image = np.where((u / 30) ** 2 + (v / 18) ** 2 <= 1, 200, 40).astype(np.uint8)
    photos = [("photos", "disc", image, [truth], [], [])]
    rescaled = bench.photo_rescales(photos)
    assert [r[1] for r in rescaled] == [(s, "disc") for s in bench.PHOTO_SCALES]
    for _, (s, _), small, (e,), _, _ in rescaled:
        assert small.shape == (round(90 * s), round(120 * s))
        assert e.semi_axes == pytest.approx((30 * s, 18 * s))
        found = [d.ellipse for d in visionfit.detect(small)]
        assert len(bench.match(found, [e])) == 1        # the mapped annotation is where the disc is
    results = [bench.Result("photos rescaled", r[1], 1, 1, 0.01, [(r[3][0], r[3][0], {})]) for r in rescaled]
    table = bench.photo_scales_table({"visionfit": results})
    assert "| visionfit | 1.000 (1/1, 0) | 1.000 (1/1, 0) |" in table
