"""The command line's failures: one line on stderr, the right exit status, never a traceback."""

import errno
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import visionfit as vf
import visionfit.cli
from tests.conftest import ROOT, SAMPLES, run_cli

GLASS = SAMPLES / "images" / "glass_rim.png"
PTS = SAMPLES / "points" / "ptsinv1.txt"


def one_line(r):
    lines = r.stderr.strip().splitlines()
    return len(lines) == 1 and "Traceback" not in r.stderr


def run_to_full_disk(*args):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    with open("/dev/full", "w") as full:
        return subprocess.run([sys.executable, "-m", "visionfit", *map(str, args)], check=False, stdout=full,
                              stderr=subprocess.PIPE, text=True, env=env, timeout=300)


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("args", [["fit", PTS], ["detect", GLASS, "--json"], ["compare", PTS]])
def test_a_full_disk_on_stdout_is_said_in_words(args):
    r = run_to_full_disk(*args)
    assert r.returncode == 1 and one_line(r), r.stderr
    assert "the disk is full" in r.stderr and "folder exist" not in r.stderr


def test_an_infinite_count_line_is_one_line(tmp_path):
    path = tmp_path / "pts.txt"
    path.write_text("inf\n0 0\n1 0\n0 1\n1 1\n2 3\n")
    r = run_cli("fit", path)
    assert r.returncode == 1 and one_line(r), r.stderr


@pytest.mark.parametrize("command", ["detect", "compare"])
def test_a_folder_or_a_fifo_as_the_image_is_one_line(tmp_path, command):
    folder = tmp_path / "photo.png"
    folder.mkdir()
    fifo = tmp_path / "pipe.png"
    os.mkfifo(fifo)
    for path in (folder, fifo):
        r = run_cli(command, path, timeout=60)
        assert r.returncode == 1 and one_line(r), r.stderr
        assert str(path) in r.stderr


@pytest.mark.parametrize("command", ["detect", "compare"])
def test_an_image_without_read_permission_is_one_line(tmp_path, monkeypatch, capsys, command):
    # the tests run as root, who may read anything: the refusal the OS would give is simulated
    from visionfit.io import images

    path = tmp_path / "secret.png"
    path.write_bytes(GLASS.read_bytes())

    def refuse(p, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(p))

    monkeypatch.setattr(images, "read_image", refuse)
    status = visionfit.cli.main([command, str(path)])
    err = capsys.readouterr().err
    assert status == 1 and err.count("\n") == 1 and "permission denied" in err and str(path) in err


