"""``python -m visionfit.batch INPUT... -o OUT``: the ``batch`` sub-command on its own."""

from __future__ import annotations

import argparse
import sys

from .command import add_parser


class _OneLineErrors(argparse.ArgumentParser):
    """Usage errors as one line on standard error and exit status 2 (as the ``visionfit`` parser does)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def main(argv=None) -> int:
    """Parse ``argv`` as ``visionfit batch``'s arguments and run it; the exit status."""
    parser = _OneLineErrors(prog="visionfit")
    add_parser(parser.add_subparsers(dest="command", required=True, parser_class=_OneLineErrors))
    args = parser.parse_args(["batch", *(sys.argv[1:] if argv is None else argv)])
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
