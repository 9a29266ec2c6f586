"""Local contrast: faint ellipses that stand out of their own surroundings.

``min_contrast`` measures an ellipse's edge in units of the image's Canny high threshold,
a global number: on a textured picture the texture raises it, and real ellipses on the
texture fall below it. An edge is visible when it is strong compared with the gradient
*around it*, so the detector searches down to :data:`FAINT_FRACTION` of ``min_contrast``
and keeps an ellipse from that faint range only when its *local contrast*, the median
gradient magnitude on the ellipse over the median magnitude in a band
:data:`BAND` pixels to either side of it, is at least :data:`LOCAL_CONTRAST`. Ellipses
at or above ``min_contrast`` are kept as before.

Measured on the benchmark scenes (``scripts/bench_detect.py``): true ellipses have a local
contrast of 5.8 and more on the textured scenes, while the faint false ones (texture
blobs, letter bowls of text) stay under 3.6.

A filled disc on strong texture (gravel) has texture on one side of its edge only: its
inside is quiet. Pooled over both sides, the band's median then lies near the texture's,
and some such discs measured a local contrast of 4.0-4.7. So a faint ellipse large enough
to have an inside band (semi-minor axis at least :data:`MIN_INSIDE_AXIS`) is also kept
when it stands out of that band alone, :func:`inside_contrast` at least
:data:`INSIDE_CONTRAST`: on the texture family the true discs measure 10.8 and more, the
faint false ones (blobs of texture, both sides textured) at most 6.7.

It imports only the detection room's own edges module.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .edges import image_gradient, magnitude

__all__ = ["BAND", "FAINT_FRACTION", "INSIDE_CONTRAST", "LOCAL_CONTRAST", "MIN_INSIDE_AXIS", "inside_contrast",
           "local_contrast", "locally_contrasted", "sampled"]

#: The faintest ellipses searched for, as a fraction of ``min_contrast``.
FAINT_FRACTION = 0.5

#: Smallest local contrast of an ellipse fainter than ``min_contrast``.
LOCAL_CONTRAST = 5.0

#: Smallest :func:`inside_contrast` of a faint ellipse whose local contrast is too low.
INSIDE_CONTRAST = 9.0

#: Smallest semi-minor axis (pixels) of an ellipse kept by its :func:`inside_contrast`: its
#: inside band (:data:`BAND` shrunk) stays a ring at least 3 px from the centre.
MIN_INSIDE_AXIS = 8.0

#: Distances (pixels) to either side of the ellipse of the background band: beyond the
#: spread of a sharp edge's gradient at the default smoothing.
BAND = (3.0, 4.0, 5.0)

#: Points per ellipse at which the magnitudes are sampled.
SAMPLES = 64


def locally_contrasted(detections: list, gray: np.ndarray, min_contrast: float, sigma: float, grad=None) -> list:
    """The detections at or above ``min_contrast``, and the fainter ones whose
    :func:`local_contrast` is at least :data:`LOCAL_CONTRAST`, or whose inside is quiet
    (:func:`_quiet_inside`). ``grad``, when given, returns the image's gradient at ``sigma``
    (shared with the later steps; see :func:`~visionfit.detection.edges.image_gradient`).

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit import detect
    >>> yy, xx = np.mgrid[0:100, 0:100]
    >>> img = np.where(np.hypot(xx - 50.3, yy - 49.6) <= 20, 180.0, 60.0)
    >>> [round(d.ellipse.b) for d in detect(img)]
    [20]
    """
    faint = [d for d in detections if d.contrast < min_contrast]
    if not faint:
        return detections
    mag = magnitude(*(grad() if grad is not None else image_gradient(gray, sigma)))
    kept = {id(d) for d in faint if local_contrast(d.ellipse, mag) >= LOCAL_CONTRAST or _quiet_inside(d.ellipse, mag)}
    return [d for d in detections if d.contrast >= min_contrast or id(d) in kept]


def local_contrast(ellipse, mag: np.ndarray) -> float:
    """Median gradient magnitude on the ellipse over the median in the band :data:`BAND`
    pixels inside and outside it (its semi-axes shrunk and grown by those distances).

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit import Ellipse
    >>> from visionfit.detection.edges import gradient, magnitude
    >>> yy, xx = np.mgrid[0:100, 0:100]
    >>> disc = np.where(np.hypot(xx - 50, yy - 50) <= 20, 180.0, 60.0).astype(np.float32)
    >>> local_contrast(Ellipse((50, 50), (20, 20), 0.0), magnitude(*gradient(disc, 1.0))) > 10
    True
    """
    values = sampled(mag, ellipse, (0.0, *(s * d for d in BAND for s in (-1.0, 1.0))))
    return float(np.median(values[0])) / max(float(np.median(values[1:])), 1e-6)


def _quiet_inside(ellipse, mag: np.ndarray) -> bool:
    """Whether the ellipse is large enough to have an inside band (:data:`MIN_INSIDE_AXIS`)
    and stands out of it (:data:`INSIDE_CONTRAST`)."""
    return ellipse.b >= MIN_INSIDE_AXIS and inside_contrast(ellipse, mag) >= INSIDE_CONTRAST


def inside_contrast(ellipse, mag: np.ndarray) -> float:
    """Median gradient magnitude on the ellipse over the median in the band :data:`BAND`
    pixels inside it only.

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit import Ellipse
    >>> from visionfit.detection.edges import gradient, magnitude
    >>> rng = np.random.default_rng(0)
    >>> yy, xx = np.mgrid[0:100, 0:100]
    >>> img = rng.normal(120, 40, (100, 100)).astype(np.float32)
    >>> img[np.hypot(xx - 50, yy - 50) <= 20] = 250.0
    >>> mag = magnitude(*gradient(img, 1.0))
    >>> e = Ellipse((50, 50), (20, 20), 0.0)
    >>> bool(inside_contrast(e, mag) > 2 * local_contrast(e, mag))
    True
    """
    values = sampled(mag, ellipse, (0.0, *(-d for d in BAND)))
    return float(np.median(values[0])) / max(float(np.median(values[1:])), 1e-6)


#: The :data:`SAMPLES` parameters t = 2 pi i / SAMPLES of the samples, and their cosines and sines.
_T = np.linspace(0, 2 * math.pi, SAMPLES, endpoint=False)
_UNIT = np.cos(_T), np.sin(_T)


def sampled(image: np.ndarray, ellipse, grows) -> np.ndarray:
    """Bilinear values (rows, :data:`SAMPLES`) of ``image`` at :data:`SAMPLES` points of the
    ellipse with its semi-axes grown by each of ``grows`` pixels in turn (the border replicated).

    Examples
    --------
    >>> from visionfit import Ellipse
    >>> sampled(np.ones((20, 20), np.float32), Ellipse((10, 10), (5, 3), 0.0), (0.0, 1.0)).shape
    (2, 64)
    """
    cos_t, sin_t = _UNIT
    ca, sa = math.cos(ellipse.angle), math.sin(ellipse.angle)
    axes = np.array([(ellipse.a + grow, max(ellipse.b + grow, 0.5)) for grow in grows])
    ux, uy = np.multiply.outer(axes[:, 0], cos_t), np.multiply.outer(axes[:, 1], sin_t)
    x = (ellipse.center[0] + ca * ux - sa * uy).astype(np.float32)
    y = (ellipse.center[1] + sa * ux + ca * uy).astype(np.float32)
    return cv2.remap(image, x, y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
