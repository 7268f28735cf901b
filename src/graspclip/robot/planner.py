"""Top-down grasp planning: from an image grasp to a gripper pose the hand can reach, or why there is none.

The strict protocol's planner (the grasp as predicted). A planar grasp only fixes the viewing
ray of its centre: :func:`aim_candidates` lists where along that ray the grasp may be, and the
first of those with a feasible approach (:func:`graspclip.robot.approach.approach_at`, which
judges the fingers, palm and pads against the depth image) is planned. The hand approaches wider
than predicted, then at the predicted opening (:func:`openings`); a doubtful approach
(:attr:`~graspclip.robot.approach.ApproachDepth.doubt`) is planned only where neither usual
opening, nor a wider one, has a clean approach. :mod:`graspclip.robot.search` builds the robot
stack's search around the prediction from the same pieces.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..grasp import Grasp
from .approach import (FOOTPRINT_MARGIN_M, TABLE_TOLERANCE_M, ApproachDepth, DepthScene, GripperFrame,
                       approach_at, part_bottom)
from .calibration import Calibration
from .gripper import SPEC, GripperSpec
from .transforms import (PREGRASP_OFFSET_M, GripperPose, StrokeWarning, TransformError, camera_to_robot,
                         depth_at_height, image_to_camera, top_down_rotation)

LIFT_HEIGHT_M = 0.15
LOCAL_RADIUS_M = 0.25  # the hand (palm diagonal ~0.12 m) plus the ray's sweep over the heights searched
AIM_STEP_M = 0.002  # resolution of the search along the grasp centre's viewing ray
# The hand approaches this much wider than the predicted opening (when the fingers then clear the
# neighbours; else at the opening itself) and closes, force-limited, until contact: predicted
# widths are a few mm off, and a finger landing on the part's own edge would stop the approach.
APPROACH_CLEARANCE_M = 0.02
OPENING_STEP_M = 0.01  # openings wider than the predicted one go up to the stroke in these steps


@dataclass(frozen=True)
class GraspPlan:
    """A feasible top-down grasp: where the TCP goes, how wide the hand opens, how high it lifts."""

    pose: GripperPose  # TCP at the fingertip height, pre-grasp above it
    fingertip_z: float
    closing_z: float  # mid-height of the pads' expected contact with the part
    top_z: float  # top of the part between the jaws (:func:`~graspclip.robot.approach.part_top`)
    table_z: float
    lift_height: float = LIFT_HEIGHT_M

    @property
    def opening(self) -> float:
        return self.pose.width


@dataclass(frozen=True)
class PlanResult:
    plan: GraspPlan | None
    reason: str = ""  # why no plan exists
    limit: str = ""  # what stopped the fingertips (ApproachDepth.limit); "" for other failures
    blocker: np.ndarray | None = None  # (3,) robot-frame point that stopped them, where one did

    @property
    def ok(self) -> bool:
        return self.plan is not None


def openings(predicted: float, stroke: float) -> list[float]:
    """The approach opening (wider, see APPROACH_CLEARANCE_M), the predicted one, then wider
    ones up to the stroke, each at most the stroke."""
    first = [predicted + APPROACH_CLEARANCE_M, predicted]
    wider = np.arange(predicted + APPROACH_CLEARANCE_M + OPENING_STEP_M, stroke, OPENING_STEP_M)
    return list(dict.fromkeys(float(min(w, stroke)) for w in [*first, *wider, stroke]))


def pose_at_height(grasp: Grasp, z: float, calib: Calibration) -> GripperPose:
    """The top-down pose whose centre is where the grasp centre's viewing ray reaches height z."""
    depth = depth_at_height(grasp.x, grasp.y, z, calib)
    return camera_to_robot(image_to_camera(grasp, None, calib, "vertical", centre_depth=depth), calib)


def _part_between_jaws(ds: DepthScene, pose: GripperPose, opening: float) -> tuple[float, float]:
    """(bottom, top) of what is between the jaws at ``pose``: its highest surface and how far down
    it is taken to reach (:func:`part_bottom`)."""
    frame = GripperFrame(ds, pose.position, pose.yaw)
    half, v_half = opening / 2, ds.calib.jaw_size_m / 2
    top = max(frame.top((-half, half), v_half)[0], ds.table_z)
    return part_bottom(ds, frame, half, v_half, top), top


