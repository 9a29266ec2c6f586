"""The studio's guards: the Host header, the run's token, the body size, and errors as JSON.

:class:`Guard` is a plain ASGI middleware in front of the whole application:

- a request whose ``Host`` is not one of this server's names gets 421 (a web page
  on another site cannot reach the studio by pointing its own name at 127.0.0.1,
  the "DNS rebinding" attack);
- a request under ``/api/`` or for ``/openapi.json`` without the run's token (the
  header ``X-Studio-Token`` or the query parameter ``token``) gets 401;
- a body longer than :data:`~.limits.MAX_UPLOAD_BYTES` gets 413.

:func:`install_error_handlers` makes every refused request a JSON ``{"error": "..."}``
with a 4xx status, and any unexpected failure a 500 without a traceback.
"""

from __future__ import annotations

import hmac
import json
import logging
import urllib.parse

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException

from ..errors import VisionfitError
from .limits import MAX_UPLOAD_BYTES

TOKEN_HEADER = "x-studio-token"
LOG = logging.getLogger("visionfit.studio")


class BodyTooLarge(Exception):
    """A request body beyond :data:`~.limits.MAX_UPLOAD_BYTES`."""


def host_name(host_header: str) -> str:
    """The name part of a Host header, lower case, without the port.

    Examples
    --------
    >>> host_name("LocalHost:8000"), host_name("[::1]:80"), host_name("127.0.0.1")
    ('localhost', '[::1]', '127.0.0.1')
    """
    host = host_header.strip().lower()
    if host.startswith("["):
        return host[: host.find("]") + 1] if "]" in host else host
    return host.rsplit(":", 1)[0] if ":" in host else host


def _needs_token(path: str) -> bool:
    return path.startswith("/api/") or path == "/api" or path == "/openapi.json"


async def _send_error(send, status: int, message: str) -> None:
    body = json.dumps({"error": message}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


class Guard:
    """ASGI middleware: Host check, token check and body limit (see the module docstring).

    Parameters
    ----------
    app : ASGI application
    token : str
        The run's token.
    hosts : iterable of str
        Host names (without port) this server answers to.
    """

    def __init__(self, app, token: str, hosts):
        self.app = app
        self.token = token.encode()
        self.hosts = {h.lower() for h in hosts}

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        refusal = self._refusal(scope, headers)
        if refusal is not None:
            await _send_error(send, *refusal)
            return
        await self.app(scope, _limited(receive), send)

    def _refusal(self, scope, headers: dict):
        host = headers.get("host", "")
        if host_name(host) not in self.hosts:
            return 421, (f"this studio does not answer to the host {host!r}; open it at the address it printed"
                         if host else "the request has no Host header")
        if _needs_token(scope["path"]) and not self._has_token(scope, headers):
            return 401, "this request needs the studio's token (open the address the studio printed, with its token)"
        length = headers.get("content-length")
        if length is not None and (not length.isdigit() or int(length) > MAX_UPLOAD_BYTES):
            return 413, f"the request body is larger than the studio's limit of {MAX_UPLOAD_BYTES} bytes"
        return None

    def _has_token(self, scope, headers: dict) -> bool:
        given = headers.get(TOKEN_HEADER)
        if given is None:
            query = urllib.parse.parse_qs(scope.get("query_string", b"").decode("latin-1"))
            given = (query.get("token") or [None])[0]
        return given is not None and hmac.compare_digest(given.encode("utf-8", "replace"), self.token)


def _limited(receive):
    """``receive`` that raises :class:`BodyTooLarge` once the body passes the limit (chunked bodies)."""
    seen = 0

    async def wrapped():
        nonlocal seen
        message = await receive()
        if message["type"] == "http.request":
            seen += len(message.get("body", b""))
            if seen > MAX_UPLOAD_BYTES:
                raise BodyTooLarge()
        return message

    return wrapped


def _location(loc) -> str:
    parts = [str(p) for p in loc if p not in ("body", "query", "path")]
    return ".".join(parts) or "the request"


def validation_message(exc: RequestValidationError) -> str:
    """The first few validation errors in one sentence, each with the field it is about."""
    errors = exc.errors()
    said = [f"{_location(e.get('loc', ()))}: {e.get('msg', 'invalid')}" for e in errors[:3]]
    more = f" (and {len(errors) - 3} more)" if len(errors) > 3 else ""
    return "invalid request: " + "; ".join(said) + more


def error(status: int, message: str) -> JSONResponse:
    """The JSON error response every refusal uses."""
    return JSONResponse({"error": message}, status_code=status)


def install_error_handlers(app: FastAPI) -> None:
    """Every refusal as ``{"error": ...}``: validation 422, VisionfitError 422, HTTP errors as raised."""

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError):
        return error(422, validation_message(exc))

    @app.exception_handler(VisionfitError)
    async def _refused(request: Request, exc: VisionfitError):
        return error(422, str(exc))

    @app.exception_handler(HTTPException)
    async def _http(request: Request, exc: HTTPException):
        message = str(exc.detail)
        if exc.status_code == 404 and message == "Not Found":
            message = f"no such address: {request.url.path}"
        elif exc.status_code == 405:
            message = f"{request.method} is not a method {request.url.path} answers"
        return error(exc.status_code, message)

    @app.exception_handler(BodyTooLarge)
    async def _too_large(request: Request, exc: BodyTooLarge):
        return error(413, f"the request body is larger than the studio's limit of {MAX_UPLOAD_BYTES} bytes")

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception):
        LOG.exception("unexpected error in %s %s", request.method, request.url.path)
        return error(500, f"internal error ({type(exc).__name__}); the server's log has the details")
