"""The study's experiments (DESIGN.md section 3) as one call: tables, figures, a report.

- ``invariance``: fit, move the points rigidly, fit again (ptsinv1, ptsinv2).
- ``specificity``: hyperbola-shaped and very elongated point sets (ptsesp1, ptsesp2).
- ``eccentricity``: a thin ellipse and a high-curvature end (ptsexcen1, ptsexcen2).
- ``noise``: reference ellipses perturbed with seeded Gaussian noise (ptsruido1a,
  ptsruido2a), once as in the study and over many seeds and noise levels.

:func:`run` returns the structured results (the numbers behind every table and
finding) and, given a folder, writes ``report.md``, ``results.json``,
``tables/*.csv`` and ``figures/*.png`` into it.

Rooms it may import: geometry, io, fitting, drawing.

Examples
--------
>>> from visionfit import experiments
>>> report = experiments.run("invariance")          # no folder: compute only
>>> report["invariance"].data["ptsinv1"]["gander"]["axes_change"] < 1e-6
True
"""

from __future__ import annotations

import importlib
import json
from dataclasses import dataclass
from pathlib import Path

from .._version import __version__
from ..errors import VisionfitError
from ..io.files import describe_os_error, write_text
from ._common import ExperimentResult, Output, Table
from .report import report_markdown

#: Experiment name -> (module, function); imported on first use, so that the
#: command line does not load matplotlib just to list the names.
EXPERIMENTS = {
    "invariance": ("invariance", "run"),
    "specificity": ("shapes", "specificity"),
    "eccentricity": ("shapes", "eccentricity"),
    "noise": ("noise", "run"),
}
NAMES = (*EXPERIMENTS, "all")
DEFAULT_SEED = 0


@dataclass
class Report:
    """The results of a run, by experiment name; ``path`` is the report.md written (or None)."""

    experiments: dict
    markdown: str
    path: Path | None = None

    def __getitem__(self, name: str) -> ExperimentResult:
        return self.experiments[name]

    def to_dict(self) -> dict:
        return {"experiments": {n: r.to_dict() for n, r in self.experiments.items()}}


def run(name: str = "all", out_dir=None, *, seed: int = DEFAULT_SEED, figures: bool = True,
        **options) -> Report:
    """Run one experiment (or ``"all"``) and, if ``out_dir`` is given, write its outputs there.

    Parameters
    ----------
    name : str
        One of :data:`NAMES`.
    out_dir : path, optional
        Folder for report.md, results.json, tables/ and figures/ (created if needed).
        Without it nothing is written.
    seed : int
        Seed of the noise experiment (the only random one).
    figures : bool
        Draw the figures (only when writing to ``out_dir``).
    **options
        For ``noise``: ``sigma`` (the study-style run), ``sigmas`` and ``trials`` (the sweep),
        ``workers`` (processes for the sweep; default one per CPU, 1 for none).
    """
    if name not in NAMES:
        raise VisionfitError(f"unknown experiment {name!r}; choose one of {', '.join(NAMES)}")
    unknown = set(options) - {"sigma", "sigmas", "trials", "workers"}
    if unknown:
        raise VisionfitError(f"unexpected experiment options {sorted(unknown)}")
    _check_noise_options(options)
    out = Output(out_dir, figures)
    chosen = list(EXPERIMENTS) if name == "all" else [name]
    results = {n: _experiment(n)(out, seed=int(seed), **options) for n in chosen}
    for r in results.values():
        out.tables(r.tables)
    markdown = report_markdown(list(results.values()), f"visionfit experiments {name} --seed {seed}",
                               __version__, csv_links=out.out_dir is not None)
    report = Report(results, markdown)
    if out.out_dir is not None:
        report.path = out.out_dir / "report.md"
        _write(report.path, markdown)
        _write(out.out_dir / "results.json", json.dumps(report.to_dict(), indent=1))
    return report


def _experiment(name: str):
    module, function = EXPERIMENTS[name]
    return getattr(importlib.import_module(f"{__name__}.{module}"), function)


def _check_noise_options(options: dict) -> None:
    sigmas = list(options.get("sigmas", ())) + ([options["sigma"]] if "sigma" in options else [])
    if any(not (isinstance(s, (int, float)) and s > 0) for s in sigmas):
        raise VisionfitError(f"noise sigmas must be positive numbers, got {sigmas}")
    workers = options.get("workers")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise VisionfitError(f"workers must be a whole number of at least 1, got {workers!r}")
    trials = options.get("trials", 2)
    if not (isinstance(trials, int) and trials >= 2):
        raise VisionfitError(f"trials must be a whole number of at least 2, got {trials!r}")


def _write(path: Path, text: str) -> None:
    """Write UTF-8 text whole or not at all (see :func:`visionfit.io.files.write_text`)."""
    try:
        write_text(path, text)
    except OSError as exc:
        raise VisionfitError(f"{path}: cannot write ({describe_os_error(exc)})") from None


__all__ = ["DEFAULT_SEED", "EXPERIMENTS", "NAMES", "ExperimentResult", "Report", "Table", "run"]
