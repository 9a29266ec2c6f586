"""The overlay of ``visionfit compare IMAGE``: each detection and the cross-check fits that differ from it.

Fits that agree with a detection (IoU at least :data:`~visionfit.cross_check.AGREE_IOU`)
would coincide with it on the image, so they are counted in the legend instead of drawn;
the ones that differ are drawn in their own colours. The legend sits in a panel to the
right of the image, so it hides nothing; each detection carries its id.
"""

from __future__ import annotations

from ..cross_check import AGREE_IOU, agreement
from .palette import PALETTE
from .render import Item, as_drawable_image, draw_items

#: The colour of the detections' own ellipses; the differing fits take the other colours.
DETECTION_COLOR = PALETTE[0]


def render_comparison(image, detections, checks, *, ids=None, agree_iou: float = AGREE_IOU, centers: bool = True):
    """Draw each detection (labelled with its id) and every cross-check fit that differs from it.

    Parameters
    ----------
    image : ndarray or path
    detections : sequence of Detection
    checks : sequence of CrossCheck
        One per detection, of its supporting points.
    ids : sequence of int, optional
        The detections' ids (default 0, 1, ...), e.g. their places in a longer list.
    agree_iou : float
        Fits with at least this IoU with the detection's ellipse are not drawn.

    Returns
    -------
    ndarray
        8-bit RGB, the image with a legend panel on its right.
    """
    img = as_drawable_image(image)
    items, differing, missing = [], {}, {}
    ids = range(len(detections)) if ids is None else ids
    for i, det, check in zip(ids, detections, checks):
        items.append(Item(ellipse=det.ellipse, label=f"#{i}", group="detection (#id beside it)",
                          color=DETECTION_COLOR, named_by_legend=False))
        found = agreement(check, det.ellipse, agree_iou)
        for name, iou in found.differ:
            differing.setdefault(name, []).append((i, iou))
            items.append(Item(ellipse=check.row(name).ellipse, group=name, color=_fit_color(name, checks)))
        for name in found.none:
            missing.setdefault(name, []).append(i)
    return draw_items(img, _relabelled(items, differing), centers=centers, legend="outside",
                      notes=_notes(detections, differing, missing, agree_iou))


def _fit_color(name, checks):
    names = [r.name for r in checks[0].rows] if checks else [name]
    others = PALETTE[1:]
    return others[names.index(name) % len(others)] if name in names else others[0]


def _relabelled(items, differing):
    """The differing fits' legend entries say on which detections they differ, and how much."""
    titles = {name: f"{name}: differs on " + ", ".join(f"#{i} (IoU {iou:.3f})" for i, iou in cases)
              for name, cases in differing.items()}
    for it in items:
        if it.group in titles:
            it.group = titles[it.group]
    return items


def _notes(detections, differing, missing, agree_iou) -> list[str]:
    if not detections:
        return ["no ellipse detected"]
    notes = []
    if not differing:
        notes.append(f"every fit agrees with every detection (IoU >= {agree_iou:g})")
    else:
        notes.append(f"fits not drawn agree with their detection (IoU >= {agree_iou:g})")
    for name, ids in missing.items():
        notes.append(f"{name}: no ellipse on " + ", ".join(f"#{i}" for i in ids))
    return notes
