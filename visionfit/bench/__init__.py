"""Benchmark support: synthetic scenes with exact ground truth (:mod:`visionfit.bench.scenes`).

Rooms it may import: geometry.
"""
