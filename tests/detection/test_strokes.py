"""Strokes: thin line-drawn ellipses are one detection of their centre line, with width and edges."""

import json
import math

import cv2
import numpy as np
import pytest

import visionfit as vf
from visionfit.detection.strokes import MAX_STROKE_SIGMAS, edge_separation, stroke_width
from visionfit.detection.summary import detection_summary
from visionfit.geometry.conics import Ellipse


def stroke_image(shape, lines, background=210.0, ink=40.0, blur=0.0, ss=8):
    """Anti-aliased ellipses drawn as lines: each (centre-line ellipse, width) paints the points
    within width / 2 of the ellipse (exact distance, ss x ss samples per pixel)."""
    h, w = shape
    ink_cover = np.zeros(shape)
    sub = (np.arange(ss) + 0.5) / ss - 0.5
    for e, width in lines:
        reach = e.a + width + 2
        x0, x1 = max(0, int(e.center[0] - reach)), min(w, int(e.center[0] + reach) + 2)
        y0, y1 = max(0, int(e.center[1] - reach)), min(h, int(e.center[1] + reach) + 2)
        xs = (np.arange(x0, x1)[:, None] + sub).ravel()
        ys = (np.arange(y0, y1)[:, None] + sub).ravel()
        pts = np.column_stack([np.tile(xs, len(ys)), np.repeat(ys, len(xs))])
        u = e.to_local(pts)
        near = np.abs(np.hypot(u[:, 0] / e.a, u[:, 1] / e.b) - 1) < (width + 2) / e.b
        on = np.zeros(len(pts), bool)
        on[near] = e.distance(pts[near]) <= width / 2
        cover = on.reshape(y1 - y0, ss, x1 - x0, ss).mean(axis=(1, 3))
        ink_cover[y0:y1, x0:x1] = np.maximum(ink_cover[y0:y1, x0:x1], cover)
    img = background + (ink - background) * ink_cover
    return cv2.GaussianBlur(img, (0, 0), blur) if blur else img


def _random_line(rng, width, a_range=(14, 100)):
    a = rng.uniform(*a_range)
    return Ellipse((150 + rng.random(), 120 + rng.random()), (a, a * rng.uniform(0.4, 1.0)), rng.uniform(0, math.pi)), width


@pytest.mark.parametrize("width", [1.5, 2.0, 2.5, 3.0])
def test_a_thin_stroke_is_one_detection_of_its_centre_line(width):
    rng = np.random.default_rng(int(width * 10))
    for _ in range(4):
        truth, _ = line = _random_line(rng, width)
        found = vf.detect(stroke_image((240, 300), [line]))
        assert [d.source for d in found] == ["stroke"]
        d = found[0]
        # measured: centre errors under 0.01 px, semi-axes under 0.02 px
        assert math.dist(d.ellipse.center, truth.center) <= 0.05
        assert abs(d.ellipse.a - truth.a) <= 0.05 and abs(d.ellipse.b - truth.b) <= 0.05
        # the width of thin lines comes from the blurred edges' distance: measured within 0.2 px
        assert abs(d.width - width) <= 0.35
        inner, outer = d.edges
        assert inner.a < d.ellipse.a < outer.a and inner.b < d.ellipse.b < outer.b
        assert abs((outer.b - inner.b) - d.width) <= 0.2
        assert d.polarity == 1                                   # a dark line
        assert len(d.points) > 1.6 * truth.perimeter              # both edges' points (about 1 per px)


def test_a_bright_stroke_on_a_dark_background_has_polarity_minus_one():
    line = (Ellipse((150.4, 120.3), (70, 45), 0.7), 2.0)
    found = vf.detect(stroke_image((240, 300), [line], background=30.0, ink=230.0))
    assert [(d.source, d.polarity) for d in found] == [("stroke", -1)]
    assert math.dist(found[0].ellipse.center, line[0].center) <= 0.05


