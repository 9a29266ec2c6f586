"""Where ``detect`` and ``compare`` write: the format the extension names, folders made, names
that tell inputs apart, and the JSON naming each output."""

import json
import shutil

import cv2
import numpy as np
import pytest

from tests.conftest import SAMPLES, run_cli

GLASS = SAMPLES / "images" / "glass_rim.png"


@pytest.mark.parametrize("name, magic", [("out.tif", (b"II*\x00", b"MM\x00*")), ("out.bmp", (b"BM",)),
                                         ("out.jpg", (b"\xff\xd8",)), ("out.png", (b"\x89PNG",))])
def test_one_input_writes_the_format_the_extension_names(tmp_path, name, magic):
    r = run_cli("detect", GLASS, "-o", tmp_path / name)
    assert r.returncode == 0, r.stderr
    out = tmp_path / name
    assert out.is_file() and out.read_bytes().startswith(magic)
    assert cv2.imread(str(out)).shape == (480, 640, 3)


def test_missing_parent_folders_are_made(tmp_path):
    r = run_cli("detect", GLASS, "-o", tmp_path / "new" / "deeper" / "rim.png", "--json")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "new" / "deeper" / "rim.png").is_file()
    assert json.loads(r.stdout)["output"] == str(tmp_path / "new" / "deeper" / "rim.png")


def test_the_same_name_twice_gets_names_that_tell_them_apart(tmp_path):
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        shutil.copy(GLASS, tmp_path / folder / "glass.png")
    inputs = [tmp_path / "a" / "glass.png", tmp_path / "b" / "glass.png", tmp_path / "a" / "glass.png"]
    r = run_cli("detect", *inputs, "-o", tmp_path / "out", "--json")
    assert r.returncode == 0, r.stderr
    outputs = [o["output"] for o in json.loads(r.stdout)]
    assert [p.rsplit("/", 1)[1] for p in outputs] == ["a_glass_detections.png", "b_glass_detections.png",
                                                       "a_glass_detections_2.png"]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(o.rsplit("/", 1)[1] for o in outputs)


def test_a_failed_write_is_one_line_and_the_other_inputs_still_run(tmp_path):
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((60, 80), 128, np.uint8))
    out = tmp_path / "out"
    (out / "blank_detections.png").mkdir(parents=True)         # a folder where the image should go
    r = run_cli("detect", blank, GLASS, "-o", out)
    assert r.returncode == 1
    assert len(r.stderr.strip().splitlines()) == 1 and "blank_detections.png" in r.stderr
    assert (out / "glass_rim_detections.png").is_file()
    assert f"wrote {out / 'glass_rim_detections.png'}" in r.stdout


def test_compare_on_points_says_when_the_reference_was_replaced():
    r = run_cli("compare", SAMPLES / "points" / "ptsesp1.txt")
    assert r.returncode == 0, r.stderr
    assert "reference fitzgibbon (in place of geometric, which gave no ellipse)" in r.stdout
    assert "compared with fitzgibbon instead" in r.stdout
    row = next(line for line in r.stdout.splitlines() if line.startswith("cv2.fitEllipse "))
    assert row.count(" - ") < 3                         # the difference columns are filled
    j = json.loads(run_cli("compare", SAMPLES / "points" / "ptsesp1.txt", "--json").stdout)["crosscheck"]
    assert j["reference"] == "fitzgibbon" and j["requested_reference"] == "geometric"


def test_compare_on_an_image_is_a_short_summary(tmp_path):
    import skimage.data

    coins = tmp_path / "coins.png"
    cv2.imwrite(str(coins), skimage.data.coins())
    r = run_cli("compare", coins, "-o", tmp_path / "cmp.png")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert len(lines) <= 24 + 4                        # a row per coin, not a table of 14 rows for each
    assert all("14 of 14" in line for line in lines[3:27])
    drawn = cv2.imread(str(tmp_path / "cmp.png"))
    assert drawn.shape[0] == 303 and drawn.shape[1] > 384        # the legend is beside the image
    assert (drawn[:, 384:] == drawn[0, -1]).mean() > 0.8          # ...in its own panel
    details = run_cli("compare", coins, "--details").stdout
    assert details.count("cv2.fitEllipseAMS") == 24