def test_opencv_and_libpng_messages_stay_off_the_terminal(tmp_path):
    gif = tmp_path / "odd.png"
    gif.write_bytes(b"GIF89a\x01\x00\x01\x00garbage")            # OpenCV logs an [ERROR:0@...] line for this
    data = bytearray(GLASS.read_bytes())
    data[len(data) // 2: len(data) // 2 + 64] = bytes(64)        # a damaged compressed stream: libpng complains
    damaged = tmp_path / "damaged.png"
    damaged.write_bytes(bytes(data))
    for path in (gif, damaged):
        r = run_cli("detect", path)
        assert r.returncode == 1 and one_line(r), r.stderr
        assert r.stderr.startswith("visionfit: error:") and "libpng error" not in r.stderr and "[ERROR" not in r.stderr


def test_several_inputs_each_failure_is_one_line_and_the_others_run(tmp_path):
    text = tmp_path / "text.png"
    text.write_text("not an image")
    r = run_cli("detect", GLASS, tmp_path / "missing.png", text, "--json")
    assert r.returncode == 1
    errors = r.stderr.strip().splitlines()
    assert len(errors) == 2 and all(e.startswith("visionfit: error:") for e in errors)
    assert [o["image"] for o in json.loads(r.stdout)] == [str(GLASS)]


# --- fit -------------------------------------------------------------------------------------
def test_a_method_that_refuses_gets_a_row_and_the_others_are_fitted(tmp_path):
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    path = tmp_path / "through_origin.txt"     # a circle through the origin: rosin's F = 1 cannot hold
    np.savetxt(path, np.column_stack([10 + 10 * np.cos(t), 10 * np.sin(t)]))
    r = run_cli("fit", path)
    assert r.returncode == 0, r.stderr
    rows = {line.split()[0]: line for line in r.stdout.splitlines()[2:12]}
    assert "refused" in rows["rosin"]
    assert all("(10.0000, 0.0000)" in rows[m] for m in ("gander", "fitzgibbon", "geometric"))
    assert re.search(r"^rosin: .+", r.stdout, re.MULTILINE)           # and a line saying why


def test_far_from_the_origin_the_advice_names_the_option(tmp_path):
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    path = tmp_path / "far.txt"
    np.savetxt(path, np.column_stack([3e6 + 20 * np.cos(t), 2e6 + 10 * np.sin(t)]))
    r = run_cli("fit", path)
    assert r.returncode == 0, r.stderr
    assert "--normalize" in r.stdout and "normalize=True" not in r.stdout
    r = run_cli("fit", path, "--method", "paton")
    assert r.returncode == 1 and one_line(r) and "--normalize" in r.stderr and "normalize=True" not in r.stderr
    r = run_cli("fit", path, "--normalize")
    assert r.returncode == 0 and "(3000000, 2000000)" in r.stdout


def test_huge_numbers_print_in_g_style(tmp_path):
    path = tmp_path / "huge.txt"
    np.savetxt(path, vf.Ellipse((0, 0), (1e12, 1e11), 0.3).sample(50))
    r = run_cli("fit", path, "--method", "fitzgibbon")
    assert r.returncode == 0, r.stderr
    assert "(1e+12, 1e+11)" in r.stdout             # %.10g, not 1000000000000.0000
    assert not re.search(r"\d{13,}", r.stdout)


# --- usage errors: status 2, the option named ----------------------------------------------
@pytest.mark.parametrize("args, words", [
    (["compare", PTS, "--reference", "nonsense"], "unknown reference 'nonsense'"),
    (["experiments", "noise", "--jobs", "0"], "--jobs"),
    (["experiments", "noise", "--trials", "1"], "--trials"),
    (["detect", GLASS, "--sigma", "50"], "--sigma"),
    (["detect", GLASS, "-o", "out.txt"], ".txt is not an image format"),
    (["detect", GLASS, GLASS, "-o", "one.png"], "need an output folder"),
    (["compare", GLASS, "-o", "folder"], "write the overlay as"),
    (["fit", PTS, "--plot", "fig.gif"], ".png"),
    # an empty -o (an unset shell variable) was taken for the current folder, or for no output
    (["experiments", "invariance", "-o", ""], "-o/--output: expected the name of a file or folder"),
    (["demo", "-o", ""], "-o/--output: expected the name"),
    (["detect", GLASS, "-o", " "], "-o/--output: expected the name"),
    (["compare", PTS, "-o", ""], "-o/--output: expected the name"),
    (["fit", PTS, "--plot", ""], "--plot: expected the name"),
    (["batch", SAMPLES / "images", "-o", ""], "-o/--output: expected the name"),
])
def test_usage_errors_exit_2_and_name_the_option(tmp_path, args, words):
    r = run_cli(*args, cwd=tmp_path)
    assert r.returncode == 2 and one_line(r) and words in r.stderr, r.stderr
    assert "workers" not in r.stderr and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["fit", "compare"])
def test_a_named_pipe_as_the_point_file_is_one_line_not_a_hang(tmp_path, command):
    # opening it waited for a writer: the command hung until killed
    fifo = tmp_path / "pipe.txt"
    os.mkfifo(fifo)
    r = run_cli(command, fifo, timeout=60)
    assert r.returncode == 1 and one_line(r) and "no points in the file" in r.stderr, r.stderr


@pytest.mark.parametrize("args, words", [(["fit", ""], "no point file named: the path is empty"),
                                         (["detect", ""], "no image file named: the path is empty")])
def test_an_empty_input_path_is_said_as_such(tmp_path, args, words):
    # it was "not a file: ." (the current folder), or ": cannot read the point file"
    r = run_cli(*args, cwd=tmp_path)
    assert r.returncode == 1 and one_line(r) and words in r.stderr, r.stderr


def test_a_file_where_the_output_folder_should_be_is_said_in_words(tmp_path):
    (tmp_path / "taken").write_text("")
    r = run_cli("detect", GLASS, "-o", tmp_path / "taken" / "sub" / "out.png")
    assert r.returncode == 1 and one_line(r), r.stderr
    r = run_cli("demo", "-o", tmp_path / "taken")
    assert r.returncode == 1 and one_line(r) and "a file of that name is in the way" in r.stderr, r.stderr


def test_points_beyond_float32_compare_without_warnings(tmp_path):
    # casting them for OpenCV printed two "overflow encountered in cast" lines on stderr
    path = tmp_path / "big.txt"
    vf.save_points(path, vf.Ellipse((0, 0), (1e40, 5e39), 0.3).sample(40))
    r = run_cli("compare", path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert "beyond its range" in r.stdout
