"""Many fits at once: :func:`~visionfit.fit_many`.

- :mod:`.dispatch` — ``fit_many`` itself: gathers the sets into stacks, solves
  them and returns lazy, read-only results;
- :mod:`.results` — what it returns: :class:`FitResults`, the results as a sequence
  and the ellipses of all sets as columns;
- :mod:`.moments` — the one pass over the points: each set's centroid, its sums of
  monomials and, from them, the Cholesky factor of its normalised design matrix;
- :mod:`.scatter` — the stacked linear algebra of the closed-form methods (the
  per-method solves from those factors; taubin and hyper from the sums as well);
- :mod:`.lockstep` — the geometric fits of many sets run in lockstep, each with
  the single fit's own steps and stopping rule.

Rooms it may import: geometry (and the rest of fitting).
"""

from .dispatch import fit_many
from .results import FitResults, StackedFitResult

__all__ = ["FitResults", "StackedFitResult", "fit_many"]
