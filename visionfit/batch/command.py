"""The ``visionfit batch`` sub-command: :func:`add_parser` adds it to a parser, :func:`run` carries it out.

``run`` prints errors as one line on standard error and returns the exit
status itself: 0 when every image succeeded, 1 when some failed (or the output
cannot be written), 2 for usage errors (inputs that name nothing, a bad
option), 130 after Ctrl-C, with a line saying how to resume.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager

from .._options import output_path, whole_number
from ..detection.parameters import add_detect_options, given_parameters
from ..errors import ParameterError, VisionfitError
from .cluster import import_distributed, local_client
from .progress import choose_mode
from .runner import run as run_batch
from .work import DEFAULT_MAX_PIXELS

PROG = "visionfit batch"

#: How long to try to reach a Dask scheduler, seconds.
DASK_CONNECT_SECONDS = 10

DESCRIPTION = (
    "Detect ellipses in every image of folders (searched recursively), globs or text files listing paths. "
    "Writes OUT/results.jsonl, one line per image as it finishes (the detect --json object with status, "
    "error, parameters hash and time), and OUT/summary.csv. Rerunning the same command skips the images "
    "already done with the same parameters and unchanged files, and repairs a line torn by a killed run."
)


def add_parser(subparsers):
    """Add the ``batch`` sub-command and its options to an argparse ``subparsers`` object."""
    p = subparsers.add_parser("batch", help="detect ellipses in folders of images, resumably, on all cores or Dask",
                              description=DESCRIPTION)
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="folder, glob pattern, list file (.txt) or image")
    p.add_argument("-o", "--output", required=True, metavar="OUT", type=output_path, help="output folder (created if needed)")
    p.add_argument("--jobs", "-j", type=whole_number(1), metavar="N",
                   help="worker processes, or Dask workers with --dask local (default: one per core)")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="run on the Dask scheduler at ADDRESS (tcp://host:8786), or 'local' for a LocalCluster")
    p.add_argument("--render", action="store_true", help="also write the annotated images into OUT/render/")
    p.add_argument("--points", action="store_true", help="include the supporting edge points in each line")
    p.add_argument("--hash", action="store_true",
                   help="tell changed files by their content (SHA-256), not their size and modification time")
    p.add_argument("--retry-errors", action="store_true", help="process again the images that failed before")
    p.add_argument("--max-pixels", type=whole_number(1), default=DEFAULT_MAX_PIXELS,
                   help=f"largest image accepted, width x height (default {DEFAULT_MAX_PIXELS:,})")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress and no summary line")
    add_detect_options(p)
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """Carry out ``visionfit batch``; the exit status."""
    try:
        with dask_client(args.dask, args.jobs) as client:
            report = run_batch(args.inputs, args.output, client=client, jobs=args.jobs, render=args.render,
                               with_points=args.points, content_hash=args.hash, retry_errors=args.retry_errors,
                               max_pixels=args.max_pixels, progress=choose_mode(args.quiet),
                               **given_parameters(args))
    except ParameterError as exc:
        return _fail(exc, 2)
    except VisionfitError as exc:
        return _fail(exc, 1)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted before any image was processed", file=sys.stderr)
        return 130
    if report.interrupted:
        print(f"{PROG}: interrupted: {report.total - report.pending} of {report.total} images have their line; "
              "rerun the same command to resume", file=sys.stderr)
    elif not args.quiet:
        print(report.describe(), file=sys.stderr)
    return report.exit_status


def _fail(exc: Exception, status: int) -> int:
    print(f"{PROG}: error: {exc}", file=sys.stderr)
    return status


@contextmanager
def dask_client(address: str | None, jobs: int | None):
    """A Dask client for ``--dask`` (None without it); a LocalCluster of ``jobs`` workers for 'local'."""
    if address is None:
        yield None
        return
    if address == "local":
        with local_client(jobs) as client:
            yield client
        return
    distributed = import_distributed()
    try:
        client = distributed.Client(address, timeout=DASK_CONNECT_SECONDS)
    except (OSError, TimeoutError) as exc:
        raise VisionfitError(f"cannot reach the Dask scheduler at {address} ({exc})") from None
    with client:
        yield client
