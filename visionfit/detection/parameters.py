"""The parameters of :func:`~visionfit.detection.pipeline.detect`: defaults and checks.

Every parameter is checked for its type, its length (``thresholds``) and its range
before any work; a bad one is a :class:`~visionfit.ParameterError` that names it.
"""

from __future__ import annotations

import argparse
import math
from numbers import Integral, Real

import numpy as np

from ..errors import ParameterError
from ..fitting.registry import METHODS
from ..io.images import DEFAULT_MAX_PIXELS, check_max_pixels
from .edges import DEFAULT_SIGMA

#: Default parameters of :func:`~visionfit.detection.pipeline.detect` (see its docstring).
DEFAULTS = {
    "min_axis": 4.0,
    "max_axis": None,
    "min_score": 0.66,
    "min_coverage": 0.5,
    "min_contrast": 1.0,
    "fitter": "auto",
    "sigma": DEFAULT_SIGMA,
    "thresholds": None,
    "tolerance": 1.0,
    "angle_tolerance": 20.0,
    "max_rms": 0.5,
    "duplicate_iou": 0.9,
    "correct_blur": True,
    "max_fit_points": 160,
    "max_pixels": DEFAULT_MAX_PIXELS,
    "source": "edges",
    "color": True,
    "threshold": "otsu",
}

#: What ``source`` may name: edge points (Canny, arcs) or thresholded regions' outlines.
SOURCES = ("edges", "regions")

#: The named ``threshold`` rules of ``source="regions"`` (else a gray level in 0..255).
THRESHOLD_RULES = ("otsu", "adaptive")

#: Largest smoothing, pixels.
MAX_SIGMA = 20.0

#: Largest ``tolerance``, pixels: farther than across any image of :data:`DEFAULT_MAX_PIXELS`
#: (the nearest-edge map's reach is worked out from it in floats, which overflow near 1e154).
MAX_TOLERANCE = 1e6

#: (name, lowest, highest, whether the lowest is allowed) of the real-valued parameters.
_RANGES = (
    ("min_axis", 0.0, math.inf, False),
    ("min_score", 0.0, 1.0, True),
    ("min_coverage", 0.0, 1.0, True),
    ("min_contrast", 0.0, math.inf, True),
    ("sigma", 0.0, MAX_SIGMA, True),
    ("tolerance", 0.0, MAX_TOLERANCE, False),
    ("max_rms", 0.0, math.inf, False),
    ("duplicate_iou", 0.0, 1.0, True),
)


def check_parameters(params: dict) -> dict:
    """All of :func:`detect`'s parameters, checked, with the defaults filled in; the angle
    tolerance in radians.

    Raises
    ------
    ParameterError
        For an unknown parameter, or one of the wrong type, length or range (NaN included),
        naming it.

    Examples
    --------
    >>> check_parameters({"thresholds": [2, 5]})["thresholds"]
    (2.0, 5.0)
    """
    unknown = set(params) - set(DEFAULTS)
    if unknown:
        raise ParameterError(f"unknown detect parameters {sorted(unknown)}; known: {sorted(DEFAULTS)}")
    p = {**DEFAULTS, **params}
    for name, lowest, highest, closed in _RANGES:
        p[name] = _in_range(name, p[name], lowest, highest, closed)
    if p["max_axis"] is not None:
        p["max_axis"] = _in_range("max_axis", p["max_axis"], 0.0, math.inf, False)
        if p["max_axis"] < p["min_axis"]:
            raise ParameterError(f"max_axis ({p['max_axis']}) is smaller than min_axis ({p['min_axis']})")
    angle = _number("angle_tolerance", p["angle_tolerance"])
    if not 0 < angle < 90:
        raise ParameterError(f"angle_tolerance must be in (0, 90) degrees, got {p['angle_tolerance']!r}")
    p["angle_tolerance"] = math.radians(angle)
    p["fitter"] = _fitter(p["fitter"])
    p["thresholds"] = _thresholds(p["thresholds"])
    if not isinstance(p["correct_blur"], (bool, np.bool_)):
        raise ParameterError(f"correct_blur must be True or False, got {p['correct_blur']!r}")
    p["correct_blur"] = bool(p["correct_blur"])
    p["max_fit_points"] = _integer_at_least("max_fit_points", p["max_fit_points"], 5)
    p["max_pixels"] = check_max_pixels(p["max_pixels"])
    _check_region_parameters(p)
    return p


def _check_region_parameters(p: dict) -> None:
    """``source``, ``color`` and ``threshold`` checked in place (the threshold as a rule name or a float)."""
    if not isinstance(p["source"], str) or p["source"] not in SOURCES:
        raise ParameterError(f"unknown source {p['source']!r}; choose one of {', '.join(SOURCES)}")
    if not isinstance(p["color"], (bool, np.bool_)):
        raise ParameterError(f"color must be True or False, got {p['color']!r}")
    p["color"] = bool(p["color"])
    value = p["threshold"]
    if isinstance(value, str):
        if value not in THRESHOLD_RULES:
            raise ParameterError(f"unknown threshold {value!r}; choose otsu, adaptive or a gray level in [0, 255]")
        return
    p["threshold"] = _in_range("threshold", value, 0.0, 255.0, True)


