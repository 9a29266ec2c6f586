"""Figures are written whole or not at all: an interrupted or failing save leaves no partial file."""

import errno

import pytest
from matplotlib.figure import Figure

import visionfit as vf
from visionfit.drawing.figures import plot_fits, save_figure


def _half_then(exc):
    def savefig(self, fname, **kwargs):
        with open(fname, "wb") as fh:
            fh.write(b"\x89PNG half a figure")
        raise exc
    return savefig


@pytest.mark.parametrize("exc, caught", [(KeyboardInterrupt(), KeyboardInterrupt),
                                         (OSError(errno.ENOSPC, "No space left on device"), vf.DrawError)])
def test_an_interrupted_or_failed_save_leaves_the_old_file_or_none(tmp_path, monkeypatch, exc, caught):
    pts = vf.Ellipse((0, 0), (3, 1), 0.3).sample(12)
    fig = plot_fits(pts, [vf.fit(pts, "fitzgibbon")])
    old = tmp_path / "old.png"
    save_figure(fig, old)
    before = old.read_bytes()
    monkeypatch.setattr(Figure, "savefig", _half_then(exc))
    with pytest.raises(caught) as info:
        save_figure(fig, old)
    with pytest.raises(caught):
        save_figure(fig, tmp_path / "new.svg")
    assert old.read_bytes() == before and not (tmp_path / "new.svg").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.png"]         # no temporary file either
    if caught is vf.DrawError:
        assert "the disk is full" in str(info.value)