def test_a_thin_line_blurred_into_a_single_ridge_is_one_stroke():
    """A 1.5 px line blurred with sigma 1 is one ridge in the image; its two flanks are
    still two gradient maxima, and they make one stroke."""
    rng = np.random.default_rng(5)
    for _ in range(3):
        truth, _ = line = _random_line(rng, 1.5, (25, 100))
        found = vf.detect(stroke_image((240, 300), [line], blur=1.0))
        assert [d.source for d in found] == ["stroke"]
        assert math.dist(found[0].ellipse.center, truth.center) <= 0.05
        assert abs(found[0].ellipse.b - truth.b) <= 0.05


@pytest.mark.parametrize("width, blur", [(1.5, 1.3), (1.5, 1.5), (2.0, 1.3), (2.0, 1.5)])
def test_a_thin_line_blurred_past_its_width_is_one_stroke(width, blur):
    """Blurred by more than about 1.2 px, a 1.5-2 px line is one dip whose width the image
    cannot show, and its flanks are 3.8-4.2 px apart, farther than three of the detector's
    blur scales (3.6 px): they are one line by the picture's own blur, which the band fit
    measures (all 24 of each such row of scripts/bench_strokes.py; none or 7 of 24 before)."""
    rng = np.random.default_rng(int(100 * width + 10 * blur))
    for _ in range(3):
        truth, _ = line = _random_line(rng, width, (25, 100))
        found = vf.detect(stroke_image((240, 300), [line], blur=blur))
        assert [d.source for d in found] == ["stroke"]
        # measured: centre errors under 0.02 px, semi-axes under 0.03 px
        assert math.dist(found[0].ellipse.center, truth.center) <= 0.05
        assert abs(found[0].ellipse.a - truth.a) <= 0.05 and abs(found[0].ellipse.b - truth.b) <= 0.05


def test_noisy_strokes_are_still_one_detection():
    rng = np.random.default_rng(11)
    for width in (1.5, 3.0):
        truth, _ = line = _random_line(rng, width, (30, 100))
        img = stroke_image((240, 300), [line]) + rng.normal(0, 4, (240, 300))
        found = vf.detect(img)
        assert [d.source for d in found] == ["stroke"]
        assert math.dist(found[0].ellipse.center, truth.center) <= 0.05


@pytest.mark.parametrize("width, gap", [(2.0, 4.0), (3.0, 2.0), (1.5, 3.0)])
def test_concentric_rings_are_one_stroke_each_never_merged_across_the_gap(width, gap):
    centre = (150.3, 149.6)
    radii = [30 + k * (width + gap) for k in range(6)]
    img = stroke_image((300, 300), [(Ellipse(centre, (r, r), 0.0), width) for r in radii])
    found = sorted(vf.detect(img), key=lambda d: d.ellipse.a)
    assert [d.source for d in found] == ["stroke"] * len(radii)
    for k, (d, r) in enumerate(zip(found, radii)):
        assert math.dist(d.ellipse.center, centre) <= 0.05
        # the innermost and outermost rings have a neighbour on one side only, whose blur
        # pushes that edge away: their centre lines lie up to 0.21 px off (measured) when the
        # gap is narrower than about three blur scales; the others are symmetric
        off = 0.25 if k in (0, len(radii) - 1) else 0.05
        assert abs(d.ellipse.a - r) <= off and abs(d.ellipse.b - r) <= off


def test_a_band_wider_than_the_stroke_limit_stays_two_edges():
    """A 7 px band is two objects at sigma 1 (limit 3 blur scales = 3.6 px), one
    stroke when smoothed with sigma 3 (limit 9.2 px)."""
    truth = Ellipse((150.2, 120.6), (80, 60), 0.4)
    img = stroke_image((240, 300), [(truth, 7.0)])
    found = vf.detect(img)
    assert sorted(d.source for d in found) == ["arc", "arc"]
    assert sorted(d.polarity for d in found) == [-1, 1]
    assert MAX_STROKE_SIGMAS * math.sqrt(1 + 0.47) < 7.0 < MAX_STROKE_SIGMAS * math.sqrt(9 + 0.47)
    wide = vf.detect(img, sigma=3.0)
    assert [d.source for d in wide] == ["stroke"]
    assert abs(wide[0].width - 7.0) <= 0.3
    assert math.dist(wide[0].ellipse.center, truth.center) <= 0.05


