"""Elongated detections closed at neither end (pieces of bands) removed; closed ones kept."""

import math
from types import SimpleNamespace

import cv2
import numpy as np
from skimage import data

from visionfit import Ellipse, detect
from visionfit.detection import pipeline
from visionfit.detection.closed_ends import (
    END_BLURS,
    MIN_END_SUPPORT,
    end_support,
    with_closed_ends,
)

BLUR = 1.0 + 0.47          # detect's edge blur variance at the default sigma


def _outline_pixels(e: Ellipse, shape=(120, 260)) -> np.ndarray:
    img = np.zeros(shape, np.uint8)
    cv2.ellipse(img, (round(e.center[0]), round(e.center[1])), (round(e.a), round(e.b)),
                math.degrees(e.angle), 0, 360, 255, 1)
    return np.argwhere(img)[:, ::-1].astype(float)


def _detection(e: Ellipse, keep=lambda u: np.ones(len(u), bool), score=1.0):
    pts = _outline_pixels(e)
    c, s = math.cos(e.angle), math.sin(e.angle)
    u = (c * (pts[:, 0] - e.center[0]) + s * (pts[:, 1] - e.center[1])) / e.a
    return SimpleNamespace(ellipse=e, points=pts[keep(u)], score=score)


def test_the_two_sides_of_a_band_are_removed_and_an_outline_closed_at_one_end_is_kept():
    e = Ellipse((130.0, 60.0), (80.0, 8.0), 0.1)
    band = _detection(e, lambda u: np.abs(u) < 0.75, score=0.7)     # flanks only: a piece of a band
    half = _detection(e, lambda u: u > -0.75, score=0.85)             # one end hidden
    whole = _detection(e)
    assert max(end_support(band)) == 0.0
    assert end_support(half)[0] > 0.8 and end_support(half)[1] == 0.0
    assert min(end_support(whole)) > 0.8                             # pixel outline: ~1 point per pixel all round
    assert with_closed_ends([band, half, whole], BLUR) == [half, whole]


def test_ellipses_too_narrow_for_their_ends_to_be_seen_and_rounder_ones_are_not_judged():
    narrow = _detection(Ellipse((130.0, 60.0), (80.0, 0.95 * END_BLURS * math.sqrt(BLUR)), 0.0), lambda u: np.abs(u) < 0.75)
    round_ = _detection(Ellipse((130.0, 60.0), (30.0, 16.0), 0.0), lambda u: np.abs(u) < 0.75)
    assert with_closed_ends([narrow, round_], BLUR) == [narrow, round_]


def test_detected_thin_ellipses_close_and_stay():
    yy, xx = np.mgrid[0:160, 0:320]
    img = np.full(xx.shape, 200.0)
    for cx, cy, a, b, t in [(90, 50, 70, 6, 0.2), (230, 60, 60, 5, -0.4), (160, 120, 100, 8, 0.05)]:
        c, s = math.cos(t), math.sin(t)
        img[(((xx - cx) * c + (yy - cy) * s) / a) ** 2 + ((-(xx - cx) * s + (yy - cy) * c) / b) ** 2 <= 1] = 60.0
    img = cv2.GaussianBlur(img, (0, 0), 0.8)
    found = detect(img)
    assert len(found) == 3
    assert all(max(end_support(d)) >= 1.5 * MIN_END_SUPPORT for d in found)   # well clear of the limit


def test_no_piece_of_a_blood_vessel_on_the_retina(monkeypatch):
    img = data.retina()
    kept = detect(img)
    assert any(d.ellipse.b > 600 for d in kept)                          # the eye's outline
    vessels = [d for d in kept if d.ellipse.b < 8 and d.ellipse.a > 3 * d.ellipse.b]
    assert vessels == []
    monkeypatch.setattr(pipeline, "with_closed_ends", lambda d, blur: d)
    assert len([d for d in detect(img) if d.ellipse.b < 8 and d.ellipse.a > 3 * d.ellipse.b]) >= 2


def test_a_detection_without_supporting_points_is_not_judged():
    bare = SimpleNamespace(ellipse=Ellipse((0.0, 0.0), (40.0, 8.0), 0.0), points=np.zeros((0, 2)), score=0.7)
    assert with_closed_ends([bare], BLUR) == [bare]
