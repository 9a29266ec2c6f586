"""The detector's batched steps give the answers of the one-at-a-time definitions."""

from __future__ import annotations

import math

import numpy as np
import pytest

import visionfit
from visionfit import Ellipse
from visionfit._arrays import first_occurrences, unique_sorted
from visionfit.bench.scenes import make_scene
from visionfit.detection.arcs import edge_chains, find_arcs, split_arcs
from visionfit.detection.candidate_fits import direct_fits
from visionfit.detection.edges import detect_edges, percentiles
from visionfit.detection.verification import support, support_many
from visionfit.io.images import to_gray


@pytest.fixture(scope="module")
def scene_edges():
    scene = make_scene("overlapping", 3)
    return scene, detect_edges(to_gray(scene.image))


def test_support_many_matches_support_one_by_one(scene_edges):
    scene, edges = scene_edges
    rng = np.random.default_rng(5)
    ellipses = [Ellipse((e.center[0] + rng.normal(0, 0.7), e.center[1] + rng.normal(0, 0.7)),
                        (e.a * rng.uniform(0.98, 1.02), e.b * rng.uniform(0.98, 1.02)), e.angle)
                for e in scene.ellipses for _ in range(2)]
    polarities = rng.choice([-1, 0, 1], len(ellipses))
    for tolerance, angle in ((1.0, math.radians(20)), (2.0, math.radians(30))):
        for s, e, pol in zip(support_many(ellipses, polarities, edges, tolerance, angle), ellipses, polarities):
            one = support(e, int(pol), edges, tolerance, angle)
            assert np.array_equal(s.ids, one.ids)
            assert np.array_equal(s.supported, one.supported)
            assert s.coverage == one.coverage
            assert s.score == pytest.approx(one.score, abs=1e-12)



def test_support_many_in_blocks_gives_the_answers_of_one_block(scene_edges, monkeypatch):
    from visionfit.detection import verification
    scene, edges = scene_edges
    ellipses = [Ellipse(e.center, (e.a * f, e.b * f), e.angle) for e in scene.ellipses for f in (0.99, 1.0, 1.01)]
    polarities = [(-1) ** k for k in range(len(ellipses))]
    whole = support_many(ellipses, polarities, edges)
    monkeypatch.setattr(verification, "BLOCK_SAMPLES", 300)   # a few ellipses a block
    assert len(verification._blocks(verification._parameters(ellipses)[1])) > 3
    for s, one in zip(support_many(ellipses, polarities, edges), whole, strict=True):
        assert np.array_equal(s.ids, one.ids) and np.array_equal(s.supported, one.supported)
        assert (s.score, s.coverage) == (one.score, one.coverage)

def test_direct_fits_agree_with_the_registry_fit(scene_edges):
    _, edges = scene_edges
    sets = [arc.ids for arc in find_arcs(edges) if len(arc) >= 20][:12]
    fits = direct_fits(edges.points[np.concatenate(sets)], [len(s) for s in sets])
    compared = 0
    for ids, fitted in zip(sets, fits):
        reference = visionfit.fit(edges.points[ids], "fitzgibbon", normalize=True).ellipse
        if fitted is None or reference is None or reference.a > 1000:
            continue
        compared += 1
        e, _ = fitted
        assert math.dist(e.center, reference.center) < 1e-6 * reference.a
        assert e.semi_axes == pytest.approx(reference.semi_axes, rel=1e-6)
    assert compared >= 5



def test_direct_fits_in_blocks_give_the_answers_of_one_block(scene_edges, monkeypatch):
    from visionfit.detection import candidate_fits
    _, edges = scene_edges
    sets = [arc.ids for arc in find_arcs(edges)] + [np.arange(4), np.arange(300)]
    points, counts = edges.points[np.concatenate(sets)], [len(s) for s in sets]
    whole = direct_fits(points, counts, min_axis=2.0)
    monkeypatch.setattr(candidate_fits, "BLOCK_POINTS", 50)   # blocks of a few sets, the largest alone
    blocks = direct_fits(points, counts, min_axis=2.0)
    assert sum(f is not None for f in whole) >= 10
    assert [None if f is None else (f[0].to_dict(), f[1]) for f in blocks] == \
        [None if f is None else (f[0].to_dict(), f[1]) for f in whole]

