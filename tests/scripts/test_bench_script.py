"""The benchmark script runs end to end in quick mode and writes its report."""

import subprocess
import sys
from pathlib import Path

import visionfit

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "bench_fit.py"


def test_quick_run_writes_every_section(tmp_path):
    out = tmp_path / "bench.md"
    done = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--trials", "2", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    text = out.read_text()
    for heading in ("## Accuracy", "## Latency per call", "## Many fits at once",
                    "## Geometric fit against cv2.fitEllipse", "## Targets"):
        assert heading in text
    for name in (*visionfit.METHODS, "cv2.fitEllipse", "cv2.fitEllipseAMS", "skimage EllipseModel"):
        assert f"| {name} |" in text


def test_geometric_only_run_reports_the_geometric_target(tmp_path):
    out = tmp_path / "geometric.md"
    done = subprocess.run([sys.executable, str(SCRIPT), "--only", "geometric", "--quick", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    text = out.read_text()
    assert "`python scripts/bench_fit.py --only geometric --quick`" in text
    assert "## Geometric fit against cv2.fitEllipse" in text and "## Latency per call" not in text
    assert "| 10000 |" in text
