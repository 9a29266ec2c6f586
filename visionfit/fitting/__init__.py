"""Fitting: every method that turns a point set into a conic, one at a time or many at once.

- :mod:`.registry` — the one entry point :func:`~visionfit.fit` and the registry
  :data:`~visionfit.METHODS`; :mod:`.result` — the :class:`~visionfit.FitResult` it
  returns (residuals computed when first read); :mod:`.lean` and :mod:`.lean_methods` — its
  lean per-call paths for the closed-form methods;
  :mod:`.kernels` — products over many points kept off multi-threaded BLAS;
- :mod:`.algebraic` — the study's five algebraic fits (paton, rosin, gander,
  bookstein, fitzgibbon); :mod:`.statistical` — taubin and hyper;
- :mod:`.geometric` — the orthogonal-distance fit (Gauss-Newton and
  Levenberg-Marquardt on the parametric model), :mod:`.geometric_small` its lean
  path for small sets; :mod:`.sampson` and
  :mod:`.jeffreys` — the Sampson-distance and bias-corrected fits;
- :mod:`.uncertainty` — standard errors of a fit and the KCR accuracy bound;
- :mod:`.many` — :func:`~visionfit.fit_many`: thousands of fits at once (stacked
  scatter matrices, lockstep geometric runs).

Rooms it may import: geometry.
"""

from .many import fit_many
from .registry import INVARIANT_METHODS, METHODS, RECOMMENDED_METHOD, STUDY_METHODS, FitResult, fit
from .uncertainty import PARAMETERS, kcr_bound

__all__ = ["INVARIANT_METHODS", "METHODS", "PARAMETERS", "RECOMMENDED_METHOD", "STUDY_METHODS", "FitResult", "fit",
           "fit_many", "kcr_bound"]