def test_the_demo_glass_rim_keeps_its_two_edges():
    found = vf.detect(vf.sample_path("images/glass_rim.png"))
    with open(vf.sample_path("images/glass_rim.json")) as f:
        truth = json.load(f)["ellipses"]
    rims = [Ellipse.from_dict(truth[k]) for k in ("rim_outer", "rim_inner") if k in truth]
    assert all(d.source != "stroke" for d in found)
    for rim in rims:
        assert max(d.ellipse.iou(rim) for d in found) > 0.97


def test_a_filled_ellipse_and_its_halo_are_not_a_stroke():
    """Two nested edges of the same polarity (a disc on a lighter ring) are a step, not a line."""
    img = np.full((200, 200), 220.0)
    for e, value in ((Ellipse((100.3, 99.6), (62, 45), 0.3), 140.0), (Ellipse((100.3, 99.6), (56, 39), 0.3), 40.0)):
        img = _paint(img, e, value)
    found = vf.detect(img)
    assert len(found) == 2 and all(d.source != "stroke" for d in found)


def _paint(img, e, value, ss=8):
    sub = (np.arange(ss) + 0.5) / ss - 0.5
    ys, xs = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    cover = np.zeros(img.shape)
    for dy in sub:
        for dx in sub:
            pts = np.column_stack([(xs + dx).ravel(), (ys + dy).ravel()])
            cover += e.contains(pts).reshape(img.shape)
    cover /= ss * ss
    return img * (1 - cover) + value * cover


def test_strokes_round_trip_through_json_and_the_summary():
    line = (Ellipse((150.4, 120.3), (70, 45), 0.7), 2.0)
    d = vf.detect(stroke_image((240, 300), [line]))[0]
    back = vf.Detection.from_dict(json.loads(json.dumps(d.to_dict())))
    assert back.width == d.width and back.edges == d.edges and back.source == "stroke"
    summary = json.loads(json.dumps(detection_summary(d, 0)))
    assert summary["source"] == "stroke" and summary["width"] == pytest.approx(d.width)
    assert [Ellipse.from_dict(e) for e in summary["edges"]] == list(d.edges)


def test_edges_have_no_width_or_edges():
    img = _paint(np.full((120, 120), 30.0), Ellipse((60.2, 59.7), (40, 25), 0.2), 220.0)
    d = vf.detect(img)[0]
    assert d.width is None and d.edges is None
    assert "width" not in detection_summary(d, 0) and "edges" not in detection_summary(d, 0)
    assert vf.Detection.from_dict(d.to_dict()).width is None


def test_stroke_width_inverts_the_edge_separation():
    widths = np.arange(0.8, 8.0, 0.4)
    seps = [edge_separation(w) for w in widths]
    assert np.all(np.diff(seps) >= 0)                        # wider lines, edges farther apart
    assert edge_separation(8.0) == pytest.approx(8.0, abs=0.05)   # wide lines: edges at their boundaries
    assert edge_separation(0.8) > 2.4                        # thin ones: about two blur scales apart
    for w in (1.5, 2.0, 3.0, 5.0):
        assert stroke_width(edge_separation(w)) == pytest.approx(w, abs=0.02)
    assert stroke_width(20.0) == pytest.approx(20.0, abs=0.1)   # beyond the table: the separation


# --- thin ellipses -----------------------------------------------------------------------


@pytest.mark.parametrize("a, b, degrees", [(200, 4, -15), (200, 5, 0), (200, 3, 20), (100, 3, 30), (50, 3, 10),
                                            (150, 4, 60)])
