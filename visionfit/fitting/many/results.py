"""What :func:`~visionfit.fit_many` returns: :class:`FitResults`, one result per set, and columns.

A stack of sets solved together (:mod:`.dispatch`) keeps its answers in arrays
(:class:`SolvedStack`); its results are :class:`StackedFitResult` objects made
only when one is indexed or iterated over, reading their values from those
arrays. The columns of :class:`FitResults` (``centers``, ``semi_axes``,
``angles``, ``status``) copy the same arrays into one place, never making a
result or an ellipse object.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ...geometry.conics import Conic, Ellipse
from ..registry import FitResult


class SolvedStack:
    """The arrays of one solved stack, shared by its results, and the conics and ellipses
    built from them so far."""

    __slots__ = (
        "_conics",
        "_residuals",
        "angle",
        "axes",
        "caller",
        "center",
        "ellipses",
        "kinds",
        "method",
        "n",
        "normalized",
        "origins",
        "radius",
        "ref",
        "rms_alg",
    )

    def __init__(self, method, normalized, caller, ref, centroid, radius, n, kinds, center, axes,
                 angle, rms_alg, residuals):
        self.method, self.normalized, self.caller, self.ref = method, normalized, caller, ref
        self.origins, self.radius, self.n, self.kinds = centroid, radius, n, kinds
        self.center, self.axes, self.angle, self.rms_alg = center, axes, angle, rms_alg
        self._residuals = residuals
        self._conics = self.ellipses = None

    def residual(self, k) -> float:
        if callable(self._residuals):
            self._residuals = self._residuals()
        return float(self._residuals[k])

    def conic(self, k) -> Conic:
        if self._conics is None:
            self._conics = [None] * len(self.n)
        conic = self._conics[k]
        if conic is None:
            x, y = self.origins[k]
            conic = Conic._trusted(self.caller[k], (float(x), float(y)), float(self.radius[k]), self.ref[k])
            self._conics[k] = conic
        return conic

    def ellipse(self, k) -> Ellipse | None:
        if self.ellipses is None:       # all at once: one conversion of the arrays to floats
            rows = np.column_stack([self.center, self.axes, self.angle]).tolist()
            trusted = Ellipse._trusted
            self.ellipses = [trusted((x, y), (a, b), angle) if ell else None
                             for (x, y, a, b, angle), ell in zip(rows, (self.kinds == "ellipse").tolist())]
        return self.ellipses[k]


class StackedFitResult(FitResult):
    """A :class:`~visionfit.FitResult` of :func:`fit_many`'s vectorised path.

    It reads its values from the arrays its stack was solved in. Its ``conic``
    is built when first read; the ``ellipse`` and ``rms_orthogonal`` of the
    whole stack are computed together when the first one is read. It is
    read-only (copies and pickles are plain FitResults) and otherwise behaves
    as the FitResult that :func:`visionfit.fit` returns for the same points.
    """

    __slots__ = ("_details", "_k", "_stack")

    converged = True
    status = "solved"
    message = "closed-form solution"
    iterations = 0
    covariance = None
    sigma = math.nan

    def __reduce__(self):
        return FitResult, tuple(getattr(self, f) for f in FitResult.__dataclass_fields__)

    @property
    def method(self) -> str:
        return self._stack.method

    @property
    def normalized(self) -> bool:
        return self._stack.normalized

    @property
    def kind(self) -> str:
        return str(self._stack.kinds[self._k])

    @property
    def n_points(self) -> int:
        return int(self._stack.n[self._k])

    @property
    def rms_algebraic(self) -> float:
        return float(self._stack.rms_alg[self._k])

    @property
    def rms_orthogonal(self) -> float:
        return self._stack.residual(self._k)

    @property
    def details(self) -> dict:
        try:
            return self._details
        except AttributeError:
            self._details = {}
            return self._details

    @property
    def conic(self) -> Conic:
        return self._stack.conic(self._k)

    @property
    def ellipse(self) -> Ellipse | None:
        ellipses = self._stack.ellipses
        if ellipses is None:
            return self._stack.ellipse(self._k)
        return ellipses[self._k]


#: Marks a result still held only by its stack's arrays.
IN_STACK = object()


def _stacked_result(stack, k) -> StackedFitResult:
    r = object.__new__(StackedFitResult)
    r._stack, r._k = stack, k
    return r


class FitResults(Sequence):
    """The results of :func:`visionfit.fit_many`: one :class:`~visionfit.FitResult` per
    point set, in order, and the fitted ellipses of all sets as columns.

    Index it, slice it (a list), iterate over it and take its ``len`` as a list;
    it compares equal to the list of the same results. Reading a column makes no
    result object: it is the fastest way to read many fits.

    Attributes
    ----------
    centers : ndarray (N, 2)
        Each set's ellipse centre; NaN where a set has no ellipse (a hyperbola, an
        error, an unbounded geometric fit).
    semi_axes : ndarray (N, 2)
        (a, b), a >= b; NaN where there is no ellipse.
    angles : ndarray (N,)
        The major axis's angle, radians in [0, pi); NaN where there is no ellipse.
    status : ndarray (N,) of str
        Each result's ``status`` ("solved", "converged", "error", ...).

    Examples
    --------
    >>> import visionfit
    >>> sets = [visionfit.Ellipse((0, 0), (5, 3), 0.2).sample(12), [[0, 0], [1, 1]]]
    >>> results = visionfit.fit_many(sets, "fitzgibbon")
    >>> len(results), results[1].status, results.status.tolist()
    (2, 'error', ['solved', 'error'])
    >>> results.semi_axes.round(6).tolist()
    [[5.0, 3.0], [nan, nan]]
    >>> (_, (width, height), degrees), none = results.to_opencv()
    >>> round(width, 6), round(height, 6), round(degrees, 3), none
    (6.0, 10.0, 101.459, None)
    """

    __slots__ = ("_columns", "_items", "_stacks", "_where")
    __hash__ = None

    def __init__(self, items: list, stacks=()):
        self._items = items
        self._stacks = list(stacks)      # (SolvedStack, the indices of its sets)
        self._where = None
        self._columns = None

    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        item = self._items[index]
        if item is IN_STACK:
            item = self._made(index)
        return item

    def __iter__(self):
        if self._stacks:
            self._make_all()
        return iter(self._items)

    def _make_all(self) -> None:
        items, new = self._items, object.__new__
        for stack, targets in self._stacks:
            for k, target in enumerate(targets):
                if items[target] is IN_STACK:
                    r = new(StackedFitResult)
                    r._stack, r._k = stack, k
                    items[target] = r

    def _made(self, index):
        if self._where is None:
            self._where = {}
            for stack, targets in self._stacks:
                for k, target in enumerate(targets):
                    self._where[target] = (stack, k)
        index = index % len(self._items)
        result = _stacked_result(*self._where[index])
        self._items[index] = result
        return result

    def __eq__(self, other):
        if isinstance(other, FitResults | list):
            return list(self) == list(other)
        return NotImplemented

    def __repr__(self) -> str:
        return f"FitResults({list(self)!r})"

    def __reduce__(self):
        return FitResults, (list(self),)

    def _column(self, name):
        if self._columns is None:
            self._columns = self._gathered()
        return self._columns[name]

    def _gathered(self) -> dict:
        n = len(self._items)
        rows = np.full((n, 5), np.nan)
        status = np.empty(n, dtype="U16")
        stacked = np.zeros(n, bool)
        for stack, targets in self._stacks:
            targets = np.asarray(targets, np.intp)
            ell = stack.kinds == "ellipse"
            rows[targets[ell]] = np.column_stack([stack.center, stack.axes, stack.angle])[ell]
            status[targets] = "solved"
            stacked[targets] = True
        for i in np.nonzero(~stacked)[0].tolist():
            r = self._items[i]
            status[i] = r.status
            e = r.ellipse
            if e is not None:
                rows[i] = (*e.center, *e.semi_axes, e.angle)
        for column in (rows, status):
            column.setflags(write=False)
        return {"centers": rows[:, :2], "semi_axes": rows[:, 2:4], "angles": rows[:, 4], "status": status}

    @property
    def centers(self) -> np.ndarray:
        return self._column("centers")

    @property
    def semi_axes(self) -> np.ndarray:
        return self._column("semi_axes")

    @property
    def angles(self) -> np.ndarray:
        return self._column("angles")

    @property
    def status(self) -> np.ndarray:
        return self._column("status")

    def to_opencv(self) -> list:
        """Each set's ellipse as OpenCV's ``cv2.fitEllipse`` gives it, None where there is none.

        ``((cx, cy), (width, height), angle_degrees)`` in OpenCV's own form: full
        axes with width <= height, the angle in [0, 180) that of the width (the
        minor axis), so a result compares directly with ``cv2.fitEllipse``'s.
        """
        centers, axes, angles = self.centers, self.semi_axes, self.angles
        deg = np.degrees(angles) + 90.0
        deg = np.where(deg >= 180.0, deg - 180.0, deg)
        rows = np.column_stack([centers, 2 * axes[:, 1], 2 * axes[:, 0], deg]).tolist()
        return [None if math.isnan(cx) else ((cx, cy), (w, h), d) for cx, cy, w, h, d in rows]
