"""Drawing: results shown on the image they came from, and figures of point-set fits.

- :mod:`.render` — :func:`~visionfit.render`: ellipses, conics, labels, legends and
  supporting points drawn anti-aliased at sub-pixel precision on a copy of the image;
- :mod:`.labels` and :mod:`.legend` — where labels go (on no other curve, mark or label)
  and legends, inside the image or in a panel beside it;
- :mod:`.compare` — the overlay of ``visionfit compare IMAGE``: detections and the
  cross-check fits that differ from them;
- :mod:`.figures` — matplotlib figures of point-set fits (PNG, SVG, EPS, PDF);
- :mod:`.palette` — the colours both use, and colour arguments read.

Rooms it may import: geometry, io, fitting, detection, cross_check.
"""

from .render import render

__all__ = ["render"]
