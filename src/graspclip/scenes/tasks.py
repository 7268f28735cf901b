"""Task-level ground truth: which of a scene's valid grasps afford which task, per target object."""

from __future__ import annotations

from dataclasses import dataclass

from ..grasp import Grasp
from .scene import Scene


@dataclass(frozen=True)
class TaskAnnotation:
    object_index: int
    category: str
    task: str
    grasps: list[Grasp]  # pixels; visible, collision free and on a part the task needs


def task_annotations(scene: Scene, ont) -> list[TaskAnnotation]:
    """Every (object, task) pair of the scene with at least one valid grasp for that task.

    A grasp counts when it is visible, collision free and on one of the parts
    ``ont.affordance(category, task)`` names. Objects knocked out of their rest pose carry no
    grasps and so never appear. For a task-only instruction every object listed for the task
    is a valid target; grouping by task is left to the dataset layer.
    """
    out: list[TaskAnnotation] = []
    for obj in scene.objects:
        if not obj.upright:
            continue
        valid = obj.valid_grasps
        if not valid:
            continue
        for task in ont.tasks_for(obj.category):
            parts = set(ont.affordance(obj.category, task))
            grasps = [g.grasp for g in valid if g.part in parts]
            if grasps:
                out.append(TaskAnnotation(obj.index, obj.category, task, grasps))
    return out
