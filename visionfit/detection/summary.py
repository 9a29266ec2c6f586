"""One detection as JSON: the format of ``visionfit detect --json``, shared by the command line,
the studio and folder runs."""

from __future__ import annotations

from ..io.json_values import json_number


def detection_summary(detection, index: int, with_points: bool = False) -> dict:
    """The documented JSON object of one detection (README, "Command line").

    Keys: ``id``, ``center``, ``semi_axes``, ``angle``, ``score``, ``coverage``,
    ``polarity``, ``eccentricity``, ``method``, ``rms_distance``, ``n_points``,
    ``fit_status``, ``source`` (what proposed it: "arc", "arc pair", "region" for
    ``detect(source="regions")``, or "stroke"), ``std_errors`` when the fit has them, ``width``
    and ``edges`` (the inner and outer edge, each ``center``, ``semi_axes``, ``angle``) for a
    stroke, and ``points`` (the supporting edge points) when ``with_points``. Non-finite
    numbers are null.
    """
    e = detection.ellipse
    out = {"id": index, "center": list(e.center), "semi_axes": list(e.semi_axes), "angle": e.angle,
           "score": detection.score, "coverage": detection.coverage, "polarity": detection.polarity,
           "eccentricity": e.eccentricity, "method": detection.method,
           "rms_distance": json_number(detection.fit.rms_orthogonal), "n_points": len(detection.points),
           "fit_status": detection.fit.status, "source": detection.source}
    std = detection.fit.std_errors
    if std is not None:
        out["std_errors"] = {k: json_number(float(v)) for k, v in dict(std).items()}
    if detection.width is not None:
        out["width"] = json_number(detection.width)
        out["edges"] = [edge.to_dict() for edge in detection.edges]
    if with_points:
        out["points"] = detection.points.tolist()
    return out
