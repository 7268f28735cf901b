"""One top-down approach judged from the depth image alone: how deep the fingertips can go, or what stops them.

Its own module because two planners ask it the same question: :mod:`graspclip.robot.planner`
(the strict protocol, the grasp as predicted) and :mod:`graspclip.robot.search` (the robot
stack's search around it) both plan from :func:`approach_at`; neither owns the footprints.

The camera's depth image, back-projected into the robot frame (:class:`DepthScene`), is the
whole world model (as on a real robot: it sees top surfaces only). At one TCP x, y, yaw and
opening (:class:`GripperFrame`) the pads' centre goes to the mid-height of the part between the
jaws (from its seen top down to the table or, for a bar raised over something else, down by its
own width: :func:`part_bottom`), raised as far as needed so that

* neither finger's footprint (finger thickness x pad width, just outside the opening) lands on
  anything standing higher than the fingertips,
* the palm clears everything under its own footprint, and
* the fingertips stay on or above the table;

the approach is feasible (:meth:`ApproachDepth.feasible`) only if the pads still reach far
enough down the part between the jaws. The part is what is seen on both sides of the grasp
centre (:func:`part_top`): a neighbour lying over it, higher on one side only, is an obstacle for
the fingers, not the thing the pads pinch. A feasible approach is doubtful
(:attr:`ApproachDepth.doubt`) where a finger would come down on the part's own surface (the part
is wider than the opening) or over a footprint the camera does not see.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .calibration import Calibration
from .gripper import GripperSpec
from .transforms import point_cloud

FINGERTIP_CLEARANCE_M = 0.0  # fingertips may touch the table: thin tools (2 mm blades) lie flat on it
OBSTACLE_CLEARANCE_M = 0.003  # fingers and palm stay this far above whatever is under them
FOOTPRINT_MARGIN_M = 0.002  # footprints grow by this (outwards and across) against calibration error
MIN_OBSTACLE_POINTS = 3  # fewer depth points than this above a limit are edge pixels, not an obstacle
MIN_PAD_OVERLAP_M = 0.005  # the pads must reach this far below the top of the part between them ...
MIN_PAD_OVERLAP_FRACTION = 0.5  # ... or this share of its height above the table, if that is less
# The part a grasp holds is seen on both sides of its centre (a prediction is centred on the part):
# what stands higher on one side only is a neighbour lying across that jaw, not the part.
PART_CENTRE_TOLERANCE_M = 0.01
TABLE_TOLERANCE_M = 0.001  # points this close to the table are the table (depth noise, aliasing)
TABLE_PERCENTILE = 5.0  # without a calibrated table height: this percentile of all seen heights
# A finger footprint holding fewer points than this share of what the camera would see of the
# table there is hidden (behind a wall, seen obliquely): unknown, not free.
MIN_SEEN_FRACTION = 0.25
# Footprint points within this of the highest part seen just inside that jaw continue the part's
# own surface under the finger (the part is wider than the opening): it would land on it.
PART_CONTINUES_M = 0.01
PART_EDGE_M = 0.004  # "just inside the jaw": this wide a strip along the closing axis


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
        return GripperFrame(self, centre, yaw).top(u_range, v_half)[0]


class GripperFrame:
    """A scene's points in the horizontal gripper frame at one TCP x, y and yaw, computed once
    for the several rectangles (fingers, palm, jaws; several openings) asked about there.

    ``bounds`` = (u_half, v_half) keeps only the points inside that rectangle: every question
    about the hand's own footprint then reads a few thousand points instead of the whole image."""

    def __init__(self, ds: DepthScene, centre: np.ndarray, yaw: float,
                 bounds: tuple[float, float] | None = None) -> None:
        c, s = np.cos(yaw), np.sin(yaw)
        self.centre, self.axis = np.asarray(centre[:2], float), np.array([c, s])  # robot x, y; closing axis
        d = ds.points[:, :2] - centre[:2]
        u = d[:, 0] * c + d[:, 1] * s
        abs_v = np.abs(-d[:, 0] * s + d[:, 1] * c)
        if bounds is None:
            self.points, self.u, self.abs_v = ds.points, u, abs_v
        else:
            keep = (np.abs(u) <= bounds[0]) & (abs_v <= bounds[1])
            self.points, self.u, self.abs_v = ds.points[keep], u[keep], abs_v[keep]
        self._asked: dict[tuple, tuple[float, np.ndarray | None]] = {}  # the palm's is asked once per opening
        self._bottoms: dict[tuple, float] = {}  # part_bottom per (opening, pads, top)

    def top(self, u_range: tuple[float, float], v_half: float) -> tuple[float, np.ndarray | None]:
        """(height, robot-frame point) of :meth:`DepthScene.top_in_rect`'s surface; (-inf, None)
        when the rectangle holds too few points."""
        key = (*u_range, v_half)
        if key not in self._asked:
            self._asked[key] = self._top(u_range, v_half)
        return self._asked[key]

    def inside(self, u_range: tuple[float, float], v_half: float) -> tuple[np.ndarray, np.ndarray]:
        """(u, z) of the points in a rectangle."""
        keep = (self.u >= u_range[0]) & (self.u <= u_range[1]) & (self.abs_v <= v_half)
        return self.u[keep], self.points[keep, 2]

    def _top(self, u_range: tuple[float, float], v_half: float) -> tuple[float, np.ndarray | None]:
        idx = np.flatnonzero((self.u >= u_range[0]) & (self.u <= u_range[1]) & (self.abs_v <= v_half))
        if idx.size < MIN_OBSTACLE_POINTS:
            return -np.inf, None
        z = self.points[idx, 2]
        k = np.argpartition(z, z.size - MIN_OBSTACLE_POINTS)[z.size - MIN_OBSTACLE_POINTS]
        return float(z[k]), self.points[idx[k]]


