"""The Perc stage of a trial: does the predicted grasp lie on a part that affords the task?

What the grasp holds is read from the scene's instance and part segmentation by
``data.regions.held_by`` (the object covering most of its centre region, the middle third of the
opening by half the jaw size; the whole opening where the centre shows only table), the same
reading the failure modes and the language probes make.
"""

from __future__ import annotations

from dataclasses import dataclass


from ..data.regions import held_by
from ..grasp import Grasp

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
    obj, part_id = held_by(grasp, scene.instance_seg, scene.part_seg)
    if obj is None:
        return PerceptionCheck(False, None, None, "the grasp lies on the table, on no object", ON_TABLE)
    part = scene.part_names[part_id] if part_id is not None else None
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
