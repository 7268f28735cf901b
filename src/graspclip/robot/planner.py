"""Top-down grasp planning against the depth image: how deep the fingers go, or why they cannot.

The camera's depth image, back-projected into the robot frame, is the planner's whole world
model (as on a real robot: it sees top surfaces only). For a grasp (centre, yaw, opening) it
puts the pads' centre at the mid-height of the part between the jaws (from its seen top down to
the table), raised as far as needed so that

* neither finger's footprint (finger thickness x pad width, just outside the opening) lands on
  anything standing higher than the fingertips,
* the palm clears everything under its own footprint, and
* the fingertips stay on or above the table;

then accepts the plan only if the pads still reach far enough down the part between the jaws.
A planar grasp only fixes the viewing ray of its centre: :func:`aim_candidates` lists where
along that ray the grasp may be, and the first of those with a feasible approach is planned.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..grasp import Grasp
from .calibration import Calibration
from .gripper import SPEC, GripperSpec
from .transforms import (PREGRASP_OFFSET_M, GripperPose, StrokeWarning, TransformError, camera_to_robot,
                         depth_at_height, image_to_camera, point_cloud, top_down_rotation)

FINGERTIP_CLEARANCE_M = 0.0  # fingertips may touch the table: thin tools (2 mm blades) lie flat on it
OBSTACLE_CLEARANCE_M = 0.003  # fingers and palm stay this far above whatever is under them
FOOTPRINT_MARGIN_M = 0.002  # footprints grow by this (outwards and across) against calibration error
MIN_OBSTACLE_POINTS = 3  # fewer depth points than this above a limit are edge pixels, not an obstacle
MIN_PAD_OVERLAP_M = 0.005  # the pads must reach this far below the top of the part between them ...
MIN_PAD_OVERLAP_FRACTION = 0.5  # ... or this share of its height above the table, if that is less
TABLE_TOLERANCE_M = 0.001  # points this close to the table are the table (depth noise, aliasing)
TABLE_PERCENTILE = 5.0  # without a calibrated table height: this percentile of all seen heights
LIFT_HEIGHT_M = 0.15
LOCAL_RADIUS_M = 0.25  # the hand (palm diagonal ~0.12 m) plus the ray's sweep over the heights searched
AIM_STEP_M = 0.002  # resolution of the search along the grasp centre's viewing ray
# The hand approaches this much wider than the predicted opening (when the fingers then clear the
# neighbours; else at the opening itself) and closes, force-limited, until contact: predicted
# widths are a few mm off, and a finger landing on the part's own edge would stop the approach.
# Measured on `graspclip sim --model shipped --all --trials 20`: half of the single-object Plan
# failures were fingers on the target itself ("cannot get below z = ...") at the exact width.
APPROACH_CLEARANCE_M = 0.02


@dataclass(frozen=True)
class GraspPlan:
    """A feasible top-down grasp: where the TCP goes, how wide the hand opens, how high it lifts."""

    pose: GripperPose  # TCP at the fingertip height, pre-grasp above it
    fingertip_z: float
    closing_z: float  # mid-height of the pads' expected contact with the part
    top_z: float  # highest point of what lies between the jaws
    table_z: float
    lift_height: float = LIFT_HEIGHT_M

    @property
    def opening(self) -> float:
        return self.pose.width


@dataclass(frozen=True)
class PlanResult:
    plan: GraspPlan | None
    reason: str = ""  # why no plan exists

    @property
    def ok(self) -> bool:
        return self.plan is not None


class DepthScene:
    """The depth image as robot-frame points, prepared once per image for many plans."""

    def __init__(self, depth_m: np.ndarray, calib: Calibration, table_z: float | None = None) -> None:
        self.depth_m = np.asarray(depth_m, np.float32)
        self.calib = calib
        cloud = point_cloud(self.depth_m, calib).reshape(-1, 3)
        self.points = cloud[np.all(np.isfinite(cloud), axis=1)]
        if table_z is None:
            table_z = calib.table_z_m
        if table_z is None:
            table_z = float(np.percentile(self.points[:, 2], TABLE_PERCENTILE)) if len(self.points) else 0.0
        self.table_z = float(table_z)

    def around(self, centre: np.ndarray, radius: float) -> "DepthScene":
        """The same scene keeping only the points within ``radius`` (x, y) of ``centre``: a plan
        looks at a hand's width around the grasp, not at the whole image."""
        local = object.__new__(DepthScene)
        local.depth_m, local.calib, local.table_z = self.depth_m, self.calib, self.table_z
        local.points = self.points[np.sum((self.points[:, :2] - centre[:2]) ** 2, axis=1) <= radius ** 2]
        return local

    def top_in_rect(self, centre: np.ndarray, yaw: float, u_range: tuple[float, float],
                    v_half: float) -> float:
        """Height of the highest seen surface in a horizontal rectangle of the gripper frame
        (u along the closing axis, v across it), ignoring up to MIN_OBSTACLE_POINTS - 1 outliers;
        -inf when the rectangle holds too few points."""
        c, s = np.cos(yaw), np.sin(yaw)
        d = self.points[:, :2] - centre[:2]
        u = d[:, 0] * c + d[:, 1] * s
        v = -d[:, 0] * s + d[:, 1] * c
        z = self.points[(u >= u_range[0]) & (u <= u_range[1]) & (np.abs(v) <= v_half), 2]
        if z.size < MIN_OBSTACLE_POINTS:
            return -np.inf
        return float(np.partition(z, z.size - MIN_OBSTACLE_POINTS)[z.size - MIN_OBSTACLE_POINTS])


