"""scripts/bench_fit_runs.py tabulates bench_fit's speed targets over fresh processes."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
import bench_fit_runs  # noqa: E402

sys.path.pop(0)

REPORT = """## Latency per call

| fitzgibbon | 24 us (3.6x / 4.2x) |

## Targets

| target | bound | measured | |
|---|---|---|---|
| `fit(pts20, "fitzgibbon")` / cv2.fitEllipseDirect | at most 8x | 9.29x | **missed** |
| cv2.fitEllipseDirect loop / `fit_many` with the columns read | at least 2x | 2.39x | met |
"""


def test_the_targets_rows_are_read_with_their_bounds():
    rows = bench_fit_runs.targets(REPORT)
    assert rows == {'`fit(pts20, "fitzgibbon")` / cv2.fitEllipseDirect': ("at most 8x", 9.29),
                    "cv2.fitEllipseDirect loop / `fit_many` with the columns read": ("at least 2x", 2.39)}


def test_the_median_decides_and_the_runs_meeting_each_bound_are_counted():
    label = '`fit(pts20, "fitzgibbon")` / cv2.fitEllipseDirect'
    runs = [{label: ("at most 8x", v)} for v in (9.3, 4.2, 7.5)]
    row = bench_fit_runs.table(runs).splitlines()[2]
    assert "| 7.50x | 4.20x | 9.30x | 2 of 3 | met |" in row


def test_quick_runs_in_fresh_processes_give_every_speed_target(capsys):
    assert bench_fit_runs.main(["--runs", "2", "--quick"]) == 0
    out = capsys.readouterr().out
    assert "over 2 fresh processes" in out
    assert out.count(" of 2 |") == 6
