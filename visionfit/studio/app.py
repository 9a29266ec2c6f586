"""The studio's ASGI application: the JSON API, its OpenAPI schema and the static front end."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

from .._version import __version__
from . import experiments_api, images_api, points_api
from .models import ErrorResponse
from .security import Guard, install_error_handlers
from .state import StudioState

STATIC = Path(__file__).resolve().parent / "static"

#: Host names a server bound to a loopback address answers to.
LOCAL_NAMES = ("127.0.0.1", "localhost", "[::1]")

_ERRORS = {status: {"model": ErrorResponse} for status in (401, 404, 413, 421, 422)}


def create_app(token: str, hosts=LOCAL_NAMES, paths=()):
    """The studio application, wrapped in its :class:`~.security.Guard`.

    Parameters
    ----------
    token : str
        The run's token, needed by every API call.
    hosts : iterable of str
        The names the server answers to (the Host header's name part).
    paths : iterable of path
        Point files and images to open at the start (shown in the page).

    Returns
    -------
    (ASGI application, FastAPI)
        The guarded application to serve and the FastAPI app inside it (``app.state.studio``
        holds the run's :class:`~.state.StudioState`).
    """
    app = FastAPI(title="visionfit studio", version=__version__, docs_url=None, redoc_url=None,
                  description="The JSON API of the visionfit studio. Every call needs the run's token "
                              "(header X-Studio-Token or query parameter token).", responses=_ERRORS)
    app.state.studio = StudioState(paths)
    install_error_handlers(app)
    for module in (points_api, images_api, experiments_api):
        app.include_router(module.router)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    @app.get("/", include_in_schema=False)
    def index():
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    return Guard(app, token, hosts), app
