"""render's refusals (DrawError, said clearly), its colour arguments and a path as the image."""

import cv2
import numpy as np
import pytest

import visionfit as vf
from visionfit.drawing.render import render

E = vf.Ellipse((30, 25), (20, 10), 0.3)
IMG = np.zeros((50, 60), np.uint8)


def test_draw_error_is_exported():
    assert vf.DrawError is vf.errors.DrawError and issubclass(vf.DrawError, vf.VisionfitError)
    from visionfit import DrawError  # noqa: F401  (importable by name, like every name in __all__)


@pytest.mark.parametrize("things, words", [
    (None, "nothing to draw"),
    (5, "cannot draw a int"),
    ("ellipse", "cannot draw a str"),
    ([E, 3.5], "cannot draw a float (item 1)"),
    ({"center": (1, 2)}, "cannot draw a dict"),
])
def test_things_that_cannot_be_drawn(things, words):
    with pytest.raises(vf.DrawError, match=words.replace("(", r"\(").replace(")", r"\)")):
        render(IMG, things)


@pytest.mark.parametrize("option, words", [
    ({"thickness": -1}, "thickness must be a whole number of pixels from 1 to 100"),
    ({"thickness": 2.5}, "thickness"),
    ({"thickness": 10**6}, "thickness"),
    ({"thickness": True}, "thickness"),
    ({"font_scale": 0}, "font_scale"),
    ({"font_scale": float("nan")}, "font_scale"),
    ({"color": "reddish"}, "unknown color 'reddish'"),
    ({"color": (1, 2)}, "triple"),
    ({"color": (0, 0, 256)}, "0..255"),
    ({"legend": "left"}, "legend must be"),
])
def test_bad_options(option, words):
    with pytest.raises(vf.DrawError, match=words):
        render(IMG, E, **option)


def test_a_legend_of_nothing_is_refused():
    with pytest.raises(vf.DrawError, match="legend"):
        render(IMG, [], legend=True)
    assert render(IMG, []).shape == (50, 60, 3)       # drawing nothing is fine


@pytest.mark.parametrize("image, words", [
    ([[0, 1, 2], [3, 4]], "not an array of numbers"),
    (np.array([["a", "b"]]), "dtype"),
    (np.zeros((4, 4), complex), "dtype"),
    (None, "no image"),
])
def test_images_that_cannot_be_drawn_on(image, words):
    with pytest.raises(vf.DrawError, match=words):
        render(image, E)


@pytest.mark.parametrize("color, rgb", [("red", (255, 50, 50)), ("#00ff80", (0, 255, 128)), ((10, 200, 30), (10, 200, 30)),
                                        (np.array([1, 2, 3]), (1, 2, 3))])
def test_color_names_hex_and_triples(color, rgb):
    out = render(np.zeros((100, 120), np.uint8), vf.Ellipse((60, 50), (40, 20), 0.0), color=color, labels=False,
                 thickness=3)
    # the middle of the line, on the ellipse's right vertex, has the colour asked for
    assert tuple(out[50, 100]) == rgb


def test_a_path_is_read(tmp_path):
    path = tmp_path / "gray.png"
    cv2.imwrite(str(path), np.full((40, 50), 90, np.uint8))
    out = render(str(path), vf.Ellipse((25, 20), (10, 5), 0.0), labels=False)
    assert out.shape == (40, 50, 3) and out[0, 0].tolist() == [90, 90, 90]
    with pytest.raises(vf.ImageError):
        render(tmp_path / "missing.png", E)
