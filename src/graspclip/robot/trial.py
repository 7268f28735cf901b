"""One simulated trial, as in the paper's real-robot experiments (Table II).

A trial: lay out N objects with the dataset's scene generator (the gripper parked out of
view), pick a target object and a task it affords, phrase an instruction (ontology
templates), render RGB-D, predict, turn the top grasp into a robot pose with the scene's
calibration, plan a collision-free top-down approach and execute it. Stages, counted
cumulatively like Table II (a trial stops at its first failing stage):

* Perc: the predicted grasp lies on the target's category (any category affording the task for
  a task-only instruction) and on a part the task needs (:mod:`graspclip.robot.perception`).
* Plan: a collision-free approach exists (:mod:`graspclip.robot.planner`).
* Act: after lifting and HOLD_TIME_S of holding, that object is off the table and the fingers
  touch one of the required parts (contacts with geoms named ``.../{part}/k``).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Callable, Sequence

import numpy as np

from ..errors import GraspclipError
from ..grasp import Grasp
from .calibration import calibration_from_scene
from .controller import SimRobot
from .gripper import gripper_attachment
from .perception import perceive
from .planner import DepthScene, plan_grasp
from .predictors import Observation

# The paper's four settings (Table II): name -> (objects, clutter).
SETTINGS: dict[str, tuple[int, str]] = {"n1": (1, "light"), "n2": (2, "light"), "n4-light": (4, "light"),
                                        "n4-heavy": (4, "heavy")}
TASK_ONLY_FRACTION = 0.25  # share of instructions that name only the task ("something to cut with")
MAX_LAYOUT_TRIES = 10  # re-draw a layout in which no object has a valid grasp for any task
DEFAULT_IMAGE_SIZE = 320  # the model's input size
STAGES = ("perc", "plan", "act")


def setting_name(n_objects: int, clutter: str) -> str:
    """``n1``, ``n2``, ``n4-light``, ``n4-heavy``: the clutter is named once it can matter (N >= 4)."""
    for name, spec in SETTINGS.items():
        if spec == (n_objects, clutter):
            return name
    return f"n{n_objects}" if clutter == "light" and n_objects < 4 else f"n{n_objects}-{clutter}"


@dataclass
class TrialResult:
    setting: str
    seed: int
    instance_ids: list[str]
    target_index: int
    target_category: str
    task: str
    instruction: str
    task_only: bool
    grasp: dict | None = None  # the top predicted grasp (pixels)
    perc: bool = False
    plan: bool = False
    act: bool = False
    failed_stage: str | None = None  # the first stage that failed; None for a success
    reason: str = ""
    grasped_index: int | None = None  # the object the grasp lies on
    grasped_part: str | None = None
    held: list[int] = field(default_factory=list)
    touched_parts: dict = field(default_factory=dict)
    fingertip_z: float | None = None
    scene_seed: int = 0
    wall_s: float = 0.0

    @property
    def success(self) -> bool:
        return self.act

    def to_dict(self) -> dict:
        d = asdict(self)
        d["touched_parts"] = {str(k): list(v) for k, v in self.touched_parts.items()}
        return d


def _choose_instances(rng: np.random.Generator, n: int, pool: Sequence[str] | None = None) -> list[str]:
    """N instances of N different categories (so an instruction naming a category is unambiguous),
    from ``pool`` (instance ids) or the whole library."""
    from ..objects import get_instance, library

    by_category: dict[str, list[str]] = {}
    for inst in (library() if pool is None else [get_instance(i) for i in pool]):
        by_category.setdefault(inst.category, []).append(inst.instance_id)
    categories = sorted(by_category)
    if n > len(categories):
        raise GraspclipError(f"at most {len(categories)} objects per trial (one per category), got {n}")
    chosen = rng.choice(len(categories), size=n, replace=False)
    return [by_category[categories[c]][int(rng.integers(len(by_category[categories[c]])))] for c in chosen]


class TrialRunner:
    """Runs trials with one predictor; keep one per process (it owns the scene renderer).

    ``instances`` restricts the objects to a pool (e.g. held-out test instances, as in the
    paper); ``label_filter`` (scene -> scene, e.g. :meth:`GraspLabelChecker.filter_scene`)
    is applied to each layout's ground truth before a target is chosen, so targets and the
    oracle use only the labels it keeps.
    """

    def __init__(self, predictor: Callable[[Observation], list[Grasp]], image_size: int = DEFAULT_IMAGE_SIZE,
                 top_k: int = 1, ontology=None, instances: Sequence[str] | None = None,
                 label_filter: Callable | None = None) -> None:
        from ..ontology import load_ontology
        from ..scenes import SceneConfig, SceneGenerator

        self.predictor = predictor
        self.top_k = top_k
        self.ontology = ontology or load_ontology()
        self.generator = SceneGenerator(SceneConfig(image_size=image_size), self.ontology)
        self._attachment = gripper_attachment()
        self.instances = list(instances) if instances is not None else None
        self.label_filter = label_filter

    def close(self) -> None:
        self.generator.close()

    def layout(self, seed: int, n_objects: int, clutter: str):
        """(world, rng, task annotations) of the first layout for ``seed`` with a graspable target."""
        from ..scenes import task_annotations

        rng = np.random.default_rng([int(seed), n_objects, 0 if clutter == "light" else 1])
        for attempt in range(MAX_LAYOUT_TRIES):
            ids = _choose_instances(rng, n_objects, self.instances)
            scene_seed = int(rng.integers(2 ** 31))
            world = self.generator.generate_world(scene_seed, ids, clutter, attachments=[self._attachment])
            if self.label_filter is not None:
                world.scene = self.label_filter(world.scene)
            annotations = task_annotations(world.scene, self.ontology)
            if annotations:
                return world, rng, annotations
        raise GraspclipError(f"trial seed {seed}: no layout of {n_objects} objects ({clutter}) with a graspable "
                             f"target in {MAX_LAYOUT_TRIES} tries")

    def run(self, seed: int, n_objects: int, clutter: str = "light",
            on_frame: Callable[[object, np.ndarray | None], None] | None = None) -> TrialResult:
        """One trial. ``on_frame(world, grasp_or_None)`` is called at the observation and while executing."""
        start = time.perf_counter()
        world, rng, annotations = self.layout(seed, n_objects, clutter)
        scene = world.scene
        targets = sorted({a.object_index for a in annotations})
        target = targets[int(rng.integers(len(targets)))]
        tasks = [a.task for a in annotations if a.object_index == target]
        task = tasks[int(rng.integers(len(tasks)))]
        category = scene.objects[target].category
        task_only = bool(rng.random() < TASK_ONLY_FRACTION)
        _, instruction = self.ontology.sample_instruction(rng, task, None if task_only else category)
        result = TrialResult(setting_name(n_objects, clutter), int(seed), [o.instance_id for o in scene.objects],
                             target, category, task, instruction, task_only, scene_seed=int(scene.seed))

        obs = Observation(scene.rgb, scene.depth, instruction, self.top_k, scene, target, task,
                          None if task_only else category)
        grasps = self.predictor(obs)
        if on_frame is not None:
            on_frame(world, grasps[0] if grasps else None)
        if not grasps:
            return self._fail(result, "perc", "the predictor returned no grasp", start)
        grasp = grasps[0]
        result.grasp = grasp.to_dict()
        check = perceive(scene, grasp, task, None if task_only else category, self.ontology)
        result.grasped_index, result.grasped_part = check.object_index, check.part
        if not check.ok:
            return self._fail(result, "perc", check.reason, start)
        result.perc = True

        calib = calibration_from_scene(scene)
        planned = plan_grasp(grasp, DepthScene(calib.depth_to_metres(scene.depth), calib))
        if not planned.ok:
            return self._fail(result, "plan", planned.reason, start)
        result.plan = True
        result.fingertip_z = planned.plan.fingertip_z

        robot = SimRobot(world, len(scene.objects))
        frame = None if on_frame is None else (lambda t: on_frame(world, None))
        execution = robot.execute(planned.plan, frame)
        result.held = list(execution.held)
        result.touched_parts = {i: list(p) for i, p in execution.touched_parts.items()}
        obj = check.object_index
        required = set(self.ontology.affordance(scene.objects[obj].category, task))
        if obj not in execution.held:
            others = [scene.objects[i].category for i in execution.held]
            what = f"; it holds the {', '.join(others)} instead" if others else ""
            return self._fail(result, "act", f"the {scene.objects[obj].category} is not held after the "
                                             f"hold{what}", start)
        if not required & set(execution.touched_parts.get(obj, ())):
            return self._fail(result, "act", f"held, but the fingers touch its {', '.join(execution.touched_parts[obj])}"
                                             f", not the {' or '.join(sorted(required))}", start)
        result.act = True
        result.wall_s = time.perf_counter() - start
        return result

    @staticmethod
    def _fail(result: TrialResult, stage: str, reason: str, start: float) -> TrialResult:
        result.failed_stage, result.reason = stage, reason
        result.wall_s = time.perf_counter() - start
        return result