def aim_candidates(grasp: Grasp, ds: DepthScene, opening: float) -> list[GripperPose]:
    """Where along its centre's viewing ray a planar grasp may be, most likely first.

    The image fixes only a ray; how far along it the grasp lies moves it sideways by up to a
    centimetre for a camera that is not straight above. Annotated grasps sit at the mid-height
    of the part they hold, taken to reach from the table (or, raised, from :func:`part_bottom`)
    to its seen top: a height h is consistent when it is the mid-height of the part found between
    the jaws there (highest first; the floor
    seen inside a cup is consistent too, but the cup's wall is what a grasp across it holds).
    Then the surface seen at the centre (a rim pinched near its top), then the highest h at which
    the jaws still straddle something at least that tall (a thin wall seen only by its top edge).
    """
    calib = ds.calib
    seen = camera_to_robot(image_to_camera(grasp, ds.depth_m, calib, "vertical"), calib)
    reach = opening / 2 + calib.finger_thickness_m + FOOTPRINT_MARGIN_M
    highest = max(ds.top_in_rect(seen.position, seen.yaw, (-reach, reach), calib.jaw_size_m / 2 + FOOTPRINT_MARGIN_M),
                  seen.position[2], ds.table_z)
    consistent: list[GripperPose] = []
    straddled: GripperPose | None = None
    last = np.inf
    for h in np.arange(highest, ds.table_z - AIM_STEP_M / 2, -AIM_STEP_M):
        pose = pose_at_height(grasp, float(h), calib)
        bottom, top = _part_between_jaws(ds, pose, opening)
        if top <= ds.table_z + TABLE_TOLERANCE_M:
            continue  # nothing but table between the jaws here
        mid = (top + bottom) / 2
        if abs(mid - h) <= AIM_STEP_M and last - h > 2 * AIM_STEP_M:  # one per run of consistent heights
            consistent.append(pose_at_height(grasp, mid, calib))
            last = h
        if straddled is None and top >= h - AIM_STEP_M:
            straddled = pose
    return consistent + [seen] + ([straddled] if straddled is not None else [])


def _first_feasible(candidates, scene: DepthScene, opening: float, spec: GripperSpec, calib: Calibration,
                    failures: list[ApproachDepth]):
    """(pose, approach) of the first height along the ray with a feasible approach, or None with
    the first candidate's approach appended to ``failures``."""
    tried = []
    for pose in candidates:
        a = approach_at(scene, GripperFrame(scene, pose.position, pose.yaw), opening, spec, calib)
        if a.feasible(scene.table_z):
            return pose, a
        tried.append(a)
    failures.append(tried[0] if tried else None)
    return None


def build_plan(pose: GripperPose, approach: ApproachDepth, opening: float, requested_width: float,
               spec: GripperSpec, table_z: float, lift_height: float = LIFT_HEIGHT_M) -> GraspPlan:
    """The plan for a feasible approach: TCP at the fingertip height, the pads closing on the part."""
    tip, top = approach.tip, approach.top
    closing = (tip + min(tip + spec.pad_length, top)) / 2
    position = np.array([pose.position[0], pose.position[1], tip])
    final = GripperPose(position, pose.quaternion, pose.yaw, opening,
                        position - PREGRASP_OFFSET_M * top_down_rotation(pose.yaw)[:, 2], requested_width)
    return GraspPlan(final, float(tip), float(closing), float(top), table_z, lift_height)


def failure(approach: ApproachDepth | None) -> PlanResult:
    if approach is None:
        return PlanResult(None, "no approach height along the grasp's viewing ray")
    return PlanResult(None, approach.reason(), approach.limit, approach.blocker)


def plan_grasp(grasp: Grasp, scene: DepthScene, spec: GripperSpec = SPEC,
               lift_height: float = LIFT_HEIGHT_M) -> PlanResult:
    """A collision-free top-down approach for an image grasp, or the reason there is none."""
    calib = scene.calib
    try:
        seen = camera_to_robot(image_to_camera(grasp, scene.depth_m, calib, "vertical"), calib)
        scene = scene.around(seen.position, LOCAL_RADIUS_M)
    except TransformError as exc:
        return PlanResult(None, str(exc))
    failures = []
    best = None  # (pose, approach, opening)
    # Wider first (see APPROACH_CLEARANCE_M), then the predicted opening itself; wider ones up to
    # the stroke only if neither is clean (a finger on the part's own flank: the part is wider).
    widths = openings(seen.width, spec.stroke)
    for k, opening in enumerate(widths):
        if k >= 2 and (best is None or not best[1].doubt):
            break
        try:
            with warnings.catch_warnings():  # the opening was checked (and warned about) just above
                warnings.simplefilter("ignore", StrokeWarning)
                candidates = aim_candidates(grasp, scene, opening)
        except TransformError as exc:
            return PlanResult(None, str(exc))
        found = _first_feasible(candidates, scene, opening, spec, calib, failures if k < 2 else [])
        if found is not None and (best is None or not found[1].doubt):  # clean beats doubtful
            best = (*found, opening)
            if not found[1].doubt:
                break
    if best is None:
        # The reason at the predicted opening (the last tried): what a user can act on.
        return failure(failures[-1])
    pose, approach, opening = best
    return PlanResult(build_plan(pose, approach, opening, seen.requested_width, spec, scene.table_z, lift_height))
