"""What each ``visionfit`` sub-command does; :mod:`visionfit.cli.parser` parses the arguments."""

from __future__ import annotations

import csv
import datetime
import io
import json
import math
import sys
from pathlib import Path

from ..cross_check import crosscheck, crosscheck_table
from ..drawing.render import render
from ..errors import VisionfitError
from ..fitting.registry import METHODS, fit
from ..geometry.conics import Ellipse
from ..io.images import save_image
from ..io.point_files import load_points
from ..io.samples import samples_dir
from ..io.tables import fit_table, format_table, truncate

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp", ".pgm", ".ppm", ".pbm", ".jp2"}
DRAWING_SUFFIXES = {".png", ".jpg", ".jpeg"}


def _json_number(v):
    return v if v is None or (isinstance(v, float) and math.isfinite(v)) or isinstance(v, int) else None


def _print_json(obj) -> None:
    print(json.dumps(obj, indent=2))


# --- fit -------------------------------------------------------------------------------
def fit_command(args) -> int:
    points = load_points(args.points)
    methods = list(METHODS) if args.method == "all" else [args.method]
    results = [fit(points, m, normalize=args.normalize) for m in methods]
    if args.plot:
        _plot_points(points, results, args.plot, labels=args.labels, title=Path(args.points).name)
    if args.json:
        _print_json({"points": args.points, "fits": [r.to_dict() for r in results]})
    else:
        print(fit_table(results))
    if args.plot:
        print(f"wrote {args.plot}", file=sys.stderr if args.json else sys.stdout)
    return 0


def _plot_points(points, curves, path, labels=False, title=None) -> None:
    from ..drawing.figures import plot_fits, save_figure

    suffix = Path(path).suffix.lower()
    if suffix not in {".png", ".svg", ".eps", ".pdf"}:
        raise VisionfitError(f"{path}: write the figure as .png, .svg, .eps or .pdf")
    save_figure(plot_fits(points, curves, labels=labels, title=title), path)


# --- detect ------------------------------------------------------------------------------
def detect_parameters(args) -> dict:
    names = {"fitter": "fitter", "min_score": "min_score", "min_axis": "min_axis", "max_axis": "max_axis",
             "sigma": "sigma"}
    return {key: getattr(args, attr) for attr, key in names.items() if getattr(args, attr, None) is not None}


def detection_summary(detection, index: int, with_points: bool = False) -> dict:
    """The documented JSON of one detection."""
    e = detection.ellipse
    out = {"id": index, "center": list(e.center), "semi_axes": list(e.semi_axes), "angle": e.angle,
           "score": detection.score, "coverage": detection.coverage, "polarity": detection.polarity,
           "eccentricity": e.eccentricity, "method": detection.method,
           "rms_distance": _json_number(detection.fit.rms_orthogonal), "n_points": int(len(detection.points)),
           "fit_status": detection.fit.status}
    std = detection.fit.std_errors
    if std is not None:
        out["std_errors"] = {k: _json_number(float(v)) for k, v in dict(std).items()}
    if with_points:
        out["points"] = detection.points.tolist()
    return out


def _read_and_detect(path: str, params: dict):
    from ..detection.pipeline import detect
    from ..io.images import read_image

    image = read_image(path)
    return image, detect(image, **params)


def _drawing_paths(output: str | None, inputs: list[str], tag: str) -> dict:
    if not output:
        return {}
    out = Path(output)
    if len(inputs) == 1 and out.suffix.lower() in DRAWING_SUFFIXES:
        return {inputs[0]: out}
    if out.suffix.lower() in DRAWING_SUFFIXES:
        raise VisionfitError(f"{output}: several inputs need an output folder, not a file")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise VisionfitError(f"{output}: cannot create the output folder ({exc.strerror})") from None
    paths, used = {}, set()
    for path in inputs:
        name = f"{Path(path).stem}_{tag}.png"
        while name in used:
            name = f"{Path(name).stem}_.png"
        used.add(name)
        paths[path] = out / name
    return paths


def _detections_table(reports) -> str:
    blocks = []
    for rep in reports:
        rows = [{"id": d["id"], "center": f"({truncate(d['center'][0])}, {truncate(d['center'][1])})",
                 "axes": f"({truncate(d['semi_axes'][0])}, {truncate(d['semi_axes'][1])})",
                 "angle": truncate(d["angle"]), "score": truncate(d["score"]),
                 "rms": truncate(d["rms_distance"]), "n": d["n_points"]} for d in rep["detections"]]
        cols = [("id", "id"), ("center", "centre"), ("axes", "semi-axes"), ("angle", "angle"),
                ("score", "score"), ("rms", "RMS dist."), ("n", "points")]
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


def detect_command(args) -> int:
    params = detect_parameters(args)
    drawings = _drawing_paths(args.output, args.images, "detections")
    reports, failures = [], 0
    for path in args.images:
        try:
            image, detections = _read_and_detect(path, params)
        except VisionfitError as exc:
            if len(args.images) == 1:
                raise
            print(f"visionfit: error: {exc}", file=sys.stderr)
            failures += 1
            continue
        if path in drawings:
            save_image(drawings[path], render(image, detections, centers=True, points=args.points))
        reports.append({"image": path, "width": int(image.shape[1]), "height": int(image.shape[0]),
                        "detections": [detection_summary(d, i, args.points) for i, d in enumerate(detections)]})
    if args.json:
        _print_json(reports[0] if len(args.images) == 1 else reports)
    elif args.csv:
        print(_detections_csv(reports))
    else:
        print(_detections_table(reports))
    for path in drawings:
        if any(r["image"] == path for r in reports):
            print(f"wrote {drawings[path]}", file=sys.stderr if (args.json or args.csv) else sys.stdout)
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
        curves += [_peer_curve(r) for r in check.rows if _is_peer(r.name)]
        _plot_points(points, [c for c in curves if c is not None], args.output, title=Path(args.input).name)
    if args.json:
        _print_json({"points": args.input, "crosscheck": check.to_dict()})
    else:
        print(f"{args.input}: {check.n_points} points, reference {check.reference}\n")
        print(crosscheck_table(check))
    if args.output:
        print(f"wrote {args.output}", file=sys.stderr if args.json else sys.stdout)
    return 0


