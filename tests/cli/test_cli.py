import json

import pytest

from tests.conftest import SAMPLES, run_cli


def run(*args, cwd=None):
    return run_cli(*args, cwd=cwd)


def test_help():
    r = run("--help")
    assert r.returncode == 0 and "fit" in r.stdout
    assert run("fit", "--help").returncode == 0


def test_fit_prints_the_six_methods():
    r = run("fit", str(SAMPLES / "points" / "ptsfig2_2.txt"))
    assert r.returncode == 0, r.stderr
    for m in ["paton", "rosin", "gander", "bookstein", "fitzgibbon", "geometric"]:
        assert m in r.stdout


def test_fit_json():
    r = run("fit", str(SAMPLES / "points" / "ptsesp1.txt"), "--json")
    assert r.returncode == 0, r.stderr
    fits = {f["method"]: f for f in json.loads(r.stdout)["fits"]}
    assert fits["paton"]["kind"] == "hyperbola"
    assert fits["fitzgibbon"]["kind"] == "ellipse" and len(fits["fitzgibbon"]["semi_axes"]) == 2
    assert fits["geometric"]["status"] == "unbounded"
    table = run("fit", str(SAMPLES / "points" / "ptsesp1.txt")).stdout
    assert "geometric: no finite best ellipse" in table


def test_fit_one_method_table():
    r = run("fit", str(SAMPLES / "points" / "ptsruido1a.txt"), "--method", "geometric")
    assert r.returncode == 0
    row = r.stdout.splitlines()[2].split()
    assert row[:2] == ["geometric", "ellipse"] and "converged" in row
    # the file's six decimals put the exact fit within 1e-7 of (10, 4): truncation shows 3.9999 or 4.0000
    assert "(10.0000," in r.stdout and ("3.9999)" in r.stdout or "4.0000)" in r.stdout)


@pytest.mark.parametrize("content, message", [
    (None, "cannot read"),
    ("3\n0 0\n1 0\n0 1\n", "at least 5 distinct points"),
    ("2\n0 0\n1 x\n", "not a number"),
])
def test_errors_are_one_line(tmp_path, content, message):
    path = tmp_path / "pts.txt"
    if content is not None:
        path.write_text(content)
    r = run("fit", str(path))
    assert r.returncode != 0
    assert message in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert "Traceback" not in r.stderr


def test_unknown_method_is_a_usage_error():
    r = run("fit", str(SAMPLES / "points" / "ptsinv1.txt"), "--method", "ransac")
    assert r.returncode == 2 and "invalid choice" in r.stderr


def test_the_studio_is_a_sub_command():
    r = run_cli("studio", "--help")
    assert r.returncode == 0 and "--no-browser" in r.stdout and "POINTS_OR_IMAGE" in r.stdout


def test_batch_is_a_sub_command(tmp_path):
    import shutil

    folder = tmp_path / "images"
    folder.mkdir()
    shutil.copy(SAMPLES / "images" / "glass_rim.png", folder / "rim.png")
    (folder / "broken.png").write_bytes(b"not an image")
    r = run_cli("batch", str(folder), "-o", str(tmp_path / "out"), "--jobs", "1", "--quiet")
    assert r.returncode == 1, r.stderr          # one image failed, the other ran
    lines = [json.loads(line) for line in (tmp_path / "out" / "results.jsonl").read_text().splitlines()]
    assert sorted(line["status"] for line in lines) == ["error", "ok"]
    ok = next(line for line in lines if line["status"] == "ok")
    assert len(ok["detections"]) >= 2 and {"center", "semi_axes", "angle", "score"} <= set(ok["detections"][0])
