"""The ``visionfit studio`` sub-command: :func:`add_parser` and :func:`run`.

The command line's parser adds it with::

    from ..studio import command as studio_command
    studio_command.add_parser(sub)

and calls ``args.func(args)`` as for every sub-command.
"""

from __future__ import annotations

import sys
import warnings

from ..errors import VisionfitError

#: The port tried first when none is given.
DEFAULT_PORT = 8765


def add_parser(subparsers):
    """Add the ``studio`` sub-command and its options to an argparse subparsers object."""
    p = subparsers.add_parser(
        "studio", help="the interactive fitting tool, as a local web page",
        description="Start the studio: a local web page for making, moving and fitting point sets "
                    "(click points in, watch the fits change), detecting ellipses in images and running "
                    "the study's experiments. Prints the page's address (with its access token) and opens "
                    "the browser; Ctrl-C stops it.")
    p.add_argument("files", nargs="*", metavar="POINTS_OR_IMAGE", help="point files and images to open")
    p.add_argument("--port", type=int, default=None,
                   help=f"port to listen on (default {DEFAULT_PORT}, or any free port when it is taken; 0: any)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1, this machine only; anything else warns)")
    p.add_argument("--no-browser", action="store_true", help="do not open the browser")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """Serve until Ctrl-C; 0 when stopped that way.

    Raises
    ------
    VisionfitError
        When the studio's packages are missing or the address cannot be used.
    """
    from .server import exposure_warning, serve

    warning = exposure_warning(args.host)
    if warning:
        print(f"visionfit studio: warning: {warning}", file=sys.stderr)
    handle = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            url, handle = _start(serve, args)
        for entry in handle.files:
            if entry["kind"] == "error":
                print(f"visionfit studio: warning: {entry['error']}", file=sys.stderr)
        print(f"visionfit studio is running at {url}\n(press Ctrl-C to stop it)", flush=True)
        while not handle.wait(0.5):
            pass
    except KeyboardInterrupt:
        if handle is not None:
            handle.stop()
        print("visionfit studio: stopped", flush=True)
        return 0
    raise VisionfitError("the studio's server stopped unexpectedly")


def _start(serve, args):
    options = {"host": args.host, "open_browser": not args.no_browser}
    if args.port is not None:
        return serve(args.files, port=args.port, **options)
    try:
        return serve(args.files, port=DEFAULT_PORT, **options)
    except VisionfitError as exc:
        if "in use" not in str(exc):
            raise
        return serve(args.files, port=0, **options)
