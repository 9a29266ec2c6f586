"""scripts/detect_unseen.py: a wrong picture name is one line on stderr and exit 2, before any work."""

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "detect_unseen.py"


@pytest.mark.parametrize("spec, says", [("skimage:nope", "scikit-image has no picture 'nope'"),
                                        ("missing.png", "no such picture"),
                                        ("skimage:coins@x", "positive number"),
                                        ("skimage:coins@-2", "positive number"),
                                        ("junk.png", "cannot read")])
def test_a_wrong_picture_is_one_clear_line(tmp_path, spec, says):
    (tmp_path / "junk.png").write_text("not an image")
    done = subprocess.run([sys.executable, str(SCRIPT), "--data", str(tmp_path), "--out", str(tmp_path / "out"), spec],
                          check=False, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    errors = [line for line in done.stderr.splitlines() if line.startswith("detect_unseen:")]
    assert len(errors) == 1 and says in errors[0] and "Traceback" not in done.stderr
    assert not list((tmp_path / "out").glob("*.png"))
