import math
import os
import subprocess
import sys
import threading

import numpy as np
import pytest

import visionfit as vf
from tests.conftest import ROOT, SAMPLES
from visionfit.geometry.points import change_axes
from visionfit.io.point_files import parse_points

STUDY_SETS = {"ptsfig2_2": 10, "ptsinv1": 8, "ptsinv2": 8, "ptsesp1": 20, "ptsesp2": 10,
              "ptsexcen1": 10, "ptsexcen2": 10, "ptsruido1a": 32, "ptsruido2a": 13}


@pytest.mark.parametrize("name, n", sorted(STUDY_SETS.items()))
def test_the_study_sets_ship_and_load(name, n):
    pts = vf.load_points(SAMPLES / "points" / f"{name}.txt")
    assert pts.shape == (n, 2)


def test_round_trip_study_format_and_csv(tmp_path, rng):
    pts = rng.normal(0, 10, (17, 2))
    vf.save_points(tmp_path / "p.txt", pts)
    assert (tmp_path / "p.txt").read_text().splitlines()[0] == "17"
    np.testing.assert_allclose(vf.load_points(tmp_path / "p.txt"), pts, atol=1e-6)
    vf.save_points(tmp_path / "p.csv", pts)
    np.testing.assert_array_equal(vf.load_points(tmp_path / "p.csv"), pts)


def test_plain_two_column_variants():
    assert parse_points("1 2\n3 4\n5 6\n").tolist() == [[1, 2], [3, 4], [5, 6]]
    assert parse_points("x;y\n1;2\n3;4\n").tolist() == [[1, 2], [3, 4]]
    assert parse_points("# comment\n1, 2\n\n3,4\n").tolist() == [[1, 2], [3, 4]]


@pytest.mark.parametrize("text, message", [
    ("", "no points"),
    ("3\n1 2\n3 4\n", "says 3 points but 2 follow"),
    ("2\n1 2\n3 x\n", "not a number"),
    ("2.5\n1 2\n", "not a whole number"),
    ("1 2 3\n4 5 6\n", "expected two numbers"),
    ("1 nan\n2 3\n", "NaN or infinity"),
])
def test_malformed_point_files(text, message):
    with pytest.raises(vf.PointFileError, match=message):
        parse_points(text)


def test_unreadable_files(tmp_path):
    with pytest.raises(vf.PointFileError, match="cannot read"):
        vf.load_points(tmp_path / "missing.txt")
    (tmp_path / "bin.txt").write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    with pytest.raises(vf.PointFileError, match="not a text file"):
        vf.load_points(tmp_path / "bin.txt")
    with pytest.raises(vf.PointFileError, match="cannot read"):
        vf.load_points(tmp_path)


def test_generated_points_lie_on_the_ellipse_and_noise_is_seeded():
    pts = vf.ellipse_points((1, 2), (5, 3), 0.3, n=40, t_range=(0, math.pi))
    e = vf.Ellipse((1, 2), (5, 3), 0.3)
    assert np.max(e.distance(pts)) < 1e-12
    assert np.allclose(pts[0], e.point_at(0.0)) and np.allclose(pts[-1], e.point_at(math.pi))
    a = vf.ellipse_points((1, 2), (5, 3), n=400, noise=0.5, seed=7)
    b = vf.ellipse_points((1, 2), (5, 3), n=400, noise=0.5, seed=7)
    np.testing.assert_array_equal(a, b)
    resid = a - vf.ellipse_points((1, 2), (5, 3), n=400)
    assert np.std(resid) == pytest.approx(0.5, rel=0.1)


def test_generation_rejects_nonsense():
    with pytest.raises(vf.FitError):
        vf.ellipse_points((0, 0), (2, 1), n=0)
    with pytest.raises(vf.FitError):
        vf.ellipse_points((0, 0), (2, 1), n=5, noise=-1)


def test_transforms():
    p = np.array([[1.0, 0.0], [0.0, 2.0]])
    np.testing.assert_allclose(vf.translate(p, (1, -1)), [[2, -1], [1, 1]])
    np.testing.assert_allclose(vf.rotate(p, math.pi / 2), [[0, 1], [-2, 0]], atol=1e-15)
    np.testing.assert_allclose(vf.rotate(p, math.pi, about=(1, 0)), [[1, 0], [2, -2]], atol=1e-15)
    # the study's change of axes: the new origin at (7, 7), axes turned by pi/4
    q = change_axes([[7.0, 8.0]], (7, 7), math.pi / 4)
    np.testing.assert_allclose(q, [[math.sqrt(0.5), math.sqrt(0.5)]])
    noisy = vf.perturb(np.zeros((1000, 2)), 0.1, seed=1)
    assert np.std(noisy) == pytest.approx(0.1, rel=0.1)


