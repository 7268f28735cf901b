"""Top-down planning against a depth image: finger footprints, the palm, the table, and Plan failures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from graspclip.grasp import Grasp
from graspclip.robot.approach import DepthScene
from graspclip.robot.calibration import Calibration
from graspclip.robot.gripper import SPEC
from graspclip.robot.planner import APPROACH_CLEARANCE_M, plan_grasp
from graspclip.robot.transforms import project_to_image

SIZE, F, HEIGHT = 320, 400.0, 0.8  # a straight-down camera 0.8 m above the table, 2 mm per pixel


def _calib() -> Calibration:
    ext = np.eye(4)
    ext[:3, :3] = np.diag([1.0, -1.0, -1.0])  # image x = robot +x, image y = robot -y
    ext[2, 3] = HEIGHT
    return Calibration(fx=F, fy=F, cx=SIZE / 2, cy=SIZE / 2, width=SIZE, height=SIZE, extrinsics=ext, table_z_m=0.0)


def _scene(boxes) -> np.ndarray:
    """Depth image of axis-aligned boxes (x0, x1, y0, y1, height) on a table, seen from above."""
    cols, rows = np.meshgrid(np.arange(SIZE) + 0.5, np.arange(SIZE) + 0.5)
    heights = np.zeros((SIZE, SIZE))
    for x0, x1, y0, y1, h in boxes:
        # a point at height h seen at pixel (c, r) lies at x = (c - cx) * (H - h) / f
        x = (cols - SIZE / 2) * (HEIGHT - h) / F
        y = -(rows - SIZE / 2) * (HEIGHT - h) / F
        inside = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        heights = np.where(inside, np.maximum(heights, h), heights)
    return (HEIGHT - heights).astype(np.float32)


def _grasp(calib, centre, yaw, width) -> Grasp:
    axis = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    uv, z = project_to_image(np.stack([centre, centre - axis * width / 2, centre + axis * width / 2]), calib)
    d = uv[2] - uv[1]
    return Grasp(uv[0, 0], uv[0, 1], math.atan2(-d[1], d[0]), float(np.hypot(*d)), 0.022 * F / z[0])


HANDLE = (-0.10, 0.10, -0.01, 0.01, 0.02)  # a 20 mm wide, 20 mm tall bar along x at the origin


def test_a_free_grasp_centres_the_pads_on_the_part():
    calib = _calib()
    result = plan_grasp(_grasp(calib, np.array([0.0, 0.0, 0.01]), math.pi / 2, 0.03), DepthScene(_scene([HANDLE]), calib))
    assert result.ok, result.reason
    plan = result.plan
    assert plan.fingertip_z == pytest.approx(0.0, abs=1e-3)  # a 20 mm bar: the pads reach down to the table
    assert plan.top_z == pytest.approx(0.02, abs=1e-3)
    assert np.allclose(plan.pose.position[:2], [0.0, 0.0], atol=2e-3)
    assert plan.pose.pregrasp_position[2] == pytest.approx(plan.fingertip_z + 0.10)


def test_plan_fails_when_a_finger_would_land_on_a_neighbour():
    calib = _calib()
    neighbour = (-0.03, 0.03, 0.022, 0.06, 0.06)  # a tall block just beyond one finger's side of the bar
    depth = DepthScene(_scene([HANDLE, neighbour]), calib)
    across = plan_grasp(_grasp(calib, np.array([0.0, 0.0, 0.01]), math.pi / 2, 0.03), depth)
    assert not across.ok and "obstacle under a finger" in across.reason
    # The same bar grasped further along, clear of the block, is fine.
    clear = plan_grasp(_grasp(calib, np.array([0.07, 0.0, 0.01]), math.pi / 2, 0.03), depth)
    assert clear.ok, clear.reason


def test_the_hand_opens_wider_than_predicted_where_the_neighbours_allow():
    calib = _calib()
    # 12 mm predicted on a 20 mm bar: the fingers would land on the bar itself; 32 mm clears it.
    narrow = plan_grasp(_grasp(calib, np.array([0.0, 0.0, 0.01]), math.pi / 2, 0.012),
                        DepthScene(_scene([HANDLE]), calib))
    assert narrow.ok, narrow.reason
    assert narrow.plan.pose.width == pytest.approx(0.012 + APPROACH_CLEARANCE_M, abs=1e-3)
    # A tall block 4 mm beyond a 30 mm opening's finger: the wider approach would hit it, the
    # predicted opening still fits, and is what the plan uses.
    block = (-0.03, 0.03, 0.015 + 0.004 + calib.finger_thickness_m, 0.06, 0.06)
    near = plan_grasp(_grasp(calib, np.array([0.0, 0.0, 0.01]), math.pi / 2, 0.03),
                      DepthScene(_scene([HANDLE, block]), calib))
    assert near.ok, near.reason
    assert near.plan.pose.width == pytest.approx(0.03, abs=1e-3)


def test_a_grasp_the_part_does_not_fit_cannot_be_planned():
    calib = _calib()
    wide_bar = (-0.10, 0.10, -0.06, 0.06, 0.02)  # 120 mm across: wider than the 85 mm stroke
    result = plan_grasp(_grasp(calib, np.array([0.0, 0.0, 0.01]), math.pi / 2, 0.08),
                        DepthScene(_scene([wide_bar]), calib))
    assert not result.ok and "pads would not hold it" in result.reason


def test_palm_clears_a_tall_part_and_limits_the_depth():
    calib = _calib()
    tall = (-0.05, 0.05, -0.015, 0.015, 0.15)  # 15 cm tall, 30 mm thick: deeper than the fingers are long
    plan = plan_grasp(_grasp(calib, np.array([0.0, 0.0, 0.075]), math.pi / 2, 0.045), DepthScene(_scene([tall]), calib))
    assert plan.ok, plan.reason
    # The palm must stay above the top: the fingertips reach at most a finger length below it.
    assert plan.plan.fingertip_z >= 0.15 - SPEC.finger_length


def test_off_image_and_holes_are_plan_failures():
    calib = _calib()
    depth = _scene([HANDLE])
    assert not plan_grasp(Grasp(-5, 10, 0, 10, 5), DepthScene(depth, calib)).ok
    holes = depth.copy()
    holes[140:180, 140:180] = np.nan
    result = plan_grasp(Grasp(160, 160, 0.0, 15, 11), DepthScene(holes, calib))
    assert not result.ok and "no valid depth" in result.reason


# A 60 mm cup-like ring (3 mm walls, rim 80 mm up) and a thin bar lying across its right rim: between
# the jaws it rises to 100 mm (resting on the rim), beyond the right finger it is 90 mm up.
CUP = [(-0.03, -0.027, -0.03, 0.03, 0.08), (0.027, 0.03, -0.03, 0.03, 0.08),
       (-0.03, 0.03, -0.03, -0.027, 0.08), (-0.03, 0.03, 0.027, 0.03, 0.08)]
BAR_OVER_RIM = [(0.015, 0.04, -0.005, 0.005, 0.10), (0.04, 0.09, -0.005, 0.005, 0.09)]


def test_a_cup_is_pinched_below_its_rim():
    calib = _calib()
    result = plan_grasp(_grasp(calib, np.array([0.0, 0.0, 0.04]), 0.0, 0.065), DepthScene(_scene(CUP), calib))
    assert result.ok, result.reason
    assert result.plan.top_z == pytest.approx(0.08, abs=2e-3)
    assert result.plan.fingertip_z + SPEC.pad_length < 0.08  # the pads sit on the wall, under the rim


def test_a_neighbour_lying_over_the_rim_is_an_obstacle_not_the_part():
    # The right finger must stay above the bar (93 mm), over the cup's 80 mm rim: nothing of the
    # cup is left between the pads. The bar is the highest thing between the jaws, but on one side
    # of the grasp centre only, so it is not the part the grasp holds: no pinch at its height.
    calib = _calib()
    result = plan_grasp(_grasp(calib, np.array([0.0, 0.0, 0.04]), 0.0, 0.065),
                        DepthScene(_scene(CUP + BAR_OVER_RIM), calib))
    assert not result.ok
    assert result.limit == "an obstacle under a finger" and "tops out at 80 mm" in result.reason
    assert result.blocker is not None and result.blocker[2] > 0.085  # the bar, not the rim


# A kettle-like body (150 mm tall) and a 20 mm bar across its top, seen 250 mm up: a handle arching
# over the body, 20 mm thick (its underside, 230 mm up, is hidden from the camera). Off the optical
# axis, so the grasp centre's viewing ray slants along the closing axis.
BODY = (0.06, 0.16, -0.05, 0.05, 0.15)
RAISED_BAR = (0.10, 0.12, -0.05, 0.05, 0.25)


def test_the_pads_close_on_a_bar_raised_over_a_body():
    # Taken to reach down to the table, the bar's mid-height would be 125 mm: the palm (over the
    # bar) stops the fingertips at 173 mm and the pads close on air under the bar. Raised over the
    # body by more than its 20 mm width, it is taken to be as thick as it is wide.
    calib = _calib()
    result = plan_grasp(_grasp(calib, np.array([0.11, 0.0, 0.24]), 0.0, 0.03),
                        DepthScene(_scene([BODY, RAISED_BAR]), calib))
    assert result.ok, result.reason
    plan = result.plan
    assert plan.top_z == pytest.approx(0.25, abs=2e-3)
    assert plan.fingertip_z < 0.23 and plan.fingertip_z + SPEC.pad_length > 0.25  # the pads span the bar
    assert plan.fingertip_z + SPEC.pad_length / 2 == pytest.approx(0.24, abs=3e-3)  # centred on it
    assert plan.pose.position[0] == pytest.approx(0.11, abs=1e-3)  # on the bar seen at the centre


# A 68 mm bottle lying on the table (its top 128 mm up), seen as 2 mm steps of its upper half.
LYING_BOTTLE = [(-0.10, 0.10, -0.034, 0.034, 0.094)] + [
    (-0.10, 0.10, -w, w, h) for h in np.arange(0.096, 0.128, 0.002) for w in [math.sqrt(0.034 ** 2 - (h - 0.094) ** 2)]]


def test_a_finger_over_the_parts_own_flank_opens_the_hand_wider():
    # At 62.5 mm a finger would rest on the flank (107 mm up) and the pads pinch the top 18 mm
    # only (enough overlap to pass): the squeeze on the upper flank pushes the part out. The part
    # seen just inside the jaw continues under the finger, so the hand opens past it instead.
    calib = _calib()
    result = plan_grasp(_grasp(calib, np.array([0.0, 0.0, 0.064]), math.pi / 2, 0.0465),
                        DepthScene(_scene(LYING_BOTTLE), calib))
    assert result.ok, result.reason
    assert result.plan.opening > 0.068 + 2 * 0.002  # clear of the 68 mm flank, with the footprint margin
    assert result.plan.fingertip_z < 0.08  # the pads reach down past the widest part, not just its top


def test_a_finger_footprint_the_camera_does_not_see_is_not_taken_for_free():
    # No valid depth where the +y finger of the 50 mm approach would go down (hidden, as behind a
    # wall seen obliquely): that footprint is unknown, and the predicted 30 mm opening, whose
    # finger lands where the table is seen, is planned instead.
    calib = _calib()
    depth = _scene([HANDLE])
    x = (np.arange(SIZE) + 0.5 - SIZE / 2) * HEIGHT / F
    rows, cols = (-x >= 0.026) & (-x <= 0.045), np.abs(x) <= 0.02  # image y = robot -y
    depth[np.ix_(rows, cols)] = np.nan
    result = plan_grasp(_grasp(calib, np.array([0.0, 0.0, 0.01]), math.pi / 2, 0.03), DepthScene(depth, calib))
    assert result.ok, result.reason
    assert result.plan.opening == pytest.approx(0.03, abs=1e-3)
