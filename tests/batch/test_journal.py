"""results.jsonl: whole lines only, a torn tail cut off, a full disk said in words with nothing torn."""

import errno
import json
import os

import pytest

from visionfit.batch import journal as journal_module
from visionfit.batch.journal import Journal, file_fingerprint, same_file
from visionfit.errors import VisionfitError


def record(name, status="ok"):
    return {"image": name, "status": status, "detections": [], "params_hash": "h", "file": None}


def test_lines_are_appended_whole_and_read_back(tmp_path):
    j = Journal.open(str(tmp_path))
    j.append(record("a.png"))
    j.append(record("b.png", "error"))
    j.close()
    again = Journal.open(str(tmp_path))
    assert again.records == {"a.png": record("a.png"), "b.png": record("b.png", "error")}
    assert (again.lines, again.repaired) == (2, 0)
    again.close()


@pytest.mark.parametrize("tail", [b'{"image": "c.png", "sta', b'{"image": "c.png"}', b"garbage"])
def test_a_torn_tail_is_cut_off(tmp_path, tail):
    j = Journal.open(str(tmp_path))
    j.append(record("a.png"))
    j.close()
    path = tmp_path / "results.jsonl"
    whole = path.read_bytes()
    path.write_bytes(whole + tail)
    again = Journal.open(str(tmp_path))
    assert list(again.records) == ["a.png"] and again.repaired == len(tail)
    again.append(record("b.png"))
    again.close()
    assert path.read_bytes() == whole + (json.dumps(record("b.png")) + "\n").encode()


def test_a_foreign_line_in_the_middle_is_refused_not_deleted(tmp_path):
    path = tmp_path / "results.jsonl"
    path.write_text('{"image": "a.png"}\nsomething else\n{"image": "b.png"}\n')
    with pytest.raises(VisionfitError, match="line 2 is not a visionfit result"):
        Journal.open(str(tmp_path))
    assert path.read_text().count("\n") == 3


def test_a_full_disk_leaves_no_partial_line(tmp_path, monkeypatch):
    j = Journal.open(str(tmp_path))
    j.append(record("a.png"))
    before = (tmp_path / "results.jsonl").read_bytes()
    real_write = os.write

    def half_then_full(fd, data):
        if fd != j._fd:
            return real_write(fd, data)
        if len(data) > 8:
            return real_write(fd, data[:8])
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(journal_module.os, "write", half_then_full)
    with pytest.raises(VisionfitError, match="disk is full.*b.png|b.png.*disk is full"):
        j.append(record("b.png"))
    monkeypatch.undo()
    j.close()
    assert (tmp_path / "results.jsonl").read_bytes() == before
    assert "b.png" not in j.records


def test_compact_keeps_the_last_line_of_each_image(tmp_path):
    j = Journal.open(str(tmp_path))
    for status in ("error", "ok"):
        j.append(record("a.png", status))
    j.append(record("b.png"))
    j.compact()
    j.append(record("c.png"))
    j.close()
    lines = [json.loads(x) for x in (tmp_path / "results.jsonl").read_text().splitlines()]
    assert [(r["image"], r["status"]) for r in lines] == [("a.png", "ok"), ("b.png", "ok"), ("c.png", "ok")]


def test_an_unwritable_output_folder_is_an_error_in_words(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(VisionfitError, match="cannot open the results"):
        Journal.open(str(blocker / "out"))


def test_fingerprints(tmp_path):
    path = tmp_path / "x.png"
    path.write_bytes(b"12345")
    plain, hashed = file_fingerprint(str(path)), file_fingerprint(str(path), content_hash=True)
    assert plain["size"] == 5 and "sha256" not in plain and len(hashed["sha256"]) == 64
    assert same_file(plain, file_fingerprint(str(path)), False)
    assert not same_file(plain, hashed, True), "an old line without a content hash is redone under --hash"
    assert file_fingerprint(str(tmp_path / "missing.png")) is None
    assert same_file(None, None, False) and not same_file(None, plain, False)