def _fingertip_height(ds: DepthScene, centre: np.ndarray, yaw: float, opening: float,
                      spec: GripperSpec, calib: Calibration) -> tuple[float, float, str]:
    """(fingertip z, top z between the jaws, what limits the fingertip) at one TCP x, y."""
    m = FOOTPRINT_MARGIN_M
    half = opening / 2
    t = calib.finger_thickness_m
    pad_half = calib.jaw_size_m / 2 + m
    fingers = max(ds.top_in_rect(centre, yaw, (half, half + t + m), pad_half),
                  ds.top_in_rect(centre, yaw, (-half - t - m, -half), pad_half))
    if fingers <= ds.table_z + TABLE_TOLERANCE_M:
        fingers = -np.inf  # only table under the fingers: the table limit below applies
    px, py, _ = spec.palm_size
    palm = ds.top_in_rect(centre, yaw, (-px / 2 - m, px / 2 + m), py / 2 + m)
    top = max(ds.top_in_rect(centre, yaw, (-half, half), calib.jaw_size_m / 2), ds.table_z)
    # Unless something is in the way, centre the pads on the part, assumed to reach from the
    # table to its seen top: deep enough to hold a lying bottle below its equator, not so deep
    # that only the pads' top edge touches a handle that rises off the table.
    limits = {"the part's mid-height": (top + ds.table_z) / 2 - spec.pad_length / 2,
              "the table": ds.table_z + FINGERTIP_CLEARANCE_M,
              "an obstacle under a finger": fingers + OBSTACLE_CLEARANCE_M,
              "something under the palm": palm - spec.finger_length + OBSTACLE_CLEARANCE_M}
    why = max(limits, key=limits.get)
    return limits[why], top, why


def _pose_at_height(grasp: Grasp, z: float, calib: Calibration) -> GripperPose:
    """The top-down pose whose centre is where the grasp centre's viewing ray reaches height z."""
    depth = depth_at_height(grasp.x, grasp.y, z, calib)
    return camera_to_robot(image_to_camera(grasp, None, calib, "vertical", centre_depth=depth), calib)


def _top_between_jaws(ds: DepthScene, pose: GripperPose, opening: float) -> float:
    top = ds.top_in_rect(pose.position, pose.yaw, (-opening / 2, opening / 2), ds.calib.jaw_size_m / 2)
    return max(top, ds.table_z)


def aim_candidates(grasp: Grasp, ds: DepthScene, opening: float) -> list[GripperPose]:
    """Where along its centre's viewing ray a planar grasp may be, most likely first.

    The image fixes only a ray; how far along it the grasp lies moves it sideways by up to a
    centimetre for a camera that is not straight above. Annotated grasps sit at the mid-height
    of the part they hold, taken to reach from the table to its seen top: a height h is
    consistent when the part found between the jaws there is 2 h tall (highest first; the floor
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
        pose = _pose_at_height(grasp, float(h), calib)
        top = _top_between_jaws(ds, pose, opening)
        if top <= ds.table_z + TABLE_TOLERANCE_M:
            continue  # nothing but table between the jaws here
        mid = (top + ds.table_z) / 2
        if abs(mid - h) <= AIM_STEP_M and last - h > 2 * AIM_STEP_M:  # one per run of consistent heights
            consistent.append(_pose_at_height(grasp, mid, calib))
            last = h
        if straddled is None and top >= h - AIM_STEP_M:
            straddled = pose
    return consistent + [seen] + ([straddled] if straddled is not None else [])


def _first_feasible(candidates, scene: DepthScene, opening: float, spec: GripperSpec, calib: Calibration,
                    failures: list[str]):
    """(pose, fingertip z, part top) of the first height along the ray with a feasible approach,
    or None with the first candidate's reason appended to ``failures``."""
    reasons = []
    for pose in candidates:
        tip, top, why = _fingertip_height(scene, pose.position, pose.yaw, opening, spec, calib)
        need = min(MIN_PAD_OVERLAP_M, MIN_PAD_OVERLAP_FRACTION * (top - scene.table_z))
        if tip <= top - need:
            return pose, tip, top
        reasons.append(f"the fingertips cannot get below z = {tip * 1000:.0f} mm ({why}), but the part between "
                       f"the jaws tops out at {top * 1000:.0f} mm: the pads would not hold it")
    failures.append(reasons[0] if reasons else "no approach height along the grasp's viewing ray")
    return None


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
    # Wider first (see APPROACH_CLEARANCE_M), then the predicted opening itself.
    for opening in dict.fromkeys(min(w, spec.stroke) for w in (seen.width + APPROACH_CLEARANCE_M, seen.width)):
        try:
            with warnings.catch_warnings():  # the opening was checked (and warned about) just above
                warnings.simplefilter("ignore", StrokeWarning)
                candidates = aim_candidates(grasp, scene, opening)
        except TransformError as exc:
            return PlanResult(None, str(exc))
        found = _first_feasible(candidates, scene, opening, spec, calib, failures)
        if found is not None:
            break
    else:
        # The reason at the predicted opening (the last tried): what a user can act on.
        return PlanResult(None, failures[-1])
    pose, tip, top = found
    closing = (tip + min(tip + spec.pad_length, top)) / 2
    position = np.array([pose.position[0], pose.position[1], tip])
    final = GripperPose(position, pose.quaternion, pose.yaw, opening,
                        position - PREGRASP_OFFSET_M * top_down_rotation(pose.yaw)[:, 2], seen.requested_width)
    return PlanResult(GraspPlan(final, float(tip), float(closing), float(top), scene.table_z, lift_height))
