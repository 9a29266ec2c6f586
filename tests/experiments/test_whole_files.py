"""The experiments' tables and reports are written whole or not at all."""

import errno

import pytest

from visionfit import VisionfitError, experiments
from visionfit.experiments import Table
from visionfit.io import files


def test_a_table_that_cannot_be_written_leaves_the_old_one(tmp_path, monkeypatch):
    table = Table("t", "A table", [("a", "a"), ("b", "b")], [{"a": 1.0, "b": 2.0}, {"a": 3.0, "b": 4.0}])
    path = tmp_path / "t.csv"
    table.write_csv(path)
    before = path.read_text()
    assert before.splitlines() == ["a,b", "1.0000,2.0000", "3.0000,4.0000"]

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files.os, "fsync", full)    # the data is written, then the disk fills up
    with pytest.raises(VisionfitError, match="the disk is full"):
        table.write_csv(path)
    assert path.read_text() == before and [p.name for p in tmp_path.iterdir()] == ["t.csv"]


def test_an_interrupted_report_leaves_no_file(tmp_path, monkeypatch):
    def interrupted(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(files.os, "fsync", interrupted)
    with pytest.raises(KeyboardInterrupt):
        experiments.run("invariance", tmp_path / "out", figures=False)
    assert [p for p in (tmp_path / "out").rglob("*") if p.is_file()] == []
