"""The pixels an instruction means: its target objects, and on them the parts its task needs.

One home for the question "is this pixel on the right object / the right part?", asked by the
auxiliary target-mask loss (training) and by the failure modes of an evaluation; and for "which
category is this pixel?", asked by the auxiliary category loss.
"""

from __future__ import annotations

import numpy as np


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
