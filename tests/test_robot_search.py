"""The robot-stack planner on hand-made depth scenes: where the predicted approach collides, the
closest one the metric still counts as the same grasp; else the next of the top-k grasps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_robot_planner import HANDLE, HEIGHT, SIZE, _calib, _grasp, _scene

from graspclip.grasp import Grasp, angle_difference
from graspclip.metrics import IOU_THRESHOLD, grasp_success
from graspclip.robot.approach import FINGER_LIMIT, DepthScene, GripperFrame, approach_at
from graspclip.robot.outcomes import plan_cause
from graspclip.robot.gripper import SPEC
from graspclip.robot.planner import APPROACH_CLEARANCE_M, OPENING_STEP_M, openings, plan_grasp, pose_at_height
from graspclip.robot.search import max_shift_fraction, neighbourhood, plan_robot_stack, rectangle_ious, search_near

ACROSS = math.pi / 2  # closing axis along robot y: across the bar, which runs along x
# A tall block just beyond the +y finger of a 30 mm grasp across the bar at x = 0, ending at
# x = -5 mm: the fingers hit it there (also 20 mm wider), not 10 mm further along the bar.
BLOCK = (-0.05, -0.005, 0.022, 0.06, 0.06)


def _labels(boxes) -> np.ndarray:
    """Instance segmentation of :func:`_scene`'s boxes: the index of the top-most box seen, -1 table."""
    heights = [(HEIGHT - _scene([b])) for b in boxes]
    stack = np.stack([np.where(h > 1e-6, h, -np.inf) for h in heights])
    return np.where(np.isfinite(stack.max(axis=0)), stack.argmax(axis=0), -1).astype(np.int16)


def _finger_footprints_clear(plan, box, calib) -> bool:
    """Neither finger footprint (pad width x finger thickness, outside the opening) overlaps ``box``
    in x, y (the box taken as a rectangle; the plans below all have a finger next to it)."""
    x0, x1, y0, y1, _ = box
    c, s = math.cos(plan.pose.yaw), math.sin(plan.pose.yaw)
    half, t, pad = plan.opening / 2, calib.finger_thickness_m, calib.jaw_size_m / 2
    for sign in (-1, 1):
        us = sign * np.linspace(half, half + t, 7)
        vs = np.linspace(-pad, pad, 7)
        u, v = (g.ravel() for g in np.meshgrid(us, vs))
        x = plan.pose.position[0] + u * c - v * s
        y = plan.pose.position[1] + u * s + v * c
        if np.any((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)):
            return False
    return True


