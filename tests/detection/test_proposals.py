"""The candidate stage's one direct-fit batch gives exactly the candidates of its two stages run alone."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from visionfit.bench.scenes import make_scene
from visionfit.detection.arcs import find_arcs
from visionfit.detection.candidates import propose
from visionfit.detection.edges import detect_edges
from visionfit.detection.proposals import all_candidates
from visionfit.detection.thin import thin_candidates
from visionfit.io.images import to_gray


def _same(a, b) -> bool:
    return (a.ellipse == b.ellipse and a.polarity == b.polarity and a.source == b.source
            and a.arcs == b.arcs and np.array_equal(a.ids, b.ids))


@pytest.mark.parametrize("family", ["outlines", "thin", "grid", "texture"])
def test_one_batch_gives_each_stage_its_own_candidates_to_the_bit(family):
    gray = to_gray(make_scene(family, 1).image).astype(np.float32)
    edges = detect_edges(gray)
    arcs = find_arcs(edges)
    # the left quarter's edge pixels explained elsewhere: the thin stage sees fewer than the arc stage
    left = np.flatnonzero(edges.points[:, 0] < gray.shape[1] / 4)
    unexplained = replace(edges, index=np.where(np.isin(edges.index, left), -1, edges.index))
    singles, pairs, thin = all_candidates(edges, arcs, unexplained, 4.0, 480.0)
    alone_singles, alone_pairs = propose(edges, arcs, 4.0, 480.0)
    alone_thin = thin_candidates(unexplained, 4.0, 480.0)
    assert len(singles) + len(pairs) > 0 and (family == "texture" or len(thin) > 0)
    for batched, alone in ((singles, alone_singles), (pairs, alone_pairs), (thin, alone_thin)):
        assert len(batched) == len(alone)
        assert all(_same(a, b) for a, b in zip(batched, alone))
