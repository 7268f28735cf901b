"""From an image grasp to a gripper pose: g_robot = T_RC(T_CI(g_img)).

T_CI (image -> camera): the grasp centre pixel and a robust depth under it (the median over
the centre of the grasp rectangle, holes ignored) give a 3-D point through the pinhole model.
The two finger ends of the rectangle are back-projected onto the plane through that point
perpendicular to the approach axis, which gives the closing axis and the opening in metres
exactly, also for a tilted camera (for a camera looking straight down this is the familiar
``width_px * z / fx``).

T_RC (camera -> robot): the calibration's 4 x 4 extrinsics.

Gripper frame (also the simulated gripper's, :mod:`graspclip.robot.gripper`): x = closing
axis, z = approach axis pointing from the palm into the object, y = z x x; origin at the tool
centre point between the fingertips. With the default vertical approach z is the robot's -z
and the yaw is the closing axis' angle about +z, counter-clockwise from +x. A camera looking
straight down with image x along robot +x and image y along robot -y (graspclip's scenes)
then has yaw == the image angle theta (both counter-clockwise, image y down).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..data.regions import footprint_samples, sample_image
from ..errors import GraspclipError
from ..grasp import Grasp, normalize_angle
from ..rotations import matrix_to_quat_wxyz, quat_wxyz_to_matrix
from .calibration import Calibration

PREGRASP_OFFSET_M = 0.10  # the pre-grasp pose backs off this far along the approach axis
# Robust depth: the median over the centre of the grasp rectangle, the middle third of the
# opening (where the grasped part is) by half the jaw size, sampled on a regular grid.
DEPTH_FOOTPRINT_ALONG = 1.0 / 3.0
DEPTH_FOOTPRINT_ACROSS = 0.5
STROKE_WARN_TOLERANCE_M = 0.002  # openings this little over the stroke (pixel rounding) are clipped quietly
MIN_RAY_PLANE_COSINE = 1e-3  # a viewing ray this close to parallel to the grasp plane never meets it

Approach = Literal["vertical", "optical"]


class TransformError(GraspclipError):
    """An image grasp cannot be turned into a pose (off the image, no depth under it, ...)."""


class StrokeWarning(UserWarning):
    """A predicted opening is wider than the gripper's stroke and was clipped to it."""


@dataclass(frozen=True)
class CameraGrasp:
    """A grasp in the camera frame (OpenCV axes, metres): the output of T_CI."""

    position: np.ndarray  # (3,) the grasp centre on the seen surface
    closing_axis: np.ndarray  # (3,) unit
    approach: np.ndarray  # (3,) unit, into the object
    width: float  # opening, clipped to the stroke
    requested_width: float  # before clipping
    depth: float  # z-depth used for the centre


@dataclass(frozen=True)
class GripperPose:
    """A grasp in the robot frame: TCP position, orientation, opening and pre-grasp position."""

    position: np.ndarray  # (3,) TCP
    quaternion: np.ndarray  # (4,) w x y z, gripper frame -> robot frame
    yaw: float  # closing axis about robot +z, CCW from +x, in [-pi/2, pi/2)
    width: float  # opening (m), clipped to the stroke
    pregrasp_position: np.ndarray  # (3,) position - PREGRASP_OFFSET_M * approach
    requested_width: float  # the opening asked for, before clipping

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) columns: the gripper's x (closing), y, z (approach) axes in the robot frame."""
        return quat_wxyz_to_matrix(self.quaternion)

    @property
    def closing_axis(self) -> np.ndarray:
        return self.rotation[:, 0]

    @property
    def approach(self) -> np.ndarray:
        return self.rotation[:, 2]

    @property
    def clipped(self) -> bool:
        return self.requested_width > self.width

    def moved_to(self, position: np.ndarray, pregrasp_offset: float = PREGRASP_OFFSET_M) -> "GripperPose":
        """The same orientation and opening at another TCP position."""
        p = np.asarray(position, np.float64)
        return GripperPose(p, self.quaternion, self.yaw, self.width, p - pregrasp_offset * self.approach,
                           self.requested_width)


