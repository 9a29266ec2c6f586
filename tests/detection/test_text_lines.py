"""Rows of letter bowls on one line of text removed; rows of isolated shapes kept."""

import cv2
import numpy as np
from skimage import data

from visionfit import detect
from visionfit.detection import text_lines
from visionfit.detection.text_lines import ROW_CROWD, text_rows


def _line_of_text():
    img = np.full((80, 620), 230, np.uint8)
    cv2.putText(img, "Region-based segmentation", (10, 55), cv2.FONT_HERSHEY_SIMPLEX, 1.0, 20, 1, cv2.LINE_AA)
    return cv2.GaussianBlur(img, (0, 0), 0.8)


def test_one_line_of_text_gives_no_ellipses_though_the_crowd_rule_alone_keeps_its_bowls(monkeypatch):
    img = _line_of_text()
    assert detect(img) == []
    monkeypatch.setattr(text_lines, "without_text_rows", lambda d, gray, sigma, isolated=None: d)
    monkeypatch.setattr(text_lines, "without_counters", lambda d, gray: list(d))
    bowls = detect(img)
    assert len(bowls) >= ROW_CROWD
    assert sum(len(r) for r in text_rows(bowls)) >= 0.8 * len(bowls)


def test_the_page_keeps_no_bowl_of_its_title_line():
    found = detect(data.page())
    assert not [d for d in found if d.ellipse.center[1] < 35]    # the title line "Region-based segmentation"
    assert len(found) <= 3


def test_a_row_of_isolated_washers_and_discs_stays(monkeypatch):
    yy, xx = np.mgrid[0:90, 0:520]
    img = np.full(xx.shape, 210.0)
    for k, cx in enumerate(range(40, 520, 60)):
        img[np.hypot(xx - cx - 0.3, yy - 45 - (k % 2)) <= 14] = 40.0
        if k % 2:
            img[np.hypot(xx - cx - 0.3, yy - 45 - (k % 2)) <= 5] = 210.0
    img = cv2.GaussianBlur(img, (0, 0), 0.8)
    found = detect(img)
    assert len([d for d in found if abs(d.ellipse.a - 14) < 1]) == 8
    monkeypatch.setattr(text_lines, "without_text_rows", lambda d, gray, sigma, isolated=None: d)
    assert len(detect(img)) == len(found)


def test_rows_need_similar_sizes_and_a_common_level():
    from types import SimpleNamespace

    from visionfit import Ellipse

    def dets(centres, sizes):
        return [SimpleNamespace(ellipse=Ellipse(c, (s * 1.2, s), 0.0)) for c, s in zip(centres, sizes)]

    level = [(30.0 * k, 40.0) for k in range(5)]
    assert len(text_rows(dets(level, [5] * 5))) == 1
    assert text_rows(dets(level, [5, 9, 5, 9, 5])) == []                          # sizes alternate by 1.8x
    assert text_rows(dets([(30.0 * k, 40.0 + 6 * (k % 2)) for k in range(5)], [5] * 5)) == []   # a zigzag
    assert text_rows(dets([(80.0 * k, 40.0) for k in range(5)], [5] * 5)) == []   # far apart


def _turned(img, degrees):
    """The image turned by ``degrees`` on a canvas large enough to hold it, background kept."""
    h, w = img.shape
    side = int(np.hypot(h, w)) + 8
    m = cv2.getRotationMatrix2D((w / 2, h / 2), degrees, 1.0)
    m[:, 2] += (side - w) / 2, (side - h) / 2
    return cv2.warpAffine(img, m, (side, side), flags=cv2.INTER_LINEAR, borderValue=230)


def test_a_line_of_text_turned_a_quarter_turn_gives_no_ellipses(monkeypatch):
    for degrees in (90.0, -90.0):
        img = _turned(_line_of_text(), degrees)
        assert detect(img) == [], degrees
        with monkeypatch.context() as m:
            m.setattr(text_lines, "without_text_rows", lambda d, gray, sigma, isolated=None: d)
            bowls = detect(img)
        assert len(bowls) >= ROW_CROWD, degrees                                  # the rows rule removed them
        assert sum(len(r) for r in text_rows(bowls)) >= 0.8 * len(bowls), degrees


def test_rows_are_found_along_rows_and_columns_but_not_across_a_zigzag_or_slanted():
    from types import SimpleNamespace

    from visionfit import Ellipse

    for degrees in (0.0, 90.0, 180.0, 270.0, 45.0):
        u = np.array([np.cos(np.radians(degrees)), np.sin(np.radians(degrees))])
        v = np.array([-u[1], u[0]])
        line = [SimpleNamespace(ellipse=Ellipse(tuple(100 + 16.0 * k * u), (6, 5), 0.3)) for k in range(5)]
        zigzag = [SimpleNamespace(ellipse=Ellipse(tuple(100 + 30.0 * k * u + 6.0 * (k % 2) * v), (6, 5), 0.3))
                  for k in range(5)]
        assert [r.tolist() for r in text_rows(line)] == ([] if degrees == 45.0 else [[0, 1, 2, 3, 4]]), degrees
        assert text_rows(zigzag) == [], degrees
