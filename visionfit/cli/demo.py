"""``visionfit demo``: the whole pipeline on the shipped glass-rim sample, into a folder."""

from __future__ import annotations

import datetime
import json
from pathlib import Path

from ..cross_check import crosscheck, crosscheck_table
from ..detection.summary import detection_summary
from ..drawing.compare import render_comparison
from ..drawing.render import render
from ..errors import VisionfitError
from ..geometry.conics import Ellipse
from ..io.files import describe_os_error
from ..io.samples import sample_path
from ..io.tables import truncate
from .image_commands import read_and_detect
from .output import emit, write_image, write_report


def _demo_folder(output: str | None) -> Path:
    if output:
        folder = Path(output)
    else:
        folder = Path(f"visionfit-demo-{datetime.datetime.now():%Y%m%d-%H%M%S}")
    try:
        folder.mkdir(parents=True, exist_ok=bool(output))
    except OSError as exc:
        raise VisionfitError(f"{folder}: cannot create the demo folder ({describe_os_error(exc)})") from None
    return folder


def demo_command(args) -> int:
    sample = sample_path("images/glass_rim.png")
    truth = json.loads(sample_path("images/glass_rim.json").read_text(encoding="utf-8"))
    image, detections = read_and_detect(str(sample), {})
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
    write_image(files["detections"], render(image, detections, centers=True, axes=True))
    write_image(files["compare"], render_comparison(image, [rim], [check], ids=[detections.index(rim)]))
    report = {"image": str(sample), "detections": [detection_summary(d, i) for i, d in enumerate(detections)],
              "rim": detection_summary(rim, detections.index(rim)), "crosscheck": check.to_dict(),
              "ground_truth_iou": matches}
    write_report(files["report"], json.dumps(report, indent=2) + "\n")
    _print_demo(sample, detections, rim, true_rim, matches, check, files)
    return 0


def _print_demo(sample, detections, rim, true_rim, matches, check, files) -> None:
    e = rim.ellipse
    emit(f"visionfit demo: {sample.name}, a glass seen at an angle ({len(detections)} ellipse(s) found)\n")
    emit(f"rim: centre ({truncate(e.center[0])}, {truncate(e.center[1])}), semi-axes "
         f"({truncate(e.a)}, {truncate(e.b)}), angle {truncate(e.angle)} rad, eccentricity "
         f"{truncate(e.eccentricity)}, score {truncate(rim.score)}")
    emit(f"     ground truth: centre ({truncate(true_rim.center[0])}, {truncate(true_rim.center[1])}), "
         f"semi-axes ({truncate(true_rim.a)}, {truncate(true_rim.b)}); IoU {truncate(e.iou(true_rim))}")
    emit("best IoU with each ground-truth ellipse: "
         + ", ".join(f"{k} {truncate(v)}" for k, v in matches.items()) + "\n")
    emit(f"cross-check of the rim's {check.n_points} edge points (reference {check.reference}):")
    emit(crosscheck_table(check) + "\n")
    for path in files.values():
        emit(f"wrote {path}")
