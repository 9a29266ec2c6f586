"""Geometry: the shapes every other room works with.

Conics and ellipses (:class:`~visionfit.Conic`, :class:`~visionfit.Ellipse`) with
their conversions to OpenCV and scikit-image, the algebra of conic coefficients,
classification and geometry of arrays of conics at once, exact orthogonal
distances to ellipses and hyperbolas, the exact overlap (IoU) of two ellipses, and
point sets made and moved (points on an ellipse, translation, rotation, noise).

Rooms it may import: none (only the base modules ``errors`` and ``_arrays``).
"""

from .conics import Conic, Ellipse
from .points import change_axes, ellipse_points, perturb, rotate, translate

__all__ = ["Conic", "Ellipse", "change_axes", "ellipse_points", "perturb", "rotate", "translate"]
