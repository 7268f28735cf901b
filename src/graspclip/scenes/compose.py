"""The MJCF world of one scene: table, lights, camera and the objects' bodies, in one model.

Everything random about the look of a scene (table pattern, colours, reflectance, lights,
camera jitter) is drawn here from the scene's generator, so a scene compiles exactly once and
physics, RGB, depth and segmentation all use that one model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .camera import CameraPose
from .config import SceneConfig
from .textures import TABLE_TEXTURE_KINDS, TABLE_TEXTURE_NAME, TABLE_TEXTURE_PX, table_texture

CAMERA_NAME = "top"
TABLE_GEOM_NAME = "table"
TABLE_HALF_M = 0.6  # larger than the view, so the image never sees past the table edge
TABLE_THICKNESS_M = 0.04
TEXREPEAT_RANGE = (1.0, 2.5)  # texture tiles per metre of table
REFLECTIVE_PROB = 0.25  # reflections cost a second render pass, so most tables are matte
REFLECTANCE_RANGE = (0.03, 0.15)
LIGHT_MAX_TILT_DEG = 40.0  # directional lights come from within this cone around straight down
LIGHT_TOTAL_DIFFUSE = (0.45, 0.95)  # summed over the lights
AMBIENT_RANGE = (0.12, 0.35)
SHADOW_MAP_PX = 1024  # MuJoCo's default 4096 is slow on a software renderer
DEPTH_NEAR_M, DEPTH_FAR_M = 0.05, 3.0  # clip planes (the model extent is fixed to 1 m below)


def object_prefix(index: int) -> str:
    """Name prefix of the index-th object's body and geoms (``f"{prefix}/{part}/{k}"``)."""
    return f"obj{index}"


@dataclass(frozen=True)
class Attachment:
    """Extra MJCF composed into a scene's world, e.g. a robot gripper parked out of view.

    ``body`` goes into the worldbody after the objects (so the objects' qpos addresses do not
    change), ``assets`` into the asset section and ``sections`` (top-level elements such as
    ``<actuator>``, ``<equality>``) after the worldbody.
    """

    body: str
    assets: str = ""
    sections: str = ""


@dataclass(frozen=True)
class WorldSpec:
    xml: str
    table_texture: np.ndarray  # (TABLE_TEXTURE_PX, TABLE_TEXTURE_PX, 3) uint8, painted after compiling
    table_kind: str


def _fmt(v: Sequence[float]) -> str:
    return " ".join(f"{float(x):.6g}" for x in v)


def _lights_xml(rng: np.random.Generator, config: SceneConfig) -> str:
    n = int(rng.integers(1, config.max_lights + 1))
    shares = rng.dirichlet(np.ones(n)) * rng.uniform(*LIGHT_TOTAL_DIFFUSE)
    lines = []
    for k in range(n):
        tilt = math.radians(rng.uniform(0, LIGHT_MAX_TILT_DEG))
        azimuth = rng.uniform(0, 2 * math.pi)
        direction = np.array([math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth), -math.cos(tilt)])
        tint = 1.0 + rng.uniform(-0.08, 0.08, 3)  # slightly warm or cool
        diffuse = np.clip(shares[k] * tint, 0, 1)
        shadow = "true" if (config.shadows and k == 0) else "false"
        lines.append(f'<light name="light{k}" directional="true" pos="{_fmt(-direction * 2)}" dir="{_fmt(direction)}" '
                     f'diffuse="{_fmt(diffuse)}" specular="{_fmt(diffuse * 0.3)}" castshadow="{shadow}"/>')
    return "\n    ".join(lines)


def compose_world(rng: np.random.Generator, config: SceneConfig, camera: CameraPose,
                  objects: Sequence[tuple[str, str]], attachments: Sequence[Attachment] = ()) -> WorldSpec:
    """MJCF for a table scene holding ``objects``, each an ``(assets_xml, body_xml)`` pair.

    ``attachments`` add MJCF that draws nothing from ``rng``, so a scene looks the same with or
    without them.
    """
    kind = TABLE_TEXTURE_KINDS[int(rng.integers(len(TABLE_TEXTURE_KINDS)))]
    texture = table_texture(rng, kind)
    repeat = rng.uniform(*TEXREPEAT_RANGE) * 2 * TABLE_HALF_M
    reflectance = rng.uniform(*REFLECTANCE_RANGE) if rng.random() < REFLECTIVE_PROB else 0.0
    shininess, specular = rng.uniform(0.0, 0.5), rng.uniform(0.0, 0.3)
    ambient = rng.uniform(*AMBIENT_RANGE)
    lights = _lights_xml(rng, config)
    size = config.image_size
    assets = "\n    ".join([a for a, _ in objects if a] + [a.assets for a in attachments if a.assets])
    bodies = "\n    ".join([b for _, b in objects] + [a.body for a in attachments])
    sections = "".join(f"  {a.sections}\n" for a in attachments if a.sections)
    xml = f"""<mujoco model="graspclip_scene">
  <compiler angle="radian"/>
  <option timestep="{config.timestep_s:.6g}" integrator="implicitfast"/>
  <statistic extent="1" center="0 0 0.2"/>
  <visual>
    <global offwidth="{size}" offheight="{size}"/>
    <quality shadowsize="{SHADOW_MAP_PX if config.shadows else 0}"/>
    <map znear="{DEPTH_NEAR_M}" zfar="{DEPTH_FAR_M}"/>
    <headlight ambient="{_fmt([ambient] * 3)}" diffuse="0 0 0" specular="0 0 0"/>
  </visual>
  <asset>
    <texture name="{TABLE_TEXTURE_NAME}" type="2d" builtin="flat" rgb1="0.5 0.5 0.5" width="{TABLE_TEXTURE_PX}" height="{TABLE_TEXTURE_PX}"/>
    <material name="table_mat" texture="{TABLE_TEXTURE_NAME}" texrepeat="{repeat:.4g} {repeat:.4g}" reflectance="{reflectance:.4g}" shininess="{shininess:.4g}" specular="{specular:.4g}"/>
    {assets}
  </asset>
  <worldbody>
    {lights}
    <geom name="{TABLE_GEOM_NAME}" type="box" size="{TABLE_HALF_M} {TABLE_HALF_M} {TABLE_THICKNESS_M / 2}" pos="0 0 {-TABLE_THICKNESS_M / 2}" material="table_mat"/>
    <camera name="{CAMERA_NAME}" pos="{_fmt(camera.position)}" quat="{_fmt(camera.quaternion_wxyz())}" fovy="{config.fovy_deg:.6g}"/>
    {bodies}
  </worldbody>
{sections}</mujoco>
"""
    return WorldSpec(xml, texture, kind)
