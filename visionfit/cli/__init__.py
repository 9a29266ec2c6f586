"""The command line: ``visionfit fit | detect | compare | demo | experiments``.

:func:`main` is the entry point. It catches Ctrl-C before anything heavy is
imported (the parser, and through it numpy, OpenCV and SciPy, are imported inside
its guard; before that, ``visionfit/__init__`` has set a start-up handler), so an
interrupt at any moment, start-up included, gives one line ("visionfit:
interrupted") and exit status 130; an error of any kind that escapes after Ctrl-C
was seen is reported as the interrupt (an extension may have turned the
KeyboardInterrupt into, say, a TypeError). A KeyboardInterrupt that Python swallows
(raised inside a finaliser, such as matplotlib's weak-reference callbacks) is
raised again a second later, and not reported as "Exception ignored". :mod:`.parser` builds the
argument parser and turns errors into one line on stderr and an exit status;
:mod:`.commands` and :mod:`.image_commands` carry out the sub-commands;
:mod:`.output` writes their files and standard output.

Rooms it may import: geometry, io, fitting, detection, cross_check, drawing, experiments, studio, batch.
"""

from __future__ import annotations

import os
import signal
import sys

#: Exit status after Ctrl-C (128 + SIGINT), as shells report it.
INTERRUPTED = 130
#: A KeyboardInterrupt that Python swallowed (raised inside a finaliser, where exceptions are
#: only reported) is raised again after this many seconds.
RETRY_SECONDS = 1.0

_seen = {"interrupt": False}


def main(argv=None) -> int:
    """Run the command line with the arguments ``argv`` (default: ``sys.argv[1:]``); return the exit status."""
    try:
        if getattr(signal.getsignal(signal.SIGINT), "visionfit_start_up", False):
            # set by visionfit/__init__ while the command line starts: this process is ours
            signal.signal(signal.SIGINT, _on_interrupt)
            sys.unraisablehook = _unraisable
        os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")   # before OpenCV is first imported
        from .parser import run

        status = run(argv)
        return interrupted() if _seen["interrupt"] else status
    except KeyboardInterrupt:
        return interrupted()
    except Exception:
        # a compiled extension can turn the KeyboardInterrupt raised inside it into another
        # error (pybind11's argument conversion makes it a TypeError): after Ctrl-C, any
        # error is the interrupt's
        if _seen["interrupt"]:
            return interrupted()
        raise


def _on_interrupt(signum, frame):
    """Ctrl-C: KeyboardInterrupt, and once more a second later should this one be swallowed."""
    _seen["interrupt"] = True
    try:
        signal.signal(signal.SIGALRM, _on_interrupt)
        signal.setitimer(signal.ITIMER_REAL, RETRY_SECONDS)
    except (AttributeError, ValueError, OSError):   # no SIGALRM (Windows)
        pass
    raise KeyboardInterrupt


def _unraisable(unraisable) -> None:
    """A Ctrl-C that landed in a finaliser is not reported (it is raised again); the rest are."""
    if not isinstance(unraisable.exc_value, KeyboardInterrupt):
        sys.__unraisablehook__(unraisable)


def _disarm_retry() -> None:
    if getattr(signal.getsignal(getattr(signal, "SIGALRM", 0)), "__name__", "") == "_on_interrupt":
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, signal.SIG_DFL)


def interrupted() -> int:
    """Say that the run was interrupted (once, whatever further Ctrl-Cs come) and give its status."""
    _disarm_retry()
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:    # not the main thread
        previous = None
    try:
        sys.stderr.write("visionfit: interrupted\n")
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    if previous is not None:
        signal.signal(signal.SIGINT, previous)
    return INTERRUPTED


def build_parser():
    """The argument parser (see :func:`visionfit.cli.parser.build_parser`)."""
    from .parser import build_parser as build

    return build()


__all__ = ["build_parser", "main"]