@pytest.mark.parametrize("make", [
    lambda: vf.ellipse_points((0, 0), (2, 1), n="x"), lambda: vf.ellipse_points((0, 0), (2, 1), n=None),
    lambda: vf.ellipse_points((0, 0), (2, 1), n=math.inf), lambda: vf.ellipse_points((0, 0), (2, 1), n=5, noise="x"),
    lambda: vf.ellipse_points((0, 0), (2, 1), n=5, noise=math.inf),
    lambda: vf.translate([[1, 2]], (1, 2, 3)), lambda: vf.translate("abc", (1, 2)),
    lambda: vf.translate([[1, 2, 3]], (1, 2)), lambda: vf.rotate([[1, 2]], "x"),
    lambda: vf.rotate([[1, 2]], math.nan), lambda: vf.rotate([[1, 2]], 1.0, about=None),
    lambda: change_axes([[1, 2]], "origin"), lambda: vf.perturb([[1, 2]], 0.1, seed="x"),
    lambda: vf.perturb([[1, 2]], 0.1, seed=-1), lambda: vf.perturb([[1, 2]], "0.1"),
    lambda: vf.perturb([[1, 2]], math.nan)])
def test_point_set_helpers_say_what_was_wrong(make):
    # these were TypeErrors and ValueErrors of math and numpy (broadcast shapes, SeedSequence, int('x'))
    with pytest.raises(vf.FitError):
        make()


@pytest.mark.parametrize("n", [-1, 2.5, "x", None, True])
def test_ellipse_sample_refuses_what_is_no_number_of_points(n):
    with pytest.raises(vf.ConicError, match="number of points"):
        vf.Ellipse((0, 0), (2, 1), 0).sample(n)
    assert vf.Ellipse((0, 0), (2, 1), 0).sample(np.int64(3)).shape == (3, 2)
    assert vf.Ellipse((0, 0), (2, 1), 0).sample(0).shape == (0, 2)


# --- nothing dropped or misread on load ----------------------------------------------------
@pytest.mark.parametrize("count", ["inf", "1e400", "nan", "-3", "2.0", "+2", "0x2", "2_0"])
def test_a_count_line_that_is_not_a_whole_number_is_an_error_naming_the_line(count):
    with pytest.raises(vf.PointFileError, match=r"<text>:1: the point count .* is not a whole number"):
        parse_points(f"{count}\n1 2\n3 4\n")


def test_a_byte_order_mark_drops_no_point(tmp_path):
    path = tmp_path / "bom.txt"
    path.write_bytes(b"\xef\xbb\xbf1.5 2\n3 4\n5 6\n")
    assert vf.load_points(path).tolist() == [[1.5, 2], [3, 4], [5, 6]]
    path.write_bytes(b"\xef\xbb\xbf2\n1 2\n3 4\n")
    assert vf.load_points(path).tolist() == [[1, 2], [3, 4]]
    assert parse_points("\ufeffx,y\n1,2\n").tolist() == [[1, 2]]


@pytest.mark.parametrize("text, line", [
    ("1 2x\n3 4\n5 6\n", 1),          # was taken for a header: the first point vanished
    ("1_00 2\n3 4\n", 1),             # was read as 100
    ("3 points\n1 2\n3 4\n5 6\n", 1),
    ("x y\n1 2\n3 1_0\n", 3),
    ("# points\n\n1 2\n3 4\n5;6;\n7 8 9\n", 6),
    ("2\n1 2\n0x10 4\n", 3),
])
def test_a_malformed_line_is_an_error_naming_its_number(text, line):
    with pytest.raises(vf.PointFileError, match=f"<text>:{line}: "):
        parse_points(text)


@pytest.mark.parametrize("header", ["x y", "X;Y", "x,y", "col_1, col_2", "points"])
def test_only_a_header_of_words_is_skipped(header):
    assert parse_points(f"{header}\n1 2\n3 4\n").tolist() == [[1, 2], [3, 4]]


