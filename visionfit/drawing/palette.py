"""The colours of annotated images, figures and comparison legends, and colour arguments read.

Annotated images use saturated colours only (no white, grey or brown, which vanish on
bright or dull backgrounds), and :mod:`.render` draws every curve over a dark outline,
so each stays visible on light and dark parts of a photograph alike.
"""

from __future__ import annotations

import numbers

from ..errors import DrawError

#: RGB colours of annotated images, saturated and far apart in hue; enough for every
#: method and the four cross-check peers of a comparison without repeats.
PALETTE = [(255, 215, 0), (0, 170, 255), (60, 230, 60), (255, 60, 230), (255, 50, 50),
           (0, 255, 255), (255, 140, 0), (255, 120, 190), (160, 100, 255), (190, 255, 60),
           (0, 220, 160), (255, 255, 100), (90, 120, 255), (255, 0, 140)]

#: The dark outline under every curve, label and mark of an annotated image.
OUTLINE = (0, 0, 0)

#: Colour names accepted by ``render(..., color=...)``, as RGB.
COLOR_NAMES = {
    "red": (255, 50, 50), "green": (60, 230, 60), "blue": (0, 120, 255), "yellow": (255, 235, 0),
    "cyan": (0, 255, 255), "magenta": (255, 60, 230), "orange": (255, 140, 0), "pink": (255, 120, 190),
    "purple": (160, 100, 255), "lime": (190, 255, 60), "white": (255, 255, 255), "black": (0, 0, 0),
}

#: One colour per method, the same in every figure.
METHOD_COLORS = {
    "paton": "#1f77b4", "rosin": "#ff7f0e", "gander": "#2ca02c",
    "bookstein": "#d62728", "fitzgibbon": "#9467bd", "geometric": "#8c564b",
    "taubin": "#393b79", "hyper": "#637939", "sampson": "#8c6d31", "jeffreys": "#843c39",
}
REFERENCE_COLOR = "#222222"
#: Colours of the cross-check peers in figures.
PEER_COLORS = {"cv2.fitEllipse": "#e377c2", "cv2.fitEllipseDirect": "#17becf", "cv2.fitEllipseAMS": "#bcbd22",
               "skimage.EllipseModel": "#7f7f7f"}
#: Colours of curves with no method colour, in order.
FIGURE_PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf")


def parse_color(value) -> tuple[int, int, int]:
    """An (R, G, B) tuple of 0..255 integers from a name, ``"#rrggbb"`` / ``"#rgb"`` or a triple.

    Raises
    ------
    DrawError
        For anything else (an unknown name, a wrong length, values outside 0..255).

    Examples
    --------
    >>> parse_color("red"), parse_color("#00ff80"), parse_color("#fff"), parse_color((1, 2, 3))
    ((255, 50, 50), (0, 255, 128), (255, 255, 255), (1, 2, 3))
    """
    if isinstance(value, str):
        return _parse_color_text(value)
    try:
        channels = tuple(value)
    except TypeError:
        raise DrawError(f"color must be a name, '#rrggbb' or an (R, G, B) triple, got {value!r}") from None
    if len(channels) != 3 or not all(_is_channel(c) for c in channels):
        raise DrawError(f"color must be an (R, G, B) triple of whole numbers 0..255, got {value!r}")
    return tuple(int(c) for c in channels)


def _is_channel(c) -> bool:
    if isinstance(c, bool) or not isinstance(c, numbers.Real):
        return False
    return float(c).is_integer() and 0 <= c <= 255


def _parse_color_text(text: str) -> tuple[int, int, int]:
    name = text.strip().lower()
    if name in COLOR_NAMES:
        return COLOR_NAMES[name]
    digits = name[1:] if name.startswith("#") else ""
    if len(digits) == 3:
        digits = "".join(d * 2 for d in digits)
    if len(digits) == 6 and all(d in "0123456789abcdef" for d in digits):
        return tuple(int(digits[i:i + 2], 16) for i in (0, 2, 4))
    raise DrawError(f"unknown color {text!r}: use one of {', '.join(COLOR_NAMES)}, '#rrggbb' or an (R, G, B) triple")
