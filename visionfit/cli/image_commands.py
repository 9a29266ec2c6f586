"""``visionfit detect`` and ``visionfit compare``: images (and, for compare, point files) in,
tables, JSON, CSV and annotated images out.

With several images each is processed on its own: a failure (an unreadable file,
an image that cannot be written) is one line on stderr, the other images still
run, and the exit status is 1 at the end.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from ..cross_check import agreement, crosscheck, crosscheck_table, table_number
from ..detection.parameters import COMMAND_LINE_PARAMETERS, given_parameters
from ..detection.summary import detection_summary
from ..drawing.compare import render_comparison
from ..drawing.render import render
from ..errors import ImageError, ParameterError, VisionfitError
from ..fitting.registry import METHODS
from ..io.files import describe_os_error
from ..io.images import IMAGE_SUFFIXES
from ..io.point_files import load_points
from ..io.quiet import c_stderr_silenced
from ..io.tables import format_table, truncate
from .commands import plot_points
from .output import (
    UsageError,
    emit,
    emit_json,
    image_output_kind,
    note,
    output_paths,
    report_error,
    write_image,
)

#: Files that ``compare`` treats as images (the others are point files).

#: The detect parameter each detection option of the command line sets, and the option.
DETECT_OPTIONS = {name: "--" + name.replace("_", "-") for name in COMMAND_LINE_PARAMETERS}


def detect_parameters(args) -> dict:
    """The detect parameters the command line sets; a UsageError naming the option for a bad one."""
    params = given_parameters(args)
    from ..detection.pipeline import detect

    try:
        detect(np.zeros((1, 1), np.uint8), **params)   # checks the parameters, detects nothing
    except ParameterError as exc:
        message = str(exc)
        for key, option in DETECT_OPTIONS.items():
            message = message.replace(key, option)
        raise UsageError(message) from None
    return params


def read_and_detect(path: str, params: dict):
    """The image at ``path`` and its detections; OS errors and decoder noise in visionfit's words."""
    from ..detection.pipeline import detect
    from ..io.images import read_image

    try:
        with c_stderr_silenced():
            image = read_image(path)
    except OSError as exc:
        raise ImageError(f"{path}: cannot read the image ({describe_os_error(exc)})") from None
    return image, detect(image, **params)


# --- detect ------------------------------------------------------------------------------
def _detections_table(reports) -> str:
    blocks = []
    cols = [("id", "id"), ("center", "centre"), ("axes", "semi-axes"), ("angle", "angle"),
            ("score", "score"), ("rms", "RMS dist."), ("n", "points")]
    for rep in reports:
        rows = [{"id": d["id"], "center": f"({table_number(d['center'][0])}, {table_number(d['center'][1])})",
                 "axes": f"({table_number(d['semi_axes'][0])}, {table_number(d['semi_axes'][1])})",
                 "angle": truncate(d["angle"]), "score": truncate(d["score"]),
                 "rms": table_number(d["rms_distance"]), "n": d["n_points"]} for d in rep["detections"]]
        body = format_table(rows, cols) if rows else "(no ellipses found)"
        blocks.append(f"{rep['image']}: {len(rows)} ellipse(s)\n{body}")
    return "\n\n".join(blocks)


def _detections_csv(reports) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["image", "id", "cx", "cy", "a", "b", "angle", "score", "coverage", "polarity", "rms_distance",
                "n_points", "method"])
    for rep in reports:
        for d in rep["detections"]:
            w.writerow([rep["image"], d["id"], *d["center"], *d["semi_axes"], d["angle"], d["score"],
                        d["coverage"], d["polarity"], d["rms_distance"], d["n_points"], d["method"]])
    return buf.getvalue().rstrip("\n")


def _detect_one(path: str, drawing, params: dict, with_points: bool) -> dict:
    image, detections = read_and_detect(path, params)
    report = {"image": path, "width": int(image.shape[1]), "height": int(image.shape[0]),
              "detections": [detection_summary(d, i, with_points) for i, d in enumerate(detections)]}
    if drawing is not None:
        write_image(drawing, render(image, detections, centers=True, points=with_points))
        report["output"] = str(drawing)
    return report


