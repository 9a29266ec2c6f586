"""Batch runs in one process: a line per image, errors that do not stop the run, resume, summary."""

import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest

from visionfit.batch import iter_results, run
from visionfit.detection import detect
from visionfit.errors import ParameterError
from visionfit.io.images import read_image

from .conftest import BROKEN, GOOD, comparable, read_lines


def test_every_image_gets_one_line_and_broken_ones_an_error(image_paths, serial_run):
    out, report = serial_run
    lines = read_lines(out)
    assert sorted(r["image"] for r in lines) == sorted(image_paths)
    assert len(image_paths) == GOOD + len(BROKEN)
    failed = {Path(r["image"]).name: r["error"] for r in lines if r["status"] == "error"}
    assert set(failed) == BROKEN
    assert all("cannot read" in message for message in failed.values())
    assert (report.total, report.processed, report.failed, report.exit_status) == (len(image_paths),
                                                                                   len(image_paths), 3, 1)


def test_a_line_is_the_detect_json_object_plus_status_hash_and_time(image_folder, tmp_path):
    path = str(image_folder / "plate_a" / "scene_001.png")
    run(path, tmp_path, jobs=1)
    (line,) = read_lines(tmp_path)
    image = read_image(path)
    found = detect(image)
    assert found, "the scene should hold ellipses"
    expected = {"image": path, "width": 160, "height": 120,
                "detections": [documented_detection(d, i) for i, d in enumerate(found)]}
    assert {k: line[k] for k in expected} == json.loads(json.dumps(expected))
    assert line["status"] == "ok" and line["error"] is None
    assert len(line["params_hash"]) == 16 and line["seconds"] > 0
    assert line["file"] == {"size": os.path.getsize(path), "mtime_ns": os.stat(path).st_mtime_ns}


def documented_detection(d, index):
    """The README's ``detect --json`` detection, from the Detection's attributes."""
    e = d.ellipse
    out = {"id": index, "center": list(e.center), "semi_axes": list(e.semi_axes), "angle": e.angle,
           "score": d.score, "coverage": d.coverage, "polarity": d.polarity, "eccentricity": e.eccentricity,
           "method": d.method, "rms_distance": d.fit.rms_orthogonal, "n_points": len(d.points),
           "fit_status": d.fit.status, "source": d.source}
    if d.fit.std_errors is not None:
        out["std_errors"] = dict(d.fit.std_errors)
    if d.width is not None:
        out["width"] = d.width
        out["edges"] = [edge.to_dict() for edge in d.edges]
    return out


def test_a_rerun_skips_what_is_done_and_redoes_changed_parameters(image_folder, tmp_path):
    inputs = [str(image_folder / "plate_a"), str(image_folder / "notes.png")]
    first = run(inputs, tmp_path, jobs=1)
    lines = read_lines(tmp_path)
    again = run(inputs, tmp_path, jobs=1)
    assert (again.processed, again.skipped) == (0, first.total)
    assert read_lines(tmp_path) == lines
    changed = run(inputs, tmp_path, jobs=1, min_score=0.8)
    assert changed.processed == first.total
    first, lines = lines, read_lines(tmp_path)
    assert len(lines) == len(first), "the superseded lines are compacted away"
    assert {r["params_hash"] for r in lines} != {r["params_hash"] for r in first}


def test_the_default_given_explicitly_is_the_same_parameters(image_folder, tmp_path):
    path = str(image_folder / "plate_a" / "scene_003.png")
    run(path, tmp_path, jobs=1)
    assert run(path, tmp_path, jobs=1, min_score=0.66, min_axis=4).skipped == 1


