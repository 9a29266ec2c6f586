"""Routes for the study's experiments: run one, read its tables and findings, view its figures."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import FileResponse

from .. import experiments
from .models import ExperimentRequest, ExperimentResponse

router = APIRouter(prefix="/api/experiments")


@router.post("", response_model=ExperimentResponse)
def run_experiment(request: Request, body: ExperimentRequest):
    """Run one experiment (or all) into a folder of this studio run; one worker process.

    ``trials`` applies to the noise sweep (seeded trials per noise level).
    """
    run_id, folder = request.app.state.studio.experiments.new()
    report = experiments.run(body.name, folder, seed=body.seed, trials=body.trials, workers=1)
    results = [r.to_dict() for r in report.experiments.values()]
    return {"run": run_id, "experiments": results, "markdown": report.markdown}


@router.get("/{run_id}/{path:path}", response_class=FileResponse,
            responses={200: {"content": {"image/png": {}, "text/csv": {}, "text/markdown": {}}}})
def run_file(request: Request, run_id: str, path: str):
    """A file of an experiment run: ``figures/NAME.png``, ``tables/NAME.csv``, ``report.md``."""
    try:
        return FileResponse(request.app.state.studio.experiments.file(run_id, path))
    except KeyError:
        raise HTTPException(404, f"no file {path!r} in experiment run {run_id!r}") from None
