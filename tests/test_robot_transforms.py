"""g_robot = T_RC(T_CI(g_img)): round trips, a tilted camera, the angle sign, width clipping, errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from graspclip.grasp import Grasp, angle_difference
from graspclip.robot.calibration import load_calibration
from graspclip.robot.transforms import (StrokeWarning, TransformError, grasp_to_pose, point_cloud, pose_to_grasp,
                                        project_to_image, robust_depth, top_down_rotation)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "calibration"
MM = 1e-3


def _calib(name: str):
    return load_calibration(EXAMPLES / f"{name}.yaml")


def _plane_depth(calib, height: float = 0.0) -> np.ndarray:
    """Metric z-depth of the horizontal plane z = height, seen at every pixel centre."""
    h, w = calib.height, calib.width
    cols, rows = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    rays = np.stack([(cols - calib.cx) / calib.fx, (rows - calib.cy) / calib.fy, np.ones_like(cols)], -1)
    dz = rays @ calib.rotation[2]  # robot z per unit camera depth
    return ((height - calib.camera_position[2]) / dz).astype(np.float32)


def _raw(calib, depth_m: np.ndarray) -> np.ndarray:
    """Back to the camera's raw units (the top-down example stores millimetres)."""
    return depth_m * 1000.0 if calib.depth_units == "mm" else depth_m


def _grasp_for(calib, centre: np.ndarray, yaw: float, width: float) -> Grasp:
    """The image grasp of a horizontal top-down grasp at ``centre`` (robot frame)."""
    axis = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    uv, z = project_to_image(np.stack([centre, centre - axis * width / 2, centre + axis * width / 2]), calib)
    d = uv[2] - uv[1]
    return Grasp(uv[0, 0], uv[0, 1], math.atan2(-d[1], d[0]), float(np.hypot(*d)), calib.jaw_size_m * calib.fx / z[0])


@pytest.mark.parametrize("name", ["topdown", "tilted"])
def test_known_point_round_trip_within_a_millimetre(name):
    calib = _calib(name)
    rng = np.random.default_rng(0)
    for _ in range(20):
        height = rng.uniform(0.0, 0.1)
        point = np.array([rng.uniform(0.40, 0.65), rng.uniform(-0.15, 0.15), height])
        grasp = _grasp_for(calib, point, rng.uniform(-1.5, 1.5), rng.uniform(0.01, 0.08))
        pose = grasp_to_pose(grasp, _raw(calib, _plane_depth(calib, height)), calib)
        assert np.linalg.norm(pose.position - point) < 1 * MM
        back = pose_to_grasp(pose, calib)  # and back to the same pixel
        assert math.hypot(back.x - grasp.x, back.y - grasp.y) < 0.05
        # Under perspective, fingers symmetric about the 3-D centre project slightly off-symmetric
        # about its pixel, so the pixel width comes back to within a fraction of a percent only.
        assert angle_difference(back.theta, grasp.theta) < 1e-3 and back.width == pytest.approx(grasp.width, rel=5e-3)


def test_tilted_camera_recovers_yaw_and_metric_width():
    calib = _calib("tilted")
    depth = _plane_depth(calib)
    centre = np.array([0.55, 0.05, 0.0])
    for yaw in np.radians([-80, -45, 0, 30, 60, 89]):
        grasp = _grasp_for(calib, centre, yaw, 0.06)
        pose = grasp_to_pose(grasp, depth, calib)
        assert angle_difference(pose.yaw, yaw) < math.radians(0.01)
        assert pose.width == pytest.approx(0.06, abs=0.1 * MM)
        assert np.allclose(pose.approach, [0, 0, -1]) and np.allclose(pose.rotation, top_down_rotation(pose.yaw))
        # The pre-grasp backs off straight up; the quaternion is a unit rotation.
        assert np.allclose(pose.pregrasp_position - pose.position, [0, 0, 0.10])
        assert np.linalg.norm(pose.quaternion) == pytest.approx(1.0)
    # Foreshortening is real here: the naive pixels * z / fx would be ~13 % off across the tilt.
    g = _grasp_for(calib, centre, 0.0, 0.06)
    naive = g.width * robust_depth(depth, g, calib) / calib.fx
    assert abs(naive - 0.06) > 5 * MM


def test_angle_sign_image_ccw_is_yaw_ccw():
    """Top-down camera with image x = robot +x and image y = robot -y (graspclip's scenes):
    theta counter-clockwise on screen is the yaw counter-clockwise about +z, sign included."""
    from graspclip.robot.calibration import Calibration

    ext = np.eye(4)
    ext[:3, :3] = np.diag([1.0, -1.0, -1.0])
    ext[2, 3] = 0.8
    calib = Calibration(fx=400, fy=400, cx=160, cy=160, width=320, height=320, extrinsics=ext)
    depth = np.full((320, 320), 0.8, np.float32)
    for theta in np.radians([-60, -20, 0, 20, 60]):
        pose = grasp_to_pose(Grasp(200, 120, theta, 30, 10), depth, calib)
        assert pose.yaw == pytest.approx(theta, abs=1e-9)
    up_right = grasp_to_pose(Grasp(200, 120, math.radians(30), 30, 10), depth, calib)
    assert up_right.closing_axis[0] > 0 and up_right.closing_axis[1] > 0  # CCW: towards +x and +y


def test_width_is_clipped_to_the_stroke_with_a_warning():
    calib = _calib("topdown")
    depth = _raw(calib, _plane_depth(calib))
    wide = _grasp_for(calib, np.array([0.5, 0.0, 0.0]), 0.3, 0.12)
    with pytest.warns(StrokeWarning, match="wider than the gripper's stroke"):
        pose = grasp_to_pose(wide, depth, calib)
    assert pose.width == calib.stroke_m and pose.requested_width == pytest.approx(0.12, abs=0.2 * MM)
    assert pose.clipped


def test_robust_depth_ignores_holes_and_outliers():
    calib = _calib("tilted")
    grasp = Grasp(320, 240, 0.0, 60, 24)
    depth = np.full((480, 640), 0.70, np.float32)
    depth[230:250, 310:316] = np.nan  # holes ...
    depth[230:250, 316:320] = 0.0
    depth[240:242, 320:330] = 5.0  # ... and a few flying pixels
    assert robust_depth(depth, grasp, calib) == pytest.approx(0.70)


def test_transform_errors():
    calib = _calib("tilted")
    depth = _plane_depth(calib)
    with pytest.raises(TransformError, match="outside the 640 x 480 image"):
        grasp_to_pose(Grasp(700, 100, 0, 20, 10), depth, calib)
    with pytest.raises(TransformError, match="outside"):
        grasp_to_pose(Grasp(10, -1, 0, 20, 10), depth, calib)
    holes = depth.copy()
    holes[200:280, 280:360] = 0.0
    with pytest.raises(TransformError, match="no valid depth under the grasp"):
        grasp_to_pose(Grasp(320, 240, 0.3, 40, 20), holes, calib)


def test_point_cloud_of_a_plane_is_flat():
    calib = _calib("tilted")
    cloud = point_cloud(_plane_depth(calib, 0.02), calib)
    assert cloud.shape == (480, 640, 3) and np.allclose(cloud[..., 2], 0.02, atol=1e-6)
