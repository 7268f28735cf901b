"""Spawn poses for the drop: spread out and upright (light clutter) or piled up (heavy clutter).

Poses are for the body (object) frame: origin at the centre of the object's footprint, z = 0
its resting bottom. Footprints are the objects' half extents rotated by their yaw (an
axis-aligned box around the rotated footprint), which is conservative but cheap. Nothing here
is final: physics decides where things end up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .camera import axis_angle_matrix, rotation_to_quaternion
from .config import SceneConfig

MAX_PLACEMENT_TRIES = 60  # rejection-sampling attempts per object before accepting the least overlap
HEAVY_CENTRE_JITTER_M = 0.06  # where the pile sits, around the table centre
HEAVY_SPREAD_M = 0.06  # std-dev of the pile members around the pile centre (per axis)
HEAVY_STACK_GAP_M = (0.005, 0.03)  # extra drop above whatever lies below, uniform range
HEAVY_INSERT_PROB = 0.6  # chance that a heavy scene with a container drops a tool into it
INSERT_PITCH_RAD = (math.radians(30), math.radians(60))  # tilt of the tool dropped into a container
INSERT_CLEARANCE_M = 0.015  # its low end starts this far above the container's rim


@dataclass(frozen=True)
class SpawnPose:
    position: np.ndarray  # (3,)
    quaternion: np.ndarray  # (4,) w x y z


@dataclass(frozen=True)
class _Footprint:
    x: float
    y: float
    ex: float  # half extents of the axis-aligned box around the rotated footprint
    ey: float
    top: float  # world z of the object's top at spawn

    def overlap_area(self, other: "_Footprint", gap: float = 0.0) -> float:
        dx = min(self.x + self.ex, other.x + other.ex) - max(self.x - self.ex, other.x - other.ex) + gap
        dy = min(self.y + self.ey, other.y + other.ey) - max(self.y - self.ey, other.y - other.ey) + gap
        return max(dx, 0.0) * max(dy, 0.0)


def _yaw_quaternion(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _rotated_extents(hx: float, hy: float, yaw: float) -> tuple[float, float]:
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    return c * hx + s * hy, s * hx + c * hy


def _sample_centre(rng: np.random.Generator, e: float, half: float, mean: float = 0.0,
                   spread: float | None = None) -> float:
    """A coordinate keeping a footprint of half size ``e`` inside [-half, half] (centred if it cannot)."""
    room = max(half - e, 0.0)
    v = rng.uniform(-room, room) if spread is None else mean + rng.normal(0.0, spread)
    return float(np.clip(v, -room, room))


def place_light(rng: np.random.Generator, half_extents: Sequence[Sequence[float]],
                config: SceneConfig) -> list[SpawnPose]:
    """Upright, random yaw, footprints apart by ``light_gap_m``, a few mm above the table.

    Larger objects are placed first (they are the hard ones to fit). When no free spot is found
    the least-overlapping candidate is used and raised above what it overlaps, so it never
    starts inside another object.
    """
    half = config.workspace_m / 2 - config.placement_margin_m
    order = np.argsort([-4 * e[0] * e[1] for e in half_extents], kind="stable")
    placed: list[_Footprint] = []
    poses: dict[int, SpawnPose] = {}
    for i in order:
        hx, hy, hz = (float(v) for v in half_extents[i])
        best, best_overlap = None, math.inf
        for _ in range(MAX_PLACEMENT_TRIES):
            yaw = rng.uniform(-math.pi, math.pi)
            ex, ey = _rotated_extents(hx, hy, yaw)
            fp = _Footprint(_sample_centre(rng, ex, half), _sample_centre(rng, ey, half), ex, ey, 0.0)
            overlap = sum(fp.overlap_area(p, config.light_gap_m) for p in placed)
            if overlap < best_overlap:
                best, best_overlap, best_yaw = fp, overlap, yaw
            if overlap == 0.0:
                break
        under = [p.top for p in placed if best.overlap_area(p) > 0]
        z = max(under, default=0.0) + config.drop_height_m
        placed.append(_Footprint(best.x, best.y, best.ex, best.ey, z + 2 * hz))
        poses[int(i)] = SpawnPose(np.array([best.x, best.y, z]), _yaw_quaternion(best_yaw))
    return [poses[i] for i in range(len(half_extents))]


def _insert_pose(rng: np.random.Generator, tool_extents: Sequence[float], container: _Footprint,
                 clear_z: float) -> SpawnPose:
    """A tool tilted over a container so that its low end starts just above ``clear_z`` (the top of
    the container and of anything piled on it) over the container's centre."""
    hx, hy, _ = (float(v) for v in tool_extents)
    yaw = rng.uniform(-math.pi, math.pi)
    pitch = rng.uniform(*INSERT_PITCH_RAD)
    long_axis = np.array([1.0, 0.0, 0.0]) if hx >= hy else np.array([0.0, 1.0, 0.0])
    half_length = max(hx, hy)
    # Tilt about the horizontal axis across the tool's length, so one end points down.
    across = np.cross([0.0, 0.0, 1.0], long_axis)
    rotation = axis_angle_matrix(np.array([0.0, 0.0, 1.0]), yaw) @ axis_angle_matrix(across, pitch)
    low_end = rotation @ (long_axis * half_length)
    if low_end[2] > 0:  # make the +end the low one
        rotation = axis_angle_matrix(np.array([0.0, 0.0, 1.0]), yaw) @ axis_angle_matrix(across, -pitch)
        low_end = rotation @ (long_axis * half_length)
    target = np.array([container.x, container.y, clear_z + INSERT_CLEARANCE_M])
    return SpawnPose(target - low_end, rotation_to_quaternion(rotation))


