"""Counters: the loops of single glyphs are not ellipses; rings, washers and holes stay."""

import cv2
import numpy as np
import pytest

import visionfit as vf
from visionfit.detection import text_lines


def _canvas(size=160, paper=235):
    return np.full((size, size), paper, np.uint8)


def _glyph(text, scale=3.0, thickness=8):
    img = _canvas()
    cv2.putText(img, text, (40, 115), cv2.FONT_HERSHEY_SIMPLEX, scale, 20, thickness, cv2.LINE_AA)
    return cv2.GaussianBlur(img, (0, 0), 0.8)


def _found(img, rule, monkeypatch):
    if not rule:
        monkeypatch.setattr(text_lines, "without_counters", lambda detections, gray: list(detections))
    found = sorted((d.source, d.polarity, round(d.ellipse.a, 1)) for d in vf.detect(img))
    monkeypatch.undo()
    return found


@pytest.mark.parametrize(("text", "scale", "thickness"), [("6", 3.0, 8), ("6", 2.2, 4), ("9", 3.0, 8), ("9", 2.2, 4)])
def test_the_loop_of_a_single_digit_is_no_ellipse(text, scale, thickness, monkeypatch):
    """A digit alone (a sudoku's cell) is neither a crowd nor a row of text: its loop's hole and
    the outline of the ink around it were both detected; the ink goes on as the digit's tail."""
    img = _glyph(text, scale, thickness)
    assert len(_found(img, False, monkeypatch)) == 2
    assert _found(img, True, monkeypatch) == []


def _washer():
    img = _canvas()
    cv2.circle(img, (80, 80), 40, 30, -1, cv2.LINE_AA)
    cv2.circle(img, (80, 80), 18, 235, -1, cv2.LINE_AA)
    return img


def _ring_and_line():
    img = _canvas()
    cv2.circle(img, (80, 80), 40, 30, 3, cv2.LINE_AA)
    cv2.line(img, (80, 120), (80, 158), 30, 3, cv2.LINE_AA)
    return img


def _hole_in_a_plate():
    img = np.full((160, 160), 40, np.uint8)
    cv2.circle(img, (80, 80), 20, 220, -1, cv2.LINE_AA)
    return img


def _ring_cut_open():
    img = _canvas()
    cv2.ellipse(img, (80, 80), (36, 36), 0, 30, 330, 30, 14, cv2.LINE_AA)
    return img


def _touching_rings():
    img = _canvas()
    cv2.circle(img, (70, 80), 30, 30, 12, cv2.LINE_AA)
    cv2.circle(img, (114, 80), 30, 30, 12, cv2.LINE_AA)
    return img


def _thin_line_against_a_thick_ring():
    img = np.full((200, 200), 150, np.uint8)
    cv2.line(img, (0, 20), (70, 95), 60, 3, cv2.LINE_AA)           # ends under the ring
    cv2.circle(img, (110, 110), 45, 60, 22, cv2.LINE_AA)
    return cv2.GaussianBlur(img, (0, 0), 1.0)


def _disc_on_a_line():
    img = _canvas()
    cv2.line(img, (0, 80), (159, 80), 30, 14)
    cv2.circle(img, (80, 80), 40, 120, -1, cv2.LINE_AA)
    return img


@pytest.mark.parametrize("make", [lambda: _glyph("O"), lambda: _glyph("0", 2.2, 4), _washer, _ring_and_line,
                                  _hole_in_a_plate, _ring_cut_open, _touching_rings,
                                  _thin_line_against_a_thick_ring, _disc_on_a_line],
                         ids=["O", "0", "washer", "drawn ring with a line", "hole in a plate", "ring cut open",
                              "touching rings", "thin line against a thick ring", "disc on a line"])
def test_rings_holes_and_discs_are_kept(make, monkeypatch):
    """Ink that is the ring alone, thin for its hole, not one piece beyond it, as wide as a
    line that is another object, or explained by other detections: the rule removes nothing."""
    img = make()
    before = _found(img, False, monkeypatch)
    assert before, "the scene must have detections for the rule to keep"
    assert _found(img, True, monkeypatch) == before


def test_a_washer_keeps_both_edges(monkeypatch):
    assert [pol for _, pol, _ in _found(_washer(), True, monkeypatch)] == [-1, 1]


def test_digits_in_the_cells_of_a_grid_are_removed_at_any_scale(monkeypatch):
    """Six digits with one loop each in a 3 x 2 grid of cells, drawn at 1x and 2x: too few and
    too far apart for the crowd and row rules; the counter rule removes all their loops. (An
    '8' stays: each of its loops is explained by the other, as two touching rings are.)"""
    for factor in (1, 2):
        cell = 70 * factor
        img = np.full((2 * cell, 3 * cell), 230, np.uint8)
        for k, digit in enumerate("696969"):
            row, col = divmod(k, 3)
            cv2.putText(img, digit, (col * cell + 18 * factor, row * cell + 52 * factor), cv2.FONT_HERSHEY_SIMPLEX,
                        1.4 * factor, 25, 3 * factor, cv2.LINE_AA)
        img = cv2.GaussianBlur(img, (0, 0), 0.7)
        before, after = _found(img, False, monkeypatch), _found(img, True, monkeypatch)
        assert len(before) >= 8
        assert after == []
