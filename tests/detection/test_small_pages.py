"""detect runs with numpy's huge-page request off, and gives it back as it was."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import visionfit
from visionfit import _pages
from visionfit.detection import pipeline

if _pages._set_madvise_hugepage is None:
    pytest.skip("this numpy has no huge-page switch", allow_module_level=True)


def _huge_pages_requested() -> bool:
    state = _pages._set_madvise_hugepage(True)
    _pages._set_madvise_hugepage(state)
    return state


@pytest.fixture
def disc():
    yy, xx = np.mgrid[0:120, 0:160]
    return np.where(((xx - 80.3) / 40) ** 2 + ((yy - 60.1) / 25) ** 2 <= 1, 200, 40).astype(np.uint8)


@pytest.fixture
def seen(monkeypatch):
    """The huge-page request as each edge stage of detect saw it."""
    states, edges = [], pipeline.detect_edges

    def watched(*args, **kwargs):
        states.append(_huge_pages_requested())
        return edges(*args, **kwargs)

    monkeypatch.setattr(pipeline, "detect_edges", watched)
    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    return states


@pytest.mark.parametrize("before", [True, False])
def test_off_inside_detect_and_restored_after(disc, seen, before):
    previous = _pages._set_madvise_hugepage(before)
    try:
        found = visionfit.detect(disc)
        assert _huge_pages_requested() is before
    finally:
        _pages._set_madvise_hugepage(previous)
    assert len(found) == 1
    assert seen and not any(seen)


def test_the_users_own_setting_is_kept(disc, seen, monkeypatch):
    monkeypatch.setenv("NUMPY_MADVISE_HUGEPAGE", "1")
    previous = _pages._set_madvise_hugepage(True)
    try:
        visionfit.detect(disc)
    finally:
        _pages._set_madvise_hugepage(previous)
    assert seen and all(seen)


def test_concurrent_calls_restore_the_setting_once_all_are_done(disc, monkeypatch):
    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    previous = _pages._set_madvise_hugepage(True)
    try:
        results = [None] * 6
        threads = [threading.Thread(target=lambda k=k: results.__setitem__(k, visionfit.detect(disc))) for k in range(6)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert _huge_pages_requested() is True
    finally:
        _pages._set_madvise_hugepage(previous)
    assert all(r is not None and len(r) == 1 for r in results)
    assert _pages._holders == 0


def test_an_error_inside_restores_the_setting():
    previous = _pages._set_madvise_hugepage(True)
    try:
        with pytest.raises(visionfit.ImageError):
            visionfit.detect(np.full((20, 20), np.nan))
        assert _huge_pages_requested() is True
    finally:
        _pages._set_madvise_hugepage(previous)