def _is_peer(name: str) -> bool:
    return name not in METHODS


def _peer_curve(row):
    if row.ellipse is None:
        return None
    from ..drawing.figures import Curve
    from ..drawing.palette import PEER_COLORS

    return Curve(row.ellipse.to_conic(), row.name, "reference", PEER_COLORS.get(row.name))


def _compare_image(args) -> int:
    image, detections = _read_and_detect(args.input, detect_parameters(args))
    checks = [crosscheck(d.points, reference=args.reference) for d in detections]
    if args.output:
        if Path(args.output).suffix.lower() not in DRAWING_SUFFIXES:
            raise VisionfitError(f"{args.output}: write the overlay as .png or .jpg")
        save_image(args.output, render(image, checks) if checks else render(image, []))
    if args.json:
        _print_json({"image": args.input, "detections": [
            {**detection_summary(d, i), "crosscheck": c.to_dict()} for i, (d, c) in enumerate(zip(detections, checks))]})
    else:
        print(f"{args.input}: {len(detections)} ellipse(s)")
        for i, (d, c) in enumerate(zip(detections, checks)):
            print(f"\ndetection {i}: score {truncate(d.score)}, {c.n_points} supporting points, reference {c.reference}")
            print(crosscheck_table(c))
    if args.output:
        print(f"wrote {args.output}", file=sys.stderr if args.json else sys.stdout)
    return 0


# --- demo --------------------------------------------------------------------------------
def _demo_folder(output: str | None) -> Path:
    if output:
        folder = Path(output)
    else:
        folder = Path(f"visionfit-demo-{datetime.datetime.now():%Y%m%d-%H%M%S}")
    try:
        folder.mkdir(parents=True, exist_ok=bool(output))
    except OSError as exc:
        raise VisionfitError(f"{folder}: cannot create the demo folder ({exc.strerror or exc})") from None
    return folder


def demo_command(args) -> int:
    sample = samples_dir() / "images" / "glass_rim.png"
    truth = json.loads((sample.with_suffix(".json")).read_text())
    image, detections = _read_and_detect(str(sample), {})
    if not detections:
        raise VisionfitError(f"the demo found no ellipse in {sample}")
    folder = _demo_folder(args.output)
    rim = max(detections, key=lambda d: d.ellipse.area)
    check = crosscheck(rim.points)
    true_rim = Ellipse.from_dict(truth["ellipses"]["rim_outer"])
    matches = {name: max((d.ellipse.iou(Ellipse.from_dict(e)) for d in detections), default=0.0)
               for name, e in truth["ellipses"].items()}
    files = {"detections": folder / "detections.png", "compare": folder / "compare.png",
             "report": folder / "report.json"}
    save_image(files["detections"], render(image, detections, centers=True, axes=True))
    save_image(files["compare"], render(image, check))
    report = {"image": str(sample), "detections": [detection_summary(d, i) for i, d in enumerate(detections)],
              "rim": detection_summary(rim, detections.index(rim)), "crosscheck": check.to_dict(),
              "ground_truth_iou": matches}
    files["report"].write_text(json.dumps(report, indent=2) + "\n")
    _print_demo(sample, detections, rim, true_rim, matches, check, files)
    return 0


def _print_demo(sample, detections, rim, true_rim, matches, check, files) -> None:
    e = rim.ellipse
    print(f"visionfit demo: {sample.name}, a glass seen at an angle ({len(detections)} ellipse(s) found)\n")
    print(f"rim: centre ({truncate(e.center[0])}, {truncate(e.center[1])}), semi-axes "
          f"({truncate(e.a)}, {truncate(e.b)}), angle {truncate(e.angle)} rad, eccentricity "
          f"{truncate(e.eccentricity)}, score {truncate(rim.score)}")
    print(f"     ground truth: centre ({truncate(true_rim.center[0])}, {truncate(true_rim.center[1])}), "
          f"semi-axes ({truncate(true_rim.a)}, {truncate(true_rim.b)}); IoU {truncate(e.iou(true_rim))}")
    print("best IoU with each ground-truth ellipse: "
          + ", ".join(f"{k} {truncate(v)}" for k, v in matches.items()) + "\n")
    print(f"cross-check of the rim's {check.n_points} edge points (reference {check.reference}):")
    print(crosscheck_table(check) + "\n")
    for label, path in files.items():
        print(f"wrote {path}")


# --- experiments -------------------------------------------------------------------------
def experiments_command(args) -> int:
    from .. import experiments

    options = {"workers": args.jobs} if args.jobs is not None else {}
    if args.trials is not None:
        options["trials"] = args.trials
    report = experiments.run(args.name, Path(args.output), seed=args.seed, **options)
    for result in report.experiments.values():
        print(f"{result.name}: {' '.join(result.findings)}\n")
    n_tables = sum(len(r.tables) for r in report.experiments.values())
    n_figures = sum(len(r.figures) for r in report.experiments.values())
    print(f"wrote {report.path} with {n_tables} tables (tables/*.csv) and {n_figures} figures (figures/*.png)")
    return 0
