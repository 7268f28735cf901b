"""graspclip.scenes: multi-object tabletop scenes synthesised in MuJoCo, with ground-truth grasps.

    gen = SceneGenerator(SceneConfig(image_size=320))
    scene = gen.generate(seed=0, instance_ids=["knife_00", "mug_01"], clutter="light")
    scene.rgb, scene.depth, scene.instance_seg, scene.part_seg, scene.intrinsics, scene.extrinsics
    task_annotations(scene, load_ontology())   # [TaskAnnotation(object_index, category, task, grasps)]

Objects are dropped onto a randomly textured and lit table and settle under physics; each
object's annotated grasps are projected into the top-down image and kept as ground truth only
where they are visible and the fingers would not hit a neighbour.
"""

from .compose import Attachment
from .config import CLUTTER_LEVELS, MAX_OBJECTS, MIN_OBJECTS, SceneConfig
from .generator import SceneGenerator, SceneWorld
from .placement import SpawnPose
from .scene import ProjectedGrasp, Scene, SceneObject
from .tasks import TaskAnnotation, task_annotations

__all__ = [
    "Attachment",
    "CLUTTER_LEVELS",
    "MAX_OBJECTS",
    "MIN_OBJECTS",
    "ProjectedGrasp",
    "Scene",
    "SceneConfig",
    "SceneGenerator",
    "SceneObject",
    "SceneWorld",
    "SpawnPose",
    "TaskAnnotation",
    "task_annotations",
]
