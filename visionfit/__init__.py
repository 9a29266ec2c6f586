"""visionfit: find ellipses in images and fit ellipses to point sets, with proof.

- Fitting: :func:`fit` with the study's six methods and the statistically better
  ones (:data:`METHODS`), :func:`fit_many`, the accuracy limit :func:`kcr_bound`,
  the :class:`Conic` and :class:`Ellipse` models, point sets
  (:mod:`visionfit.geometry.points`, :mod:`visionfit.io.point_files`).
- Detection: :func:`detect` returns :class:`Detection` objects.
- Proof: :func:`crosscheck` against OpenCV and scikit-image, :func:`render` on the image.

The package is built in rooms, each a sub-package that imports only the rooms
below it (see the README's "Architecture"): ``geometry`` and ``io`` at the bottom,
then ``fitting``, ``detection``, ``cross_check``, ``drawing``, and on top
``experiments``, ``bench`` and ``cli``. This module only gathers the public API,
and lazily (PEP 562): ``import visionfit`` loads no room, and so neither numpy nor
OpenCV, until a name is first used, which keeps the command line's start-up short
and interruptible.
"""

from __future__ import annotations

import os
import signal
import sys


def _imported_to_run_the_command_line() -> bool:
    """Whether this import is ``python -m visionfit`` or the ``visionfit`` script starting."""
    argv0 = sys.argv[0] if sys.argv else ""
    if argv0 == "-m":    # set so while ``python -m`` imports the package
        return "visionfit" in sys.orig_argv or "-mvisionfit" in sys.orig_argv
    return os.path.basename(argv0) == "visionfit"


def _interrupted_at_start_up(signum, frame):
    """Ctrl-C before the command line's own handling is in place: the usual line and status, at once
    (nothing has been written that would need cleaning up)."""
    try:
        os.write(2, b"visionfit: interrupted\n")
    finally:
        os._exit(130)


_interrupted_at_start_up.visionfit_start_up = True   # visionfit.cli.main replaces it by KeyboardInterrupt

if _imported_to_run_the_command_line():   # first of all, so that no Ctrl-C of the start-up shows a traceback
    signal.signal(signal.SIGINT, _interrupted_at_start_up)

import importlib  # noqa: E402  (after the interrupt handling, which must come first)

from ._version import __version__ as __version__  # noqa: E402

#: Every public name and the module it comes from.
_SOURCES = {
    "CrossCheck": "cross_check", "crosscheck": "cross_check", "crosscheck_table": "cross_check",
    "Detection": "detection", "detect": "detection",
    "detect_many": "batch",
    "render": "drawing",
    **dict.fromkeys(("ConicError", "DrawError", "FitError", "ImageError", "ParameterError", "PointFileError",
                     "RecordError", "VisionfitError"), "errors"),
    **dict.fromkeys(("INVARIANT_METHODS", "METHODS", "PARAMETERS", "RECOMMENDED_METHOD", "STUDY_METHODS",
                     "FitResult", "fit", "fit_many", "kcr_bound"), "fitting"),
    **dict.fromkeys(("Conic", "Ellipse", "change_axes", "ellipse_points", "perturb", "rotate", "translate"),
                    "geometry"),
    **dict.fromkeys(("DEFAULT_MAX_PIXELS", "load_points", "read_image", "sample_path", "save_image", "save_points"),
                    "io"),
}

#: The sub-packages, importable as attributes too (``visionfit.cross_check.crosscheck_table``).
_ROOMS = ("geometry", "io", "fitting", "detection", "cross_check", "drawing", "experiments", "bench", "studio",
          "batch", "cli")

__all__ = [
    "DEFAULT_MAX_PIXELS",
    "INVARIANT_METHODS",
    "METHODS",
    "PARAMETERS",
    "RECOMMENDED_METHOD",
    "STUDY_METHODS",
    "Conic",
    "ConicError",
    "CrossCheck",
    "Detection",
    "DrawError",
    "Ellipse",
    "FitError",
    "FitResult",
    "ImageError",
    "ParameterError",
    "PointFileError",
    "RecordError",
    "VisionfitError",
    "change_axes",
    "crosscheck",
    "crosscheck_table",
    "detect",
    "detect_many",
    "ellipse_points",
    "fit",
    "fit_many",
    "kcr_bound",
    "load_points",
    "perturb",
    "read_image",
    "render",
    "rotate",
    "sample_path",
    "save_image",
    "save_points",
    "translate",
]


def __getattr__(name: str):
    """Import the room that holds ``name`` on first use (PEP 562)."""
    if name in _ROOMS:
        return importlib.import_module(f".{name}", __name__)
    room = _SOURCES.get(name)
    if room is None:
        raise AttributeError(f"module 'visionfit' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{room}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__) | set(_ROOMS))
