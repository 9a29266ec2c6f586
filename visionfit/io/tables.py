"""Text tables of fit results, in the study's style (values truncated to four decimals)."""

from __future__ import annotations

import math


def truncate(value: float, digits: int = 4) -> str:
    """Truncate (not round) to ``digits`` decimals, as the study's tables did.

    The value is first rounded to 9 decimals, so that floating-point noise such
    as 3.9999999999 shows as 4.0000 rather than 3.9999.

    >>> truncate(0.98765), truncate(3.9999999999), truncate(-1.23456)
    ('0.9876', '4.0000', '-1.2345')
    """
    if value is None or not math.isfinite(value):
        return "-"
    factor = 10**digits
    t = math.trunc(round(value, 9) * factor) / factor
    return f"{t:.{digits}f}".replace("-0.0000", "0.0000")


def fit_row(result) -> dict:
    """One table row (strings) for a :class:`~visionfit.FitResult`."""
    row = {"method": result.method, "kind": result.kind}
    if result.conic is not None and result.kind in ("ellipse", "hyperbola"):
        (cx, cy), (p, q), angle = result.conic.geometry
        row.update(center=f"({truncate(cx)}, {truncate(cy)})", semi_axes=f"({truncate(p)}, {truncate(q)})",
                   eccentricity=truncate(result.conic.eccentricity), angle=truncate(angle))
    else:
        row.update(center="-", semi_axes="-", eccentricity="-", angle="-")
    row["rms_distance"] = truncate(result.rms_orthogonal)
    if result.method == "geometric":
        row["status"] = f"{result.status} ({result.iterations} it.)"
    else:
        row["status"] = result.status
    return row


_COLUMNS = [("method", "method"), ("kind", "kind"), ("center", "centre"), ("semi_axes", "semi-axes"),
            ("eccentricity", "eccentricity"), ("angle", "angle (rad)"), ("rms_distance", "RMS dist."),
            ("status", "status")]


def format_table(rows: list[dict], columns=None) -> str:
    """Rows of strings as an aligned plain-text table."""
    columns = columns or _COLUMNS
    widths = [max(len(title), *(len(str(r.get(key, ""))) for r in rows)) for key, title in columns]
    lines = ["  ".join(title.ljust(w) for (_, title), w in zip(columns, widths))]
    lines.append("  ".join("-" * w for w in widths))
    for r in rows:
        lines.append("  ".join(str(r.get(key, "")).ljust(w) for (key, _), w in zip(columns, widths)))
    return "\n".join(line.rstrip() for line in lines)


def fit_table(results) -> str:
    """The table, then one line per fit that did not converge, saying why."""
    notes = [f"{r.method}: {r.message}" for r in results if r.status not in ("solved", "converged")]
    return "\n".join([format_table([fit_row(r) for r in results]), *notes])
