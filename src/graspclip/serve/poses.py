"""The service's one boundary with :mod:`graspclip.robot`: calibration in, gripper poses out.

``build_calibration`` validates a parsed calibration mapping (the YAML of docs/calibration.md);
``gripper_poses`` turns pixel grasps + a raw depth image into robot-frame poses with
``graspclip.robot.transforms`` (T_RC . T_CI). If the robot module is not installed the
service answers 501 for depth/calibration requests and everything else keeps working.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from ..grasp import Grasp
from .errors import NOT_IMPLEMENTED, UNPROCESSABLE, ApiError


def _robot():
    """graspclip.robot's public API, or a 501 where it cannot be imported."""
    try:
        from .. import robot
    except ImportError as exc:
        raise ApiError(NOT_IMPLEMENTED, "poses_unavailable",
                       f"gripper poses need graspclip.robot, which this installation lacks ({exc}); "
                       "send the image without depth and calibration for pixel grasps") from None
    return robot


def poses_available() -> bool:
    try:
        _robot()
    except ApiError:
        return False
    return True


def build_calibration(data: Mapping) -> Any:
    robot = _robot()
    try:
        return robot.calibration_from_dict(data, source="calibration")
    except robot.CalibrationError as exc:
        raise ApiError(UNPROCESSABLE, "invalid_calibration", str(exc)) from None


def _floats(v: np.ndarray) -> list[float]:
    return [float(x) for x in np.asarray(v).ravel()]


def gripper_poses(grasps: Sequence[Grasp], depth: np.ndarray, calib: Any) -> list[dict]:
    """One entry per grasp, in order: the pose (metres, radians, robot frame) or ``{"error"}``
    where that grasp has no valid depth under it (the others still get theirs)."""
    robot = _robot()
    try:
        depth_m = calib.depth_to_metres(depth)  # once, not per grasp; checks size and units
    except robot.CalibrationError as exc:
        raise ApiError(UNPROCESSABLE, "invalid_depth", str(exc)) from None
    out: list[dict] = []
    for g in grasps:
        try:  # grasp_to_pose's two steps, on the depth converted once above
            pose = robot.camera_to_robot(robot.image_to_camera(g, depth_m, calib), calib)
        except robot.TransformError as exc:
            out.append({"error": str(exc)})
            continue
        out.append({"position": _floats(pose.position), "quaternion_wxyz": _floats(pose.quaternion),
                    "yaw": float(pose.yaw), "width": float(pose.width),
                    "requested_width": float(pose.requested_width), "clipped": bool(pose.clipped),
                    "pregrasp_position": _floats(pose.pregrasp_position)})
    return out
