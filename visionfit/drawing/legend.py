"""Legends of annotated images: inside the image (in its emptiest corner) or in a panel beside it."""

from __future__ import annotations

import cv2
import numpy as np

from .labels import FONT

#: Background of a legend panel drawn beside the image.
PANEL = (32, 32, 32)
TEXT = (255, 255, 255)


def _layout(entries, scale, thickness):
    pad = int(8 * scale) + 4
    sizes = [cv2.getTextSize(text, FONT, scale, thickness)[0] for text, _ in entries]
    line_h = max(h for _, h in sizes) + pad
    swatch = 3 * line_h // 2
    width = swatch + max(w for w, _ in sizes) + 3 * pad
    return pad, line_h, swatch, width, line_h * len(entries) + pad


def _write_entries(img, entries, x0, y0, scale, thickness, layout):
    pad, line_h, swatch, _, _ = layout
    for i, (text, color) in enumerate(entries):
        y = y0 + pad + i * line_h + line_h // 2
        x_text = x0 + pad
        if color is not None:
            cv2.line(img, (x0 + pad, y), (x0 + pad + swatch, y), (0, 0, 0), max(2, thickness + 1) + 2, cv2.LINE_AA)
            cv2.line(img, (x0 + pad, y), (x0 + pad + swatch, y), color, max(2, thickness + 1), cv2.LINE_AA)
            x_text += pad + swatch
        cv2.putText(img, text, (x_text, y + line_h // 3), FONT, scale, TEXT, thickness, cv2.LINE_AA)


def draw_legend(img, entries, scale, thickness, outside=False, occupied=None) -> np.ndarray:
    """Draw the legend ``entries`` ((text, colour or None for a line of text)); return the image.

    Inside, the legend goes in the corner where it covers least of what is drawn
    (``occupied``, an :class:`~visionfit.drawing.labels.Occupancy`), over a darkened
    background; ``outside`` appends a panel to the right (and below, if the
    legend is taller than the image) and returns the larger image.
    """
    layout = _layout(entries, scale, thickness)
    pad, width, height = layout[0], layout[3], layout[4]
    if outside:
        h, w = img.shape[:2]
        canvas = np.empty((max(h, height + 2 * pad), w + width + pad, 3), np.uint8)
        canvas[:] = PANEL
        canvas[:h, :w] = img
        _write_entries(canvas, entries, w, pad, scale, thickness, layout)
        return canvas
    x0, y0 = _emptiest_corner(img.shape, width, height, pad, occupied)
    roi = img[y0:y0 + height, x0:x0 + width]
    roi[:] = (0.35 * roi).astype(np.uint8)
    _write_entries(img, entries, x0, y0, scale, thickness, layout)
    return img


def _emptiest_corner(shape, width, height, pad, occupied):
    h, w = shape[:2]
    corners = [(pad, pad), (max(0, w - width - pad), pad), (pad, max(0, h - height - pad)),
               (max(0, w - width - pad), max(0, h - height - pad))]
    if occupied is None:
        return corners[0]
    return min(corners, key=lambda c: occupied.cost((c[0], c[1], c[0] + width, c[1] + height)))
