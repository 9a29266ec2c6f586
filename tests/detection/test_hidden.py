"""Partly hidden ellipses: kept below min_score only where another detection covers the rest."""

import math

import numpy as np
import pytest

import visionfit as vf
from visionfit.detection.hidden import by_arc_length, covered_fraction
from visionfit.geometry.conics import Ellipse

YY, XX = np.mgrid[0:200, 0:260]
BEHIND = Ellipse((100.0, 100.0), (50.0, 40.0), 0.0)


def _paint(img, e: Ellipse, value):
    u = e.to_local(np.column_stack([XX.ravel(), YY.ravel()]))
    img[((u[:, 0] / e.a) ** 2 + (u[:, 1] / e.b) ** 2 <= 1).reshape(img.shape)] = value


def _scene(front_x, front_value=210.0):
    img = np.full(XX.shape, 120.0)
    _paint(img, BEHIND, 40.0)
    _paint(img, Ellipse((front_x, 100.0), (45.0, 45.0), 0.0), front_value)
    return img.astype(np.uint8)


@pytest.mark.parametrize("front_x", [150.0, 145.0, 140.0])
def test_an_ellipse_partly_hidden_by_a_disc_in_front_is_found(front_x):
    found = vf.detect(_scene(front_x))
    behind = [d for d in found if d.ellipse.iou(BEHIND) > 0.9]
    assert len(behind) == 1 and len(found) == 2
    d = behind[0]
    assert d.score < 0.66                       # under min_score: kept as a hidden ellipse
    # measured: within 0.2 px (the visible arc ends at the front disc's blurred edge)
    assert math.dist(d.ellipse.center, BEHIND.center) <= 0.4
    assert abs(d.ellipse.a - BEHIND.a) <= 0.4 and abs(d.ellipse.b - BEHIND.b) <= 0.4


def test_a_partial_outline_with_nothing_in_front_is_no_ellipse():
    """The same visible arc, but the rest cut away into the background: a crescent, no ellipse."""
    found = vf.detect(_scene(145.0, front_value=120.0))
    assert all(d.ellipse.iou(BEHIND) < 0.8 for d in found)


def test_a_relief_inside_a_disc_around_its_centre_is_no_hidden_ellipse():
    """A coin's inner rim, partly worn away, lies inside the coin and shares its centre."""
    img = np.full(XX.shape, 60.0)
    coin, rim = Ellipse((130.0, 100.0), (70.0, 66.0), 0.2), Ellipse((130.6, 100.4), (45.0, 42.0), 0.2)
    _paint(img, coin, 200.0)
    _paint(img, rim, 150.0)
    u = np.column_stack([XX.ravel(), YY.ravel()]) - coin.center
    img[((np.arctan2(u[:, 1], u[:, 0]) > 0.3) & (np.arctan2(u[:, 1], u[:, 0]) < 2.8)
         & (np.hypot(u[:, 0], u[:, 1]) < 60)).reshape(img.shape)] = 200.0      # 40 % of the rim worn away
    found = vf.detect(img.astype(np.uint8))
    assert any(d.ellipse.iou(coin) > 0.95 for d in found)
    assert all(d.ellipse.iou(rim) < 0.8 for d in found)


def test_covered_fraction_counts_only_outline_inside_an_occluder_that_meets_the_visible_arc():
    e = Ellipse((0.0, 0.0), (20.0, 20.0), 0.0)
    outline = by_arc_length(e, 720)
    seen = outline[outline[:, 0] < 14]                      # the part left of x = 14
    front = Ellipse((28.0, 0.0), (20.0, 20.0), 0.0)        # its outline crosses e's at x = 14
    # less the 1.5 px beyond each end of the visible arc that its points reach (0.024 of the perimeter)
    assert covered_fraction(e, seen, [front]) == pytest.approx(np.mean(outline[:, 0] >= 14) - 0.024, abs=0.005)
    assert covered_fraction(e, seen, []) == 0.0
    far = Ellipse((36.0, 0.0), (20.0, 20.0), 0.0)          # covers x > 18, but the visible arc stops short of it
    assert covered_fraction(e, outline[outline[:, 0] < -5], [far]) == 0.0
    around = Ellipse((0.5, 0.0), (30.0, 30.0), 0.0)        # e lies inside it, around its centre
    assert covered_fraction(e, seen, [around]) == 0.0


def test_by_arc_length_spaces_points_evenly():
    pts = by_arc_length(Ellipse((3.0, -2.0), (40.0, 10.0), 0.7), 200)
    steps = np.hypot(*np.diff(np.vstack([pts, pts[:1]]), axis=0).T)
    # equal arcs; their chords are shorter where the outline turns fastest (the tips: radius 2.5 px)
    assert np.ptp(steps) < 0.01 * steps.mean()


def _cut_by_frame(centre, radius=30.0, value=60.0):
    """A disc of the given centre on the 200 x 260 canvas, cut by the frame, lightly blurred."""
    import cv2

    img = np.full(XX.shape, 200.0)
    img[np.hypot(XX - centre[0], YY - centre[1]) <= radius] = value
    return cv2.GaussianBlur(img, (0, 0), 0.8)


@pytest.mark.parametrize("centre", [(100.3, 184.8), (130.3, 9.8), (8.3, 99.8), (250.2, 120.3)])
def test_a_disc_that_runs_out_of_the_picture_is_found_for_what_the_frame_hides(centre, monkeypatch):
    from visionfit.detection import pipeline

    img = _cut_by_frame(centre)
    found = vf.detect(img)
    # a third of the outline outside: a fit to the visible 60 % of the circle is good to a few tenths of a pixel
    assert len(found) == 1
    assert math.dist(found[0].ellipse.center, centre) < 0.5
    assert found[0].ellipse.a == pytest.approx(30.0, abs=0.6)
    with_hidden = pipeline.with_hidden
    monkeypatch.setattr(pipeline, "with_hidden", lambda d, c, p, frame=None: with_hidden(d, c, p))
    assert vf.detect(img) == []                      # without the frame as an occluder it is missed


def test_a_square_cut_by_the_frame_and_an_arc_stopping_short_of_it_give_nothing():
    img = np.full(XX.shape, 200.0)
    img[150:, 100:160] = 60.0                           # a square running out of the bottom
    assert vf.detect(img) == []
    e = Ellipse((100.0, 185.0), (30.0, 30.0), 0.0)
    outline = by_arc_length(e, 360)
    from visionfit.detection.hidden import beyond_frame

    seen = outline[:, 1] < 175.0                         # support ends 25 px before the frame
    assert not beyond_frame(outline, seen, XX.shape, reach=2).any()
    seen = outline[:, 1] <= 199.5
    assert beyond_frame(outline, seen, XX.shape, reach=2).mean() == pytest.approx(np.mean(outline[:, 1] > 199.5))
