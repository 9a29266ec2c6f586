"""Elongated ellipses must be seen to close: a piece of a band is not an ellipse.

An elongated ellipse turns almost all of its angle at its two ends; between them its flanks
are nearly straight. Two parallel edges (the sides of a blood vessel, an arm, a strip of a
label, the coping of a curved wall) therefore support most of the perimeter of a long thin
ellipse laid along them, and pass the score, while nothing in the picture closes it: the
band goes on past where the ellipse's ends would be. A person calls such an outline an
ellipse only when at least one end is seen to turn round.

For a detection at least :data:`ELONGATED` times as long as wide and wide enough for its
ends to be told from its flanks (semi-minor axis at least :data:`END_BLURS` times the edge
blur, the standard deviation of the detector's smoothing and its gradient's together: a
narrower ellipse's ends are smoothed into a point of edge and their edge points are lost
whatever the picture), an **end** is the part of its outline within ``1 - END`` of a
semi-major axis of a tip (``|u| >= END`` in the ellipse's own frame, ``u`` the coordinate
along the major axis in units of ``a``). The end's
*support* is the number of the detection's supporting points there over the number a fully
supported outline would have there (its share of the perimeter, arc length, times the
detection's points per supported perimeter: ``len(points) / score``). A detection whose two
ends both have a support under :data:`MIN_END_SUPPORT` is removed; one closed end is enough
(an ellipse half hidden behind another, a tail seen to end once).

Measured with the rule off on the benchmark's scenes (16 of each family): of the 123 true
elongated detections, those at least :data:`END_BLURS` blurs wide have a better end of 0.65
or more (thin ellipses 4 px wide; 0.75 in the other families); the narrower ones (3 px) go
down to 0.31, which is why they are not judged. On pictures the detector was never tuned
on, the bands it took for ellipses measure 0.0-0.43 (blood vessels of ``data.retina()``, an
arm, a strip of a label, a wall's coping).

It imports nothing of the package: it reads the detections it is given.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ELONGATED", "END", "END_BLURS", "MIN_END_SUPPORT", "end_support", "with_closed_ends"]

#: Smallest ratio of the semi-axes of a detection the rule looks at.
ELONGATED = 2.0

#: An end: the outline where |u| >= END (u along the major axis in semi-major axes).
END = 0.8

#: Smallest support of the better-seen end (a fraction of a fully supported end).
MIN_END_SUPPORT = 0.5

#: Narrowest detection judged: its semi-minor axis in edge blurs (standard deviations).
END_BLURS = 3.0


def with_closed_ends(detections: list, blur: float) -> list:
    """The detections less the elongated ones neither of whose ends is seen (module text; one
    without supporting points is not judged). ``blur`` is the variance (pixels squared) of the
    edge blur: the smoothing's and the gradient's (``sigma ** 2 + 0.47`` in ``detect``).

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit import detect
    >>> img = np.full((120, 240), 200.0)
    >>> img[52:68, :] = 60.0                        # a band across the image
    >>> yy, xx = np.mgrid[0:120, 0:240]
    >>> img[((xx - 120) / 60) ** 2 + ((yy - 25) / 12) ** 2 <= 1] = 60.0   # a long ellipse
    >>> [(round(d.ellipse.a), round(d.ellipse.b)) for d in detect(img)]
    [(60, 12)]
    """
    narrowest = END_BLURS * math.sqrt(blur)
    return [d for d in detections if d.ellipse.a < ELONGATED * d.ellipse.b or d.ellipse.b < narrowest
            or len(d.points) == 0 or max(end_support(d)) >= MIN_END_SUPPORT]


def end_support(detection) -> tuple[float, float]:
    """The support of the detection's two ends (u >= END, u <= -END): supporting points
    there over the points a fully supported outline would have there.

    Examples
    --------
    >>> import cv2
    >>> from types import SimpleNamespace
    >>> from visionfit import Ellipse
    >>> outline = cv2.ellipse(np.zeros((80, 100), np.uint8), (50, 40), (30, 6), 0, 0, 360, 255, 1)
    >>> pts = np.argwhere(outline)[:, ::-1].astype(float)         # its pixels, x and y
    >>> e = Ellipse((50.0, 40.0), (30.0, 6.0), 0.0)
    >>> [bool(0.8 < s < 1.25) for s in end_support(SimpleNamespace(ellipse=e, points=pts, score=1.0))]
    [True, True]
    >>> flanks = pts[np.abs(pts[:, 0] - 50) < 20]                 # the two sides of a band
    >>> end_support(SimpleNamespace(ellipse=e, points=flanks, score=0.8))
    (0.0, 0.0)
    """
    e = detection.ellipse
    points = np.asarray(detection.points, dtype=float).reshape(-1, 2)
    expected = len(points) / max(float(detection.score), 1e-6) * _end_share(e.a, e.b)
    if expected <= 0:
        return 0.0, 0.0
    c, s = math.cos(e.angle), math.sin(e.angle)
    u = (c * (points[:, 0] - e.center[0]) + s * (points[:, 1] - e.center[1])) / e.a
    return float(np.count_nonzero(u >= END)) / expected, float(np.count_nonzero(u <= -END)) / expected


def _end_share(a: float, b: float) -> float:
    """The share of an ellipse's perimeter (arc length) within one end (u >= END)."""
    t = np.linspace(0.0, 2 * math.pi, 721)
    x, y = a * np.cos(t), b * np.sin(t)
    seg = np.hypot(np.diff(x), np.diff(y))
    mid = 0.5 * (np.cos(t[1:]) + np.cos(t[:-1]))
    return float(seg[mid >= END].sum() / seg.sum())
