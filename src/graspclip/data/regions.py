"""The pixels an instruction means: its target objects, and on them the parts its task needs.

One home for the question "is this pixel on the right object / the right part?", asked by the
auxiliary target-mask loss (training) and by the failure modes of an evaluation; for "which
category is this pixel?", asked by the auxiliary category loss; and for "which pixel does a grasp
hold?" (``grasped_pixel``), asked by the failure modes and the language probes.
"""

from __future__ import annotations

import math

import numpy as np

JAW_LINE_SAMPLES = 33  # points read along the closing axis between the jaws (a 160-px opening: every 5 px)


def grasped_pixel(grasp, instance: np.ndarray) -> tuple[int, int]:
    """(row, col) of the pixel a grasp is judged by: its centre where that is on an object; else the
    object pixel between its jaws (on the closing axis, within the opening) nearest the centre, since
    that is what the fingers close on: a grasp across a ring handle (scissors' loops) has its centre
    in the hole; else the centre (the grasp holds nothing)."""
    h, w = instance.shape

    def pixel(x: float, y: float) -> tuple[int, int]:
        return min(max(int(math.floor(y)), 0), h - 1), min(max(int(math.floor(x)), 0), w - 1)

    centre = pixel(grasp.x, grasp.y)
    if instance[centre] >= 0:
        return centre
    ax, ay = grasp.axis
    for t in sorted(np.linspace(-0.5, 0.5, JAW_LINE_SAMPLES) * grasp.width, key=abs):
        rc = pixel(grasp.x + t * ax, grasp.y + t * ay)
        if instance[rc] >= 0:
            return rc
    return centre


def needed_parts(ontology, category: str, task: str | None) -> tuple[str, ...] | None:
    """The parts of ``category`` a grasp for ``task`` must hold; None when any part will do (no
    task, or a category the ontology does not know, as in imported data)."""
    if task is None or ontology is None or category not in ontology.categories:
        return None
    return ontology.affordance(category, task) or None


def category_map(instance: np.ndarray, objects: list[dict], categories) -> np.ndarray:
    """(H, W) int64: each pixel's object category as an index into ``categories`` (the ontology's
    order), -1 off every object and on an object of a category ``categories`` does not hold."""
    order = {name: i for i, name in enumerate(categories)}
    lookup = np.array([order.get(o["category"], -1) for o in objects] + [-1], np.int64)
    return lookup[np.where((instance >= 0) & (instance < len(objects)), instance, len(objects))]


def target_object_mask(instance: np.ndarray, meta: dict) -> np.ndarray:
    """(H, W) bool: on any target of the instruction, whatever the part."""
    return np.isin(instance, [int(t["index"]) for t in meta.get("targets", [])])


def target_part_mask(instance: np.ndarray, part: np.ndarray, meta: dict, ontology) -> np.ndarray:
    """(H, W) bool: on a target of the instruction, on a part its task needs (any part of it when
    the task names none)."""
    parts = np.zeros(instance.shape, bool)
    names = ontology.parts if ontology is not None else ()
    for t in meta.get("targets", []):
        on = instance == int(t["index"])
        needed = needed_parts(ontology, t["category"], meta.get("task"))
        if needed is None:
            parts |= on
        else:
            ids = [names.index(p) for p in needed if p in names]
            parts |= on & np.isin(part, ids)
    return parts
