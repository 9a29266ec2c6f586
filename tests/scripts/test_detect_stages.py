"""The stage timer of scripts/detect_stages.py times every stage detect runs, and leaves detect as it was."""

import sys
from pathlib import Path

import pytest

import visionfit
from visionfit.bench.scenes import make_scene
from visionfit.detection import pipeline

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
detect_stages = pytest.importorskip("detect_stages")
sys.path.pop(0)


def test_every_stage_is_timed_and_restored():
    before = {name: getattr(pipeline, attr) for name, attr in detect_stages.STAGES.items()}
    row = detect_stages.measure(make_scene("outlines", 0).image, 1, None)
    assert set(detect_stages.STAGES) <= set(row)
    assert all(row[name] >= 0 for name in detect_stages.STAGES)
    assert sum(row[name] for name in detect_stages.STAGES) <= row["detect"] + 1e-6
    assert {name: getattr(pipeline, attr) for name, attr in detect_stages.STAGES.items()} == before
    text = detect_stages.table("t", {"scene": row})
    assert "| scene |" in text and "EdgeDrawing" not in text


def test_timing_changes_no_detection():
    image = make_scene("grid", 0).image
    plain = [d.to_dict() for d in visionfit.detect(image)]
    spent = {}
    with detect_stages.timed_stages(spent):
        timed = [d.to_dict() for d in visionfit.detect(image)]
    assert timed == plain and set(spent) == set(detect_stages.STAGES)
