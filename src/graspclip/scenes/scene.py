"""The scene record: images, camera and per-object ground truth, with a JSON-safe metadata form.

Camera conventions (what ``intrinsics`` / ``extrinsics`` mean):

* ``intrinsics`` is the pinhole matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` in pixels, in the
  continuous pixel coordinates of :mod:`graspclip.grasp` (pixel (c, r) spans [c, c+1) x [r, r+1)),
  so ``u = fx * X / Z + cx`` lands inside the pixel the renderer draws the point in.
* ``extrinsics`` is camera -> world (4 x 4) for an OpenCV-style camera frame: x right, y down
  (image rows), z forward along the optical axis. ``depth`` is that frame's z (not the ray length).
* World: z up, the table top at z = 0, metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..grasp import Grasp
from .config import SceneConfig


@dataclass(frozen=True)
class ProjectedGrasp:
    """One of an object's annotated grasps, seen in this scene's image."""

    grasp: Grasp  # pixels
    part: str
    visible: bool  # its centre region shows this object (not covered by another one)
    collision_free: bool  # neither finger footprint hits a neighbour sticking up at that spot
    object_grasp_index: int  # index into the instance's ``grasps``
    z_m: float = 0.0  # world height of the grasp centre (metres)
    depth_m: float = 0.0  # camera z-depth of the grasp centre (metres)
    width_m: float = 0.0  # opening in metres (the annotation's width)

    @property
    def valid(self) -> bool:
        return self.visible and self.collision_free

    def to_dict(self) -> dict:
        return {"grasp": self.grasp.to_dict(), "part": self.part, "visible": self.visible,
                "collision_free": self.collision_free, "object_grasp_index": self.object_grasp_index,
                "z_m": self.z_m, "depth_m": self.depth_m, "width_m": self.width_m}

    @classmethod
    def from_dict(cls, d: dict) -> "ProjectedGrasp":
        return cls(Grasp.from_dict(d["grasp"]), str(d["part"]), bool(d["visible"]),
                   bool(d["collision_free"]), int(d["object_grasp_index"]), float(d.get("z_m", 0.0)),
                   float(d.get("depth_m", 0.0)), float(d.get("width_m", 0.0)))


@dataclass(frozen=True)
class SceneObject:
    index: int  # this object's value in ``instance_seg``
    instance_id: str
    category: str
    position: np.ndarray  # (3,) settled body position, world metres
    quaternion: np.ndarray  # (4,) settled body orientation, w x y z
    upright: bool  # still in its rest orientation; if False it has no grasps (a distractor)
    bbox_px: tuple[float, float, float, float]  # (x0, y0, x1, y1) of its visible pixels, x1/y1 exclusive
    grasps: list[ProjectedGrasp] = field(default_factory=list)
    tilt_deg: float = 0.0  # angle between the body z-axis and world z
    pixel_count: int = 0  # visible pixels in ``instance_seg``

    @property
    def valid_grasps(self) -> list[ProjectedGrasp]:
        return [g for g in self.grasps if g.valid]

    def to_dict(self) -> dict:
        return {"index": self.index, "instance_id": self.instance_id, "category": self.category,
                "position": [float(v) for v in self.position],
                "quaternion": [float(v) for v in self.quaternion], "upright": self.upright,
                "bbox_px": [float(v) for v in self.bbox_px], "grasps": [g.to_dict() for g in self.grasps],
                "tilt_deg": self.tilt_deg, "pixel_count": self.pixel_count}

    @classmethod
    def from_dict(cls, d: dict) -> "SceneObject":
        return cls(int(d["index"]), str(d["instance_id"]), str(d["category"]),
                   np.asarray(d["position"], np.float64), np.asarray(d["quaternion"], np.float64),
                   bool(d["upright"]), tuple(float(v) for v in d["bbox_px"]),
                   [ProjectedGrasp.from_dict(g) for g in d["grasps"]], float(d.get("tilt_deg", 0.0)),
                   int(d.get("pixel_count", 0)))


@dataclass
class Scene:
    """A rendered scene. Image arrays are ``None`` for a scene rebuilt from metadata alone."""

    seed: int
    clutter: str
    config: SceneConfig
    intrinsics: np.ndarray  # (3, 3)
    extrinsics: np.ndarray  # (4, 4) camera -> world, OpenCV camera axes
    objects: list[SceneObject]
    part_names: tuple[str, ...]  # ``part_seg`` value k means part_names[k]
    rgb: np.ndarray | None = None  # (H, W, 3) uint8
    depth: np.ndarray | None = None  # (H, W) float32 metres, camera z-depth
    instance_seg: np.ndarray | None = None  # (H, W) int16, -1 table / background
    part_seg: np.ndarray | None = None  # (H, W) int16, -1 none
    settle_steps: int = 0  # physics steps simulated
    settled: bool = True  # False if the time limit came before every object was at rest

    @property
    def image_shape(self) -> tuple[int, int]:
        return (self.config.image_size, self.config.image_size)

    def to_dict(self) -> dict:
        """Everything except the image arrays, as JSON-safe Python types."""
        return {"seed": int(self.seed), "clutter": self.clutter, "config": self.config.to_dict(),
                "intrinsics": np.asarray(self.intrinsics, float).tolist(),
                "extrinsics": np.asarray(self.extrinsics, float).tolist(),
                "objects": [o.to_dict() for o in self.objects], "part_names": list(self.part_names),
                "settle_steps": int(self.settle_steps), "settled": bool(self.settled)}

    @classmethod
    def from_dict(cls, d: dict, rgb: np.ndarray | None = None, depth: np.ndarray | None = None,
                  instance_seg: np.ndarray | None = None, part_seg: np.ndarray | None = None) -> "Scene":
        try:
            return cls(seed=int(d["seed"]), clutter=str(d["clutter"]), config=SceneConfig.from_dict(d["config"]),
                       intrinsics=np.asarray(d["intrinsics"], np.float64),
                       extrinsics=np.asarray(d["extrinsics"], np.float64),
                       objects=[SceneObject.from_dict(o) for o in d["objects"]],
                       part_names=tuple(d["part_names"]), rgb=rgb, depth=depth, instance_seg=instance_seg,
                       part_seg=part_seg, settle_steps=int(d.get("settle_steps", 0)),
                       settled=bool(d.get("settled", True)))
        except KeyError as exc:
            raise ValueError(f"scene metadata is missing the key {exc.args[0]!r}") from None
