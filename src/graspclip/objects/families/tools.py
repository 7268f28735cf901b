"""Workshop tools lying flat: hammer (more to come)."""

from __future__ import annotations

import math

from ..assembly import Assembly
from ..geometry import rot_z, z_to
from ..meshes import loft_x
from ..parts import straight_handle
from ..registry import Params, category

HEAD_GRASP_GAP = 0.012  # m between a head grasp's centre line and the handle's side


@category("hammer", ranges={"length": (0.28, 0.35), "head_length": (0.095, 0.13), "head_width": (0.022, 0.03),
                            "head_height": (0.022, 0.03), "handle_half_width": (0.012, 0.016),
                            "claw_taper": (0.3, 0.5)},
          choices={"handle_material": ("wood", "plastic"), "handle_style": ("oval", "round", "faceted"),
                   "back": ("claw", "ball")})
def hammer(p: Params, a: Assembly) -> None:
    L, hl, hw, hh = p["length"], p["head_length"], p["head_width"], p["head_height"]
    xh = L - hw / 2  # head centre line
    steel = a.material("metal")
    straight_handle(a, a.material(p["handle_material"]), 0.0, xh, p["handle_half_width"], p["handle_style"], 6,
                    taper=0.85, grasp_to=L - hw - 0.005)
    block = 0.35 * hl  # half length of the central block along y
    a.add("head", "box", (hw / 2, block, hh / 2), steel, (xh, 0.0, hh / 2))
    face_r, face_len = 0.5 * min(hw, hh), 0.5 * hl - block
    a.add("head", "cylinder", (face_r, face_len / 2), steel, (xh, -block - face_len / 2, hh / 2), z_to((0, 1, 0)))
    if p["back"] == "claw":
        claw = loft_x([(0.0, hw / 2, hh / 2), (face_len, hw / 2 * p["claw_taper"], hh / 2 * p["claw_taper"])], 4,
                      z_centre=hh / 2)
        a.add_mesh("head", claw, steel, (xh, block, 0.0), rot_z(math.pi / 2))
    else:
        a.add("head", "sphere", (0.5 * min(hw, hh),), steel, (xh, block + 0.3 * face_len, hh / 2))
    gap = p["handle_half_width"] + HEAD_GRASP_GAP
    for y in (-0.5 * hl + 0.012, -gap - 0.002, gap + 0.002, block - 0.01):
        a.grasp("head", xh, y, hh / 2, 0.0, hw if abs(y) <= block else 2 * face_r)
