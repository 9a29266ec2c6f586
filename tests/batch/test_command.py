"""``visionfit batch`` as a command: exit statuses, one-line errors, SIGKILL and Ctrl-C, resume."""

import argparse
import json
import signal
import time
from pathlib import Path

import pytest

from visionfit.batch.command import add_parser, run
from visionfit.bench.scenes import FAMILIES, make_scene
from visionfit.io.images import save_image

from .conftest import BROKEN, comparable, read_lines, run_batch_process


@pytest.fixture(scope="module")
def slow_folder(tmp_path_factory):
    """24 images of 320x240 (tens of ms each), so that a run can be stopped part way."""
    folder = tmp_path_factory.mktemp("slow")
    for i in range(24):
        scene = make_scene(FAMILIES[i % len(FAMILIES)], 100 + i, shape=(240, 320))
        save_image(folder / f"view_{i:02d}.png", scene.image)
    return folder


@pytest.fixture(scope="module")
def slow_reference(slow_folder, tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    assert parse_and_run([str(slow_folder), "-o", str(out), "-j", "1", "-q"]) == 0
    return comparable(read_lines(out))


def parse_and_run(argv):
    parser = argparse.ArgumentParser(prog="visionfit")
    add_parser(parser.add_subparsers(dest="command", required=True))
    return run(parser.parse_args(["batch", *argv]))


def finish(process, timeout=120):
    out, err = process.communicate(timeout=timeout)
    return process.returncode, out, err


def wait_for_lines(out: Path, n: int, process, timeout=60.0) -> None:
    results, end = out / "results.jsonl", time.monotonic() + timeout
    while time.monotonic() < end and process.poll() is None:
        if results.exists() and results.read_bytes().count(b"\n") >= n:
            return
        time.sleep(0.005)
    raise AssertionError("the run ended (or stalled) before it had written the lines expected")


def test_broken_images_give_exit_1_and_a_summary_saying_how_many(image_folder, tmp_path):
    status, _, err = finish(run_batch_process(image_folder, "-o", tmp_path, "--jobs", "2"))
    assert status == 1, err
    assert f"{len(BROKEN)} failed" in err and "Traceback" not in err
    assert sum(line.startswith("error: ") for line in err.splitlines()) == len(BROKEN)
    assert "libpng" not in err                      # the decoder's own lines stay off the terminal
    assert (tmp_path / "summary.csv").exists()


def test_all_good_is_exit_0(image_folder, tmp_path, capsys):
    assert parse_and_run([str(image_folder / "plate_a"), "-o", str(tmp_path), "-j", "1"]) == 0
    assert "0 failed" in capsys.readouterr().err


def test_a_usage_error_is_exit_2_in_one_line(tmp_path):
    status, _, err = finish(run_batch_process("no/such/folder", "-o", tmp_path))
    assert status == 2
    assert err == "visionfit batch: error: no/such/folder: no such file or folder\n"


@pytest.mark.parametrize("argv, message", [(["{folder}", "--min-score", "2"], "min_score must be in [0, 1]"),
                                           (["{folder}", "--jobs", "0"], "positive whole number"),
                                           (["{folder}/*.nothing"], "matches no file")])
def test_usage_errors_are_exit_2(image_folder, tmp_path, capsys, argv, message):
    argv = [a.format(folder=image_folder) for a in argv]
    try:
        status = parse_and_run([*argv, "-o", str(tmp_path)])
    except SystemExit as exit:
        status = exit.code
    assert status == 2
    assert message in capsys.readouterr().err


def test_quiet_prints_nothing_in_process(image_folder, tmp_path, capsys):
    assert parse_and_run([str(image_folder / "plate_a"), "-o", str(tmp_path), "-q", "-j", "1"]) == 0
    assert capsys.readouterr() == ("", "")


def test_progress_lines_when_not_a_terminal(image_folder, tmp_path, capsys):
    assert parse_and_run([str(image_folder / "plate_a"), "-o", str(tmp_path), "-j", "1"]) == 0
    err = capsys.readouterr().err
    assert "batch: 23/23 images, 0 errors" in err and "images/s" in err


def test_sigkill_part_way_then_a_rerun_gives_exactly_one_line_per_image(slow_folder, slow_reference, tmp_path):
    process = run_batch_process(slow_folder, "-o", tmp_path, "-j", "1", "-q")
    wait_for_lines(tmp_path, 3, process)
    process.kill()
    finish(process)
    done_before = len(read_lines(tmp_path))
    assert 3 <= done_before < len(slow_reference), "the run should have been killed part way"
    status, _, err = finish(run_batch_process(slow_folder, "-o", tmp_path, "-j", "2"))
    assert status == 0, err
    lines = read_lines(tmp_path)
    assert len(lines) == len({r["image"] for r in lines}) == len(slow_reference)
    assert comparable(lines) == slow_reference
    assert f"{done_before} already done" in err


def test_ctrl_c_finishes_the_images_in_flight_says_how_to_resume_and_exits_130(slow_folder, slow_reference,
                                                                                tmp_path):
    process = run_batch_process(slow_folder, "-o", tmp_path, "-j", "1")
    wait_for_lines(tmp_path, 2, process)
    process.send_signal(signal.SIGINT)
    status, _, err = finish(process)
    assert status == 130, err
    assert "rerun the same command to resume" in err and "Traceback" not in err
    lines = read_lines(tmp_path)
    assert len(lines) < len(slow_reference)
    assert all(r["status"] == "ok" for r in lines), "images in flight finish; none is cut short"
    assert finish(run_batch_process(slow_folder, "-o", tmp_path, "-j", "1", "-q"))[0] == 0
    assert comparable(read_lines(tmp_path)) == slow_reference


def test_a_killed_worker_process_loses_nothing(slow_folder, slow_reference, tmp_path):
    from visionfit.batch import iter_results

    from .conftest import kill_one_grandchild

    seen = []
    for record in iter_results(str(slow_folder), tmp_path, jobs=2):
        seen.append(record["image"])
        if len(seen) == 3:
            kill_one_grandchild()
    assert sorted(seen) == sorted(slow_reference)
    assert comparable(read_lines(tmp_path)) == slow_reference


def test_results_jsonl_lines_are_json_objects_one_per_line(image_folder, tmp_path):
    parse_and_run([str(image_folder / "plate_b"), "-o", str(tmp_path), "-q", "-j", "2"])
    for line in (tmp_path / "results.jsonl").read_text().splitlines():
        assert isinstance(json.loads(line), dict)


def test_every_shared_detect_option_reaches_the_run(monkeypatch, tmp_path):
    """batch takes its detect options from detection.parameters' shared list, so one added there
    (``--regions``, say) is a batch option too, and its value reaches detect."""
    from visionfit.batch import command
    from visionfit.detection.parameters import (
        COMMAND_LINE_PARAMETERS,
        add_detect_options,
    )

    shared = argparse.ArgumentParser()
    add_detect_options(shared)
    batch = add_parser(argparse.ArgumentParser(prog="visionfit").add_subparsers(dest="command"))
    batch_options = {o for a in batch._actions for o in a.option_strings}
    shared_options = {o for a in shared._actions for o in a.option_strings} - {"-h", "--help"}
    assert shared_options <= batch_options
    assert {name.replace("_", "-") for name in COMMAND_LINE_PARAMETERS} <= {o.lstrip("-") for o in shared_options}

    seen = {}
    monkeypatch.setattr(command, "run_batch", lambda inputs, out, **kw: seen.update(kw) or _Report())
    assert parse_and_run(["x.png", "-o", str(tmp_path), "--min-score", "0.7", "--sigma", "1.5", "-q"]) == 0
    assert (seen["min_score"], seen["sigma"]) == (0.7, 1.5) and "fitter" not in seen, "unset options keep defaults"


class _Report:
    interrupted, exit_status = False, 0
