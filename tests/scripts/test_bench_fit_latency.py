"""scripts/bench_fit_latency.py times every closed-form method beside both OpenCV peers."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
bench_fit_latency = pytest.importorskip("bench_fit_latency")
sys.path.pop(0)


def test_a_row_per_size_with_a_ratio_for_each_method(capsys):
    assert bench_fit_latency.main(["--sizes", "20,50", "--methods", "fitzgibbon,hyper", "--rounds", "2"]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith(("| 20 |", "| 50 |"))]
    assert len(rows) == 2
    assert all(row.count("x / ") == 2 and row.count(" us") == 4 for row in rows)


def test_an_unknown_method_is_one_line_on_stderr(capsys):
    assert bench_fit_latency.main(["--methods", "nonesuch", "--rounds", "1"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_general_adds_the_geometric_fits_general_path_beside_its_lean_path(capsys):
    assert bench_fit_latency.main(["--sizes", "20", "--methods", "geometric", "--rounds", "1", "--general"]) == 0
    out = capsys.readouterr().out
    assert "| geometric | geometric, general path |" in out
    row = next(line for line in out.splitlines() if line.startswith("| 20 |"))
    assert row.count("x / ") == 2
