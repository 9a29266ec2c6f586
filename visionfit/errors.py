"""Exceptions raised by visionfit.

Every error that bad input can cause is a :class:`VisionfitError`; the CLI turns
them into one line on stderr and a non-zero exit status.
"""


class VisionfitError(Exception):
    """Base class of every error visionfit raises on purpose."""


class FitError(VisionfitError, ValueError):
    """The points cannot be fitted: wrong shape, too few distinct points,
    non-finite values, collinear data, or a numerically hopeless input."""


class PointFileError(VisionfitError, ValueError):
    """A point file is missing, unreadable or not in a supported format."""


class ConicError(VisionfitError, ValueError):
    """A conic was asked for something it does not have, such as the centre of a
    parabola or the ellipse of a hyperbola."""


class ImageError(VisionfitError, ValueError):
    """An image is missing, unreadable, not an image, or an array of the wrong
    shape, dtype or content (empty, NaN-filled) to detect ellipses in."""


class ParameterError(VisionfitError, ValueError):
    """A detection parameter is out of its range or of the wrong type."""


class DrawError(VisionfitError, ValueError):
    """The image or the things to draw cannot be rendered or written."""


class RecordError(VisionfitError, ValueError):
    """A saved record (the dict of a Detection or a FitResult, as their ``to_dict`` make, or
    its JSON) is not one: a key missing, a value of the wrong type or shape."""