def test_direct_fits_limits_and_small_sets():
    pts = np.vstack([Ellipse((5, 4), (3, 2), 0.5).sample(12), [[0, 0], [1, 1], [2, 2]],
                     Ellipse((40, 30), (20, 10), 1.0).sample(40)])
    assert [f is None for f in direct_fits(pts, [12, 3, 40])] == [False, True, False]
    assert [f is None for f in direct_fits(pts, [12, 3, 40], min_axis=5.0)] == [True, True, False]
    small, _, big = direct_fits(pts, [12, 3, 40], max_rms=None)
    assert math.isnan(small[1]) and big[0].semi_axes == pytest.approx((20, 10))


def test_split_arcs_is_find_arcs_per_chain(scene_edges):
    _, edges = scene_edges
    together = find_arcs(edges)
    one_by_one = [arc for chain in edge_chains(edges) for arc in split_arcs(edges, chain)]
    assert len(together) == len(one_by_one) > 10
    for a, b in zip(together, one_by_one):
        assert np.array_equal(a.ids, b.ids) and a.polarity == b.polarity and a.convexity == b.convexity
        assert a.turn == pytest.approx(b.turn, abs=1e-12)


def test_array_helpers_match_numpy():
    rng = np.random.default_rng(2)
    for n in (0, 1, 2, 7, 500):
        v = rng.integers(0, 40, n)
        assert np.array_equal(unique_sorted(v), np.unique(v))
        assert np.array_equal(first_occurrences(v), np.unique(v, return_index=True)[1])
        f = rng.random(n + 1).astype(np.float32)
        assert np.array_equal(percentiles(f, (50, 85)), np.percentile(f, [50, 85]))


def test_support_refuses_an_edge_map_that_does_not_reach_far_enough(scene_edges):
    scene, edges = scene_edges                      # the default reach: tolerances up to 2 px
    e = scene.ellipses[0]
    assert support(e, 0, edges, tolerance=2.0).score > 0.5
    with pytest.raises(visionfit.ParameterError, match="reaches 4 px; this one reaches 3 px"):
        support(e, 0, edges, tolerance=3.0)
    with pytest.raises(visionfit.ParameterError, match="2 ellipses but 1 polarities"):
        support_many([e, e], [1], edges)
    far = detect_edges(to_gray(scene.image), reach=4)
    assert support(e, 0, far, tolerance=3.0).score >= support(e, 0, edges, tolerance=2.0).score


@pytest.mark.parametrize("family", ["outlines", "grid"])
def test_final_fits_in_blocks_give_the_detections_of_one_block(family, monkeypatch):
    """The same detections to rounding (the batched fits' last bits depend on the batch)."""
    from visionfit.detection import pipeline
    image = make_scene(family, 1).image
    whole = visionfit.detect(image)
    monkeypatch.setattr(pipeline, "FINAL_BLOCK_POINTS", 150)   # one to a few ellipses a block
    blocks = visionfit.detect(image)
    assert len(whole) >= 4 and len(blocks) == len(whole)
    for d, e in zip(blocks, whole):
        assert (d.method, d.source, d.polarity, d.points.tolist()) == (e.method, e.source, e.polarity, e.points.tolist())
        assert d.ellipse.center == pytest.approx(e.ellipse.center, abs=1e-9)
        assert d.ellipse.semi_axes == pytest.approx(e.ellipse.semi_axes, abs=1e-9)
        assert (d.score, d.coverage, d.contrast) == pytest.approx((e.score, e.coverage, e.contrast), abs=1e-12)
