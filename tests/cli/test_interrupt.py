"""Ctrl-C sent to a real ``python -m visionfit``: at start-up, during the imports, during the work.

Every time: "visionfit: interrupted" on stderr, exit status 130, no traceback, and no
partial file left behind. (A SIGINT that arrives while the Python interpreter itself
is still initialising, before the first line of visionfit runs, is Python's to handle.)
"""

import os
import re
import signal
import subprocess
import sys
import threading
import time

import cv2
import pytest

from tests.conftest import ROOT, SAMPLES

GLASS = SAMPLES / "images" / "glass_rim.png"


def start(*args, importtime=False, cwd=None):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    flags = ["-X", "importtime"] if importtime else []
    return subprocess.Popen([sys.executable, *flags, "-m", "visionfit", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=cwd)


def finish(proc):
    _, err = proc.communicate(timeout=120)
    err = "\n".join(line for line in err.splitlines() if not line.startswith("import time:"))
    return proc.returncode, err.strip()


def mapped(pid: int, library: str) -> bool:
    try:
        with open(f"/proc/{pid}/maps") as fh:
            return library in fh.read()
    except OSError:
        return False


def wait_for(proc, condition, timeout=60.0):
    end = time.monotonic() + timeout
    while not condition() and proc.poll() is None and time.monotonic() < end:
        time.sleep(0.001)
    assert proc.poll() is None, "the command ended before the moment to interrupt it"


def interrupt_when_line(proc, pattern):
    """Send SIGINT as soon as stderr shows a line matching ``pattern``; return the rest of stderr."""
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if re.search(pattern, line):
            proc.send_signal(signal.SIGINT)
            break


@pytest.mark.parametrize("module", ["visionfit", "visionfit.cli"])
def test_right_after_start(module):
    # -X importtime reports each module as its import ends: the signal comes the moment the
    # package (or its CLI) has been imported, before main's own handling was ever reached
    for _ in range(3):
        proc = start("detect", GLASS, importtime=True)
        interrupt_when_line(proc, rf"\|\s+{re.escape(module)}$")
        status, err = finish(proc)
        assert (status, err) == (130, "visionfit: interrupted")


@pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="needs /proc")
@pytest.mark.parametrize("library", ["numpy", "cv2"])
def test_during_the_imports(library):
    proc = start("detect", GLASS)
    wait_for(proc, lambda: mapped(proc.pid, library))
    proc.send_signal(signal.SIGINT)
    assert finish(proc) == (130, "visionfit: interrupted")


@pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="needs /proc")
@pytest.mark.parametrize("jobs", ["1", "2"])
def test_during_the_experiments_no_partial_file_is_left(tmp_path, jobs):
    out = tmp_path / "results"
    proc = start("experiments", "all", "-o", out, "--jobs", jobs)
    wait_for(proc, lambda: any((out / "figures").glob("*.png")))
    threading.Event().wait(0.3)                        # in the middle of writing figures
    proc.send_signal(signal.SIGINT)
    assert finish(proc) == (130, "visionfit: interrupted")
    files = [p for p in out.rglob("*") if p.is_file()]
    assert files and not [p for p in files if p.name.endswith(".part")]
    for p in files:                                    # every file there is whole
        if p.suffix == ".png":
            assert cv2.imread(str(p)) is not None, p
        else:
            assert p.read_text(encoding="utf-8").endswith("\n"), p


SWALLOWED = """
import os, signal, sys, time
import visionfit.cli as cli
import visionfit.cli.parser as parser

def start_up(signum, frame):
    raise SystemExit("the start-up handler should have been replaced")
start_up.visionfit_start_up = True
signal.signal(signal.SIGINT, start_up)          # as visionfit/__init__ leaves it for the command line

class Finaliser:
    def __del__(self):
        os.kill(os.getpid(), signal.SIGINT)     # Ctrl-C while Python runs a finaliser: it swallows the error

def work(argv):
    Finaliser()
    end = time.monotonic() + 20
    while time.monotonic() < end:
        pass
    return 0

parser.run = work
sys.exit(cli.main([]))
"""


def test_a_ctrl_c_swallowed_by_a_finaliser_still_ends_the_run():
    started = time.monotonic()
    r = subprocess.run([sys.executable, "-c", SWALLOWED], capture_output=True, text=True, timeout=60,
                       env={**os.environ, "PYTHONPATH": str(ROOT)}, check=False)
    assert (r.returncode, r.stderr.strip()) == (130, "visionfit: interrupted")
    assert time.monotonic() - started < 15                 # raised again, not left until the work ends


TURNED = """
import os, signal, sys
import visionfit.cli as cli
import visionfit.cli.parser as parser

def start_up(signum, frame):
    raise SystemExit("the start-up handler should have been replaced")
start_up.visionfit_start_up = True
signal.signal(signal.SIGINT, start_up)

def work(argv):
    try:
        os.kill(os.getpid(), signal.SIGINT)
        signal.pause()
    except KeyboardInterrupt:      # as pybind11's argument conversion does with it
        raise TypeError("incompatible function arguments") from None
    return 0

parser.run = work
sys.exit(cli.main([]))
"""


def test_a_ctrl_c_an_extension_turned_into_another_error_is_still_an_interrupt():
    r = subprocess.run([sys.executable, "-c", TURNED], capture_output=True, text=True, timeout=60,
                       env={**os.environ, "PYTHONPATH": str(ROOT)}, check=False)
    assert (r.returncode, r.stderr.strip()) == (130, "visionfit: interrupted")


def test_an_error_without_a_ctrl_c_is_not_taken_for_one():
    code = TURNED.replace("os.kill(os.getpid(), signal.SIGINT)\n        signal.pause()",
                          "raise KeyboardInterrupt")
    code = code.replace("signal.signal(signal.SIGINT, start_up)", "")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env={**os.environ, "PYTHONPATH": str(ROOT)}, check=False)
    assert r.returncode == 1 and "TypeError" in r.stderr