def test_thin_ellipses_are_found_with_their_length(a, b, degrees):
    """Tips sharper than a pixel and nearly straight sides give no arc; whole outlines do.
    With the default parameters: slender ellipses are in range down to half of min_axis."""
    truth = Ellipse((250.3, 150.6), (a, b), math.radians(degrees) % math.pi)
    img = _paint(np.full((300, 500), 40.0), truth, 200.0)
    found = vf.detect(img)
    assert len(found) == 1
    e = found[0].ellipse
    # measured: IoU >= 0.993, a within 1.5 px, the centre within 0.15 px along the major
    # axis (before the thin refit a ran 2-7 px long)
    assert e.iou(truth) > 0.99
    assert math.dist(e.center, truth.center) <= 0.2
    assert abs(e.a - a) <= 0.01 * a and abs(e.b - b) <= 0.05


def test_a_noisy_thin_ellipse_is_found():
    rng = np.random.default_rng(3)
    truth = Ellipse((250.3, 150.6), (180, 4), math.radians(-15) % math.pi)
    img = _paint(np.full((300, 500), 40.0), truth, 200.0) + rng.normal(0, 4, (300, 500))
    found = vf.detect(img)
    assert len(found) == 1 and found[0].ellipse.iou(truth) > 0.97


@pytest.mark.parametrize("crossing_degrees", [90])
def test_a_thin_ellipse_crossed_by_a_line_is_found(crossing_degrees):
    """A line across a thin ellipse joins its edge pixels to the ellipse's outline: the
    outline is also taken apart from the line where their gradients disagree. (Lines
    crossing at 35-60 degrees still hide it: their edges bend into the outline's.)"""
    truth = Ellipse((250.3, 150.6), (180, 3.5), math.radians(-15) % math.pi)
    img = _paint(np.full((300, 500), 120.0), truth, 230.0)
    t = math.radians(-15 + crossing_degrees)
    p0, p1 = (200 - 150 * math.cos(t), 164 - 150 * math.sin(t)), (200 + 150 * math.cos(t), 164 + 150 * math.sin(t))
    img = img.astype(np.float32)
    cv2.line(img, (round(p0[0]), round(p0[1])), (round(p1[0]), round(p1[1])), 20.0, 2, cv2.LINE_AA)
    img = cv2.GaussianBlur(img, (0, 0), 0.8)
    found = [d.ellipse for d in vf.detect(img)]
    assert [e for e in found if e.iou(truth) > 0.9]


def test_a_thin_ellipse_cut_by_the_frame_needs_an_explicit_min_axis():
    """Under the default min_axis a slender ellipse must show both tips (a line the border
    cuts may go on beyond it); with min_axis=2 it is in range as any other."""
    truth = Ellipse((90.3, 150.6), (150, 3), 0.0)
    img = _paint(np.full((300, 500), 40.0), truth, 200.0)
    assert vf.detect(img) == []
    assert [d for d in vf.detect(img, min_axis=2) if d.ellipse.iou(truth) > 0.95]


def test_small_slender_shapes_stay_below_min_axis():
    """The slender allowance is for long ellipses: 15 x 2.5 px is a speck of texture at the
    default min_axis, and is found when min_axis allows it."""
    truth = Ellipse((60.3, 50.6), (15, 2.5), 0.3)
    img = _paint(np.full((100, 120), 40.0), truth, 200.0)
    assert vf.detect(img) == []
    assert [d for d in vf.detect(img, min_axis=2) if d.ellipse.iou(truth) > 0.9]


@pytest.mark.parametrize("shape", ["bar", "lines", "thin bar"])
def test_straight_edges_make_no_thin_ellipses(shape):
    img = np.full((200, 400), 40.0)
    if shape == "bar":
        img[96:104, 50:350] = 200.0                          # a 300 x 8 rectangle
    elif shape == "thin bar":
        img[97:103, 80:320] = 200.0                          # 240 x 6
    else:
        for y in (60, 66, 72, 130, 135):
            img[y:y + 2, 30:370] = 200.0                     # parallel lines 2 px wide
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    assert vf.detect(img) == []
    assert vf.detect(img, min_axis=2) == []


