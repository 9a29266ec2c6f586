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
``experiments``, ``bench`` and ``cli``. This module only gathers the public API.
"""

from ._version import __version__ as __version__
from .cross_check import CrossCheck, crosscheck, crosscheck_table
from .detection import Detection, detect
from .drawing import render
from .errors import ConicError, DrawError, FitError, ImageError, ParameterError, PointFileError, VisionfitError
from .fitting import (
                     INVARIANT_METHODS,
                     METHODS,
                     PARAMETERS,
                     RECOMMENDED_METHOD,
                     STUDY_METHODS,
                     FitResult,
                     fit,
                     fit_many,
                     kcr_bound,
)
from .geometry import Conic, Ellipse, change_axes, ellipse_points, perturb, rotate, translate
from .io import load_points, read_image, save_image, save_points

__all__ = [
    "Conic",
    "ConicError",
    "CrossCheck",
    "Detection",
    "DrawError",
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
    "change_axes",
    "crosscheck",
    "crosscheck_table",
    "detect",
    "ellipse_points",
    "fit",
    "fit_many",
    "kcr_bound",
    "load_points",
    "perturb",
    "read_image",
    "render",
    "rotate",
    "save_image",
    "save_points",
    "translate",
]
