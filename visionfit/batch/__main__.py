"""``python -m visionfit.batch INPUT... -o OUT``: the ``batch`` sub-command on its own."""

from __future__ import annotations

import argparse
import sys

from .command import add_parser


def main(argv=None) -> int:
    """Parse ``argv`` as ``visionfit batch``'s arguments and run it; the exit status."""
    parser = argparse.ArgumentParser(prog="visionfit")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["batch", *(sys.argv[1:] if argv is None else argv)])
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
