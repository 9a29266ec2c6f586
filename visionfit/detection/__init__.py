"""Detection: ellipses found in images, stage by stage.

The modules read as the pipeline: :mod:`.edges` (gray image, smoothing, Canny
with automatic thresholds, sub-pixel edge points with gradients, the nearest-edge
map) -> :mod:`.arcs` (edge chains split at corners, inflections and straight
runs) -> :mod:`.candidates` (ellipses proposed from single arcs and consistent arc
pairs) -> :mod:`.candidate_fits` (the batched direct fits of the candidates;
:mod:`.proposals` fits the arc candidates and the thin ones of :mod:`.thin` in one batch) ->
:mod:`.verification` (support of each ellipse by edge points whose gradient agrees
with its normal, angular coverage) -> :mod:`.duplicates` (of verified ellipses that
are one, the best supported) -> :mod:`.pipeline` (:func:`~visionfit.detect`:
the stages in order, claims, duplicates, final fits, :class:`~visionfit.Detection`), on
every level of the image pyramid of :mod:`.pyramid` (coarse detections refined down
level by level, the levels merged), then :mod:`.plausibility` (faint ellipses kept only
where they stand out of their local surroundings), :mod:`.thin` (thin ellipses proposed
from whole slender outlines and refitted) and :mod:`.strokes` (the two edges of a thin
line-drawn ellipse made one detection of its centre line) and :mod:`.embedded` (crowds of
similar ellipses joined to other contour, the letter bowls of text, removed), last :mod:`.significance`
(a-contrario: an ellipse is kept only where chance would make fewer than one as contrasted in the
image, a bar that grows with the image). :mod:`.color` makes the
three-channel image of colour edges (the default on colour pictures), whose gradient's
direction :mod:`.structure_tensor` computes; ``detect(source="regions")`` runs :mod:`.regions` (threshold, outlines, sub-pixel points) and :mod:`.region_fits`
(robust fits, which outlines are ellipses) instead; :mod:`.final_corrections` holds
the steps both sources' final fits share.

Rooms it may import: geometry, io, fitting.
"""

from .pipeline import DEFAULTS, Detection, detect

__all__ = ["DEFAULTS", "Detection", "detect"]
