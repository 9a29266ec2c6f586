"""Drawing: results shown on the image they came from, and figures of point-set fits.

- :mod:`.render` — :func:`~visionfit.render`: ellipses, conics, labels, legends and
  supporting points drawn anti-aliased at sub-pixel precision on a copy of the image;
- :mod:`.figures` — matplotlib figures of point-set fits (PNG, SVG, EPS, PDF);
- :mod:`.palette` — the colours both use.

Rooms it may import: geometry, io, fitting, detection, cross_check.
"""

from .render import render

__all__ = ["render"]