def part_top(ds: DepthScene, frame: GripperFrame, half: float, v_half: float) -> float:
    """Top of the part between the jaws (opening ``2 half``, pads ``2 v_half`` across): the highest
    surface seen on both sides of the grasp centre, each side reaching PART_CENTRE_TOLERANCE_M
    past it; the table where there is none.

    Not the highest thing between the jaws: a neighbour lying over the part (scissors across a
    cup's rim) rises above it on one side only, and pinching at its height closes on air above
    the part. Where it reaches under a finger or the palm it is an obstacle those limits raise the
    hand above; the pads are then judged against the part below it.
    """
    m = min(PART_CENTRE_TOLERANCE_M, half)
    left = frame.top((-half, m), v_half)[0]
    right = frame.top((-m, half), v_half)[0]
    return max(min(left, right), ds.table_z)


def part_bottom(ds: DepthScene, frame: GripperFrame, half: float, v_half: float, top: float) -> float:
    """How far down the part between the jaws (opening ``2 half``, pads ``2 v_half`` across,
    seen up to ``top``) is taken to reach: the table, as for a part lying or standing on it,
    unless it is a bar raised over something else (a kettle's handle arching over its body).

    A depth image shows neither a part's underside nor the gap under it. Raised means: the lowest
    surface seen between the jaws is higher above the table than the part rises above that
    surface, and the part rises above it by more than its own seen width along the closing axis
    (its points above the half-way height). Such a bar is taken to be as thick as it is wide;
    aimed at the mid-height of table and top, the pads would close under it.
    """
    key = (half, v_half, top)
    if key not in frame._bottoms:
        frame._bottoms[key] = _part_bottom(ds, frame, half, v_half, top)
    return frame._bottoms[key]


def _part_bottom(ds: DepthScene, frame: GripperFrame, half: float, v_half: float, top: float) -> float:
    u, z = frame.inside((-half, half), v_half)
    k = MIN_OBSTACLE_POINTS
    if z.size < 2 * k:
        return ds.table_z
    floor = float(np.partition(z, k - 1)[k - 1])  # ignoring up to k - 1 outliers, as for the tops
    rise = top - floor
    if floor - ds.table_z <= rise:
        return ds.table_z
    u = u[z > floor + rise / 2]
    if u.size < 2 * k:
        return ds.table_z
    u = np.partition(u, (k - 1, u.size - k))
    width = float(u[u.size - k] - u[k - 1])
    return top - width if rise > width else ds.table_z


def hand_bounds(spec: GripperSpec, calib: Calibration) -> tuple[float, float]:
    """(u_half, v_half) of the rectangle holding every footprint :func:`approach_at` reads, at
    any opening up to the stroke: the palm's and the fingers'."""
    px, py, _ = spec.palm_size
    m = FOOTPRINT_MARGIN_M
    return (max(px / 2, spec.stroke / 2 + calib.finger_thickness_m) + m,
            max(py / 2, calib.jaw_size_m / 2) + m)


@dataclass(frozen=True)
class ApproachDepth:
    """How deep the fingertips can go at one TCP x, y, yaw and opening, and what stops them."""

    tip: float  # fingertip z
    top: float  # top z of the part between the jaws (:func:`part_top`)
    limit: str  # the binding limit (a key of the limits in :func:`approach_at`)
    blocker: np.ndarray | None  # the seen point behind a finger or palm limit
    # Why a feasible approach is second-rate ("" if it is not): a finger over the part's own
    # flank or over a footprint the camera does not see. Planners take such an approach only
    # when no other opening or pose has a clean one.
    doubt: str = ""

    def feasible(self, table_z: float) -> bool:
        """The pads reach far enough down the part between the jaws."""
        return self.tip <= self.top - min(MIN_PAD_OVERLAP_M, MIN_PAD_OVERLAP_FRACTION * (self.top - table_z))

    def reason(self) -> str:
        return (f"the fingertips cannot get below z = {self.tip * 1000:.0f} mm ({self.limit}), but the part between "
                f"the jaws tops out at {self.top * 1000:.0f} mm: the pads would not hold it")


