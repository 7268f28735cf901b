"""One simulated trial, as in the paper's real-robot experiments (Table II).

A trial: lay out N objects with the dataset's scene generator (the gripper parked out of
view), pick a target object and a task it affords, phrase an instruction (ontology
templates), render RGB-D, predict the top-k grasps, turn a grasp into a robot pose with the
scene's calibration, plan a collision-free top-down approach and execute it. Stages, counted
cumulatively like Table II (a protocol stops at its first failing stage):

* Perc: the grasp lies on the target's category (any category affording the task for a
  task-only instruction) and on a part the task needs (:mod:`graspclip.robot.perception`).
* Plan: a collision-free approach exists.
* Act: after lifting and HOLD_TIME_S of holding, that object is off the table and the fingers
  touch one of the required parts (contacts with geoms named ``.../{part}/k``).

Each trial is judged under three protocols on the same scene and prediction
(:mod:`graspclip.robot.outcomes`), never mixed:

* strict, the paper's: the top grasp as predicted, planned by :func:`plan_grasp`;
* stack, a robot stack's: the first of the top-k grasps that :func:`plan_robot_stack` can plan
  as predicted or within the metric's neighbourhood (Perc judges the rectangle it plans);
* retry: when the stack's lift comes up empty (the hand holds nothing, which a real gripper
  senses), the robot opens, moves out of view, looks again and runs the stack once more on
  the new images. Predictors that read the ground truth (the oracle) get no second try: the
  labels describe the first layout only.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np

from ..errors import GraspclipError
from ..grasp import Grasp
from .approach import DepthScene
from .calibration import Calibration, calibration_from_scene
from .controller import SimRobot
from .gripper import gripper_attachment
from .outcomes import NO_GRASP, NOT_HELD, NOTHING_NEAR, Outcome, judge_execution, plan_cause
from .perception import perceive
from .planner import GraspPlan, plan_grasp
from .predictors import Observation
from .search import DEFAULT_TOP_K, plan_robot_stack

# The paper's four settings (Table II): name -> (objects, clutter).
SETTINGS: dict[str, tuple[int, str]] = {"n1": (1, "light"), "n2": (2, "light"), "n4-light": (4, "light"),
                                        "n4-heavy": (4, "heavy")}
TASK_ONLY_FRACTION = 0.25  # share of instructions that name only the task ("something to cut with")
MAX_LAYOUT_TRIES = 10  # re-draw a layout in which no object has a valid grasp for any task
DEFAULT_IMAGE_SIZE = 320  # the model's input size
PROTOCOLS = ("strict", "stack", "retry")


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
    strict: Outcome = field(default_factory=Outcome)
    stack: Outcome | None = None
    retry: Outcome | None = None  # only where the stack's lift came up empty and a second try ran
    scene_seed: int = 0
    wall_s: float = 0.0

    @property
    def success(self) -> bool:
        """The strict protocol's success (the paper's number)."""
        return self.strict.act

    @property
    def stack_success(self) -> bool:
        return self.stack is not None and self.stack.act

    @property
    def retry_success(self) -> bool:
        """A success of the stack at its first or its second try."""
        return self.stack_success or (self.retry is not None and self.retry.act)

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in ("setting", "seed", "instance_ids", "target_index", "target_category",
                                           "task", "instruction", "task_only")}
        for name in PROTOCOLS:
            outcome = getattr(self, name)
            d[name] = None if outcome is None else outcome.to_dict()
        d["scene_seed"], d["wall_s"] = self.scene_seed, self.wall_s
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "TrialResult":
        d = dict(d)
        for name in PROTOCOLS:
            d[name] = None if d.get(name) is None else Outcome.from_dict(d[name])
        return cls(**d)


@dataclass
class _Look:
    """One observation of a trial's world and what every protocol needs to judge a grasp in it."""

    world: object
    scene: object  # graspclip.scenes.Scene (its images and segmentation as seen now)
    robot: SimRobot
    calib: Calibration
    depth: DepthScene
    task: str
    category: str | None  # the category the instruction names; None for a task-only one
    show: Callable[[Grasp | None, str], None]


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
    oracle use only the labels it keeps. ``top_k`` grasps are asked for (the strict protocol
    uses the first); ``second_try=False`` skips the retry protocol.
    """

    def __init__(self, predictor: Callable[[Observation], list[Grasp]], image_size: int = DEFAULT_IMAGE_SIZE,
                 top_k: int = DEFAULT_TOP_K, ontology=None, instances: Sequence[str] | None = None,
                 label_filter: Callable | None = None, second_try: bool = True) -> None:
        from ..ontology import load_ontology
        from ..scenes import SceneConfig, SceneGenerator

        if top_k < 1:
            raise GraspclipError(f"top_k must be >= 1, got {top_k}")
        self.predictor = predictor
        self.top_k = top_k
        self.ontology = ontology or load_ontology()
        self.generator = SceneGenerator(SceneConfig(image_size=image_size), self.ontology)
        self._attachment = gripper_attachment()
        self.instances = list(instances) if instances is not None else None
        self.label_filter = label_filter
        self.second_try = second_try and not getattr(predictor, "uses_ground_truth", False)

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
            on_frame: Callable[..., None] | None = None) -> TrialResult:
        """One trial under every protocol. ``on_frame(world, grasp_or_None, label)`` is called at
        each observation (with the grasp about to be tried) and while executing."""
        start = time.perf_counter()
        world, rng, annotations = self.layout(seed, n_objects, clutter)
        scene = world.scene
        targets = sorted({a.object_index for a in annotations})
        target = targets[int(rng.integers(len(targets)))]
        tasks = [a.task for a in annotations if a.object_index == target]
        task = tasks[int(rng.integers(len(tasks)))]
        category = scene.objects[target].category
        task_only = bool(rng.random() < TASK_ONLY_FRACTION)
        named = None if task_only else category
        _, instruction = self.ontology.sample_instruction(rng, task, named)
        result = TrialResult(setting_name(n_objects, clutter), int(seed), [o.instance_id for o in scene.objects],
                             target, category, task, instruction, task_only, scene_seed=int(scene.seed))

        def show(grasp: Grasp | None, label: str) -> None:
            if on_frame is not None:
                on_frame(world, grasp, label)

        calib = calibration_from_scene(scene)
        look = _Look(world, scene, SimRobot(world, len(scene.objects)), calib,
                     DepthScene(calib.depth_to_metres(scene.depth), calib), task, named, show)
        grasps = self.predictor(Observation(scene.rgb, scene.depth, instruction, self.top_k, scene, target, task,
                                            named))
        result.strict = self._strict(look, grasps)
        result.stack = self._stack(look, grasps, result.strict)
        if self.second_try and result.stack.cause == NOT_HELD:
            result.retry = self._second_try(look, instruction, target)
        result.wall_s = time.perf_counter() - start
        return result

    # ---- protocols ----------------------------------------------------------------------
    def _strict(self, look: _Look, grasps: list[Grasp]) -> Outcome:
        """The paper's protocol: the top grasp as predicted."""
        out = Outcome()
        if not grasps:
            return out.fail("perc", "the predictor returned no grasp", NO_GRASP)
        grasp = grasps[0]
        out.grasp, out.rank, out.grasps_tried = grasp.to_dict(), 1, 1
        look.show(grasp, "strict")
        check = self._perceive(look, grasp, out)
        if check is None:
            return out
        planned = plan_grasp(grasp, look.depth)
        if not planned.ok:
            return out.fail("plan", planned.reason, plan_cause(planned, look.scene.instance_seg, look.calib,
                                                               check.object_index))
        return self._execute(look, planned.plan, check.object_index, out)

    def _stack(self, look: _Look, grasps: list[Grasp], strict: Outcome | None, from_current: bool = False,
               label: str = "stack") -> Outcome:
        """The robot stack: the first of ``grasps`` with a feasible approach, as predicted or moved
        within the metric's neighbourhood. A plan the strict protocol already executed (the top
        grasp as predicted) is not executed again: the outcome is the same."""
        out = Outcome()
        if not grasps:
            return out.fail("perc", "the predictor returned no grasp", NO_GRASP)
        search = plan_robot_stack(grasps, look.depth)
        out.grasps_tried, out.evaluated = search.grasps_tried, search.evaluated
        if not search.ok:
            out.grasp, out.rank = grasps[0].to_dict(), 1
            if self._perceive(look, grasps[0], out) is None:
                return out
            return out.fail("plan", f"{search.strict.reason}; and no feasible approach within the metric's "
                                    f"neighbourhood of any of the top {len(grasps)}", NOTHING_NEAR)
        out.grasp, out.rank = search.grasp.to_dict(), search.rank
        out.searched, out.moved = search.searched, search.moved
        if strict is not None and strict.plan and search.rank == 1 and not search.searched:
            return replace(strict, grasps_tried=out.grasps_tried, evaluated=out.evaluated)
        look.show(search.grasp, f"{label}: grasp {search.rank}{', searched' if search.searched else ''}")
        check = self._perceive(look, search.grasp, out)
        if check is None:
            return out
        return self._execute(look, search.plan, check.object_index, out, from_current)

    def _second_try(self, look: _Look, instruction: str, target: int) -> Outcome:
        """Open, move out of view, let the scene come to rest, look again, run the stack again."""
        robot, scene = look.robot, look.scene
        look.show(None, "2nd try: release")
        robot.release_and_settle(scene.config.settle_speed, lambda t: look.show(None, ""))
        rgb, depth, geoms = self.generator.render(look.world)
        instance_seg, part_seg = robot.segmentation(geoms, scene.part_names)
        seen = replace(scene, rgb=rgb, depth=depth, instance_seg=instance_seg, part_seg=part_seg)
        again = replace(look, scene=seen, depth=DepthScene(look.calib.depth_to_metres(depth), look.calib))
        grasps = self.predictor(Observation(rgb, depth, instruction, self.top_k, seen, target, look.task,
                                            look.category))
        return self._stack(again, grasps, None, from_current=True, label="2nd try")

    # ---- stages -------------------------------------------------------------------------
    def _perceive(self, look: _Look, grasp: Grasp, out: Outcome):
        """Perc on ``out``; the check when it passes, None (and ``out`` failed) when not."""
        check = perceive(look.scene, grasp, look.task, look.category, self.ontology)
        out.grasped_index, out.grasped_part = check.object_index, check.part
        if not check.ok:
            out.fail("perc", check.reason, check.cause)
            return None
        out.perc = True
        return check

    def _execute(self, look: _Look, plan: GraspPlan, obj: int, out: Outcome, from_current: bool = False) -> Outcome:
        out.plan, out.opening, out.fingertip_z = True, float(plan.opening), float(plan.fingertip_z)
        execution = look.robot.execute(plan, lambda t: look.show(None, ""), from_current)
        out.held = list(execution.held)
        out.touched_parts = {i: list(p) for i, p in execution.touched_parts.items()}
        categories = [o.category for o in look.scene.objects]
        required = set(self.ontology.affordance(categories[obj], look.task))
        reason, cause = judge_execution(execution.held, execution.touched_parts, obj, categories, required)
        if reason:
            return out.fail("act", reason, cause)
        out.act = True
        return out