def detect_command(args) -> int:
    params = detect_parameters(args)
    drawings = output_paths(args.output, args.images, "detections")
    reports, failures = [], 0
    for path, drawing in zip(args.images, drawings):
        try:
            reports.append(_detect_one(path, drawing, params, args.points))
        except VisionfitError as exc:
            report_error(exc)
            failures += 1
    if reports or len(args.images) > 1:
        if args.json:
            emit_json(reports[0] if len(args.images) == 1 else reports)
        elif args.csv:
            emit(_detections_csv(reports))
        else:
            emit(_detections_table(reports))
    for rep in reports:
        if "output" in rep:
            note(f"wrote {rep['output']}", args.json or args.csv)
    return 1 if failures else 0


# --- compare -----------------------------------------------------------------------------
def _is_image(path: str) -> bool:
    return Path(path).suffix.lower() in IMAGE_SUFFIXES


def compare_command(args) -> int:
    if _is_image(args.input):
        return _compare_image(args)
    points = load_points(args.input)
    check = crosscheck(points, reference=args.reference)
    if args.output:
        curves = [r.fit for r in check.rows if r.fit is not None and r.fit.conic is not None]
        curves += [c for c in (_peer_curve(r) for r in check.rows if r.name not in METHODS) if c is not None]
        plot_points(points, curves, args.output, title=Path(args.input).name)
    if args.json:
        emit_json({"points": args.input, "crosscheck": check.to_dict()})
    else:
        emit(f"{args.input}: {check.n_points} points, reference {_reference_words(check)}\n")
        emit(crosscheck_table(check))
    if args.output:
        note(f"wrote {args.output}", args.json)
    return 0


def _reference_words(check) -> str:
    if not check.requested_reference:
        return check.reference
    return f"{check.reference} (in place of {check.requested_reference}, which gave no ellipse)"


def _peer_curve(row):
    if row.ellipse is None:
        return None
    from ..drawing.figures import Curve
    from ..drawing.palette import PEER_COLORS

    return Curve(row.ellipse.to_conic(), row.name, "reference", PEER_COLORS.get(row.name))


def _compare_image(args) -> int:
    params = detect_parameters(args)
    if args.output and image_output_kind(args.output) != "file":
        raise UsageError(f"-o {args.output}: write the overlay as a .png, .jpg, .tif or .bmp file")
    image, detections = read_and_detect(args.input, params)
    checks = [crosscheck(d.points, reference=args.reference) for d in detections]
    if args.output:
        write_image(Path(args.output), render_comparison(image, detections, checks))
    if args.json:
        emit_json({"image": args.input, "detections": [
            {**detection_summary(d, i), "crosscheck": c.to_dict()} for i, (d, c) in enumerate(zip(detections, checks))]})
    elif args.details:
        _print_details(args.input, detections, checks)
    else:
        emit(comparison_summary(args.input, detections, checks))
    if args.output:
        note(f"wrote {args.output}", args.json)
    return 0


def _print_details(path, detections, checks) -> None:
    emit(f"{path}: {len(detections)} ellipse(s)")
    for i, (d, c) in enumerate(zip(detections, checks)):
        emit(f"\ndetection {i}: score {truncate(d.score)}, {c.n_points} supporting points, "
             f"reference {_reference_words(c)}")
        emit(crosscheck_table(c))


def comparison_summary(path, detections, checks) -> str:
    """One row per detection: how many of the cross-check's fits agree with its ellipse, and
    which differ most or give none."""
    rows = []
    for i, (d, c) in enumerate(zip(detections, checks)):
        found = agreement(c, d.ellipse)
        e = d.ellipse
        rows.append({"id": i, "center": f"({table_number(e.center[0])}, {table_number(e.center[1])})",
                     "axes": f"({table_number(e.a)}, {table_number(e.b)})", "n": c.n_points,
                     "agree": f"{len(found.agree)} of {len(c.rows)}",
                     "least": "-" if found.least is None else f"{truncate(found.least[1])} ({found.least[0]})",
                     "none": ", ".join(found.none) or "-"})
    cols = [("id", "id"), ("center", "centre"), ("axes", "semi-axes"), ("n", "points"),
            ("agree", "fits with IoU >= 0.99"), ("least", "least IoU"), ("none", "no ellipse")]
    head = f"{path}: {len(detections)} ellipse(s); each detection's points fitted by every method and peer, " \
           "compared with the detection's ellipse (--details for the full tables, --json for everything)"
    return head + ("\n" + format_table(rows, cols) if rows else "\n(no ellipses found)")
