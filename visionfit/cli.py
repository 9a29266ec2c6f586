"""The ``visionfit`` command line."""

from __future__ import annotations

import argparse
import json
import sys

from . import __version__
from .errors import VisionfitError
from .fitting import METHODS, STUDY_METHODS, fit
from .points import load_points
from .report import fit_table
from .sample_data import sample_points_path


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _methods(choice: str) -> list[str]:
    return list(METHODS) if choice == "all" else [choice]


def _fit_all(points, methods, normalize):
    return [fit(points, m, normalize=normalize) for m in methods]


def _print_fits(results, as_json: bool, source: str) -> None:
    if as_json:
        print(json.dumps({"points": source, "fits": [r.to_dict() for r in results]}, indent=2))
    else:
        print(fit_table(results))


def cmd_fit(args) -> int:
    points = load_points(args.points)
    results = _fit_all(points, _methods(args.method), args.normalize)
    _print_fits(results, args.json, args.points)
    return 0


def cmd_demo(args) -> int:
    path = sample_points_path(args.sample)
    points = load_points(path)
    print(f"visionfit demo: the study's six methods on {path.name} ({len(points)} points)\n")
    _print_fits(_fit_all(points, STUDY_METHODS, False), args.json, str(path))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="visionfit", description="Find ellipses in images and fit ellipses to point sets.")
    parser.add_argument("--version", action="version", version=f"visionfit {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("fit", help="fit a point file with one or all methods",
                       description="Fit a point file (the study's format, or two columns / CSV).")
    p.add_argument("points", help="point file")
    p.add_argument("--method", "-m", default="all", choices=[*METHODS, "all"], help="method (default: all)")
    p.add_argument("--normalize", action="store_true",
                   help="centre and scale the points before an algebraic fit")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=cmd_fit)

    d = sub.add_parser("demo", help="fit all six methods to a shipped sample and print the table")
    d.add_argument("--sample", default="ptsfig2_2", help="shipped point set (default: ptsfig2_2)")
    d.add_argument("--json", action="store_true", help="print JSON instead of a table")
    d.set_defaults(func=cmd_demo)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except VisionfitError as exc:
        print(f"visionfit: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("visionfit: interrupted", file=sys.stderr)
        return 130