def place_heavy(rng: np.random.Generator, half_extents: Sequence[Sequence[float]], containers: Sequence[bool],
                config: SceneConfig) -> list[SpawnPose]:
    """A pile: footprints drawn close together and spawned at staggered heights, so that objects
    land on, against or (when there is a container) inside each other."""
    n = len(half_extents)
    half = config.workspace_m / 2 - config.placement_margin_m
    centre = rng.uniform(-HEAVY_CENTRE_JITTER_M, HEAVY_CENTRE_JITTER_M, 2)
    poses: dict[int, SpawnPose] = {}
    placed: list[_Footprint] = []
    container_ids = [i for i in range(n) if containers[i]]
    insert: tuple[int, int] | None = None
    tools = [i for i in range(n) if not containers[i]]
    if container_ids and tools and rng.random() < HEAVY_INSERT_PROB:
        insert = (int(rng.choice(container_ids)), int(rng.choice(tools)))
    order = [int(i) for i in rng.permutation(n)]
    if insert is not None:  # the container must be down before the tool is dropped into it
        order.remove(insert[1])
        order.append(insert[1])
    footprints: dict[int, _Footprint] = {}
    for i in order:
        hx, hy, hz = (float(v) for v in half_extents[i])
        if insert is not None and i == insert[1]:
            box = footprints[insert[0]]
            # Anything within the tool's reach of the container mouth must be below its low end.
            reach = max(hx, hy)
            reach_box = _Footprint(box.x, box.y, reach, reach, 0.0)
            clear_z = max(p.top for p in placed if p.overlap_area(reach_box) > 0)
            poses[i] = _insert_pose(rng, half_extents[i], box, clear_z)
            continue
        yaw = rng.uniform(-math.pi, math.pi)
        ex, ey = _rotated_extents(hx, hy, yaw)
        x = _sample_centre(rng, ex, half, centre[0], HEAVY_SPREAD_M)
        y = _sample_centre(rng, ey, half, centre[1], HEAVY_SPREAD_M)
        fp = _Footprint(x, y, ex, ey, 0.0)
        under = [p.top for p in placed if fp.overlap_area(p) > 0]
        z = max(under, default=0.0) + (rng.uniform(*HEAVY_STACK_GAP_M) if under else config.drop_height_m)
        fp = _Footprint(x, y, ex, ey, z + 2 * hz)
        placed.append(fp)
        footprints[i] = fp
        poses[i] = SpawnPose(np.array([x, y, z]), _yaw_quaternion(yaw))
    return [poses[i] for i in range(n)]
