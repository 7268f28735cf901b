"""The pixels an instruction means: its target objects, and on them the parts its task needs.

One home for the question "is this pixel on the right object / the right part?", asked by the
auxiliary target-mask loss (training) and by the failure modes of an evaluation; for "which
category is this pixel?", asked by the auxiliary category loss; and for "what does a grasp hold?"
(``held_by``), asked by the robot's perception check, the failure modes and the language probes.
"""

from __future__ import annotations

import numpy as np

FOOTPRINT_SAMPLES = 9  # per side of a footprint's sample grid
MIN_FOOTPRINT_HALF_PX = 1.0  # tiny grasps still read their centre pixel and its neighbours
# (share of the opening, share of the jaw size) of the regions read, in turn, until one shows an
# object: the grasp's centre (what it holds), then the whole opening (a grasp across a ring handle,
# scissors' finger loops, or on two arms with a gap between them, such as tongs, has table at its centre).
HELD_REGIONS = ((1.0 / 3.0, 0.5), (1.0, 0.5))
OFF_IMAGE = -2


def footprint_samples(grasp, along: float, across: float, n: int = FOOTPRINT_SAMPLES) -> np.ndarray:
    """(n*n, 2) pixel sample points of the grasp's central rectangle: ``along`` of the opening
    by ``across`` of the jaw size."""
    half_a = max(grasp.width * along / 2, MIN_FOOTPRINT_HALF_PX)
    half_c = max(grasp.height * across / 2, MIN_FOOTPRINT_HALF_PX)
    s = (np.arange(n) + 0.5) / n * 2 - 1
    sa, sc = (m.ravel() for m in np.meshgrid(s, s, indexing="ij"))
    axis = grasp.axis
    normal = np.array([-axis[1], axis[0]])
    return (np.array([grasp.x, grasp.y]) + (sa * half_a)[:, None] * axis + (sc * half_c)[:, None] * normal)


def sample_image(image: np.ndarray, pts: np.ndarray, fill=np.nan) -> np.ndarray:
    """Values of ``image`` at the pixels containing ``pts`` (..., 2); ``fill`` off the image."""
    h, w = image.shape[:2]
    cols, rows = np.floor(pts[..., 0]).astype(int), np.floor(pts[..., 1]).astype(int)
    inside = (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
    out = np.full(pts.shape[:-1], fill, dtype=np.result_type(image.dtype, np.asarray(fill).dtype))
    out[inside] = image[rows[inside], cols[inside]]
    return out


def held_by(grasp, instance: np.ndarray, part: np.ndarray) -> tuple[int | None, int | None]:
    """(object index, part id) a grasp holds: of the first of :data:`HELD_REGIONS` that shows an
    object, the object covering most of its object pixels and that object's most covered part there
    (table pixels left out: an opening is wider than what it holds); (None, None) on the table, and
    part None where the object's pixels there have no part."""
    for along, across in HELD_REGIONS:
        pts = footprint_samples(grasp, along, across)
        objects = sample_image(instance, pts, OFF_IMAGE).astype(int)
        on_object = objects >= 0
        if on_object.any():
            break
    else:
        return None, None
    ids, counts = np.unique(objects[on_object], return_counts=True)
    obj = int(ids[np.argmax(counts)])
    parts = sample_image(part, pts, -1).astype(int)[on_object & (objects == obj)]
    parts = parts[parts >= 0]
    return obj, (int(np.bincount(parts).argmax()) if parts.size else None)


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