def _number(name: str, value) -> float:
    """``value`` as a finite float; a ParameterError naming ``name`` for anything else
    (strings and booleans included)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Real):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    try:
        v = float(value)
    except OverflowError:                # an int beyond the float range
        v = math.inf
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    return v


def _in_range(name: str, value, lowest: float, highest: float, closed: bool) -> float:
    v = _number(name, value)
    if v > highest or v < lowest or (v == lowest and not closed):
        low = f"[{lowest:g}" if closed else f"({lowest:g}"
        which = "positive" if (lowest, highest, closed) == (0.0, math.inf, False) else f"in {low}, {highest:g}]"
        raise ParameterError(f"{name} must be {which}, got {value!r}")
    return v


def _integer_at_least(name: str, value, least: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Integral) or value < least:
        raise ParameterError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


def _fitter(value) -> str:
    if not isinstance(value, str) or (value not in METHODS and value != "auto"):
        raise ParameterError(f"unknown fitter {value!r}; choose auto or one of {', '.join(METHODS)}")
    return value


def _thresholds(value):
    """None, or (low, high) as two finite floats with 0 <= low <= high and high > 0 (detections'
    contrast is measured in units of the high threshold)."""
    if value is None:
        return None
    if not isinstance(value, (tuple, list, np.ndarray)) or getattr(value, "ndim", 1) != 1 or len(value) != 2:
        raise ParameterError(f"thresholds must be None or a pair (low, high) of numbers, got {value!r}")
    low, high = (_number("thresholds", v) for v in value)
    if not 0 <= low <= high or high == 0:
        raise ParameterError(f"thresholds must be 0 <= low <= high with high > 0, got {value!r}")
    return low, high


#: The detect parameters the command lines (``detect``, ``compare``, ``batch``) and the studio set.
COMMAND_LINE_PARAMETERS = ("fitter", "min_score", "min_axis", "max_axis", "sigma", "source", "threshold", "color")


def add_detect_options(parser) -> None:
    """Add ``--fitter``, ``--min-score``, ``--min-axis``, ``--max-axis``, ``--sigma``,
    ``--source`` (and ``--regions``), ``--threshold`` and ``--color`` (and ``--gray``) to an argparse parser;
    :func:`given_parameters` reads them back."""
    parser.add_argument("--fitter", choices=("auto", *METHODS),
                        help=f"final fitter (default {DEFAULTS['fitter']}: geometric for partly covered "
                             "ellipses, fitzgibbon for complete ones)")
    parser.add_argument("--min-score", type=float,
                        help=f"smallest supported fraction of the perimeter (default {DEFAULTS['min_score']:g})")
    parser.add_argument("--min-axis", type=float,
                        help=f"smallest semi-minor axis in pixels (default {DEFAULTS['min_axis']:g})")
    parser.add_argument("--max-axis", type=float, help="largest semi-major axis in pixels (default: image size)")
    parser.add_argument("--sigma", type=float,
                        help=f"Gaussian smoothing before the gradient, pixels (default {DEFAULTS['sigma']:g})")
    parser.add_argument("--source", choices=SOURCES,
                        help="what the ellipses are fitted to: edges (default) or the outlines of thresholded "
                             "regions (blobs, ragged outlines)")
    parser.add_argument("--regions", dest="source", action="store_const", const="regions",
                        help="the same as --source regions")
    parser.add_argument("--threshold", type=threshold_option, metavar="otsu|adaptive|LEVEL",
                        help="with --regions: otsu (default), adaptive, or a gray level 0..255 of the image "
                             "stretched to its own range")
    edges = parser.add_mutually_exclusive_group()
    edges.add_argument("--color", action="store_const", const=True,
                       help="colour edges (gray and colour differences) on colour images: the default")
    edges.add_argument("--gray", dest="color", action="store_const", const=False,
                       help="gray edges only, on colour images too (their BT.601 luma)")


def threshold_option(text: str):
    """An argparse type: ``otsu``, ``adaptive`` or a number (its range is checked with the others).

    Examples
    --------
    >>> threshold_option("otsu"), threshold_option("120")
    ('otsu', 120.0)
    """
    if text in THRESHOLD_RULES:
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected otsu, adaptive or a gray level 0..255, got {text!r}") from None


def given_parameters(args) -> dict:
    """The detect parameters set on a command line parsed with :func:`add_detect_options`
    (the others keep detect's defaults)."""
    return {name: getattr(args, name) for name in COMMAND_LINE_PARAMETERS if getattr(args, name, None) is not None}
