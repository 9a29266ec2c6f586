"""The principal direction of several channels' gradients: Di Zenzo's multi-channel gradient.

:func:`principal_gradient` works on the gradients of the pixels where
:func:`~visionfit.detection.edges.color_gradient` needs it, as 1-D arrays; it imports nothing
of the project.
"""

from __future__ import annotations

import numpy as np


def principal_gradient(channels, sign_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """The principal eigenvector (vx, vy) of the structure tensor ``J = sum_c g_c g_c^T`` of
    the channels' gradients ``g_c`` (a list of (gx, gy) pairs of 1-D float32 arrays), of length
    ``sqrt(lambda_max)``: the root sum of squares of the channels' gradients projected on its
    direction. Its sign is that of the first channel's projection on it where that is at
    least ``sign_fraction`` of the length, else of the next channel's that is, else +1.

    Examples
    --------
    >>> x, y = np.float32([3.0]), np.float32([0.0])
    >>> vx, vy = principal_gradient([(-x, y), (x, y)], 0.25)     # opposite steps: the first decides
    >>> round(float(vx[0]), 3), abs(float(vy[0]))
    (-4.243, 0.0)
    """
    gxx, gyy, gxy = (sum(x * y for x, y in pairs) for pairs in
                     ([(x, x) for x, _ in channels], [(y, y) for _, y in channels], channels))
    half = 0.5 * (gxx - gyy)
    root = np.sqrt(half * half + gxy * gxy)
    vx = np.where(half >= 0, half + root, gxy)       # the better conditioned of the eigenvector's two forms
    vy = np.where(half >= 0, gxy, root - half)
    norm = np.sqrt(vx * vx + vy * vy)
    scale = np.sqrt(np.maximum(0.5 * (gxx + gyy) + root, 0)) / np.where(norm > 0, norm, 1)
    vx *= scale
    vy *= scale
    length = scale * norm
    sign, undecided = np.ones_like(vx), np.ones(vx.shape, dtype=bool)
    for x, y in channels:
        p = x * vx + y * vy
        decided = undecided & (np.abs(p) >= sign_fraction * length * length)
        sign[decided] = np.sign(p[decided])
        undecided &= ~decided
    return vx * sign, vy * sign
