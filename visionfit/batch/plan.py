"""What a run has to do: its settings, and which images it skips because their line is still good.

An image is skipped when its last line in ``results.jsonl`` has the same
parameters hash and the same file (size and modification time, or the SHA-256
with ``content_hash``), and is ``ok`` (or an error and ``retry_errors`` is off),
and, with ``render``, its drawing is there.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from ..detection.parameters import check_parameters
from ..errors import ParameterError
from .journal import file_fingerprint, params_hash, same_file
from .work import Settings, Task

RENDER_FOLDER = "render"


def make_settings(params: dict, max_pixels: int, with_points: bool) -> Settings:
    """Check the detection parameters (a ParameterError before any work) and hash them.

    The hash is taken over the checked parameters with the defaults filled in, so that
    ``min_score=0.66`` (the default) and ``min_axis=4`` (for 4.0) hash as if left out.

    Examples
    --------
    >>> given = make_settings({"min_score": 0.66, "min_axis": 4}, 10**8, False)
    >>> given.params_hash == make_settings({}, 10**8, False).params_hash
    True
    """
    checked = check_parameters({**params, "max_pixels": max_pixels})
    shaping = {"detect": checked, "with_points": bool(with_points)}
    return Settings(dict(params), checked["max_pixels"], bool(with_points), params_hash(shaping))


@dataclass
class Plan:
    """The images of a run: those to process (``todo``) and how many were skipped."""

    paths: list
    todo: list = field(default_factory=list)
    skipped: int = 0


def plan_run(paths, records: dict, settings: Settings, out: str, *, render: bool = False,
             content_hash: bool = False, retry_errors: bool = False) -> Plan:
    """Decide, image by image, whether its line in ``records`` still holds."""
    plan = Plan(list(paths))
    drawings = render_paths(plan.paths, out) if render else {}
    for path in plan.paths:
        fingerprint = file_fingerprint(path, content_hash)
        task = Task(path, fingerprint, drawings.get(path))
        if _still_good(records.get(path), task, settings, content_hash, retry_errors):
            plan.skipped += 1
        else:
            plan.todo.append(task)
    return plan


def _still_good(old: dict | None, task: Task, settings: Settings, content_hash: bool, retry_errors: bool) -> bool:
    if old is None or old.get("params_hash") != settings.params_hash:
        return False
    if not same_file(old.get("file"), task.fingerprint, content_hash):
        return False
    if old.get("status") != "ok":
        return not retry_errors
    return task.render_path is None or os.path.exists(task.render_path)


def render_paths(paths, out: str) -> dict:
    """``OUT/render/<path below the inputs' common folder>.png`` for each image, each name used once.

    Examples
    --------
    >>> sorted(render_paths(["a/x.png", "a/b/x.jpg", "a/x.jpg"], "out").values())  # doctest: +NORMALIZE_WHITESPACE
    ['out/render/b/x.png', 'out/render/x.jpg.png', 'out/render/x.png']
    """
    absolute = {p: os.path.abspath(p) for p in paths}
    if not absolute:
        return {}
    root = os.path.commonpath([os.path.dirname(a) for a in absolute.values()])
    chosen, used = {}, set()
    for path, full in absolute.items():
        relative = os.path.relpath(full, root)
        name = os.path.splitext(relative)[0] + ".png"
        if name in used:
            name = relative + ".png"
        used.add(name)
        chosen[path] = os.path.join(out, RENDER_FOLDER, name)
    return chosen


def outside(paths, out: str) -> list:
    """The paths that are not inside the output folder (its drawings are not inputs); a
    :class:`~visionfit.ParameterError` when that leaves none of them (``-o`` the input folder
    itself), which would otherwise be a run of nothing that says it succeeded."""
    root = os.path.abspath(out) + os.sep
    kept = [p for p in paths if not os.path.abspath(p).startswith(root)]
    if paths and not kept:
        raise ParameterError(f"{out}: every input is inside this output folder, whose files are not inputs; "
                             "write the results to another folder")
    return kept
