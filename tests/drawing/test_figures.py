"""Figures of point-set fits: what is drawn, where, and how it is saved."""

import numpy as np
import pytest

import visionfit
from visionfit.drawing.figures import Curve, auto_view, fit_curve, plot_fits, save_figure
from visionfit.errors import VisionfitError
from visionfit.io.samples import sample_points_path


def _drawn(ax):
    """The (N, 2) vertices of every line with data (NaN breaks removed)."""
    out = []
    for line in ax.get_lines():
        xy = np.column_stack(line.get_data()).astype(float)
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if len(xy):
            out.append(xy)
    return out


def _legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_ellipse_is_drawn_on_its_curve_with_equal_axes():
    e = visionfit.Ellipse((2, -1), (4, 1.5), 0.6)
    pts = e.sample(15)
    fig = plot_fits(pts, [fit_curve(visionfit.fit(pts, "fitzgibbon"))], labels=True)
    ax = fig.axes[0]
    assert ax.get_aspect() == 1.0
    curve, points = _drawn(ax)
    assert np.max(e.distance(curve)) < 1e-6          # the drawn polyline lies on the fitted ellipse
    np.testing.assert_allclose(points, pts)
    assert [t.get_text() for t in ax.texts] == [str(i) for i in range(1, 16)]
    assert _legend_texts(ax) == ["fitzgibbon (ellipse)", "points"]


def test_hyperbola_has_both_branches_crossing_the_view():
    conic = visionfit.Conic([1, 0, -1, 0, 0, -1])      # x^2 - y^2 = 1
    view = (-5, 5, -5, 5)
    ax = plot_fits(None, [Curve(conic, "h")], view=view).axes[0]
    lines = _drawn(ax)
    assert len(lines) == 2
    for line in lines:
        assert np.max(np.abs(conic.evaluate(line)) / (1 + np.sum(line**2, axis=1))) < 1e-9
        inside = (np.abs(line[:, 0]) <= 5) & (np.abs(line[:, 1]) <= 5)
        edge = np.sqrt(24)                                               # where the branch leaves the view
        assert line[inside, 1].max() > edge - 0.05 and line[inside, 1].min() < -edge + 0.05
        assert line[~inside, 1].max() > edge and line[~inside, 1].min() < -edge   # and goes on beyond it
    signs = sorted(np.sign(line[:, 0]).mean() for line in lines)
    assert signs == [-1.0, 1.0]                                        # one branch each side
    assert ax.get_xlim() == (-5, 5) and ax.get_ylim() == (-5, 5)


def test_parabola_and_line_pair_are_contoured_and_listed_in_the_legend():
    ax = plot_fits(None, [visionfit.Conic([1, 0, 0, 0, -1, 0]), visionfit.Conic([1, 0, -1, 0, 0, 0])],
                   view=(-1, 1, -1, 1)).axes[0]
    assert len(ax.collections) == 2                                     # one contour set each
    assert _legend_texts(ax) == ["parabola", "degenerate"]
    for cs, conic in zip(ax.collections, [visionfit.Conic([1, 0, 0, 0, -1, 0])]):
        verts = np.vstack([p.vertices for p in cs.get_paths()])
        assert np.max(np.abs(conic.evaluate(verts))) < 0.02            # grid resolution of the contour


def test_fit_without_a_conic_appears_in_the_legend_only():
    pts = visionfit.load_points(sample_points_path("ptsesp1"))
    geo = visionfit.fit(pts, "geometric")
    assert geo.conic is None
    ax = plot_fits(pts, [geo]).axes[0]
    assert _legend_texts(ax)[0] == "geometric: no finite ellipse (unbounded)"
    assert len(_drawn(ax)) == 1                                         # just the points


def test_view_keeps_points_and_leaves_out_huge_ellipses():
    pts = visionfit.load_points(sample_points_path("ptsexcen2"))
    fits = [fit_curve(visionfit.fit(pts, m)) for m in ("rosin", "geometric")]
    xmin, xmax, ymin, ymax = auto_view(pts, fits)
    assert xmin < pts[:, 0].min() and xmax > pts[:, 0].max()
    assert ymin < pts[:, 1].min() and ymax > pts[:, 1].max()
    geo = fits[1].conic.to_ellipse()
    assert ymax - ymin < geo.a                                          # the 10-unit ellipse is clipped
    rosin_top = fits[0].conic.to_ellipse().sample(400)[:, 1].max()
    assert ymax > rosin_top                                             # the small one is shown whole


@pytest.mark.parametrize("ext, magic", [("png", b"\x89PNG"), ("svg", b"<?xml"), ("pdf", b"%PDF")])
def test_save_formats(tmp_path, ext, magic):
    pts = visionfit.Ellipse((0, 0), (3, 1), 0).sample(10)
    path = save_figure(plot_fits(pts, [visionfit.fit(pts, "gander")]), tmp_path / f"f.{ext}")
    assert open(path, "rb").read(5).startswith(magic)


def test_svg_is_vector(tmp_path):
    pts = visionfit.Ellipse((0, 0), (3, 1), 0).sample(10)
    text = open(save_figure(plot_fits(pts, [visionfit.fit(pts, "gander")]), tmp_path / "f.svg")).read()
    assert "<path" in text and "<image" not in text


def test_save_errors_are_visionfit_errors(tmp_path):
    fig = plot_fits(np.zeros((1, 2)))
    with pytest.raises(VisionfitError, match="jpg"):
        save_figure(fig, tmp_path / "f.jpg")
    with pytest.raises(VisionfitError, match="cannot write"):
        save_figure(fig, tmp_path / "missing" / "f.png")
    with pytest.raises(VisionfitError, match="cannot draw"):
        plot_fits(None, ["not a curve"])
    with pytest.raises(VisionfitError, match="style"):
        Curve(None, "x", style="dotted")


@pytest.mark.parametrize("points", [[[1e12, 1e12]] * 3, [[1e12, 0.0], [1e12, 5e-324]], [[0.0, 0.0]]])
def test_points_at_one_place_far_from_the_origin_still_get_a_view(points):
    xmin, xmax, ymin, ymax = auto_view(np.array(points), [])
    assert xmin < xmax and ymin < ymax
    plot_fits(points)