def test_a_piece_of_a_long_bar_is_no_thin_ellipse():
    """Both sides of a bar run on past the tips of any ellipse fitted to part of it (the
    joint between bricks, a wire) and support nearly all of its perimeter."""
    img = np.full((200, 500), 120.0)
    img[97:103, :] = 200.0                                   # a bar across the whole image
    img[60:140, 200:204] = 60.0                              # a post crossing it
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    assert [d for d in vf.detect(img) if d.ellipse.b <= 0.2 * d.ellipse.a] == []


@pytest.mark.parametrize(("width", "blur"), [(1.5, 0.6), (2.5, 0.9), (3.0, 0.5)])
def test_the_band_fit_finds_the_minimum_scipy_least_squares_finds(width, blur):
    """The band's width and blur are fitted with MINPACK's Levenberg-Marquardt directly; on a
    noisy profile they agree with scipy's least_squares(method="lm") on the same model."""
    from scipy.optimize import least_squares
    from scipy.special import ndtr

    from visionfit.detection.band_profile import _design, _fitted_width

    xs = np.arange(-6.0, 6.0 + 1e-9, 0.25)
    profile = 200 - 150 * (ndtr((xs + width / 2) / blur) - ndtr((xs - width / 2) / blur))
    profile += np.random.default_rng(3).normal(0, 2.0, xs.size)

    def residuals(q):
        design = _design(xs, abs(q[0]), abs(q[1]))
        gram = design.T @ design + 1e-9 * np.eye(3)
        return design @ np.linalg.solve(gram, design.T @ profile) - profile

    reference = least_squares(residuals, [3.5, 1.0], method="lm", x_scale=[1.0, 1.0])
    found = _fitted_width(xs, profile, 3.5)
    assert reference.success and found is not None
    assert found == pytest.approx(np.abs(reference.x), abs=1e-6)
    assert found[0] == pytest.approx(width, abs=0.3)


@pytest.mark.parametrize("width", [2.5, 3.0])
@pytest.mark.parametrize("blur", [0.5, 0.8])
def test_the_band_width_of_a_line_half_over_another_shape(width, blur):
    """What lies beside a line changes along it: here half of a ring runs over a shape brighter
    or darker than the background, on both its sides. Each normal has its own levels, so the
    width is still measured within 0.2 px (a median profile of both halves read such lines
    anywhere from 0 to 3 px)."""
    from visionfit.detection.band_profile import band_width

    rng = np.random.default_rng(int(10 * width + blur * 10))
    n, ss = 200, 4
    yy, xx = np.mgrid[0:n * ss, 0:n * ss] / ss - (ss - 1) / (2 * ss)
    cx, cy, r0 = n / 2 + 0.3, n / 2 - 0.2, 0.3 * n
    r = np.hypot(xx - cx, yy - cy)
    for cut in (-6.0, -1.0, 3.0):
        for shape_level in (100.0, 230.0):
            img = np.full(r.shape, 170.0)
            img[(xx > cx + cut) & (r < r0 + 15)] = shape_level
            img[np.abs(r - r0) <= width / 2] = 60.0
            img = cv2.GaussianBlur(img.reshape(n, ss, n, ss).mean(axis=(1, 3)), (0, 0), blur)
            img += rng.normal(0, 4.0, img.shape)
            edge = width / 2 + 0.5
            measured = band_width(img, Ellipse((cx, cy), (r0 - edge, r0 - edge), 0.0),
                                  Ellipse((cx, cy), (r0 + edge, r0 + edge), 0.0))
            assert measured is not None
            assert measured[0] == pytest.approx(width, abs=0.2), (cut, shape_level)
