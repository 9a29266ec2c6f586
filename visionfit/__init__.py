"""visionfit: find ellipses in images and fit ellipses to point sets, with proof.

The fitting core: :func:`fit` with the study's six methods (:data:`METHODS`),
the :class:`Conic` and :class:`Ellipse` models, point-set input/output,
generation and transforms.
"""

from .conic import Conic
from .crosscheck import CrossCheck, crosscheck
from .draw import render, save_image
from .ellipse import Ellipse
from .errors import ConicError, FitError, PointFileError, VisionfitError
from .fitting import INVARIANT_METHODS, METHODS, RECOMMENDED_METHOD, STUDY_METHODS, FitResult, fit
from .points import (
    ellipse_points,
    load_points,
    perturb,
    rotate,
    save_points,
    translate,
)
from .uncertainty import PARAMETERS, kcr_bound
from .batch import fit_many

__version__ = "0.1.0"

__all__ = [
    "Conic",
    "CrossCheck",
    "crosscheck",
    "render",
    "save_image",
    "ConicError",
    "Ellipse",
    "FitError",
    "FitResult",
    "INVARIANT_METHODS",
    "METHODS",
    "PARAMETERS",
    "PointFileError",
    "RECOMMENDED_METHOD",
    "STUDY_METHODS",
    "VisionfitError",
    "ellipse_points",
    "fit",
    "fit_many",
    "kcr_bound",
    "load_points",
    "perturb",
    "rotate",
    "save_points",
    "translate",
]
