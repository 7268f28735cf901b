"""graspclip.robot: from image grasps to robot poses.

    calib = load_calibration("examples/calibration/topdown.yaml")   # or calibration_from_scene(scene)
    pose = grasp_to_pose(grasp, depth, calib)    # g_robot = T_RC(T_CI(g_img)): GripperPose
"""

from .calibration import Calibration, CalibrationError, calibration_from_dict, calibration_from_scene, \
    load_calibration, save_calibration
from .transforms import (PREGRASP_OFFSET_M, CameraGrasp, GripperPose, StrokeWarning, TransformError, camera_to_robot,
                         grasp_to_pose, image_to_camera, pose_to_grasp, project_to_image, robust_depth)

__all__ = [
    "PREGRASP_OFFSET_M", "Calibration", "CalibrationError", "CameraGrasp", "GripperPose", "StrokeWarning",
    "TransformError", "calibration_from_dict", "calibration_from_scene", "camera_to_robot", "grasp_to_pose",
    "image_to_camera", "load_calibration", "pose_to_grasp", "project_to_image", "robust_depth", "save_calibration",
]
