"""Repeated embedded shapes: letter bowls of text removed, isolated small ellipses kept."""

import cv2
import numpy as np
import pytest

from visionfit import detect
from visionfit.detection import text_lines
from visionfit.detection.embedded import CROWD, embedding


def _without_glyph_rules(monkeypatch):
    monkeypatch.setattr(text_lines, "without_glyph_crowds", lambda d, gray, sigma, isolated=None: d)
    monkeypatch.setattr(text_lines, "without_text_rows", lambda d, gray, sigma, isolated=None: d)


YY, XX = np.mgrid[0:160, 0:420]


def _text():
    img = np.full((200, 640), 230, np.uint8)
    for y in range(40, 200, 40):
        cv2.putText(img, "ledge dope babble ogre", (10, y), cv2.FONT_HERSHEY_SIMPLEX, 1.0, 20, 3, cv2.LINE_AA)
    return img


def _lollipops(n):
    """``n`` dark discs of radius 12, each joined to a stem (a 'd' without its counter), in
    two rows of up to seven."""
    img = np.full(XX.shape, 220.0)
    for k in range(n):
        cx, cy = 30 + 60 * (k % 7), 50 + 80 * (k // 7)
        img[np.hypot(XX - cx, YY - cy) <= 12] = 30
        img[cy - 45:cy + 12, cx + 9:cx + 15] = 30
    return img


def test_bold_text_gives_no_ellipses_while_its_bowls_alone_pass_every_other_test(monkeypatch):
    img = _text()
    assert detect(img) == []
    _without_glyph_rules(monkeypatch)
    assert len(detect(img)) >= 2 * CROWD      # the bowls the stage removes


def test_a_crowd_of_discs_joined_to_stems_is_removed_but_one_alone_is_kept():
    assert detect(_lollipops(14)) == []
    one = detect(_lollipops(1))
    assert len(one) == 1 and abs(one[0].ellipse.a - 12) < 0.5
    assert embedding(one[0], one, _lollipops(1).astype(np.float32), 1.0)["embedded"]


@pytest.mark.parametrize("radius", [4.5, 7.0])
def test_a_grid_of_small_dots_on_a_card_next_to_its_border_stays(radius, monkeypatch):
    img = np.full(XX.shape, 90.0)
    img[5:155, 5:415] = 235.0                 # the card: its border passes close to the outer dots
    centres = [(cx, cy) for cx in range(5 + 2 * 7, 415, 28) for cy in range(5 + 2 * 7, 155, 28)]
    for cx, cy in centres:
        img[np.hypot(XX - cx - 0.3, YY - cy + 0.2) <= radius] = 20.0
    img = cv2.GaussianBlur(img, (0, 0), 0.8)
    found = [d for d in detect(img) if abs(d.ellipse.a - radius) < 1]
    assert len(found) >= 0.9 * len(centres)
    _without_glyph_rules(monkeypatch)
    assert len(detect(img)) == len(found)    # the stage removed none of them


def test_coins_with_their_relief_stay_at_twice_their_size():
    from skimage import data

    coins = data.coins()
    big = cv2.resize(coins, (coins.shape[1] * 2, coins.shape[0] * 2), interpolation=cv2.INTER_LINEAR)
    assert len([d for d in detect(big) if d.ellipse.a > 25]) >= 24


@pytest.mark.parametrize(("radius", "width"), [(5.0, 1.5), (9.0, 3.0)])
def test_a_crowd_of_small_rings_stays(radius, width, monkeypatch):
    img = np.full(XX.shape, 210.0)
    for cx in range(30, 420, 40):
        for cy in range(30, 160, 40):
            img[np.abs(np.hypot(XX - cx - 0.2, YY - cy + 0.3) - radius) <= width / 2] = 40.0
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    found = len(detect(img))
    assert found >= 40
    _without_glyph_rules(monkeypatch)
    assert len(detect(img)) == found


def test_a_crowd_of_buttons_with_detected_holes_stays():
    yy, xx = np.mgrid[0:200, 0:520]
    img = np.full(xx.shape, 200.0)
    for cx in range(35, 520, 50):
        for cy in range(35, 200, 50):
            img[np.hypot(xx - cx, yy - cy) <= 21] = 60.0
            for dx, dy in ((-1, -1), (1, -1), (-1, 1), (1, 1)):
                img[np.hypot(xx - cx - 8 * dx, yy - cy - 8 * dy) <= 5] = 200.0
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    buttons = [d for d in detect(img) if abs(d.ellipse.a - 21) < 1]
    assert len(buttons) == 40
