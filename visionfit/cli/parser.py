"""The ``visionfit`` command line: fit, detect, compare, demo (and the study's experiments)."""

from __future__ import annotations

import argparse
import sys

from .._options import output_path, whole_number
from .._version import __version__
from ..batch.command import add_parser as add_batch_parser
from ..cross_check import PEERS
from ..detection.parameters import add_detect_options
from ..errors import VisionfitError
from ..fitting.registry import METHODS
from ..io.quiet import silence_opencv_log
from ..studio import command as studio_command
from . import commands, demo, image_commands
from .output import UsageError, discard, report_error

#: Exit status of a command line that cannot be carried out as written (argparse's).
USAGE = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.exit(USAGE, f"{self.prog}: error: {message}\n")


def reference_name(text: str) -> str:
    """An argparse type: a visionfit method or a cross-check peer."""
    names = (*METHODS, *PEERS)
    if text not in names:
        raise argparse.ArgumentTypeError(f"unknown reference {text!r}; choose one of {', '.join(names)}")
    return text


def _add_fit(sub) -> None:
    p = sub.add_parser("fit", help="fit a point file with one or all methods",
                       description="Fit a point file (the study's format, or two columns / CSV) and print "
                                   "the study's table: centre, semi-axes, eccentricity, rotation per method.")
    p.add_argument("points", help="point file")
    p.add_argument("--method", "-m", default="all", choices=[*METHODS, "all"], help="method (default: all)")
    p.add_argument("--normalize", action="store_true",
                   help="centre and scale the points before an algebraic fit")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--plot", metavar="OUT", type=output_path, help="also write a figure of the points and fits (.png, .svg, .eps)")
    p.add_argument("--labels", action="store_true", help="number the points in the figure")
    p.set_defaults(func=commands.fit_command)


def _add_detect(sub) -> None:
    p = sub.add_parser("detect", help="detect ellipses in images",
                       description="Detect ellipses in one or more images; write annotated images, print "
                                   "a table, JSON or CSV.")
    p.add_argument("images", nargs="+", metavar="IMAGE", help="image files (PNG, JPEG, TIFF, BMP, ...)")
    p.add_argument("-o", "--output", type=output_path, help="annotated images: a .png, .jpg, .tif or .bmp file for one input, "
                                          "else a folder (created if needed)")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print JSON (one object per image, a list for several)")
    fmt.add_argument("--csv", action="store_true", help="print CSV, one row per detection")
    p.add_argument("--points", action="store_true", help="include the supporting edge points in JSON and drawings")
    add_detect_options(p)
    p.set_defaults(func=image_commands.detect_command)


def _add_compare(sub) -> None:
    p = sub.add_parser("compare", help="cross-check every method against OpenCV and scikit-image",
                       description="Fit the same points with every visionfit method and cv2.fitEllipse, "
                                   "cv2.fitEllipseDirect, cv2.fitEllipseAMS and skimage.EllipseModel, and "
                                   "compare each with a reference. INPUT is a point file, or an image whose "
                                   "detections are cross-checked one by one from their supporting points.")
    p.add_argument("input", metavar="POINTS|IMAGE")
    p.add_argument("--reference", default="geometric", type=reference_name,
                   help="the row the others are compared with (default geometric; when it gives no ellipse, "
                        "the first of jeffreys, fitzgibbon that does)")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.add_argument("--details", action="store_true",
                   help="for an image: print every detection's full cross-check table, not the summary")
    p.add_argument("-o", "--output", type=output_path, help="write an overlay of the fits (for an image: .png, .jpg, .tif or .bmp; "
                                          "for a point file: a figure, .png, .svg, .eps or .pdf)")
    add_detect_options(p)
    p.set_defaults(func=image_commands.compare_command)


def _add_demo(sub) -> None:
    p = sub.add_parser("demo", help="detect, cross-check and draw the shipped glass-rim sample",
                       description="Run the whole pipeline on the shipped glass-rim image: detect the rim, "
                                   "cross-check its points against OpenCV and scikit-image, and write the "
                                   "annotated images and a JSON report into a folder.")
    p.add_argument("-o", "--output", type=output_path, help="output folder (default: a new ./visionfit-demo-<time> folder)")
    p.set_defaults(func=demo.demo_command)


def _add_experiments(sub) -> None:
    from ..experiments import DEFAULT_SEED, NAMES

    e = sub.add_parser("experiments", help="rerun the study's experiments: report.md, CSV tables, PNG figures",
                       description="Rerun the study's experiments on the shipped point sets and write "
                                   "report.md, results.json, tables/*.csv and figures/*.png into a folder.")
    e.add_argument("name", choices=NAMES, help="which experiment (all: every one)")
    e.add_argument("-o", "--output", default="visionfit-experiments", type=output_path,
                   help="output folder, created if needed (default: ./visionfit-experiments)")
    e.add_argument("--seed", type=whole_number(0), default=DEFAULT_SEED,
                   help=f"seed of the noise experiment (default: {DEFAULT_SEED})")
    e.add_argument("--trials", type=whole_number(2), default=None,
                   help="noise sweep: seeded trials per noise level, at least 2 (default: 60)")
    e.add_argument("--jobs", "-j", type=whole_number(1), default=None,
                   help="noise sweep: worker processes (default: one per CPU; the results do not depend on it)")
    e.set_defaults(func=commands.experiments_command)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="visionfit", description="Find ellipses in images and fit ellipses to point sets.")
    parser.add_argument("--version", action="version", version=f"visionfit {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_fit(sub)
    _add_detect(sub)
    _add_compare(sub)
    _add_demo(sub)
    _add_experiments(sub)
    studio_command.add_parser(sub)
    add_batch_parser(sub)
    return parser


def run(argv=None) -> int:
    """Parse ``argv`` and run the sub-command; errors become one line on stderr and an exit status.

    0 on success, 1 when the input cannot be processed, 2 for a command line that
    cannot be carried out (argparse's status), 141 when standard output is closed
    (a pipe whose reader stopped). Ctrl-C is handled by :func:`visionfit.cli.main`.
    """
    args = build_parser().parse_args(argv)
    silence_opencv_log()
    try:
        return args.func(args)
    except UsageError as exc:
        print(f"visionfit {args.command}: error: {exc}", file=sys.stderr)
        return USAGE
    except VisionfitError as exc:
        report_error(exc)
        return 1
    except BrokenPipeError:
        discard(sys.stdout)
        return 141


__all__ = ["build_parser", "run"]