# ---- rotations ----------------------------------------------------------------------------------
def top_down_rotation(yaw: float) -> np.ndarray:
    """Gripper frame of a vertical approach: x = (cos yaw, sin yaw, 0), z = down."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


# ---- pinhole ------------------------------------------------------------------------------------
def pixel_rays(u: np.ndarray, v: np.ndarray, calib: Calibration) -> np.ndarray:
    """Camera-frame rays (..., 3) with z = 1 through continuous pixel coordinates (u, v)."""
    u, v = np.asarray(u, np.float64), np.asarray(v, np.float64)
    return np.stack([(u - calib.cx) / calib.fx, (v - calib.cy) / calib.fy, np.ones_like(u)], axis=-1)


def pixel_to_camera(u, v, z, calib: Calibration) -> np.ndarray:
    """Pixel (u, v) at z-depth ``z`` (m) -> camera-frame point(s) (..., 3)."""
    return pixel_rays(u, v, calib) * np.asarray(z, np.float64)[..., None]


def camera_to_pixel(points: np.ndarray, calib: Calibration) -> tuple[np.ndarray, np.ndarray]:
    """Camera-frame point(s) (..., 3) -> continuous pixel coordinates (..., 2) and z-depth (...)."""
    p = np.asarray(points, np.float64)
    z = p[..., 2]
    uv = np.stack([calib.fx * p[..., 0] / z + calib.cx, calib.fy * p[..., 1] / z + calib.cy], axis=-1)
    return uv, z


def robot_to_camera(points: np.ndarray, calib: Calibration) -> np.ndarray:
    inv = np.linalg.inv(calib.extrinsics)
    p = np.asarray(points, np.float64)
    return p @ inv[:3, :3].T + inv[:3, 3]


def camera_to_robot_points(points: np.ndarray, calib: Calibration) -> np.ndarray:
    p = np.asarray(points, np.float64)
    return p @ calib.rotation.T + calib.camera_position


def project_to_image(points_robot: np.ndarray, calib: Calibration) -> tuple[np.ndarray, np.ndarray]:
    """Robot-frame point(s) -> pixel coordinates (..., 2) and camera z-depth (...)."""
    return camera_to_pixel(robot_to_camera(points_robot, calib), calib)


def point_cloud(depth_m: np.ndarray, calib: Calibration) -> np.ndarray:
    """(H, W, 3) robot-frame points seen at the pixel centres of a metric depth image (NaN at holes)."""
    h, w = depth_m.shape
    cols, rows = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    cam = pixel_to_camera(cols, rows, depth_m, calib)
    return camera_to_robot_points(cam, calib)


def depth_at_height(u: float, v: float, z_robot: float, calib: Calibration) -> float:
    """Camera z-depth at which the viewing ray of pixel (u, v) reaches robot height ``z_robot``."""
    ray = calib.rotation @ pixel_rays(u, v, calib)
    if abs(ray[2]) < MIN_RAY_PLANE_COSINE:
        raise TransformError(f"the viewing ray of pixel ({u:.1f}, {v:.1f}) is horizontal; it never reaches "
                             f"height {z_robot:.3f} m")
    return float((z_robot - calib.camera_position[2]) / ray[2])


# ---- T_CI ---------------------------------------------------------------------------------------
def _check_inside(grasp: Grasp, calib: Calibration) -> None:
    if not (0 <= grasp.x < calib.width and 0 <= grasp.y < calib.height):
        raise TransformError(f"grasp centre ({grasp.x:.1f}, {grasp.y:.1f}) px is outside the "
                             f"{calib.width} x {calib.height} image")


def robust_depth(depth_m: np.ndarray, grasp: Grasp, calib: Calibration) -> float:
    """Median metric depth over the centre of the grasp rectangle, ignoring holes (NaN, <= 0)."""
    _check_inside(grasp, calib)
    values = sample_image(np.asarray(depth_m, np.float64), footprint_samples(
        grasp, DEPTH_FOOTPRINT_ALONG, DEPTH_FOOTPRINT_ACROSS))
    values = values[np.isfinite(values) & (values > 0)]
    if values.size == 0:
        raise TransformError(f"no valid depth under the grasp at ({grasp.x:.1f}, {grasp.y:.1f}) px: every pixel of "
                             "its centre footprint is a hole (0 or NaN)")
    return float(np.median(values))


def _approach_in_camera(approach: Approach, calib: Calibration) -> np.ndarray:
    if approach == "vertical":
        return calib.rotation.T @ np.array([0.0, 0.0, -1.0])
    if approach == "optical":
        return np.array([0.0, 0.0, 1.0])
    raise GraspclipError(f"approach must be 'vertical' or 'optical', got {approach!r}")


def image_to_camera(grasp: Grasp, depth_m: np.ndarray | None, calib: Calibration, approach: Approach = "vertical",
                    centre_depth: float | None = None) -> CameraGrasp:
    """T_CI: an image grasp and a *metric* depth image (``calib.depth_to_metres``) -> camera frame.

    ``centre_depth`` (m) replaces the robust depth at the centre (``depth_m`` may then be None).
    """
    _check_inside(grasp, calib)
    z = robust_depth(depth_m, grasp, calib) if centre_depth is None else float(centre_depth)
    if not (math.isfinite(z) and z > 0):
        raise TransformError(f"grasp depth must be a positive number of metres, got {z!r}")
    a = _approach_in_camera(approach, calib)
    centre = pixel_to_camera(grasp.x, grasp.y, z, calib)
    # Finger ends on the plane through the centre perpendicular to the approach. A zero-width
    # grasp still has a direction: measure it with a 1-px opening.
    half_px = max(grasp.width, 1.0) / 2
    ends_px = np.array([grasp.x, grasp.y]) + np.outer([-half_px, half_px], grasp.axis)
    rays = pixel_rays(ends_px[:, 0], ends_px[:, 1], calib)
    cos = rays @ a
    if np.any(np.abs(cos) < MIN_RAY_PLANE_COSINE * np.linalg.norm(rays, axis=1)):
        raise TransformError("the grasp's viewing rays are parallel to its grasp plane (camera looks along it)")
    ends = rays * ((centre @ a) / cos)[:, None]
    d = ends[1] - ends[0]
    span = float(np.linalg.norm(d))
    axis = d / span
    requested = span * grasp.width / (2 * half_px)
    width = requested
    if requested > calib.stroke_m + STROKE_WARN_TOLERANCE_M:
        warnings.warn(f"grasp opening {requested * 1000:.1f} mm is wider than the gripper's stroke "
                      f"({calib.stroke_m * 1000:.1f} mm); clipped to the stroke", StrokeWarning, stacklevel=2)
    if requested > calib.stroke_m:
        width = calib.stroke_m
    return CameraGrasp(centre, axis, a, float(width), float(requested), z)


# ---- T_RC ---------------------------------------------------------------------------------------
def camera_to_robot(cg: CameraGrasp, calib: Calibration, pregrasp_offset: float = PREGRASP_OFFSET_M) -> GripperPose:
    """T_RC: a camera-frame grasp -> the gripper pose in the robot frame."""
    r = calib.rotation
    position = r @ cg.position + calib.camera_position
    z = r @ cg.approach
    z /= np.linalg.norm(z)
    x = r @ cg.closing_axis
    x -= (x @ z) * z  # exactly perpendicular to the approach
    x /= np.linalg.norm(x)
    if not -math.pi / 2 <= math.atan2(x[1], x[0]) < math.pi / 2:
        x = -x  # the gripper is symmetric: the same grasp with the other finger leading
    yaw = normalize_angle(math.atan2(x[1], x[0]))
    rot = np.column_stack([x, np.cross(z, x), z])
    return GripperPose(position, matrix_to_quat_wxyz(rot), float(yaw), cg.width,
                       position - pregrasp_offset * z, cg.requested_width)


def grasp_to_pose(grasp: Grasp, depth: np.ndarray, calib: Calibration, approach: Approach = "vertical",
                  pregrasp_offset: float = PREGRASP_OFFSET_M) -> GripperPose:
    """g_robot = T_RC(T_CI(g_img)) for a *raw* depth image (converted and checked with ``calib``)."""
    depth_m = calib.depth_to_metres(depth)
    return camera_to_robot(image_to_camera(grasp, depth_m, calib, approach), calib, pregrasp_offset)


def pose_to_grasp(pose: GripperPose, calib: Calibration) -> Grasp:
    """The image grasp of a gripper pose (the inverse of :func:`grasp_to_pose` for its position)."""
    half = pose.closing_axis * (pose.width / 2)
    uv, z = project_to_image(np.stack([pose.position, pose.position - half, pose.position + half]), calib)
    d = uv[2] - uv[1]
    theta = math.atan2(-d[1], d[0])  # minus: image y points down, theta is CCW on screen
    return Grasp(float(uv[0, 0]), float(uv[0, 1]), theta, float(np.hypot(*d)),
                 float(calib.jaw_size_m * calib.fx / z[0]))
