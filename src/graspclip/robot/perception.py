"""The Perc stage of a trial: does the predicted grasp lie on a part that affords the task?

The grasp's centre region (the middle third of the opening by half the jaw size, where the
part it holds lies; the whole opening when the centre shows only table) is read from the
scene's instance and part segmentation. The object covering most of its object pixels is the
one grasped, and its most covered part the part held; table pixels are left out (a grasp's
opening is wider than the part it holds).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..grasp import Grasp
from .transforms import footprint_samples, sample_image

# (share of the opening, share of the jaw size) of the regions read, in turn, until one shows an
# object: the grasp's centre (what it holds), then the whole opening (a grasp on two arms with
# a gap between them, such as tongs, has table at its centre).
REGIONS = ((1.0 / 3.0, 0.5), (1.0, 0.5))
OFF_IMAGE = -2
# Failure causes, for grouping a report's failures (the reason says the particulars).
ON_TABLE, WRONG_OBJECT, NOT_AFFORDED, WRONG_PART = ("on no object", "on the wrong object",
                                                    "on an object that does not afford the task", "on the wrong part")


@dataclass(frozen=True)
class PerceptionCheck:
    ok: bool
    object_index: int | None  # the object the grasp lies on (None: the table)
    part: str | None
    reason: str = ""
    cause: str = ""  # one of the causes above; "" when ok


def perceive(scene, grasp: Grasp, task: str, category: str | None, ontology) -> PerceptionCheck:
    """Perc for ``task``: on an object of ``category`` (any category for a task-only
    instruction) and on one of the parts ``ontology.affordance(category, task)`` names."""
    for along, across in REGIONS:
        pts = footprint_samples(grasp, along, across)
        objects = sample_image(scene.instance_seg, pts, OFF_IMAGE).astype(int)
        parts = sample_image(scene.part_seg, pts, -1).astype(int)
        on_object = objects >= 0
        if on_object.any():
            break
    else:
        return PerceptionCheck(False, None, None, "the grasp lies on the table, on no object", ON_TABLE)
    ids, counts = np.unique(objects[on_object], return_counts=True)
    obj = int(ids[np.argmax(counts)])
    own_parts = parts[on_object & (objects == obj)]
    own_parts = own_parts[own_parts >= 0]
    part = scene.part_names[int(np.bincount(own_parts).argmax())] if own_parts.size else None
    found = scene.objects[obj].category
    if category is not None and found != category:
        return PerceptionCheck(False, obj, part, f"the grasp is on the {found}, not on the {category}",
                               WRONG_OBJECT)
    required = ontology.affordance(found, task)
    if not required:
        return PerceptionCheck(False, obj, part, f"the grasp is on the {found}, which does not afford {task!r}",
                               NOT_AFFORDED)
    if part not in required:
        return PerceptionCheck(False, obj, part, f"the grasp is on the {found}'s {part}; {task!r} needs the "
                                                 f"{' or '.join(required)}", WRONG_PART)
    return PerceptionCheck(True, obj, part)