def test_a_changed_file_is_redone_by_time_and_by_content_with_hash(image_folder, tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    for name in ("scene_001.png", "scene_003.png"):
        (folder / name).write_bytes((image_folder / "plate_a" / name).read_bytes())
    out = tmp_path / "out"
    run(str(folder), out, jobs=1)
    touched = folder / "scene_001.png"
    os.utime(touched, ns=(1, 1))
    report = run(str(folder), out, jobs=1)
    assert (report.processed, report.skipped) == (1, 1)
    run(str(folder), out, jobs=1, content_hash=True)
    os.utime(touched, ns=(2, 2))
    assert run(str(folder), out, jobs=1, content_hash=True).processed == 0, "same content: skipped with --hash"
    touched.write_bytes((image_folder / "plate_b" / "scene_000.png").read_bytes())
    report = run(str(folder), out, jobs=1, content_hash=True)
    assert report.processed == 1
    line = {r["image"]: r for r in read_lines(out)}[str(touched)]
    assert line["width"] == 160 and "sha256" in line["file"]


def test_errors_are_skipped_unless_retried(image_folder, tmp_path):
    run(str(image_folder / "notes.png"), tmp_path, jobs=1)
    assert run(str(image_folder / "notes.png"), tmp_path, jobs=1).processed == 0
    report = run(str(image_folder / "notes.png"), tmp_path, jobs=1, retry_errors=True)
    assert (report.processed, report.failed, report.exit_status) == (1, 1, 1)
    assert len(read_lines(tmp_path)) == 1


def test_a_torn_last_line_is_cut_off_and_its_image_redone(image_folder, tmp_path):
    first = run(str(image_folder / "plate_b"), tmp_path, jobs=1)
    results = tmp_path / "results.jsonl"
    data = results.read_bytes()
    last = data[: -1].rsplit(b"\n", 1)[1]
    results.write_bytes(data[: len(data) - len(last) // 2 - 1])
    report = run(str(image_folder / "plate_b"), tmp_path, jobs=1)
    assert report.repaired > 0 and report.processed == 1
    lines = read_lines(tmp_path)
    assert len(lines) == len({r["image"] for r in lines}) == first.total


def test_summary_lists_every_input_in_order(image_paths, serial_run):
    out, _ = serial_run
    with open(out / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["image"] for r in rows] == image_paths
    by_image = {r["image"]: r for r in read_lines(out)}
    for row in rows:
        line = by_image[row["image"]]
        assert row["status"] == line["status"]
        assert row["count"] == (str(len(line["detections"])) if line["status"] == "ok" else "")


def test_render_draws_each_image_and_a_rerun_draws_the_missing(image_folder, tmp_path):
    inputs = [str(image_folder / "plate_a" / "scene_001.png"), str(image_folder / "plate_b" / "scene_002.png")]
    run(inputs, tmp_path, jobs=1)
    report = run(inputs, tmp_path, jobs=1, render=True)
    assert report.processed == 2, "images done without drawings are redone for --render"
    drawn = sorted(p.relative_to(tmp_path / "render").as_posix() for p in (tmp_path / "render").rglob("*.png"))
    assert drawn == ["plate_a/scene_001.png", "plate_b/scene_002.png"]
    assert read_image(tmp_path / "render" / drawn[0]).shape == (120, 160, 3)
    assert run(inputs, tmp_path, jobs=1, render=True).processed == 0


def test_the_output_folder_inside_an_input_folder_is_not_an_input(image_folder, tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "a.png").write_bytes((image_folder / "plate_a" / "scene_001.png").read_bytes())
    run(str(folder), folder / "out", jobs=1, render=True)
    assert run(str(folder), folder / "out", jobs=1, render=True).total == 1


def test_the_input_folder_as_the_output_folder_is_a_usage_error(image_folder, tmp_path):
    # every input was left out as inside the output folder: a run of 0 images that exited 0
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "a.png").write_bytes((image_folder / "plate_a" / "scene_001.png").read_bytes())
    with pytest.raises(ParameterError, match="every input is inside this output folder"):
        run(str(folder), folder, jobs=1)
    assert sorted(p.name for p in folder.iterdir()) == ["a.png"]


def test_iter_results_yields_records_already_written(image_folder, tmp_path):
    inputs = [str(image_folder / "plate_a" / "scene_001.png"), str(image_folder / "empty.png")]
    seen = []
    for record in iter_results(inputs, tmp_path, jobs=1):
        assert record["image"] in {r["image"] for r in read_lines(tmp_path)}
        seen.append(record["status"])
    assert sorted(seen) == ["error", "ok"]


def test_two_processes_give_the_serial_results(image_folder, serial_records, tmp_path):
    report = run(str(image_folder), tmp_path, jobs=2)
    assert report.processed == report.total
    assert comparable(read_lines(tmp_path)) == serial_records


def test_points_go_in_the_line_when_asked(image_folder, tmp_path):
    path = str(image_folder / "plate_a" / "scene_001.png")
    run(path, tmp_path, jobs=1, with_points=True)
    (line,) = read_lines(tmp_path)
    points = np.asarray(line["detections"][0]["points"])
    assert points.shape == (line["detections"][0]["n_points"], 2)


def test_an_image_over_the_pixel_limit_is_an_error_line_and_the_run_goes_on(image_folder, tmp_path):
    inputs = [str(image_folder / "plate_a" / "scene_001.png"), str(image_folder / "plate_b" / "scene_000.png")]
    report = run(inputs, tmp_path, jobs=1, max_pixels=160 * 120 - 1)
    assert report.failed == 2
    assert all("pixel" in r["error"] for r in read_lines(tmp_path))
    assert run(inputs, tmp_path, jobs=1).processed == 2, "another pixel limit is another parameters hash"


def test_a_full_disk_stops_the_run_with_an_error_and_whole_lines(image_folder, tmp_path, monkeypatch):
    import errno

    from visionfit.batch import journal
    from visionfit.errors import VisionfitError

    real_write, calls = os.write, []

    def fills_up(fd, data):
        calls.append(fd)
        if len(calls) > 3 and data.startswith(b"{"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)

    monkeypatch.setattr(journal.os, "write", fills_up)
    with pytest.raises(VisionfitError, match="disk is full"):
        run(str(image_folder / "plate_b"), tmp_path, jobs=1)
    monkeypatch.undo()
    lines = read_lines(tmp_path)
    assert len(lines) == 3
    report = run(str(image_folder / "plate_b"), tmp_path, jobs=1)
    assert (report.skipped, report.processed) == (3, report.total - 3)


def test_leaving_iter_results_early_abandons_the_rest_and_a_rerun_finishes(image_folder, serial_records, tmp_path):
    plate = str(image_folder / "plate_a")
    for count, _ in enumerate(iter_results(plate, tmp_path, jobs=2), 1):
        if count == 2:
            break
    assert 2 <= len(read_lines(tmp_path)) < 23
    report = run(plate, tmp_path, jobs=2)
    assert report.skipped >= 2 and report.skipped + report.processed == 23
    assert comparable(read_lines(tmp_path)) == {k: v for k, v in serial_records.items() if k.startswith(plate)}
