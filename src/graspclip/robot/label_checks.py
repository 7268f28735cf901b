"""Physically checked grasp labels: try every annotated grasp of an instance with the simulated robot.

The instance lies alone at the table centre in its rest pose; each annotated grasp, as the
scene's camera sees it, goes through the same transform, planner and execution as a trial.
A grasp is flagged when no collision-free approach exists, when the object is not held
after the lift and the hold, or when the fingers end up off the grasp's part.

The dataset hook: ``GraspLabelChecker.filter_scene(scene)`` returns the scene without its
flagged grasps (``ProjectedGrasp.object_grasp_index`` names the annotation), so a dataset
generator can keep only grasps a robot can execute; ``flagged(instance_id)`` gives the
indices themselves. Results are cached in memory and, with ``cache_path``, in a JSON file
keyed by a fingerprint of the instance's geometry and grasps and of the gripper.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

CHECK_VERSION = 3  # bump when the check itself changes (2: the planner's approach clearance; 3: stiff pad contacts at 1 ms steps), to invalidate cached results
DEFAULT_IMAGE_SIZE = 160  # the camera only has to show one object


@dataclass(frozen=True)
class GraspCheck:
    instance_id: str
    index: int  # into the instance's ``grasps``
    part: str
    planned: bool
    held: bool
    on_part: bool
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.planned and self.held and self.on_part


def instance_fingerprint(instance_id: str) -> str:
    from ..objects import get_instance
    from . import gripper

    inst = get_instance(instance_id)
    payload = {"version": CHECK_VERSION, "id": instance_id, "params": {k: str(inst.params[k]) for k in sorted(inst.params)},
               "grasps": [g.to_dict() for g in inst.grasps],
               "gripper": [gripper.STROKE_M, gripper.PAD_WIDTH_M, gripper.PAD_LENGTH_M, gripper.FINGER_THICKNESS_M,
                           gripper.FINGER_LENGTH_M, gripper.GRIP_FORCE_N, gripper.PAD_FRICTION]}
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:16]


def check_object_grasps(instance_id: str, generator=None, seed: int = 0) -> list[GraspCheck]:
    """Try each annotated grasp of ``instance_id`` alone on the table; one GraspCheck per grasp."""
    from ..scenes import SceneConfig, SceneGenerator, SpawnPose
    from .approach import DepthScene
    from .calibration import calibration_from_scene
    from .controller import SimRobot
    from .gripper import gripper_attachment
    from .planner import plan_grasp

    own = generator is None
    gen = generator or SceneGenerator(SceneConfig(image_size=DEFAULT_IMAGE_SIZE))
    try:
        drop = gen.config.drop_height_m
        world = gen.generate_world(seed, [instance_id], "light",
                                   spawn_poses=[SpawnPose(np.array([0.0, 0.0, drop]), np.array([1.0, 0.0, 0.0, 0.0]))],
                                   attachments=[gripper_attachment()])
    finally:
        if own:
            gen.close()
    scene = world.scene
    calib = calibration_from_scene(scene)
    depth = DepthScene(calib.depth_to_metres(scene.depth), calib)
    if not scene.objects[0].grasps:
        raise ValueError(f"{instance_id}: no grasps in its rest pose (did it tip over when dropped?)")
    robot = SimRobot(world, 1)
    results = []
    for pg in scene.objects[0].grasps:
        if not pg.visible:
            results.append(GraspCheck(instance_id, pg.object_grasp_index, pg.part, False, False, False,
                                      "not visible from the camera"))
            continue
        planned = plan_grasp(pg.grasp, depth)
        if not planned.ok:
            results.append(GraspCheck(instance_id, pg.object_grasp_index, pg.part, False, False, False, planned.reason))
            continue
        execution = robot.execute(planned.plan)
        held = 0 in execution.held
        touched = execution.touched_parts.get(0, ())
        on_part = pg.part in touched
        reason = "" if held and on_part else (
            "not held after the hold" if not held else f"held by its {', '.join(touched)}, not the {pg.part}")
        results.append(GraspCheck(instance_id, pg.object_grasp_index, pg.part, True, held, on_part, reason))
    return results


class GraspLabelChecker:
    """Memoised (optionally persisted) :func:`check_object_grasps`, and the dataset hook."""

    def __init__(self, cache_path: str | os.PathLike | None = None, seed: int = 0, generator=None) -> None:
        self.cache_path = Path(cache_path) if cache_path else None
        self.seed = seed
        self._generator = generator
        self._results: dict[str, tuple[str, list[GraspCheck]]] = {}
        stored = {}
        if self.cache_path and self.cache_path.is_file():
            stored = json.loads(self.cache_path.read_text(encoding="utf-8"))
        if stored.get("version") == CHECK_VERSION:  # results of another check version are recomputed
            for iid, entry in stored.get("instances", {}).items():
                self._results[iid] = (entry["fingerprint"], [GraspCheck(**c) for c in entry["checks"]])

    def _gen(self):
        if self._generator is None:
            from ..scenes import SceneConfig, SceneGenerator

            self._generator = SceneGenerator(SceneConfig(image_size=DEFAULT_IMAGE_SIZE))
        return self._generator

    def check(self, instance_id: str) -> list[GraspCheck]:
        fp = instance_fingerprint(instance_id)
        cached = self._results.get(instance_id)
        if cached is None or cached[0] != fp:
            self._results[instance_id] = (fp, check_object_grasps(instance_id, self._gen(), self.seed))
            self._save()
        return self._results[instance_id][1]

    def flagged(self, instance_id: str) -> frozenset[int]:
        """Indices (into the instance's ``grasps``) of the grasps the robot could not execute."""
        return frozenset(c.index for c in self.check(instance_id) if not c.ok)

    def filter_scene(self, scene):
        """``scene`` without its flagged grasps: the hook for a dataset generator."""
        objects = [replace(o, grasps=[g for g in o.grasps if g.object_grasp_index not in self.flagged(o.instance_id)])
                   for o in scene.objects]
        return replace(scene, objects=objects)

    def _save(self) -> None:
        if self.cache_path is None:
            return
        from ..fileio import write_bytes_atomic

        data = {"version": CHECK_VERSION, "instances": {
            iid: {"fingerprint": fp, "checks": [asdict(c) for c in checks]}
            for iid, (fp, checks) in sorted(self._results.items())}}
        write_bytes_atomic(self.cache_path, json.dumps(data, indent=1).encode("utf-8"))

    def close(self) -> None:
        if self._generator is not None:
            self._generator.close()
            self._generator = None
