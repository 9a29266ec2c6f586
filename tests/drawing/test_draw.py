
import numpy as np
import pytest

import visionfit as vf
from visionfit.cross_check import crosscheck
from visionfit.drawing.render import render
from visionfit.errors import DrawError
from visionfit.io.images import save_image, to_rgb8


def _ink(img, background):
    return np.any(img != background, axis=-1)


def test_the_ellipse_is_drawn_where_it_is():
    e = vf.Ellipse((200.3, 150.7), (120.2, 60.4), 0.4)
    out = render(np.zeros((300, 400), np.uint8), e, labels=False, thickness=1)
    ys, xs = np.nonzero(_ink(out, 0))
    d = e.distance(np.column_stack([xs, ys]))
    assert np.percentile(d, 95) < 1.5  # anti-aliased line of width 1 around the true curve
    on_curve = np.round(e.sample(200)).astype(int)
    assert np.mean(_ink(out, 0)[on_curve[:, 1], on_curve[:, 0]]) > 0.95


@pytest.mark.parametrize("image", [
    np.zeros((50, 60), np.uint8), np.zeros((50, 60, 3), np.uint8), np.zeros((50, 60, 4), np.uint8),
    np.zeros((50, 60), np.uint16), np.random.default_rng(0).random((50, 60)), np.zeros((50, 60), bool),
])
def test_input_kinds_give_rgb8_of_the_same_size(image):
    out = render(image, vf.Ellipse((30, 25), (20, 10), 0.0))
    assert out.shape == (50, 60, 3) and out.dtype == np.uint8


def test_several_methods_get_a_legend_and_distinct_colours():
    pts = vf.ellipse_points((200, 150), (100, 40), 0.3, 40, (0, 2.5), noise=1.0, seed=2)
    fits = [vf.fit(pts, m) for m in ("fitzgibbon", "geometric")]
    out = render(np.zeros((300, 400), np.uint8), fits)
    colours = {tuple(c) for c in out.reshape(-1, 3)[::7] if c.any()}
    assert len(colours) > 2
    legend_corner = out[5:40, 5:120]
    assert legend_corner.any()


def test_hyperbolas_and_crosschecks_render():
    from tests.conftest import sample_points

    pts = sample_points("ptsesp1") * 30 + 40
    out = render(np.zeros((400, 400), np.uint8), vf.fit(pts, "paton"))
    assert out.any()
    out = render(np.zeros((400, 400), np.uint8), crosscheck(pts, reference="fitzgibbon"))
    assert out.any()


def test_bad_inputs():
    with pytest.raises(DrawError):
        to_rgb8(np.zeros((4, 4, 2)))
    with pytest.raises(DrawError):
        to_rgb8(np.full((4, 4), np.nan))
    with pytest.raises(DrawError):
        render(np.zeros((10, 10)), ["not an ellipse"])


def test_save_image(tmp_path):
    img = render(np.zeros((40, 40), np.uint8), vf.Ellipse((20, 20), (10, 5), 1.0))
    save_image(tmp_path / "a.png", img)
    save_image(tmp_path / "a.jpg", img)
    assert (tmp_path / "a.png").stat().st_size > 0 and (tmp_path / "a.jpg").stat().st_size > 0
    with pytest.raises(DrawError, match=".png"):
        save_image(tmp_path / "a.gif", img)
    with pytest.raises(DrawError, match="cannot write"):
        save_image(tmp_path / "missing" / "a.png", img)


def test_saved_files_keep_rgb_order(tmp_path):
    import cv2

    img = np.zeros((10, 10, 3), np.uint8)
    img[..., 0] = 255  # pure red in RGB
    save_image(tmp_path / "red.png", img)
    bgr = cv2.imread(str(tmp_path / "red.png"))
    assert bgr[0, 0].tolist() == [0, 0, 255]


def test_palette_gives_every_compared_fit_its_own_colour():
    from visionfit.cross_check import PEERS
    from visionfit.drawing.palette import PALETTE
    assert len(set(PALETTE)) == len(PALETTE) >= len(vf.METHODS) + len(PEERS)
