"""Point sets and options checked before any fit: shape, numbers, size, position; the iterative
fits' numeric options and ``normalize`` (the error contract's first half)."""

from __future__ import annotations

import math
from numbers import Integral, Real

import numpy as np

from ..errors import FitError
from .geometric import rms_radius

#: Points farther from the origin than this many times their spread (RMS radius) are not
#: fitted in raw coordinates, by fit and fit_many alike. Measured by
#: scripts/raw_offset_error.py (noise-free and noisy points, full and quarter arcs, thin and
#: moderate ellipses), the raw algebraic fits keep the centre and semi-axes to 5e-8 of the
#: major semi-axis up to this ratio; the error grows about as the square of the ratio (at
#: most 2e-12 at 10, 4e-10 at 100, 6e-7 at 3,000, 6e-6 at 10,000, 4e-4 at 100,000).
MAX_RAW_OFFSET_RATIO = 1e3

#: The worst relative error of the raw fits measured up to :data:`MAX_RAW_OFFSET_RATIO`.
RAW_ERROR_AT_GUARD = 5e-8

#: Largest coordinate magnitude accepted (squares and products must stay finite).
MAX_COORDINATE = 1e50

#: Smallest RMS radius a raw-coordinate algebraic fit accepts (its quartic terms would underflow).
MIN_RAW_RADIUS = 1e-60

#: paton's constraint ||a|| = 1 weighs the coefficients of x^2, x and 1 alike, so its raw
#: answer depends on the points' scale, not only on their offset. Measured by
#: scripts/paton_scale_error.py (noise-free arcs, offsets up to the guard's), the error of its
#: centre and semi-axes grows as 1 / radius^2 below an RMS radius of 1 (2e-8 at 1e-3 near the
#: origin, 3e-6 at 1e-4, 5e-2 at 1e-6) and it turns to hyperbolas once coordinates reach
#: about 5e13 (fine to 1e12 and below). Outside (RMS radius, largest |coordinate|) below,
#: paton refuses raw coordinates.
PATON_RAW_RADIUS = (1e-3, 1e12)

#: Points whose second singular value (centred) is below this fraction of the first are collinear.
COLLINEAR_TOL = 1e-10


def is_complex(points) -> bool:
    """Whether the points hold complex numbers (which a float conversion would truncate)."""
    try:
        return bool(np.iscomplexobj(points))
    except (TypeError, ValueError):
        return False


def has_masked_values(points) -> bool:
    """Whether the points are a masked array with masked values (which a float conversion would keep)."""
    return np.ma.isMaskedArray(points) and bool(np.ma.getmaskarray(points).any())


def as_points(points) -> np.ndarray:
    """Validate a point set and return it as a float (N, 2) array.

    An (N, 1, 2) array, the shape of an OpenCV contour from ``cv2.findContours``,
    is taken as its N points.
    """
    if has_masked_values(points):
        raise FitError(f"the points are a masked array with {int(np.ma.getmaskarray(points).sum())} masked "
                       "values, which a fit would use as they are; drop those points first "
                       "(points[~points.mask.any(axis=1)])")
    if is_complex(points):
        raise FitError("points must be real numbers, got complex values")
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise FitError(f"points must be numbers in an (N, 2) array: {exc}") from None
    if arr.ndim == 3 and arr.shape[1:] == (1, 2):     # an OpenCV contour (cv2.findContours)
        arr = arr.reshape(-1, 2)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise FitError(f"points must have shape (N, 2) (or (N, 1, 2), an OpenCV contour), got {arr.shape}")
    if arr.shape[0] == 0:
        raise FitError("no points given")
    if not np.all(np.isfinite(arr)):
        raise FitError("points contain NaN or infinity")
    if np.max(np.abs(arr)) > MAX_COORDINATE:
        raise FitError(f"coordinates beyond +-{MAX_COORDINATE:g} cannot be fitted; rescale the points")
    return arr


def _count_distinct(pts: np.ndarray) -> int:
    return int(np.unique(pts[:, 0] + 1j * pts[:, 1]).size)


