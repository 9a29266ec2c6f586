"""Strokes are drawn as their centre line, with dashed edges where those show apart from it."""

import dataclasses

import numpy as np

import visionfit as vf
from visionfit.drawing.render import _detection_item, render


def _stroke(centre: vf.Ellipse, width: float):
    pts = centre.sample(80)
    edge = vf.fit(pts, "fitzgibbon")
    plain = vf.Detection(ellipse=centre, score=0.99, coverage=1.0, polarity=1, contrast=3.0, points=pts, fit=edge)
    half = width / 2
    edges = (vf.Ellipse(centre.center, (centre.a - half, centre.b - half), centre.angle),
             vf.Ellipse(centre.center, (centre.a + half, centre.b + half), centre.angle))
    return plain, dataclasses.replace(plain, source="stroke", width=width, edges=edges)


def _ink(img):
    return img.max(axis=-1) > 100       # clearly drawn, not just the anti-aliased fringe


def _on(img, ellipse, n=400):
    at = np.round(ellipse.sample(n)).astype(int)
    return _ink(img)[at[:, 1], at[:, 0]]


def test_a_wide_stroke_has_its_centre_line_solid_and_its_edges_dashed():
    plain, stroke = _stroke(vf.Ellipse((200.3, 150.2), (120, 80), 0.3), 16.0)
    out = render(np.zeros((300, 400), np.uint8), stroke, labels=False, thickness=1)
    assert _on(out, stroke.ellipse).mean() > 0.95
    for edge in stroke.edges:
        assert 0.3 < _on(out, edge).mean() < 0.85              # dashes: part of the edge, not all of it
    bare = render(np.zeros((300, 400), np.uint8), plain, labels=False, thickness=1)
    assert _on(bare, stroke.edges[0]).mean() < 0.05           # a plain detection has no edges drawn


def test_a_thin_stroke_is_drawn_as_its_centre_line_alone():
    """Edges a pixel from the centre line would merge with it: only the line is drawn."""
    plain, stroke = _stroke(vf.Ellipse((200.3, 150.2), (120, 80), 0.3), 2.0)
    out = render(np.zeros((300, 400), np.uint8), stroke, labels=False, thickness=1)
    bare = render(np.zeros((300, 400), np.uint8), plain, labels=False, thickness=1)
    assert np.array_equal(out, bare)


def test_a_stroke_label_gives_its_width():
    plain, stroke = _stroke(vf.Ellipse((200.3, 150.2), (120, 80), 0.3), 2.04)
    assert _detection_item(stroke, 3).label == "3: 0.99 w2.0"
    assert _detection_item(plain, 3).label == "3: 0.99"
    out = render(np.zeros((300, 400), np.uint8), [plain, stroke])
    assert out.shape == (300, 400, 3)
