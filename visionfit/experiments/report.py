"""The experiments' markdown report: every table, links to every figure, the findings."""

from __future__ import annotations

from pathlib import Path

#: Figures whose names end like this are shown inline; the others are linked.
_INLINE = ("_all.png", "noise_sweep_ptsruido1a.png", "noise_sweep_ptsruido2a.png")


def _figure_links(figures) -> list[str]:
    lines = []
    inline = [f for f in figures if f.endswith(_INLINE)]
    for f in inline:
        lines.append(f"![{Path(f).stem}]({f})")
    linked = [f for f in figures if f not in inline]
    if linked:
        lines.append("Figures: " + " · ".join(f"[{Path(f).stem}]({f})" for f in linked))
    return lines


def experiment_markdown(result, csv_links: bool = True) -> str:
    """One experiment's section."""
    lines = [f"## {result.title}", "", f"**Setup.** {result.setup}", "",
             f"**The study found.** {result.study}", ""]
    lines += [f"**What these numbers show.** {' '.join(result.findings)}", ""]
    for table in result.tables:
        link = f" ([CSV](tables/{table.name}.csv))" if csv_links else ""
        lines += [f"### {table.title}{link}", "", table.to_markdown(), ""]
    if result.figures:
        lines += _figure_links(result.figures) + [""]
    return "\n".join(lines)


def report_markdown(results, command: str, version: str, csv_links: bool = True) -> str:
    """The whole report for a list of :class:`ExperimentResult`."""
    head = ["# visionfit experiments: the study's evidence, reproduced", "",
            f"Made by `{command}` (visionfit {version}). All values are truncated (not rounded) to four "
            "decimals, as the study's tables were. The sentences under \"What these numbers show\" are "
            "generated from the numbers in the tables.", ""]
    head += [f"- [{r.title}](#{_anchor(r.title)})" for r in results] + [""]
    return "\n".join(head) + "\n" + "\n".join(experiment_markdown(r, csv_links) for r in results)


def _anchor(title: str) -> str:
    kept = "".join(ch for ch in title.lower() if ch.isalnum() or ch in " -")
    return kept.replace(" ", "-")
