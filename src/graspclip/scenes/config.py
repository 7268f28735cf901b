"""Scene synthesis settings: one frozen, JSON-safe dataclass every stage reads from."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

CLUTTER_LEVELS = ("light", "heavy")
MIN_OBJECTS, MAX_OBJECTS = 1, 6


@dataclass(frozen=True)
class SceneConfig:
    """Everything that shapes a scene apart from its seed, instances and clutter level.

    Lengths in metres, angles in degrees, times in seconds. Defaults give a 320-px top-down
    view of a 0.6 m x 0.6 m table area from 0.8 m, and a settle of at most 1.5 s simulated (stopping early once still).
    """

    image_size: int = 320
    # ---- camera -------------------------------------------------------------------------
    workspace_m: float = 0.6  # side of the table square the image spans (at table level)
    camera_height_m: float = 0.8
    camera_pos_jitter_m: float = 0.004  # per-axis uniform jitter of the camera position
    camera_tilt_jitter_deg: float = 3.0  # max tilt of the optical axis away from straight down
    camera_roll_jitter_deg: float = 3.0  # max rotation about the optical axis
    # ---- placement ----------------------------------------------------------------------
    placement_margin_m: float = 0.02  # footprints stay this far inside the workspace edge
    light_gap_m: float = 0.01  # min gap between footprints in light clutter
    drop_height_m: float = 0.003  # light clutter: spawn this far above the table / support
    # ---- physics ------------------------------------------------------------------------
    timestep_s: float = 0.004
    max_settle_s: float = 1.5  # heavy piles need ~0.8 s (median) to come to rest; light ones 0.06 s
    min_settle_s: float = 0.06  # never stop before this: spawned objects start at rest
    settle_speed: float = 0.02  # m/s: no point of any body faster than this == settled
    # ---- rendering ----------------------------------------------------------------------
    shadows: bool = True
    max_lights: int = 3
    # ---- annotation ---------------------------------------------------------------------
    jaw_size_m: float = 0.02  # jaw (pad) size across the closing axis, a 2F-85-like pad
    finger_thickness_m: float = 0.012  # finger extent along the closing axis, outside the opening
    visible_fraction: float = 0.6  # own-object share of the grasp centre region to count as visible
    collision_margin_m: float = 0.01  # fingertips reach this far below the grasp centre
    max_collision_fraction: float = 0.03  # share of a finger footprint tolerated (edge aliasing)
    upright_tolerance_deg: float = 15.0  # body z-axis vs world z: beyond this the grasps are void

    def __post_init__(self) -> None:
        if self.image_size < 16:
            raise ValueError(f"image_size must be >= 16 pixels, got {self.image_size}")
        if not 0 < self.workspace_m < 2 * self.camera_height_m:
            raise ValueError("workspace_m must be positive and smaller than twice the camera height")
        if self.timestep_s <= 0 or self.max_settle_s < 0:
            raise ValueError("timestep_s must be > 0 and max_settle_s >= 0")
        if not 0 < self.visible_fraction <= 1:
            raise ValueError(f"visible_fraction must be in (0, 1], got {self.visible_fraction}")
        if not 1 <= self.max_lights <= 8:
            raise ValueError(f"max_lights must be in 1..8, got {self.max_lights}")

    @property
    def fovy_deg(self) -> float:
        """Vertical field of view that makes the workspace square fill the image at table level."""
        return math.degrees(2 * math.atan(self.workspace_m / 2 / self.camera_height_m))

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "SceneConfig":
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown scene config keys: {sorted(unknown)}")
        return cls(**d)
