"""Run the studio: uvicorn in a background thread, on a socket bound before it starts."""

from __future__ import annotations

import ipaddress
import os
import secrets
import socket
import threading
import time
import warnings
import webbrowser

from ..errors import VisionfitError
from ..io.files import describe_os_error

#: Addresses that only this machine can reach.
LOOPBACK = ("127.0.0.1", "localhost", "::1")

#: How long :func:`serve` waits for the server to accept requests, seconds.
START_TIMEOUT = 20.0


def missing_extra() -> str | None:
    """None when the studio's packages are installed, else how to install them."""
    try:
        import fastapi  # noqa: F401
        import python_multipart  # noqa: F401
        import uvicorn  # noqa: F401
    except ImportError as exc:
        return (f"the studio needs packages that are not installed ({exc.name}); "
                "install them with: pip install 'visionfit[studio]'")
    return None


def exposure_warning(host: str) -> str | None:
    """A warning when ``host`` lets other machines reach the studio, else None."""
    if host in LOOPBACK:
        return None
    return (f"the studio listens on {host}: other machines on the network can reach it "
            "(anyone with its address and token can use it)")


def _bind(host: str, port: int) -> socket.socket:
    try:
        family = socket.AF_INET6 if ipaddress.ip_address(host).version == 6 else socket.AF_INET
    except ValueError:
        family = socket.AF_INET
    # IPPROTO_TCP explicitly: asyncio turns Nagle's algorithm off only on sockets that say they
    # are TCP, and with it on every answer on a kept-alive connection waited for a delayed ACK (40 ms).
    sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
        sock.listen(64)
    except OSError as exc:
        sock.close()
        reason = "the port is in use" if getattr(exc, "errno", None) in (98, 48) else describe_os_error(exc)
        raise VisionfitError(f"cannot listen on {host}:{port}: {reason}") from None
    except OverflowError:
        sock.close()
        raise VisionfitError(f"cannot listen on port {port}: a port is a number from 0 to 65535") from None
    return sock


def _host_names(host: str) -> tuple[str, ...]:
    from .app import LOCAL_NAMES

    if host in LOOPBACK:
        return LOCAL_NAMES
    names = {host.lower(), f"[{host.lower()}]", socket.gethostname().lower(), socket.getfqdn().lower()}
    return tuple(sorted(names | set(LOCAL_NAMES)))


class StudioServer:
    """A running studio: its ``url`` (with the token), ``stop()``, ``wait()``; a context manager."""

    def __init__(self, url: str, server, thread: threading.Thread, sock: socket.socket, state):
        self.url = url
        self._server, self._thread, self._socket, self._state = server, thread, sock, state

    @property
    def files(self) -> list[dict]:
        """The files named at the start, each with its points, image or error."""
        return self._state.files

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def wait(self, timeout: float | None = None) -> bool:
        """Wait until the server stops (or ``timeout`` seconds); True when it has stopped."""
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def stop(self, timeout: float = 10.0) -> None:
        """Stop serving, close the socket and remove the run's temporary folders."""
        self._server.should_exit = True
        self._thread.join(timeout)
        self._socket.close()
        self._state.experiments.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()

    def __repr__(self) -> str:
        return f"StudioServer({self.url!r}, running={self.running})"


def serve(paths=(), *, host: str = "127.0.0.1", port: int = 0, token: str | None = None,
          open_browser: bool = False) -> tuple[str, StudioServer]:
    """Start a studio server in a background thread.

    Parameters
    ----------
    paths : iterable of path
        Point files and images to open in the page.
    host : str
        Address to listen on; anything but a loopback address warns (other machines can reach it).
    port : int
        Port; 0 picks a free one.
    token : str, optional
        The run's token (default: a new random one).
    open_browser : bool
        Open the page in the default browser.

    Returns
    -------
    (str, StudioServer)
        The page's address with its token, and the handle that stops the server.

    Raises
    ------
    VisionfitError
        When the studio's packages are missing or the address cannot be used.
    """
    problem = missing_extra()
    if problem:
        raise VisionfitError(problem)
    import uvicorn

    from .app import create_app

    warning = exposure_warning(host)
    if warning:
        warnings.warn(warning, UserWarning, stacklevel=2)
    token = token or secrets.token_urlsafe(24)
    sock = _bind(host, int(port))
    app, inner = create_app(token, _host_names(host), [os.fspath(p) for p in paths])
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", access_log=False, lifespan="off"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, name="visionfit-studio", daemon=True)
    thread.start()
    _wait_started(server, thread, sock)
    shown = "127.0.0.1" if host in ("0.0.0.0", "localhost") else (f"[{host}]" if ":" in host else host)
    url = f"http://{shown}:{sock.getsockname()[1]}/?token={token}"
    if open_browser:
        webbrowser.open(url)
    return url, StudioServer(url, server, thread, sock, inner.state.studio)


def _wait_started(server, thread, sock) -> None:
    deadline = time.monotonic() + START_TIMEOUT
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            server.should_exit = True
            sock.close()
            raise VisionfitError("the studio's server did not start")
        time.sleep(0.01)
