"""visionfit: find ellipses in images and fit ellipses to point sets, with proof.

- Fitting: :func:`fit` with the study's six methods and the statistically better
  ones (:data:`METHODS`), :func:`fit_many`, the accuracy limit :func:`kcr_bound`,
  the :class:`Conic` and :class:`Ellipse` models, point sets (:mod:`visionfit.points`).
- Detection: :func:`detect` returns :class:`Detection` objects.
- Proof: :func:`crosscheck` against OpenCV and scikit-image, :func:`render` on the image.
"""

from .batch import fit_many
from .conic import Conic
from .cross_check import CrossCheck, crosscheck
from .detection import Detection, detect
from .draw import render, save_image
from .ellipse import Ellipse
from .errors import ConicError, FitError, ImageError, ParameterError, PointFileError, VisionfitError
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

__version__ = "0.1.0"

__all__ = [
    "Conic",
    "ConicError",
    "CrossCheck",
    "Detection",
    "Ellipse",
    "FitError",
    "FitResult",
    "ImageError",
    "INVARIANT_METHODS",
    "METHODS",
    "PARAMETERS",
    "ParameterError",
    "PointFileError",
    "RECOMMENDED_METHOD",
    "STUDY_METHODS",
    "VisionfitError",
    "crosscheck",
    "detect",
    "ellipse_points",
    "fit",
    "fit_many",
    "kcr_bound",
    "load_points",
    "perturb",
    "render",
    "rotate",
    "save_image",
    "save_points",
    "translate",
]
