"""Benchmark support: synthetic scenes with exact ground truth (:mod:`visionfit.bench.scenes`,
the harder families in :mod:`visionfit.bench.families`, the anti-aliased painting in
:mod:`visionfit.bench.render`).

Rooms it may import: geometry.
"""
