"""The studio: the study's interactive fitting tool as a local web page.

``visionfit studio`` (or :func:`serve` from Python) starts a local server with a
JSON API over the library's own functions (fit, crosscheck, detect, render, the
point-set makers and the experiments) and a front end of plain JavaScript
modules and SVG shipped in the package. Every API call needs the run's token and
a Host header naming this server; the limits are in :mod:`.limits`.

- :mod:`.app` builds the ASGI application (FastAPI) from the route modules
  :mod:`.points_api`, :mod:`.images_api` and :mod:`.experiments_api`, with the
  request and response models of :mod:`.models` and the guards of :mod:`.security`;
- :mod:`.server` runs it (uvicorn in a thread) and gives a handle that stops it;
- :mod:`.command` is the ``studio`` sub-command of the command line.

The server's packages come with the extra ``visionfit[studio]``; this module
imports none of them until :func:`serve` is called.

Rooms it may import: geometry, io, fitting, detection, cross_check, drawing, experiments.
"""

from __future__ import annotations


def serve(paths=(), **options):
    """Start a studio server in the background; return ``(url, handle)``.

    See :func:`visionfit.studio.server.serve` for the options. ``handle.stop()``
    stops the server.
    """
    from .server import serve as _serve

    return _serve(paths, **options)


__all__ = ["serve"]
