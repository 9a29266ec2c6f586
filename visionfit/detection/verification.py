"""Validation of ellipses against the edge map.

The ellipse is sampled at least once per pixel of arc length. A sample is
*supported* when an edge point lies within ``tolerance`` pixels of it across the
curve (and within one pixel along it) and that point's gradient agrees with the
ellipse's normal: within ``angle_tolerance`` and with the ellipse's polarity
(gradient pointing out of a dark ellipse, into a bright one). The score is the
supported fraction of the perimeter; the angular coverage is the fraction of
the ellipse's sectors that have support at all. Support only counts in runs of
at least ``min_run`` pixels of perimeter (gaps of up to ``GAP`` samples bridged):
scattered texture edges that happen to touch an ellipse here and there do not
make it an ellipse. Lookups go through the edge map's nearest-edge-point map
(one probe per sample for tolerances up to a pixel, three along the normal
beyond); the map must reach :func:`reach` pixels from the edges for every edge
point that could support a sample to be found. :func:`support_many` validates
many ellipses at once: the samples of all of them are one array (or a few, of at
most :data:`BLOCK_SAMPLES` each, so that memory stays bounded), and every step
is vectorised over it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from .._arrays import (
    first_of_runs,
    positions_in_segments,
    segment_starts,
    unique_sorted,
)
from ..errors import ParameterError
from ..geometry.conics import Ellipse
from .edges import EdgeMap

#: Sectors (equal parameter ranges) counted for angular coverage.
SECTORS = 24
#: Unsupported gaps of at most this many samples (about a pixel each) do not break a run.
GAP = 2
#: Default shortest run of support that counts, pixels of perimeter.
MIN_RUN = 10.0


@dataclass
class Support:
    """How well an ellipse is backed by the edge map.

    ``score`` is the supported fraction of the perimeter, ``coverage`` the fraction
    of sectors with support, ``ids`` the supporting edge points, ``supported`` and
    ``weights`` the per-sample support and arc-length weight.
    """

    score: float
    coverage: float
    ids: np.ndarray
    supported: np.ndarray
    weights: np.ndarray


@dataclass
class _Samples:
    """The samples of K ellipses in one array: ellipse k's are ``start[k]:start[k] + count[k]``;
    sample j belongs to ellipse ``owner[j]`` and lies in sector ``sector[j]`` of it."""

    count: np.ndarray
    start: np.ndarray
    owner: np.ndarray
    sector: np.ndarray
    x: np.ndarray
    y: np.ndarray
    nx: np.ndarray
    ny: np.ndarray
    speed: np.ndarray


class _Tables:
    """Rows cos t, sin t and the sector of t = 2 pi i / m (i < m) per sample count m, cached
    up to ``budget`` samples in all (the same ellipse sizes recur while candidates are verified)."""

    def __init__(self, budget: int):
        self.tables: dict = {}
        self.size = 0
        self.budget = budget

    def __call__(self, counts: list[int]) -> np.ndarray:
        """The tables of the counts, one after another; the missing ones are made together."""
        found = {m: self.tables.get(m) for m in dict.fromkeys(counts)}
        missing = [m for m, table in found.items() if table is None]
        if missing:
            found.update(_make_tables(missing))
            if self.size + sum(missing) > self.budget:
                self.tables, self.size = {}, 0
            self.tables.update((m, found[m]) for m in missing)
            self.size += sum(missing)
        return np.concatenate([found[m] for m in counts], axis=1)


def _make_tables(counts: list[int]) -> dict:
    sizes = np.array(counts)
    local = positions_in_segments(sizes)
    t = local * np.repeat(2 * math.pi / sizes, sizes)
    rows = np.stack([np.cos(t), np.sin(t), (local * SECTORS) // np.repeat(sizes, sizes)])
    return {m: rows[:, b:b + m].copy() for m, b in zip(counts, segment_starts(sizes).tolist())}


#: At most about 12 MB of cached sample tables.
_tables = _Tables(budget=500_000)


def _parameters(ellipses) -> tuple[np.ndarray, list[int]]:
    """Rows (cx, cy, a, b, cos, sin) of the ellipses and their sample counts ``max(24, ceil(2 pi a))``."""
    rows = [(e.center[0], e.center[1], e.semi_axes[0], e.semi_axes[1], math.cos(e.angle), math.sin(e.angle))
            for e in ellipses]
    return np.array(rows), [max(24, math.ceil(2 * math.pi * r[2])) for r in rows]


def _samples(rows: np.ndarray, counts: list[int]) -> _Samples:
    """Samples of the ellipses of :func:`_parameters`: parameters t = 2 pi i / m, m the
    count, points, outward unit normals and speeds |dx/dt| (each sum and product in the
    order ``u ca - v sa + cx``, ``u sa + v ca + cy`` with ``u = a cos t``, ``v = b sin t``, and
    likewise for the normal from ``(b cos t, a sin t) / speed``, in place)."""
    count = np.array(counts)
    start = segment_starts(count)
    c, s, sector = _tables(counts)
    cx, cy, a, b, ca, sa = np.repeat(rows.T, count, axis=1)
    u, v, nu, nv = a * c, b * s, b * c, a * s
    speed = nu * nu
    np.multiply(nv, nv, out=a)
    speed += a
    np.sqrt(speed, out=speed)
    nu /= speed
    nv /= speed
    x = u * ca
    np.multiply(v, sa, out=a)
    x -= a
    x += cx
    u *= sa                         # y, in u
    np.multiply(v, ca, out=b)
    u += b
    u += cy
    nx = nu * ca
    np.multiply(nv, sa, out=a)
    nx -= a
    nu *= sa                        # ny, in nu
    nv *= ca
    nu += nv
    return _Samples(count, start, np.repeat(np.arange(len(rows)), count), sector.astype(np.intp), x, u, nx, nu, speed)


#: Probes per sample, as offsets along the ellipse normal in pixels, by tolerance.
_PROBES = {1: (0.0,), 2: (-1.0, 0.0, 1.0)}


def _probes(tolerance: float) -> tuple:
    return _PROBES[1 if tolerance <= 1.0 else 2]


def reach(tolerance: float) -> int:
    """How far (pixels) the nearest-edge map must reach for validation at ``tolerance``:
    far enough that every edge point that could support a sample is within reach of
    the probe closest to it.

    A supporting point lies within ``tolerance`` of its sample across the curve and a
    pixel along it, so within ``hypot(gap, 1)`` of the closest probe, ``gap`` the
    largest distance across the curve from a point to its closest probe; its pixel is
    within a pixel of it, and the probe's pixel within ``sqrt(2) / 2`` of the probe.

    Examples
    --------
    >>> reach(1.0), reach(2.0), reach(3.0)
    (3, 3, 4)
    """
    probes = sorted(_probes(tolerance))
    gap = max([tolerance - probes[-1], probes[0] + tolerance]
              + [(b - a) / 2 for a, b in itertools.pairwise(probes)])
    farthest = 1.0 + math.hypot(gap, 1.0) + math.sqrt(0.5)
    squared = math.floor(farthest * farthest)      # pixel distances are square roots of integers
    return math.isqrt(squared - 1) + 1


def support(ellipse: Ellipse, polarity: int, edges: EdgeMap, tolerance: float = 1.0,
            angle_tolerance: float = math.radians(20.0), min_run: float = MIN_RUN) -> Support:
    """Perimeter support of ``ellipse`` in ``edges`` (see the module docstring).

    ``polarity`` is +1 for an ellipse darker than its surroundings (gradients
    point out of it), -1 for a brighter one, 0 to accept either.

    Examples
    --------
    >>> import numpy as np
    >>> from visionfit.detection.edges import detect_edges
    >>> yy, xx = np.mgrid[0:80, 0:80]
    >>> img = (255 * ((xx - 40.0) ** 2 + (yy - 40.0) ** 2 <= 400)).astype(np.float32)
    >>> s = support(Ellipse((40, 40), (20, 20), 0), -1, detect_edges(img))
    >>> s.score > 0.95, s.coverage
    (True, 1.0)
    """
    return support_many([ellipse], [polarity], edges, tolerance, angle_tolerance, min_run)[0]


def support_many(ellipses, polarities, edges: EdgeMap, tolerance: float = 1.0,
                 angle_tolerance: float = math.radians(20.0), min_run: float = MIN_RUN) -> list[Support]:
    """:func:`support` of each ellipse with its polarity, all at once (the same answers).

    Raises ParameterError when the edge map's nearest-edge map does not reach far enough
    for ``tolerance`` (:func:`reach`; ``detect_edges(..., reach=...)`` makes one that does).
    """
    if edges.reach < reach(tolerance):
        raise ParameterError(f"validation at tolerance {tolerance:g} needs an edge map that reaches "
                             f"{reach(tolerance)} px; this one reaches {edges.reach} px "
                             f"(detect_edges(..., reach={reach(tolerance)}))")
    ellipses, polarities = list(ellipses), list(polarities)
    if len(polarities) != len(ellipses):
        raise ParameterError(f"{len(ellipses)} ellipses but {len(polarities)} polarities")
    if len(ellipses) == 0:
        return []
    rows, counts = _parameters(ellipses)
    polarities = np.asarray(polarities)
    out = []
    for lo, hi in _blocks(counts):
        out += _support_block(rows[lo:hi], counts[lo:hi], polarities[lo:hi], edges, tolerance, angle_tolerance,
                              min_run)
    return out


#: Samples validated together at most (in blocks of whole ellipses): every step is vectorised
#: over a block, so its arrays take some hundred bytes per sample, a few tens of MB per block.
BLOCK_SAMPLES = 100_000


def _blocks(counts: list[int]) -> list[tuple[int, int]]:
    """Consecutive (start, stop) ranges of the ellipses of at most :data:`BLOCK_SAMPLES` samples
    each (or one ellipse, if it alone has more)."""
    ends = np.cumsum(counts)
    if ends[-1] <= BLOCK_SAMPLES:
        return [(0, len(counts))]
    bounds, lo = [], 0
    while lo < len(counts):
        base = ends[lo - 1] if lo else 0
        hi = max(lo + 1, int(np.searchsorted(ends, base + BLOCK_SAMPLES, side="right")))
        bounds.append((lo, hi))
        lo = hi
    return bounds


def _support_block(rows, counts, polarities, edges: EdgeMap, tolerance: float, angle_tolerance: float,
                   min_run: float) -> list[Support]:
    """:func:`support_many` of one block of ellipses (:func:`_parameters`)."""
    smp = _samples(rows, counts)
    eid, ok = _matches(smp, polarities, edges, tolerance, angle_tolerance)
    supported = ok.any(axis=0)
    supported &= _in_long_runs(smp, supported, min_run)
    k = len(counts)
    score = np.add.reduceat(smp.speed * supported, smp.start) / np.add.reduceat(smp.speed, smp.start)
    coverage = _coverage(smp, supported, k)
    n = max(len(edges), 1)
    hit = np.flatnonzero(ok & supported)     # (probe, sample) flattened, probe-major
    keys = smp.owner[hit % supported.size if len(ok) > 1 else hit] * n + eid.ravel()[hit]
    keys = unique_sorted(keys[first_of_runs(keys)])
    owner_of_key = keys // n
    bounds = np.searchsorted(owner_of_key, np.arange(k + 1))
    ids = keys - owner_of_key * n
    first, last, cuts = smp.start.tolist(), (smp.start + smp.count).tolist(), bounds.tolist()
    return [Support(score=sc, coverage=cov, ids=ids[cuts[j]:cuts[j + 1]], supported=supported[first[j]:last[j]],
                    weights=smp.speed[first[j]:last[j]])
            for j, (sc, cov) in enumerate(zip(score.tolist(), coverage.tolist()))]


def _matches(smp: _Samples, polarity: np.ndarray, edges: EdgeMap, tolerance: float, angle_tolerance: float):
    """The edge point found at each probe of each sample, as (probe, sample) arrays, and
    whether it supports the sample and no earlier probe of the sample found it.

    Whether a point supports a sample does not depend on the probe that found it, so a
    point an earlier probe found is not tested again: it would add nothing to the sample's
    support, nor to the supporting points.
    """
    probes = _probes(tolerance)
    shape = (len(probes), smp.x.size)
    if len(edges) == 0:
        return np.zeros(shape, dtype=np.intp), np.zeros(shape, dtype=bool)
    eid = _nearest(edges, *_probed(smp, probes), scratch=len(probes) > 1)
    signed = bool((np.abs(polarity) == 1).all())
    pol = np.repeat(polarity.astype(float) if signed else polarity, smp.count)
    columns = (smp.x, smp.y, smp.nx, smp.ny, pol)
    ok = np.zeros(shape, dtype=bool)
    ok[0] = _supports_sample(eid[0], columns, signed, edges, tolerance, angle_tolerance)
    for k in range(1, len(probes)):
        new = eid[k] != eid[0]
        for earlier in range(1, k):
            new &= eid[k] != eid[earlier]
        at = np.flatnonzero(new)
        ok[k, at] = _supports_sample(eid[k, at], tuple(c[at] for c in columns), signed, edges, tolerance,
                                     angle_tolerance)
    return eid, ok


def _probed(smp: _Samples, probes: tuple) -> tuple[np.ndarray, np.ndarray]:
    """x and y (probe, sample) of the samples moved each probe's offset px along their normals
    (``x + offset nx``; exactly ``x - nx`` and ``x + nx`` for offsets -1 and 1)."""
    if probes == (0.0,):
        return smp.x[None], smp.y[None]
    x, y = np.empty((len(probes), smp.x.size)), np.empty((len(probes), smp.x.size))
    for k, offset in enumerate(probes):
        if offset == 0.0:
            x[k], y[k] = smp.x, smp.y
        elif abs(offset) == 1.0:
            ufunc = np.add if offset > 0 else np.subtract
            ufunc(smp.x, smp.nx, out=x[k])
            ufunc(smp.y, smp.ny, out=y[k])
        else:
            np.add(smp.x, offset * smp.nx, out=x[k])
            np.add(smp.y, offset * smp.ny, out=y[k])
    return x, y


def _nearest(edges: EdgeMap, x: np.ndarray, y: np.ndarray, scratch: bool = False) -> np.ndarray:
    """The nearest-edge map at the pixels of the points (clipped to the image), as intp (the
    map's int32 ids index several times faster once converted); ``scratch``: ``x`` and ``y`` may be
    overwritten."""
    h, w = edges.shape
    col = np.rint(x, out=x if scratch else None)
    np.clip(col, 0, w - 1, out=col)
    row = np.rint(y, out=y if scratch else None)
    np.clip(row, 0, h - 1, out=row)
    return edges.nearest_ids(row, col, overwrite=True).astype(np.intp)


def _supports_sample(eid: np.ndarray, columns: tuple, signed: bool, edges: EdgeMap, tolerance: float,
                     angle_tolerance: float) -> np.ndarray:
    """Per sample, whether the edge point ``eid`` found for it (-1: none) supports it; ``columns``
    the samples' x, y, nx, ny and polarity (floats +1 or -1 if ``signed``, else any of -1, 0, 1)."""
    x, y, nx, ny, pol = columns
    px, py, gx, gy = edges.columns
    dx, dy = px.take(eid) - x, py.take(eid) - y
    if not signed:
        cosine = gx.take(eid) * nx + gy.take(eid) * ny
        facing = np.where(pol == 0, np.abs(cosine), pol * cosine)
    else:       # pol (gx nx + gy ny), exactly: pol is +1 or -1
        facing = gx.take(eid) * (pol * nx) + gy.take(eid) * (pol * ny)
    near = (np.abs(dx * nx + dy * ny) <= tolerance) & (np.abs(dx * ny - dy * nx) <= 1.0)
    return near & (facing >= math.cos(angle_tolerance)) & (eid >= 0)


def _coverage(smp: _Samples, supported: np.ndarray, k: int) -> np.ndarray:
    return sector_coverage(smp.owner * SECTORS + smp.sector, supported, k)


def sector_coverage(key: np.ndarray, supported: np.ndarray, k: int) -> np.ndarray:
    """Fraction of each of ``k`` ellipses' :data:`SECTORS` sectors in which at least a third
    of the samples are supported; ``key`` is each sample's ellipse times SECTORS plus its sector.

    Examples
    --------
    >>> key = np.repeat(np.arange(SECTORS), 3)          # one ellipse, three samples a sector
    >>> float(sector_coverage(key, key < 12, 1)[0])     # the first half supported
    0.5
    """
    hits = np.bincount(key, weights=supported, minlength=k * SECTORS).reshape(k, SECTORS)
    sizes = np.bincount(key, minlength=k * SECTORS).reshape(k, SECTORS)
    return np.add.reduce(hits >= np.maximum(1, sizes // 3), axis=1, dtype=np.intp) / SECTORS


def _cyclic_shift(values: np.ndarray, ends: dict, k: int) -> np.ndarray:
    """Per sample, ``values`` at the sample ``k`` places before it on its own ellipse (after it
    for negative ``k``), cyclically; ``ends[abs(k)]`` the positions of the first and of the last
    ``abs(k)`` samples of each ellipse (:func:`_ends`; ``abs(k)`` at most the fewest samples of
    an ellipse, 24)."""
    out = np.empty_like(values)
    heads, tails = ends[abs(k)]
    if k > 0:
        out[k:] = values[:-k]
        out[heads] = values[tails]      # the first k samples of each ellipse take its last k
    else:
        out[:k] = values[-k:]
        out[tails] = values[heads]
    return out


def _ends(smp: _Samples, most: int) -> dict:
    """Per k up to ``most``, the positions of the first k and of the last k samples of each ellipse."""
    return {k: (np.add.outer(smp.start, np.arange(k)).ravel(), np.add.outer(smp.start + smp.count - k,
                                                                           np.arange(k)).ravel())
            for k in range(1, most + 1)}


def _in_long_runs(smp: _Samples, supported: np.ndarray, min_run: float) -> np.ndarray:
    """Samples in cyclic runs of support (gaps up to GAP bridged) at least min_run long.

    Runs are labelled by their first sample; the run that wraps round the end of an
    ellipse's samples also takes the samples at its beginning.
    """
    ends = _ends(smp, GAP)
    before, after = _cyclic_shift(supported, ends, 1), _cyclic_shift(supported, ends, -1)
    for gap in range(2, GAP + 1):
        before |= _cyclic_shift(supported, ends, gap)
        after |= _cyclic_shift(supported, ends, -gap)
    bridged = supported | (before & after)
    first = bridged & ~_cyclic_shift(bridged, ends, 1)
    # an ellipse with no unbridged sample has no run start: all its support counts
    all_round = np.repeat(~np.logical_or.reduceat(~bridged, smp.start), smp.count)
    label = np.cumsum(first)
    end = smp.start + smp.count - 1
    previous_count = np.repeat(np.concatenate([[0], label[end[:-1]]]), smp.count)
    wrapped = bridged & (label == previous_count)
    label = np.where(wrapped, np.repeat(label[end], smp.count), label) - 1
    in_run = bridged & ~all_round
    lengths = smp.speed * np.repeat(2 * math.pi / smp.count, smp.count)
    label = label[in_run]
    run_length = np.bincount(label, weights=lengths[in_run], minlength=int(first.sum()))
    long_run = np.zeros(supported.size, dtype=bool)
    long_run[in_run] = run_length[label] >= min_run
    return long_run | all_round
