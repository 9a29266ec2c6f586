"""The benchmark script runs end to end in quick mode and writes its report."""

import subprocess
import sys
from pathlib import Path

import visionfit

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "bench_fit.py"


def _report(tmp_path, *args) -> str:
    """The report of a run of the script with ``args``, which must succeed."""
    out = tmp_path / "bench.md"
    done = subprocess.run([sys.executable, str(SCRIPT), *args, "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return out.read_text()


def test_quick_run_writes_every_section(tmp_path):
    text = _report(tmp_path, "--quick", "--trials", "2")
    for heading in ("## Accuracy", "## Latency per call", "## Many fits at once",
                    "## Geometric fit against cv2.fitEllipse", "## Targets"):
        assert heading in text
    for name in (*visionfit.METHODS, "cv2.fitEllipse", "cv2.fitEllipseAMS", "skimage EllipseModel"):
        assert f"| {name} |" in text


def test_geometric_only_run_times_only_the_geometric_fit(tmp_path):
    text = _report(tmp_path, "--only", "geometric", "--quick", "--cpu-time")
    assert "`python scripts/bench_fit.py --only geometric --quick --cpu-time`" in text
    assert "times are CPU time of the process" in text
    assert "## Geometric fit against cv2.fitEllipse" in text and "## Latency per call" not in text
    assert "| 10000 |" in text


def test_many_only_run_times_only_the_batch(tmp_path):
    text = _report(tmp_path, "--only", "many", "--quick")
    assert "## Many fits at once" in text and "## Latency per call" not in text
    assert "## Geometric fit against cv2.fitEllipse" not in text
    assert "| batched hyper / batched fitzgibbon | at most 2x |" in text
