"""The image's gradient, computed once for the detector's steps that each need all of it.

The first edge level (the image itself), the plausibility test and the significance test all
take the smoothed gradient of the whole image at the detector's ``sigma``
(:func:`~visionfit.detection.edges.image_gradient`): on a colour image that is the
multi-channel gradient, several milliseconds on 480 x 360. A :class:`SharedGradient`
computes it at the first call and holds it. The edge step takes it only on images of at
most :data:`SHARED_GRADIENT_PIXELS` pixels: holding it from there to the last steps costs 8
bytes per pixel, which large images keep free (their last steps compute it again).

It imports only the detection room's edges module.
"""

from __future__ import annotations

import numpy as np

from .edges import DEFAULT_SIGMA, image_gradient

__all__ = ["SHARED_GRADIENT_PIXELS", "SharedGradient"]

#: Largest image (pixels) whose gradient the detector holds from its first edge level to its
#: last steps (8 bytes per pixel, gray or colour); a larger one's is computed again there.
SHARED_GRADIENT_PIXELS = 1 << 21


class SharedGradient:
    """:func:`image_gradient` of ``image`` at ``sigma``, computed once for the steps that each
    need the whole image's (calling it returns ``(gx, gy)``); :meth:`of` hands it to the edge
    step of ``image`` itself when that is at most :data:`SHARED_GRADIENT_PIXELS` pixels.

    Examples
    --------
    >>> grad = SharedGradient(np.zeros((8, 8), np.float32), 1.0)
    >>> grad() is grad(), grad.of(np.zeros((8, 8), np.float32), 1.0)
    (True, None)
    """

    def __init__(self, image: np.ndarray, sigma: float = DEFAULT_SIGMA):
        self.image, self.sigma, self._gradient = image, sigma, None

    def __call__(self) -> tuple[np.ndarray, np.ndarray]:
        if self._gradient is None:
            self._gradient = image_gradient(self.image, self.sigma)
        return self._gradient

    def of(self, image: np.ndarray, sigma: float):
        """The gradient when ``image`` is this one (the same object) at this ``sigma`` and
        small enough to hold it, else None."""
        small = image.shape[0] * image.shape[1] <= SHARED_GRADIENT_PIXELS
        return self() if image is self.image and sigma == self.sigma and small else None