FINGER_LIMIT, PALM_LIMIT = "an obstacle under a finger", "something under the palm"


ON_PART, UNSEEN = "a finger over the part's own flank", "a finger footprint the camera does not see"


def _finger(ds: DepthScene, frame: GripperFrame, half: float, sign: int, pad_half: float
            ) -> tuple[float, np.ndarray | None, float, bool]:
    """(obstacle height, its point, part height, unseen) for the finger on the ``sign`` side of an
    opening ``2 half``.

    The obstacle is what stands under the footprint, ignoring up to MIN_OBSTACLE_POINTS - 1 edge
    pixels. The part height is the highest footprint point, however few, that continues the part
    seen just inside the jaw (-inf if none): the part is wider than the opening there (a wrench
    head's corner, a lying bottle's flank). Unseen: the camera hardly sees the footprint (hidden
    behind a wall), which is unknown, not free."""
    t, m = ds.calib.finger_thickness_m, FOOTPRINT_MARGIN_M
    outer = (half, half + t + m) if sign > 0 else (-half - t - m, -half)
    height, point = frame.top(outer, pad_half)
    _, z = frame.inside(outer, pad_half)
    _, inner = frame.inside((half - PART_EDGE_M, half) if sign > 0 else (-half, -half + PART_EDGE_M), pad_half - m)
    part = -np.inf
    if inner.size and inner.max() > ds.table_z + TABLE_TOLERANCE_M:
        on = (np.abs(z - inner.max()) <= PART_CONTINUES_M) & (z > ds.table_z + TABLE_TOLERANCE_M)
        part = float(z[on].max()) if on.any() else -np.inf
    centre = frame.centre + sign * (half + (t + m) / 2) * frame.axis
    unseen = z.size < MIN_SEEN_FRACTION * _table_pixels(ds.calib, centre, (t + m) * 2 * pad_half)
    return height, point, part, unseen


def _table_pixels(calib: Calibration, xy: np.ndarray, area: float) -> float:
    """How many pixels a horizontal patch of ``area`` on the table at robot ``xy`` covers."""
    table_z = calib.table_z_m if calib.table_z_m is not None else 0.0
    d = np.array([xy[0], xy[1], table_z]) - calib.camera_position
    dist = float(np.linalg.norm(d))
    return area * calib.fx * calib.fy * abs(d[2]) / dist ** 3


def approach_at(ds: DepthScene, frame: GripperFrame, opening: float, spec: GripperSpec,
                calib: Calibration) -> ApproachDepth:
    """The fingertip height at one TCP x, y (``frame``) and opening."""
    m = FOOTPRINT_MARGIN_M
    half = opening / 2
    pad_half = calib.jaw_size_m / 2 + m
    right, left = _finger(ds, frame, half, 1, pad_half), _finger(ds, frame, half, -1, pad_half)
    fingers, finger_point = max(right[:2], left[:2], key=lambda r: r[0])
    if fingers <= ds.table_z + TABLE_TOLERANCE_M:
        fingers = -np.inf  # only table under the fingers: the table limit below applies
    px, py, _ = spec.palm_size
    palm, palm_point = frame.top((-px / 2 - m, px / 2 + m), py / 2 + m)
    top = part_top(ds, frame, half, calib.jaw_size_m / 2)
    # Unless something is in the way, centre the pads on the part, taken to reach from its seen
    # top down to part_bottom: deep enough to hold a lying bottle below its equator, not so deep
    # that only the pads' top edge touches a handle that rises off the table, nor that the pads
    # close under a handle raised over its object's body.
    bottom = part_bottom(ds, frame, half, calib.jaw_size_m / 2, top)
    limits = {"the part's mid-height": (top + bottom) / 2 - spec.pad_length / 2,
              "the table": ds.table_z + FINGERTIP_CLEARANCE_M,
              FINGER_LIMIT: fingers + OBSTACLE_CLEARANCE_M,
              PALM_LIMIT: palm - spec.finger_length + OBSTACLE_CLEARANCE_M}
    why = max(limits, key=limits.get)
    blocker = {FINGER_LIMIT: finger_point, PALM_LIMIT: palm_point}.get(why)
    tip = limits[why]
    # A finger coming down within the clearance of the part's own surface lands on it.
    doubt = (ON_PART if max(right[2], left[2]) >= tip - OBSTACLE_CLEARANCE_M else
             UNSEEN if right[3] or left[3] else "")
    return ApproachDepth(tip, top, why, blocker, doubt)
