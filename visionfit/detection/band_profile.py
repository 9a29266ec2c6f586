"""The width of the band between two nested edges, measured on the image itself.

The edge detector places the two edges of a thin line farther apart than the line is wide
(its smoothing pulls them apart), and a picture's own blur pulls them farther still: from
the edges alone a blurred 3 px line and a sharp 3.6 px band look the same. The image's
gray levels across the band tell them apart. :func:`band_width` samples the image along
the normals of the band's middle ellipse and fits every profile with the profile of a sharp
band blurred by a Gaussian::

    g(x) = L + (B - L) Phi((x + w/2) / s) + (R - B) Phi((x - w/2) / s)

(``x`` the signed distance from the middle ellipse, outwards; ``L``, ``B``, ``R`` the
levels inside, on and outside the band; ``w`` its width; ``s`` the blur of the picture
together with its pixels and the bilinear sampling; ``Phi`` the normal distribution
function). ``w`` and ``s`` are the band's, one pair for all its normals. Where the normals
agree on the levels beside the band (:data:`LEVELS_AGREE`: a line on an even background),
the model is fitted to their median profile, which clutter crossing a few normals does not
move. Where they do not (a line drawn half over a filled shape, a shaded background), one
median profile mixes two backgrounds and reads the line up to several pixels off, so every
normal gets its own levels; normals that something crosses (clutter, a covering shape) fit
far worse than the rest, and those :data:`TRIM` times worse than the median one are left out
and the fit repeated. ``w`` is the band's own width, whatever the blur: within about 0.15 px
for lines 2.5-3 px wide, blurred by up to 0.8 px, with noise, half of them over another shape
(``tests/detection/test_strokes.py`` measures it; the median profile alone read some of those
0-3 px). A band narrower than about 1.5 ``s`` is not resolved: ``w`` and the band's contrast
then trade off (only their product shows) and ``w`` may come out anywhere below about 1.5
``s`` (a 1.5 px line blurred by 0.8 px measures 0.1-2.2 px), but such a band reads narrow
either way; with their own levels the normals of such a line fit best at ``w`` near 0.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import map_coordinates
from scipy.optimize import leastsq
from scipy.special import ndtr

from ..geometry.conics import Ellipse
from .final_corrections import outward_normals

__all__ = ["band_width"]

#: Normals sampled round the band, and the step along each (px).
NORMALS = 48
STEP = 0.25

#: The profile reaches this far (px) beyond each edge.
REACH = 4.0

#: Fewer normals than this fraction inside the image: no measurement.
MIN_INSIDE = 0.25

#: Normals whose RMS misfit is more than this many times the median normal's are left out.
TRIM = 3.0

#: Profiles agree on the levels beside the band when these vary between them by at most this
#: fraction of the median profile's range, measured this far (px) beyond each edge.
LEVELS_AGREE = 0.03
SIDE_MARGIN = 2.0


def band_width(image: np.ndarray, inner: Ellipse, outer: Ellipse) -> tuple[float, float] | None:
    """(``w``, ``s``): the width (px) of the band between the ellipses ``inner`` and ``outer``
    (its two edges, ``inner`` nested in ``outer``) and its blur, fitted to the image's
    profiles across it (module docstring), or None when too little of it lies in the image
    or the fit fails.

    Examples
    --------
    >>> import numpy as np
    >>> yy, xx = np.mgrid[0:120, 0:120]
    >>> r = np.hypot(xx - 60.3, yy - 59.8)
    >>> img = np.clip(40 + 180 * (np.abs(r - 40) - 0.5), 40, 220)   # a 2 px dark ring
    >>> edges = Ellipse((60.3, 59.8), (38.6, 38.6), 0.0), Ellipse((60.3, 59.8), (41.4, 41.4), 0.0)
    >>> width, blur = band_width(img, *edges)
    >>> round(width, 1)
    2.0
    """
    mid = Ellipse(tuple(0.5 * (np.asarray(inner.center) + outer.center)),
                  (0.5 * (inner.a + outer.a), 0.5 * (inner.b + outer.b)), outer.angle)
    separation = 0.5 * ((outer.a - inner.a) + (outer.b - inner.b))
    on = mid.sample(NORMALS)
    normals = outward_normals(mid, on)
    half = 0.5 * separation + REACH
    xs = np.arange(-half, half + 1e-9, STEP)
    grid = on[:, None, :] + xs[None, :, None] * normals[:, None, :]
    h, w = image.shape[:2]
    inside = np.all((grid[..., 0] >= 0) & (grid[..., 0] <= w - 1) & (grid[..., 1] >= 0) & (grid[..., 1] <= h - 1),
                    axis=1)
    if np.count_nonzero(inside) < MIN_INSIDE * NORMALS:
        return None
    grid = grid[inside]
    x, y = grid[..., 0].ravel(), grid[..., 1].ravel()
    # bilinear sampling reads the pixels next to the points only: on the part of the image
    # around them (a margin of two pixels), at the points shifted by a whole number of pixels
    # (exact: they all lie past the part's corner), the same values
    x0, y0 = max(0, int(x.min()) - 2), max(0, int(y.min()) - 2)
    part = image[y0:min(h, int(y.max()) + 3), x0:min(w, int(x.max()) + 3)]
    values = map_coordinates(np.asarray(part, dtype=np.float64), [y - y0, x - x0], order=1).reshape(grid.shape[:2])
    return _fitted_width(xs, values, separation)


def _fitted_width(xs: np.ndarray, profiles: np.ndarray, separation: float) -> tuple[float, float] | None:
    """(``w``, ``s``) of the blurred-band model (module docstring) fitted to ``profiles``
    (one per row, or one 1-D profile) sampled at ``xs``: to their median when they agree on
    the levels beside the band (:func:`_levels_agree`), else to each with its own levels, the
    worst fitting left out (:data:`TRIM`)."""
    profiles = np.atleast_2d(profiles)
    middle = np.median(profiles, axis=0)
    if len(profiles) == 1 or _levels_agree(xs, profiles, separation, middle):
        return _answer(_fit(xs, middle[None, :], np.array([separation, 1.0])))
    fitted = _fit(xs, profiles, np.array([separation, 1.0]))
    if fitted is None:
        return None
    misfit = np.sqrt(np.mean(_residuals(xs, profiles, fitted) ** 2, axis=1))
    kept = misfit <= TRIM * np.median(misfit)
    if not kept.all():
        fitted = _fit(xs, profiles[kept], fitted)
    return _answer(fitted)


def _levels_agree(xs: np.ndarray, profiles: np.ndarray, separation: float, middle: np.ndarray) -> bool:
    """Whether the profiles' levels beyond the edges (farther than :data:`SIDE_MARGIN` from
    them, on each side) vary between the profiles by at most :data:`LEVELS_AGREE` of the range of
    ``middle``, their median profile (interquartile ranges of each profile's median level there)."""
    side = 0.5 * separation + SIDE_MARGIN
    inside, outside = (np.median(profiles[:, part], axis=1) for part in (xs < -side, xs > side))
    spread = max(np.subtract(*np.percentile(levels, [75, 25])) for levels in (inside, outside))
    return bool(spread <= LEVELS_AGREE * np.ptp(middle))


def _fit(xs: np.ndarray, profiles: np.ndarray, start: np.ndarray) -> np.ndarray | None:
    """(``w``, ``s``) (signs free) fitted from ``start``, or None where the fit fails.

    ``L``, ``B`` and ``R`` enter linearly: for each (``w``, ``s``) they are each profile's
    linear least squares solution, and Levenberg-Marquardt (MINPACK's, with forward-difference
    derivatives: :func:`_forward_differences`) searches the two others (``|w|``, ``|s|``).
    """
    values, jacobian = _forward_differences(lambda q: _residuals(xs, profiles, q).ravel())
    if not np.all(np.isfinite(values(start))):
        return None
    x, _, _, _, status = leastsq(values, start, Dfun=jacobian, full_output=True, ftol=_TOLERANCE, xtol=_TOLERANCE,
                                 gtol=_TOLERANCE, maxfev=100 * len(start), factor=100.0, diag=[1.0, 1.0])
    return x if status in (1, 2, 3, 4) else None


def _residuals(xs: np.ndarray, profiles: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Per profile (row), the model's misfit at width ``|q[0]|`` and blur ``|q[1]|``, its levels its own best."""
    design = _design(xs, abs(q[0]), abs(q[1]))
    gram = design.T @ design + _RIDGE
    levels = np.linalg.solve(gram, design.T @ profiles.T)
    return (design @ levels).T - profiles


def _answer(fitted: np.ndarray | None) -> tuple[float, float] | None:
    if fitted is None:
        return None
    width, blur = abs(float(fitted[0])), abs(float(fitted[1]))
    return (width, blur) if blur > 0.05 else None


#: Added to the normal equations of ``L``, ``B``, ``R``: a band too thin to show makes ``B`` free.
_RIDGE = 1e-9 * np.eye(3)

#: MINPACK's relative tolerances on the cost, the parameters and the gradient.
_TOLERANCE = 1e-8

#: Relative step of the forward differences (the square root of the float64 epsilon).
_STEP = np.finfo(np.float64).eps ** 0.5


def _forward_differences(residuals):
    """(values, jacobian): ``residuals`` and its Jacobian by forward differences, step
    ``_STEP max(1, |q_i|)`` with the sign of ``q_i`` (scipy's default for ``least_squares``),
    each remembering its answer at the point last asked for (MINPACK asks for the Jacobian
    where it has just asked for the residuals, and scipy checks both at the start first)."""
    def jacobian(q):
        f0 = values(q)
        step = _STEP * ((q >= 0).astype(float) * 2 - 1) * np.maximum(1.0, np.abs(q))
        out = np.empty((f0.size, q.size))
        for i in range(q.size):
            moved = q.copy()
            moved[i] = q[i] + step[i]
            out[:, i] = (residuals(moved) - f0) / ((q[i] + step[i]) - q[i])
        return out

    values = _remembering_last(residuals)
    return values, _remembering_last(jacobian)


def _remembering_last(function):
    """``function`` of a parameter vector, computed once for repeated calls at the same point
    (each caller gets its own copy of the answer)."""
    last: list = [None, None]

    def remembered(q):
        key = tuple(q.tolist())
        if key != last[0]:
            last[0], last[1] = key, function(q)
        return last[1].copy()

    return remembered


def _design(xs: np.ndarray, width: float, blur: float) -> np.ndarray:
    """Columns of ``L``, ``B``, ``R`` in the model: ``1 - Phi_in``, ``Phi_in - Phi_out``, ``Phi_out``."""
    inner, outer = ndtr((xs + width / 2) / blur), ndtr((xs - width / 2) / blur)
    design = np.empty((xs.size, 3))
    np.subtract(1.0, inner, out=design[:, 0])
    np.subtract(inner, outer, out=design[:, 1])
    design[:, 2] = outer
    return design
