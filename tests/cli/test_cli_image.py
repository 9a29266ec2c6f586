"""The image commands from the shell: detect, compare, demo (and their bad inputs)."""

import json

import cv2
import numpy as np
import pytest

from tests.conftest import SAMPLES, run_cli

GLASS = SAMPLES / "images" / "glass_rim.png"


def run(*args, cwd=None):
    return run_cli(*args, cwd=cwd)


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    import skimage.data

    d = tmp_path_factory.mktemp("images")
    cv2.imwrite(str(d / "coins.png"), skimage.data.coins())
    cv2.imwrite(str(d / "blank.png"), np.full((120, 160), 128, np.uint8))
    (d / "text.png").write_text("this is not an image")
    return d


def test_detect_coins_prints_24_detections_in_the_documented_json(images, tmp_path):
    r = run("detect", str(images / "coins.png"), "--json", "-o", str(tmp_path / "coins.png"))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["image"].endswith("coins.png") and out["width"] == 384 and out["height"] == 303
    assert len(out["detections"]) == 24
    for d in out["detections"]:
        assert len(d["center"]) == 2 and len(d["semi_axes"]) == 2
        assert d["semi_axes"][0] >= d["semi_axes"][1] > 0 and 0 <= d["angle"] < np.pi and 0 < d["score"] <= 1
    drawn = cv2.imread(str(tmp_path / "coins.png"))
    assert drawn.shape == (303, 384, 3)


def test_detect_takes_colour_edges_of_a_colour_file_and_gray_ones_with_gray(tmp_path):
    # a red disc on green of the same gray level, as a file (written BGR, read back RGB)
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:120, 0:160]
    rgb = np.zeros((120, 160, 3)) + (60, 120, 60)
    rgb[np.hypot(xx - 80.3, yy - 60.2) <= 30] = (180, 58.3, 60)
    rgb = np.clip(rgb + rng.normal(0, 2, rgb.shape), 0, 255).astype(np.uint8)
    path = tmp_path / "disc.png"
    cv2.imwrite(str(path), rgb[:, :, ::-1])
    found = {flags: json.loads(run("detect", str(path), "--json", *flags).stdout)["detections"]
             for flags in ((), ("--color",), ("--gray",))}
    assert len(found[()]) == 1 and found[("--color",)] == found[()]
    assert abs(found[()][0]["center"][0] - 80.3) < 0.2 and found[("--gray",)] == []


def test_detect_several_images_writes_a_folder_and_a_json_list(images, tmp_path):
    r = run("detect", str(GLASS), str(images / "blank.png"), "--json", "-o", str(tmp_path / "out"))
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert [len(o["detections"]) >= 1 for o in out] == [True, False]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["blank_detections.png", "glass_rim_detections.png"]


def test_detect_csv(images):
    r = run("detect", str(GLASS), "--csv")
    lines = r.stdout.strip().splitlines()
    assert r.returncode == 0 and lines[0].startswith("image,id,cx,cy,a,b,angle,score")
    assert len(lines) >= 3  # both edges of the rim


def test_blank_image_is_an_empty_list(images):
    r = run("detect", str(images / "blank.png"), "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["detections"] == []


@pytest.mark.parametrize("args, message", [
    (["detect", "missing.png"], "not found"),
    (["detect", "{images}/text.png"], "cannot read"),
    (["compare", "{images}/text.png"], "cannot read"),
    (["compare", "{points}/ptsinv1.txt", "--reference", "ransac"], "unknown reference"),
    (["detect", "{glass}", "--fitter", "ransac"], "invalid choice"),
    (["detect", "{glass}", "--min-score", "2"], "--min-score must be in [0, 1]"),
    (["detect", "{glass}", "--gray", "--color"], "not allowed with argument"),
    (["detect", "{glass}", "{glass}", "-o", "one.png"], "folder"),
    (["fit", "{points}/ptsinv1.txt", "--plot", "fig.gif"], ".png"),
])
def test_bad_input_is_one_line_and_non_zero(images, tmp_path, args, message):
    args = [a.format(images=images, points=SAMPLES / "points", glass=GLASS) for a in args]
    r = run(*args, cwd=tmp_path)
    assert r.returncode != 0
    assert message in r.stderr and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_compare_points_table_json_and_overlay(tmp_path):
    pts = SAMPLES / "points" / "ptsexcen2.txt"
    r = run("compare", str(pts), "-o", str(tmp_path / "overlay.png"))
    assert r.returncode == 0, r.stderr
    for name in ["geometric (ref)", "cv2.fitEllipse", "cv2.fitEllipseDirect", "cv2.fitEllipseAMS", "skimage.EllipseModel"]:
        assert name in r.stdout
    assert (tmp_path / "overlay.png").stat().st_size > 0
    rows = {row["name"]: row for row in json.loads(run("compare", str(pts), "--json").stdout)["crosscheck"]["rows"]}
    assert rows["fitzgibbon"]["iou"] == pytest.approx(rows["cv2.fitEllipseDirect"]["iou"], abs=1e-4)


def test_compare_image(tmp_path):
    r = run("compare", str(GLASS), "--json", "-o", str(tmp_path / "cmp.png"))
    assert r.returncode == 0, r.stderr
    dets = json.loads(r.stdout)["detections"]
    assert dets and all(len(d["crosscheck"]["rows"]) >= 10 for d in dets)
    drawn = cv2.imread(str(tmp_path / "cmp.png"))
    # the image, and the legend in a panel to its right
    assert drawn.shape[0] == 480 and drawn.shape[1] > 640 and (drawn[:, :640] != 0).any()


def test_demo_hits_the_rim_and_writes_its_files(tmp_path):
    r = run("demo", "-o", str(tmp_path / "demo"))
    assert r.returncode == 0, r.stderr
    report = json.loads((tmp_path / "demo" / "report.json").read_text())
    assert report["ground_truth_iou"]["rim_outer"] > 0.99
    assert report["ground_truth_iou"]["rim_inner"] > 0.99
    for name in ("detections.png", "compare.png", "report.json"):
        assert (tmp_path / "demo" / name).stat().st_size > 0
        assert f"wrote {tmp_path / 'demo' / name}" in r.stdout


def test_demo_default_folder(tmp_path):
    r = run("demo", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    folders = [p for p in tmp_path.iterdir() if p.name.startswith("visionfit-demo-")]
    assert len(folders) == 1 and (folders[0] / "report.json").exists()