def check_fittable(pts: np.ndarray) -> tuple[np.ndarray, float]:
    """Reject point sets no conic fit can use; return (centroid, RMS radius)."""
    distinct = _count_distinct(pts[:: max(1, len(pts) // 64)])
    if distinct < 5:
        distinct = _count_distinct(pts)
    if distinct < 5:
        raise FitError(f"an ellipse needs at least 5 distinct points, got {distinct}")
    centroid = pts.mean(axis=0)
    centred = pts - centroid
    radius = rms_radius(centred)
    sv = np.linalg.svd(centred / radius, compute_uv=False)
    if sv[1] <= COLLINEAR_TOL * sv[0]:
        raise FitError("the points are collinear: no ellipse passes through them")
    return centroid, radius


def paton_raw_unclear(offset, radius):
    """Whether paton in raw coordinates is outside :data:`PATON_RAW_RADIUS` (floats or arrays)."""
    return (radius < PATON_RAW_RADIUS[0]) | (offset + radius > PATON_RAW_RADIUS[1])


def _offset_guard(method: str, centroid, radius, called: str | None = None) -> None:
    """Refuse a raw-coordinate fit by ``method`` that rounding would spoil.

    ``called`` is the method the user called when ``method`` only gives its start.
    """
    who = method if called in (None, method) else f"{called}: its {method} start"
    if radius < MIN_RAW_RADIUS:
        raise FitError(f"{who}: the points spread only {radius:.3g}; a fit in raw coordinates "
                       "would underflow; pass normalize=True")
    offset = float(np.hypot(*centroid))
    if method == "paton" and paton_raw_unclear(offset, radius):
        low, high = PATON_RAW_RADIUS
        raise FitError(f"{who}: the points spread {radius:.3g} at {offset:.3g} from the origin; in raw "
                       f"coordinates paton's answer depends on their scale unless they spread at least "
                       f"{low:g} and stay within {high:g} of the origin; pass normalize=True")
    if offset > MAX_RAW_OFFSET_RATIO * radius:
        raise FitError(
            f"{who}: the points lie {offset:.3g} from the origin, {offset / radius:.3g} times their "
            f"spread ({radius:.3g}); in raw coordinates beyond {MAX_RAW_OFFSET_RATIO:g} times "
            f"rounding would cost more than {RAW_ERROR_AT_GUARD:g} of the shape; pass normalize=True"
        )


#: The iterative fits' numeric options: (least value, whether it is allowed, whole numbers only).
#: sampson's tolerances go to MINPACK's Levenberg-Marquardt, which needs them at least the
#: machine epsilon, and its max_iter at least 1.
_OPTION_RANGES = {"xtol": (0.0, True, False), "ftol": (0.0, True, False), "max_iter": (0, True, True),
                  "max_axis_ratio": (0.0, False, False), "sigma": (0.0, True, False)}
_SAMPSON_LEAST = {"xtol": float(np.finfo(float).eps), "ftol": float(np.finfo(float).eps), "max_iter": 1}


def check_options(method: str, options: dict) -> None:
    """A :class:`FitError` naming the option for a numeric option of an iterative fit that is
    of the wrong type (booleans and strings included), NaN, infinite or out of its range
    (jeffreys' ``sigma`` may also be None: estimated).

    Examples
    --------
    >>> check_options("geometric", {"xtol": 1e-8, "max_iter": 50})
    >>> check_options("geometric", {"max_iter": 2.5})
    Traceback (most recent call last):
    ...
    visionfit.errors.FitError: geometric: max_iter must be a whole number >= 0, got 2.5
    """
    for name, value in options.items():
        if name not in _OPTION_RANGES or (name == "sigma" and value is None):
            continue
        least, closed, whole = _OPTION_RANGES[name]
        if method == "sampson" and name in _SAMPSON_LEAST:
            least, closed = _SAMPSON_LEAST[name], True
        if not _option_in_range(value, least, closed, whole):
            what = "a whole number" if whole else "a finite number"
            raise FitError(f"{method}: {name} must be {what} {'>=' if closed else '>'} {least:g}, got {value!r}")


def _option_in_range(value, least, closed: bool, whole: bool) -> bool:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Integral if whole else Real):
        return False
    if whole:
        return value > least or (closed and value == least)
    v = float(value)
    return math.isfinite(v) and (v > least or (closed and v == least))


def check_normalize(normalize) -> None:
    """A :class:`FitError` unless ``normalize`` is None, True or False (a string such as "no" is true)."""
    if not (normalize is None or normalize is True or normalize is False or isinstance(normalize, np.bool_)):
        raise FitError(f"normalize must be True, False or None, got {normalize!r}")
