"""visionfit: find ellipses in images and fit ellipses to point sets, with proof.

The fitting core: :func:`fit` with the study's six methods (:data:`METHODS`),
the :class:`Conic` and :class:`Ellipse` models, point-set input/output,
generation and transforms; and :func:`detect`, the ellipses in an image.
"""

from .conic import Conic
from .crosscheck import CrossCheck, crosscheck
from .draw import render, save_image
from .detect import Detection, detect
from .ellipse import Ellipse
from .errors import ConicError, FitError, ImageError, ParameterError, PointFileError, VisionfitError
from .fitting import INVARIANT_METHODS, METHODS, FitResult, fit
from .points import (
    ellipse_points,
    load_points,
    perturb,
    rotate,
    save_points,
    translate,
)

__version__ = "0.1.0"

__all__ = [
    "Conic",
    "CrossCheck",
    "crosscheck",
    "render",
    "save_image",
    "ConicError",
    "Detection",
    "Ellipse",
    "FitError",
    "FitResult",
    "ImageError",
    "INVARIANT_METHODS",
    "METHODS",
    "ParameterError",
    "PointFileError",
    "VisionfitError",
    "detect",
    "ellipse_points",
    "fit",
    "load_points",
    "perturb",
    "rotate",
    "save_points",
    "translate",
]
