"""Duplicate removal (visionfit.detection.duplicates) against the dense pair loop it replaced."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from visionfit import Ellipse
from visionfit.bench.scenes import FAMILIES, make_scene
from visionfit.detection.arcs import find_arcs
from visionfit.detection.duplicates import without_duplicates
from visionfit.detection.edges import detect_edges
from visionfit.detection.parameters import check_parameters
from visionfit.detection.pipeline import LOOSE_TOLERANCE, _search
from visionfit.detection.verification import reach
from visionfit.io.images import to_gray


def reference(found, max_iou, n_points):
    """The implementation before the spatial index: every kept one compared with every
    later one, supports marked in a dense (results x edge points) matrix."""
    found = sorted(found, key=lambda f: -f[1].score)
    kept = []
    marks = np.zeros((len(found), n_points), dtype=bool)
    for ellipse, s, cand in found:
        shared = np.count_nonzero(marks[:len(kept), s.ids], axis=1) if kept else ()
        if not any(c.polarity == cand.polarity and _same(ellipse, s, e, t, n, max_iou)
                   for (e, t, c), n in zip(kept, shared)):
            marks[len(kept), s.ids] = True
            kept.append((ellipse, s, cand))
    return kept


def _same(first, first_support, second, second_support, shared, max_iou):
    if shared >= 0.5 * min(first_support.ids.size, second_support.ids.size):
        return True
    if not (math.dist(first.center, second.center) < min(first.b, second.b) and 0.5 < first.a / second.a < 2.0):
        return False
    small, big = sorted((first.area, second.area))
    return small > max_iou * big and first.iou(second) > max_iou


def verified(image):
    """The verified ellipses of ``detect(image)`` before duplicate removal, and the edge count."""
    p = check_parameters({})
    gray = to_gray(image)
    p["max_axis"] = float(max(gray.shape))
    edges = detect_edges(gray, p["sigma"], p["thresholds"], reach=reach(LOOSE_TOLERANCE * p["tolerance"]))
    return _search(edges, find_arcs(edges), p), len(edges)


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("clean", [False, True])
def test_same_results_as_the_pair_loop_on_benchmark_scenes(family, clean):
    for seed in range(3):
        found, n = verified(make_scene(family, seed, clean=clean).image)
        new, old = without_duplicates(found, 0.9, n), reference(found, 0.9, n)
        assert [id(f[0]) for f in new] == [id(f[0]) for f in old]
        assert len(new) <= len(found)


def _result(ellipse, score, ids, polarity):
    return (ellipse, SimpleNamespace(score=score, ids=np.unique(ids)), SimpleNamespace(polarity=polarity))


def crowd(rng, clusters, per_cluster, n_points):
    """Clusters of nearly equal ellipses of both polarities, each with supports drawn from a
    shared pool of edge points (so pairs share none, some or most of their points)."""
    found = []
    for _ in range(clusters):
        centre, a = rng.uniform(20, 480, 2), rng.uniform(5, 40)
        pool = rng.choice(n_points, size=int(8 * a), replace=False)
        for _ in range(per_cluster):
            jitter = rng.normal(0, rng.choice([0.05, 0.5, 3.0]), 2)
            axes = sorted(a * rng.uniform(0.6, 1.0, 2) * rng.choice([1.0, 1.02, 1.8]), reverse=True)
            ellipse = Ellipse(tuple(centre + jitter), tuple(axes), float(rng.uniform(0, math.pi)))
            ids = rng.choice(pool, size=int(rng.integers(6, pool.size)), replace=False)
            found.append(_result(ellipse, float(rng.choice([0.7, 0.8, 0.9, rng.uniform(0.6, 1)])), ids,
                                 int(rng.choice([-1, 1]))))
    return found


@pytest.mark.parametrize("seed", range(4))
def test_same_results_as_the_pair_loop_on_crowds_of_near_duplicates(seed):
    rng = np.random.default_rng(seed)
    found = crowd(rng, clusters=25, per_cluster=8, n_points=5000)
    for max_iou in (0.5, 0.9):
        new, old = without_duplicates(found, max_iou, 5000), reference(found, max_iou, 5000)
        assert [id(f[0]) for f in new] == [id(f[0]) for f in old]
        assert 25 <= len(new) < len(found)   # at least one per cluster survives, some are dropped


def test_opposite_polarities_and_distant_ellipses_are_kept():
    ids = np.arange(40)
    inner = _result(Ellipse((50, 50), (20, 12), 0.3), 0.9, ids, 1)
    outer = _result(Ellipse((50, 50), (20.5, 12.5), 0.3), 0.8, ids, -1)
    far = _result(Ellipse((150, 50), (20, 12), 0.3), 0.7, ids + 100, 1)
    assert len(without_duplicates([inner, outer, far], 0.9, 200)) == 3
    same = _result(Ellipse((50.2, 50), (20.1, 12), 0.3), 0.95, ids + 200, 1)
    kept = without_duplicates([inner, outer, far, same], 0.9, 300)
    assert [r[1].score for r in kept] == [0.95, 0.8, 0.7]


def test_empty_and_single():
    one = _result(Ellipse((5, 5), (3, 2), 0), 0.9, np.arange(6), 1)
    assert without_duplicates([], 0.9, 0) == []
    assert without_duplicates([one], 0.9, 6) == [one]
