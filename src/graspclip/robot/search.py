"""The robot-stack planner: from a right perception to a feasible grasp, within what the metric allows.

The strict protocol (the paper's) plans the top grasp as predicted (:func:`plan_grasp`). A robot
stack does not give up when that approach collides: it looks, in the depth image alone, for the
collision-free approach closest to the prediction among the grasps the metric would still count
as the same grasp:

* the closing axis turned by less than the metric's angle tolerance,
* the centre moved along the closing and jaw axes only so far that the rectangle (at the
  predicted width and jaw size) keeps an IoU above the metric's threshold with the predicted one,
* any opening up to the stroke: the force-limited close stops on the part, so the opening only
  decides where the fingers come down, not what they hold.

Closest means, first, the opening nearest the strict planner's (its own two, then wider in
OPENING_STEP_M steps: a wider hand sweeps further and takes more of the scene between its jaws),
then, among the poses feasible at that opening, the highest IoU with the predicted rectangle (a
turn and a shift both lower it). A doubtful approach (:attr:`ApproachDepth.doubt`: a finger over
the part's own flank or over a footprint the camera does not see) is taken only where no clean
one exists at any opening and pose. If no such approach exists, the next of the model's top-k
grasps is searched in the same way.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..grasp import IOU_GRID_PX, Grasp, angle_difference
from ..metrics import ANGLE_TOLERANCE_DEG, IOU_THRESHOLD
from .gripper import SPEC, GripperSpec
from .approach import DepthScene, GripperFrame, approach_at, hand_bounds
from .planner import (LIFT_HEIGHT_M, LOCAL_RADIUS_M, GraspPlan, PlanResult, aim_candidates, build_plan, openings,
                      plan_grasp, pose_at_height)
from .transforms import StrokeWarning, TransformError, camera_to_robot, image_to_camera, pixel_rays

YAW_STEP_DEG = 5.0  # the turns tried: multiples of this, strictly inside the angle tolerance
SHIFT_STEPS = 6  # shifts per side and axis, evenly up to the largest one a pure shift may make
DEFAULT_TOP_K = 5  # model grasps a robot-stack trial may fall back to


@dataclass(frozen=True)
class Candidate:
    grasp: Grasp  # the moved rectangle, at the predicted width and jaw size (image pixels)
    iou: float  # with the predicted rectangle


@dataclass(frozen=True)
class SearchResult:
    """A robot-stack plan (or why none), which grasp it came from and what the search cost."""

    plan: GraspPlan | None
    grasp: Grasp | None  # the rectangle planned: the prediction itself or a moved one
    rank: int  # 1-based index of the model grasp it came from (0: none planned)
    searched: bool  # found by the neighbourhood search, not by the strict planner on a model grasp
    moved: bool  # the rectangle planned is a moved one, not the model grasp itself
    evaluated: int  # approaches checked (pose x opening), over every grasp tried
    grasps_tried: int
    strict: PlanResult  # the strict planner on the top grasp: its reason when nothing is found

    @property
    def ok(self) -> bool:
        return self.plan is not None


def max_shift_fraction(iou_threshold: float = IOU_THRESHOLD) -> float:
    """The largest shift along one axis, as a share of the rectangle's side along it, that keeps
    IoU above the threshold: (s - d) / (s + d) > t  <=>  d < s (1 - t) / (1 + t)."""
    return (1 - iou_threshold) / (1 + iou_threshold)


def rectangle_ious(centres: np.ndarray, thetas: np.ndarray, grasp: Grasp) -> np.ndarray:
    """IoU of rectangles of ``grasp``'s size at ``centres`` (N, 2) and ``thetas`` (N,) with ``grasp``:
    :meth:`Grasp.iou`, vectorised (the search scores over a thousand rectangles per grasp)."""
    import shapely

    axes = np.stack([np.cos(thetas), -np.sin(thetas)], axis=1)  # Grasp.axis: image y points down
    a = axes * (grasp.width / 2)
    n = np.stack([-axes[:, 1], axes[:, 0]], axis=1) * (grasp.height / 2)
    corners = np.stack([centres - a - n, centres + a - n, centres + a + n, centres - a + n], axis=1)
    polys = shapely.set_precision(shapely.polygons(corners), IOU_GRID_PX)
    base = shapely.set_precision(grasp.polygon(), IOU_GRID_PX)
    inter = shapely.area(shapely.intersection(polys, base, grid_size=IOU_GRID_PX))
    union = shapely.area(polys) + base.area - inter
    return np.clip(np.divide(inter, union, out=np.zeros_like(inter), where=union > 0), 0.0, 1.0)


def neighbourhood(grasp: Grasp, angle_tol_deg: float = ANGLE_TOLERANCE_DEG,
                  iou_threshold: float = IOU_THRESHOLD) -> list[Candidate]:
    """The rectangles the metric counts as ``grasp`` (angle and IoU tests against it), the
    prediction first, then by falling IoU."""
    tol = math.radians(angle_tol_deg)
    step = math.radians(YAW_STEP_DEG)
    turns = np.array([k * step for k in range(-int(tol / step), int(tol / step) + 1) if abs(k * step) < tol])
    frac = max_shift_fraction(iou_threshold) * np.arange(-SHIFT_STEPS, SHIFT_STEPS + 1) / (SHIFT_STEPS + 1)
    turn, fu, fv = (g.ravel() for g in np.meshgrid(turns, frac, frac, indexing="ij"))
    normal = np.array([-grasp.axis[1], grasp.axis[0]])
    centres = (np.array([grasp.x, grasp.y]) + (fu * grasp.width)[:, None] * grasp.axis
               + (fv * grasp.height)[:, None] * normal)
    thetas = grasp.theta + turn
    iou = rectangle_ious(centres, thetas, grasp)
    iou[(turn == 0) & (fu == 0) & (fv == 0)] = 1.0  # the prediction itself, exactly
    keep = np.flatnonzero(iou > iou_threshold)
    # Among equal IoUs the smaller turn, then the smaller shift, first.
    order = keep[np.lexsort((np.abs(fu[keep]) + np.abs(fv[keep]), np.abs(turn[keep]), -iou[keep]))]
    out = [Candidate(Grasp(float(centres[i, 0]), float(centres[i, 1]), float(thetas[i]), grasp.width, grasp.height,
                           grasp.score), float(iou[i])) for i in order]
    return [c for c in out if angle_difference(c.grasp.theta, grasp.theta) < tol]


def _on_plane(pixels: np.ndarray, height: float, calib) -> np.ndarray:
    """(N, 2) robot x, y where the viewing rays of ``pixels`` (N, 2) reach robot height ``height``."""
    rays = pixel_rays(pixels[:, 0], pixels[:, 1], calib) @ calib.rotation.T
    return (calib.camera_position + rays * ((height - calib.camera_position[2]) / rays[:, 2])[:, None])[:, :2]


def search_near(grasp: Grasp, scene: DepthScene, spec: GripperSpec = SPEC,
                lift_height: float = LIFT_HEIGHT_M) -> tuple[GraspPlan | None, Grasp | None, int]:
    """(plan, moved rectangle, approaches checked) of the closest feasible approach in the
    metric's neighbourhood of ``grasp``; (None, None, n) when there is none."""
    calib = scene.calib
    with warnings.catch_warnings():  # openings are clipped to the stroke below, quietly
        warnings.simplefilter("ignore", StrokeWarning)
        try:
            seen = camera_to_robot(image_to_camera(grasp, scene.depth_m, calib, "vertical"), calib)
            near = scene.around(seen.position, LOCAL_RADIUS_M)
            # The height along the centre's viewing ray the strict planner would try first: the
            # moved rectangles are taken at the same height, so a shift in pixels is one on the part.
            height = float(aim_candidates(grasp, near, seen.width)[0].position[2])
        except TransformError:
            return None, None, 0
        candidates = neighbourhood(grasp)
    # Where each candidate's centre and finger ends meet the horizontal plane at that height: its
    # TCP x, y and yaw (what image_to_camera and camera_to_robot give, for all of them at once).
    centres = np.array([[c.grasp.x, c.grasp.y] for c in candidates])
    axes = np.array([c.grasp.axis for c in candidates]) * (grasp.width / 2)
    centre_xy, left, right = (_on_plane(px, height, calib) for px in (centres, centres - axes, centres + axes))
    yaws = np.arctan2(right[:, 1] - left[:, 1], right[:, 0] - left[:, 0])
    spread = float(np.max(np.linalg.norm(centre_xy - seen.position[:2], axis=1)))
    bounds = hand_bounds(spec, calib)
    local = near.around(seen.position, math.hypot(*bounds) + spread)  # every footprint any candidate reads
    widths = openings(seen.width, spec.stroke)
    evaluated = 0
    best = None  # (opening index, candidate, approach): the candidates come best IoU first
    for cand, xy, yaw in zip(candidates, centre_xy, yaws):
        if not (0 <= cand.grasp.x < calib.width and 0 <= cand.grasp.y < calib.height):
            continue  # moved off the image
        frame = GripperFrame(local, xy, float(yaw), bounds)
        # A clean approach at any opening beats a doubtful one; among clean ones the narrower wins.
        for k, opening in enumerate(widths[:best[0] if best is not None and not best[2].doubt else len(widths)]):
            evaluated += 1
            found = approach_at(local, frame, opening, spec, calib)
            if found.feasible(local.table_z):
                if best is None or not found.doubt:  # a clean one here is at a narrower opening
                    best = (k, cand, found)
                if not found.doubt:
                    break
        if best is not None and best[0] == 0 and not best[2].doubt:
            break  # nothing can beat the first opening at the highest IoU
    if best is None:
        return None, None, evaluated
    k, cand, found = best
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StrokeWarning)
        pose = pose_at_height(cand.grasp, height, calib)
    return build_plan(pose, found, widths[k], seen.requested_width, spec, local.table_z, lift_height), cand.grasp, \
        evaluated


def plan_robot_stack(grasps: list[Grasp], scene: DepthScene, spec: GripperSpec = SPEC,
                     lift_height: float = LIFT_HEIGHT_M) -> SearchResult:
    """The robot-stack protocol's plan: each of ``grasps`` (best first) as predicted, then its
    neighbourhood, until one has a feasible approach."""
    strict = plan_grasp(grasps[0], scene, spec, lift_height) if grasps else PlanResult(None, "no grasp")
    evaluated = 0
    for rank, grasp in enumerate(grasps, start=1):
        own = strict if rank == 1 else plan_grasp(grasp, scene, spec, lift_height)
        if own.ok:
            return SearchResult(own.plan, grasp, rank, False, False, evaluated, rank, strict)
        plan, moved, n = search_near(grasp, scene, spec, lift_height)
        evaluated += n
        if plan is not None:
            return SearchResult(plan, moved, rank, True, moved != grasp, evaluated, rank, strict)
    return SearchResult(None, None, 0, False, False, evaluated, len(grasps), strict)