def test_the_neighbourhood_is_what_the_metric_counts_as_the_same_grasp():
    g = Grasp(100.0, 120.0, 0.3, 14.0, 11.0)
    cands = neighbourhood(g)
    assert cands[0].grasp == g and cands[0].iou == 1.0
    assert all(grasp_success(c.grasp, [g]) for c in cands)  # the metric itself accepts every one
    ious = [c.iou for c in cands]
    assert ious == sorted(ious, reverse=True) and min(ious) > IOU_THRESHOLD
    turns = {round(math.degrees(angle_difference(c.grasp.theta, g.theta))) for c in cands}
    assert max(turns) == 25 and 0 in turns  # turned up to the tolerance's last step, strictly inside 30
    shifts = np.array([[c.grasp.x - g.x, c.grasp.y - g.y] for c in cands])
    along = shifts @ g.axis
    assert max(along) == pytest.approx(max_shift_fraction() * 6 / 7 * g.width)  # shifts stay inside the limit
    # The vectorised IoU is Grasp.iou.
    sample = cands[:: max(1, len(cands) // 40)]
    centres = np.array([[c.grasp.x, c.grasp.y] for c in sample])
    got = rectangle_ious(centres, np.array([c.grasp.theta for c in sample]), g)
    assert got == pytest.approx([c.grasp.iou(g) for c in sample], abs=1e-9)


def test_openings_go_from_the_strict_planners_up_to_the_stroke():
    assert openings(0.03, 0.085) == pytest.approx([0.05, 0.03, 0.06, 0.07, 0.08, 0.085])
    assert openings(0.08, 0.085) == pytest.approx([0.085, 0.08])
    assert openings(0.03, 0.085)[0] == pytest.approx(0.03 + APPROACH_CLEARANCE_M)


def test_a_finger_on_a_neighbour_moves_the_grasp_along_the_part_within_the_metric():
    calib = _calib()
    boxes = [HANDLE, BLOCK]
    depth = DepthScene(_scene(boxes), calib)
    predicted = _grasp(calib, np.array([0.0, 0.0, 0.01]), ACROSS, 0.03)
    strict = plan_grasp(predicted, depth)
    assert not strict.ok and strict.limit == FINGER_LIMIT
    assert strict.blocker[2] == pytest.approx(0.06, abs=2e-3)  # the block's top stopped it
    assert plan_cause(strict, _labels(boxes), calib, target=0) == "a finger lands on a neighbour"
    plan, moved, evaluated = search_near(predicted, depth)
    assert plan is not None and evaluated > 1
    assert grasp_success(moved, [predicted]) and moved.iou(predicted) < 1.0  # moved, within the metric
    assert _finger_footprints_clear(plan, BLOCK, calib)
    assert plan.fingertip_z == pytest.approx(0.0, abs=1e-3) and plan.top_z == pytest.approx(0.02, abs=1e-3)
    assert abs(plan.pose.position[1]) < 0.005  # still centred on the bar
    # The same through the robot-stack planner: the top grasp, moved.
    stack = plan_robot_stack([predicted], depth)
    assert stack.ok and (stack.rank, stack.searched, stack.moved, stack.grasps_tried) == (1, True, True, 1)
    assert stack.strict.reason == strict.reason


def test_moving_within_the_metric_comes_before_opening_wider():
    calib = _calib()
    short = (-0.05, -0.005, 0.022, 0.032, 0.06)  # BLOCK cut short: a hand opened to the stroke clears it
    depth = DepthScene(_scene([HANDLE, short]), calib)
    predicted = _grasp(calib, np.array([0.0, 0.0, 0.01]), ACROSS, 0.03)
    first = openings(0.03, SPEC.stroke)[0]
    as_predicted = pose_at_height(predicted, 0.01, calib)
    frame = GripperFrame(depth, as_predicted.position, as_predicted.yaw)
    assert not approach_at(depth, frame, first, SPEC, calib).feasible(depth.table_z)
    assert approach_at(depth, frame, SPEC.stroke, SPEC, calib).feasible(depth.table_z)  # the prediction, wide open
    plan, moved, _ = search_near(predicted, depth)
    assert plan is not None and moved != predicted and grasp_success(moved, [predicted])  # ... came second
    assert plan.opening == pytest.approx(first, abs=1e-3) and _finger_footprints_clear(plan, short, calib)


def test_a_finger_on_the_part_itself_opens_the_hand_wider():
    calib = _calib()
    wide = (-0.10, 0.10, -0.02, 0.02, 0.02)  # 40 mm across: a 12 mm (32 mm with the clearance) opening lands on it
    depth = DepthScene(_scene([wide]), calib)
    predicted = _grasp(calib, np.array([0.0, 0.0, 0.01]), ACROSS, 0.012)
    strict = plan_grasp(predicted, depth)
    assert not strict.ok and plan_cause(strict, _labels([wide]), calib, target=0) == \
        "a finger lands on the target itself"
    plan, moved, _ = search_near(predicted, depth)
    assert plan is not None and moved == predicted  # the rectangle as predicted (no move clears the part) ...
    assert 0.04 < plan.opening < 0.04 + OPENING_STEP_M  # ... opened just past the part, the first width that clears it
    assert np.allclose(plan.pose.position[:2], [0.0, 0.0], atol=2e-3)


def test_no_approach_near_the_top_grasp_falls_back_to_the_next():
    calib = _calib()
    slab = (0.02, 0.20, -0.08, 0.08, 0.02)  # 160 mm across: wider than the stroke everywhere near the grasp
    bar = (-0.20, -0.08, -0.01, 0.01, 0.02)
    depth = DepthScene(_scene([slab, bar]), calib)
    on_slab = _grasp(calib, np.array([0.11, 0.0, 0.01]), ACROSS, 0.08)
    on_bar = _grasp(calib, np.array([-0.14, 0.0, 0.01]), ACROSS, 0.03)
    assert search_near(on_slab, depth)[0] is None
    stack = plan_robot_stack([on_slab, on_bar], depth)
    assert stack.ok and (stack.rank, stack.searched, stack.grasps_tried) == (2, False, 2) and stack.grasp == on_bar
    assert stack.evaluated > 100  # the whole neighbourhood of the top grasp was searched first
    assert not stack.strict.ok  # the strict protocol's verdict on the top grasp is kept
    alone = plan_robot_stack([on_slab], depth)
    assert not alone.ok and alone.rank == 0 and alone.grasp is None


def test_the_search_never_leaves_the_image_or_the_depth():
    calib = _calib()
    depth = DepthScene(_scene([HANDLE]), calib)
    plan, moved, evaluated = search_near(Grasp(-5, 10, 0, 10, 5), depth)
    assert (plan, moved, evaluated) == (None, None, 0)
    edge = Grasp(1.0, SIZE / 2, 0.0, 12.0, 11.0)  # on the image's left edge, most moves leave it
    plan, moved, _ = search_near(edge, depth)
    assert moved is None or 0 <= moved.x < SIZE


def test_a_corner_of_the_part_under_a_finger_is_not_edge_noise():
    # A 6 mm plate 51 mm across, one pixel of its edge reaching 1.8 mm under the +y finger of the
    # 50 mm approach (a wrench head's corner): too few points for an obstacle of its own, but it
    # continues the plate seen just inside the jaw, so the pad would land on it.
    calib = _calib()
    plate, corner = (-0.10, 0.10, -0.0255, 0.0255, 0.006), (-0.0005, 0.0015, 0.025, 0.027, 0.006)
    depth = DepthScene(_scene([plate, corner]), calib)
    plan, _, _ = search_near(_grasp(calib, np.array([0.0, 0.0, 0.003]), ACROSS, 0.03), depth)
    assert plan is not None and plan.top_z == pytest.approx(0.006, abs=1e-3)
    assert _finger_footprints_clear(plan, corner, calib)