def test_numbers_in_plain_decimal_spellings_are_read():
    text = "+1.5 -2.\n.5 1e3\n-1E-3 7\n"
    assert parse_points(text).tolist() == [[1.5, -2.0], [0.5, 1000.0], [-0.001, 7.0]]
    with pytest.raises(vf.PointFileError, match="<text>:2: .*NaN or infinity"):
        parse_points("1 2\n3 1e400\n")


# --- written whole or not at all ------------------------------------------------------------
def test_a_failed_save_leaves_the_previous_file_and_no_partial_one(tmp_path, monkeypatch):
    import errno
    import os

    from visionfit.io import files

    path = tmp_path / "points.txt"
    vf.save_points(path, [[1, 2], [3, 4], [5, 6]])
    before = path.read_bytes()

    def disk_full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(files.os, "fsync", disk_full)
    with pytest.raises(vf.PointFileError, match="disk is full"):
        vf.save_points(path, np.zeros((1000, 2)))
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["points.txt"]


def test_ctrl_c_during_a_save_leaves_no_truncated_file(tmp_path, monkeypatch):
    from visionfit.io import files

    def interrupted(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(files.os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        vf.save_points(tmp_path / "new.csv", np.ones((50, 2)))
    assert list(tmp_path.iterdir()) == []


def _load_in_a_child(path) -> str:
    """What load_points says of ``path``, in a child process that a hang cannot stop the tests with."""
    code = (f"import visionfit as vf\ntry:\n    print(len(vf.load_points({str(path)!r})))\n"
            "except vf.PointFileError as e:\n    print(e)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    return done.stdout


def test_a_named_pipe_nothing_writes_to_is_no_hang(tmp_path):
    # open() of a named pipe waits for a writer: `visionfit fit PIPE` hung until killed
    pipe = tmp_path / "pipe.txt"
    os.mkfifo(pipe)
    assert "no points in the file" in _load_in_a_child(pipe)


def test_a_named_pipe_is_read_as_its_writer_writes(tmp_path):
    pipe = tmp_path / "pipe.txt"
    os.mkfifo(pipe)

    def write():
        while True:
            try:
                pipe.write_text("5\n1 2\n3 4\n5 7\n8 1\n2 9\n")
                return
            except BrokenPipeError:    # a reader that came before this writer had opened, and left
                continue

    writer = threading.Thread(target=write, daemon=True)
    writer.start()
    for _ in range(100):               # a reader sees the data once the writer has the pipe open
        got = _load_in_a_child(pipe).strip()
        if got == "5":
            break
        assert got.endswith("no points in the file")
    assert got == "5"
    writer.join(timeout=10)


@pytest.mark.parametrize("path, message", [(None, "expected the path"), (3, "expected the path"),
                                           ("a\0b.txt", "NUL character"), ("x" * 300, "too long")])
def test_a_path_that_is_no_file_name_is_a_point_file_error(path, message):
    with pytest.raises(vf.PointFileError, match=message):
        vf.load_points(path)


def test_a_bytes_path_is_read(tmp_path):
    vf.save_points(tmp_path / "p.txt", [[1, 2], [3, 4]])
    assert vf.load_points(os.fsencode(tmp_path / "p.txt")).tolist() == [[1, 2], [3, 4]]


@pytest.mark.parametrize("points, message", [([1, 2, 3], "shape"), (np.zeros((4, 3)), "shape"), ("abc", "numbers"),
                                             (None, "shape"), ([[np.nan, 1]], "NaN"), ([[1, 2], [3]], "numbers")])
def test_points_that_no_point_file_can_hold_are_refused_before_writing(tmp_path, points, message):
    # (4, 3) was reshaped into six made-up points; [1, 2, 3] and "abc" were ValueError tracebacks
    with pytest.raises(vf.PointFileError, match=message):
        vf.save_points(tmp_path / "p.txt", points)
    assert not (tmp_path / "p.txt").exists()


def test_a_contour_and_no_points_are_written():
    from visionfit.io.point_files import format_points
    assert format_points(np.array([[[1, 2]], [[3, 4]]])) == "2\n1.000000 2.000000\n3.000000 4.000000\n"
    assert format_points([]) == "0\n"


@pytest.mark.parametrize("path, words", [(None, "expected a file name"), ("", "an empty file name"),
                                         ("a\0b.txt", "NUL character")])
def test_saving_to_no_file_name_is_a_point_file_error(path, words):
    # a TypeError of os.fspath, or a ValueError (embedded null byte) from the write
    with pytest.raises(vf.PointFileError, match=words):
        vf.save_points(path, [[1, 2]])
