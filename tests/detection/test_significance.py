"""The a-contrario significance test: the bar a small faint ellipse must pass grows with the image."""

from __future__ import annotations

import math

import numpy as np
import pytest

from visionfit import Ellipse, detect
from visionfit.bench.render import paint, paint_stroke, smooth_texture
from visionfit.bench.scenes import make_scene
from visionfit.detection.edges import gradient
from visionfit.detection.significance import explained_mask, log_nfa, significant


def _textured(shape, seed=0, amplitude=8.0):
    return (128.0 + smooth_texture(np.random.default_rng(seed), shape, amplitude)).astype(np.float32)


def test_the_same_faint_ellipse_needs_more_on_a_larger_image():
    """Same ellipse, same surroundings: the expected number of chance ones grows with the
    number of places (image area over ellipse area), so log NFA by ln of the area ratio."""
    small = _textured((240, 320))
    large = np.tile(small, (4, 4))
    e = Ellipse((160.0, 120.0), (10.0, 8.0), 0.3)
    for img in (small, large):
        paint(img, e, 140.0, alpha=0.5)
    gs, gl = gradient(small, 1.0), gradient(large, 1.0)
    ls, ll = log_nfa(e, -1, *gs), log_nfa(e, -1, *gl)
    assert ll - ls == pytest.approx(math.log(16.0), abs=0.6)


def test_strong_ellipse_is_significant_on_a_large_image():
    img = _textured((1500, 2000), amplitude=10.0)
    e = Ellipse((700.0, 900.0), (9.0, 7.0), 0.0)
    paint(img, e, 200.0)
    assert log_nfa(e, -1, *gradient(img, 1.0)) < -5


def test_wrong_polarity_or_no_ellipse_is_not_significant():
    img = _textured((360, 480))
    e = Ellipse((240.0, 180.0), (15.0, 10.0), 0.5)
    paint(img, e, 200.0)
    g = gradient(img, 1.0)
    assert log_nfa(e, -1, *g) < -10
    assert log_nfa(e, +1, *g) > 0
    assert log_nfa(Ellipse((100.0, 100.0), (15.0, 10.0), 0.5), -1, *g) > 0


def test_a_thin_line_ellipse_is_tested_by_its_edges():
    """A stroke's centre line has no flux of its own (its two edges cancel): its evidence
    is its edges, and a clear stroke is kept."""
    img = _textured((360, 480), amplitude=4.0)
    e = Ellipse((240.0, 180.0), (60.0, 35.0), 0.2)
    paint_stroke(img, e, 2.0, 60.0)
    strokes = [d for d in detect(img) if d.source == "stroke"]
    assert len(strokes) == 1 and strokes[0].ellipse.iou(e) > 0.9
    gray = img - img.min()
    assert significant(strokes, gray * (255.0 / gray.max()), 1.0) == strokes


def test_neighbours_do_not_count_as_background():
    """A crowd of equal ellipses: the others' outlines are left out of each one's chance
    model (they are explained, not chance), so none of them is dismissed by the rest."""
    img = np.full((300, 300), 200.0, np.float32)
    crowd = [Ellipse((25.0 + 50 * i, 25.0 + 50 * j), (15.0, 15.0), 0.0) for i in range(6) for j in range(6)]
    for e in crowd:
        paint(img, e, 60.0)
    mask = explained_mask(crowd, img.shape)
    g = gradient(img, 1.0)
    assert all(log_nfa(e, -1, *g, explained=mask) < 0 for e in crowd)


def test_blobs_of_texture_on_a_large_scene_are_not_detected():
    """A 4000 x 3000 scene of the benchmark's large family (one of those not in the
    benchmark) where the detector found eleven blobs of the background texture, 8-15 px,
    besides the four ellipses: now only the four."""
    scene = make_scene("large", 7)
    found = detect(scene.image)
    assert len(found) == len(scene.ellipses)
    assert all(max(d.ellipse.iou(t) for t in scene.ellipses) > 0.9 for d in found)


def _disc_grid(shape, pitch, radius, skip=lambda x, y: False):
    """Ellipses of radius ``radius`` on a square grid of ``pitch`` px, less those ``skip`` names."""
    h, w = shape
    return [Ellipse((float(x), float(y)), (radius, radius), 0.0)
            for y in range(pitch // 2, h, pitch) for x in range(pitch // 2, w, pitch) if not skip(x, y)]


def test_a_crowd_costs_a_bounded_search_and_keeps_the_ellipse(monkeypatch):
    """In a crowd that leaves no placement clear of the others' outlines within reach (every
    cell of a 20 px grid filled), the annulus is widened at most WIDENINGS times (one lookup
    of the placed outlines per annulus, however large the image), and the ellipse, with no
    chance model, is kept."""
    from visionfit.detection import significance

    shape = (1200, 1200)
    crowd = _disc_grid(shape, 20, 8.0)
    mask = explained_mask(crowd, shape)
    rounds = []
    real = significance._clear_of
    monkeypatch.setattr(significance, "_clear_of", lambda *args: rounds.append(1) or real(*args))
    g = gradient(np.zeros(shape, np.float32), 1.0)
    target = crowd[len(crowd) // 2 + 30]
    assert log_nfa(target, -1, *g, explained=mask) == -math.inf
    assert len(rounds) == significance.WIDENINGS + 1


def test_widening_escapes_a_local_crowd(monkeypatch):
    """A strong disc ringed by a local crowd that covers its first annulus (2 to
    6 semi-major axes): no chance model there, but the widened annulus reaches the clear
    background beyond, so the disc is measured (and significant) rather than kept untested."""
    from visionfit.detection import significance

    shape = (600, 600)
    img = _textured(shape, amplitude=6.0)
    target = Ellipse((300.0, 300.0), (10.0, 10.0), 0.0)
    crowd = _disc_grid(shape, 14, 6.0, skip=lambda x, y: not 15 <= math.hypot(x - 300, y - 300) <= 62)
    for e in crowd + [target]:
        paint(img, e, 200.0)
    mask = explained_mask(crowd + [target], shape)
    g = gradient(img, 1.0)
    assert log_nfa(target, -1, *g, explained=mask) < -10
    monkeypatch.setattr(significance, "WIDENINGS", 0)
    assert log_nfa(target, -1, *g, explained=mask) == -math.inf
