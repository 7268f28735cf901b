"""Cutlery: knife, fork, spoon (handle + working part lying flat along +x)."""

from __future__ import annotations

import math

from ..assembly import Assembly
from ..meshes import prism
from ..parts import flat_plate, spoon_bowl, straight_handle
from ..registry import Params, category

HANDLE_GRASPS = 6
FORK_TINE_GAP = 0.6  # gap between tines as a share of a tine's width
FLAT_CUTLERY_STYLE = {"metal": "flat", "plastic": "flat", "wood": "oval"}  # wooden handles are thicker


def knife_blade_outline(x0: float, length: float, height: float, y_top: float, tip_drop: float):
    """Convex outline of a knife blade: straight spine, flat edge curving up to the tip."""
    y_low, tip_y = y_top - height, y_top - tip_drop * height
    pts = [(x0, y_top), (x0 + 0.7 * length, y_top), (x0 + length, tip_y)]
    for i in range(8, -1, -1):  # edge from the tip back to the heel
        u = i / 8
        pts.append((x0 + length * (0.55 + 0.45 * u), y_low + (tip_y - y_low) * u ** 2))
    pts.append((x0, y_low))
    return pts


@category("knife", ranges={"length": (0.20, 0.33), "handle_frac": (0.38, 0.46), "blade_height": (0.018, 0.045),
                           "handle_half_width": (0.009, 0.013), "blade_thickness": (0.0015, 0.0025),
                           "tip_drop": (0.2, 0.6), "bulge": (0.0, 0.25)},
          choices={"handle_style": ("round", "oval", "flat"), "handle_material": ("wood", "plastic")})
def knife(p: Params, a: Assembly) -> None:
    lh = p["length"] * p["handle_frac"]
    lb = p["length"] - lh
    hw = p["handle_half_width"]
    straight_handle(a, a.material(p["handle_material"]), 0.0, lh, hw, p["handle_style"], 5, bulge=p["bulge"])
    outline = knife_blade_outline(lh - 0.005, lb + 0.005, p["blade_height"], 0.8 * hw, p["tip_drop"])
    flat_plate(a, "blade", a.material("metal"), outline, p["blade_thickness"], 5,
               grasp_x=(lh + 0.1 * lb, lh + 0.6 * lb))


@category("spoon", ranges={"length": (0.15, 0.20), "bowl_frac": (0.28, 0.36), "bowl_width": (0.032, 0.045),
                           "bowl_depth": (0.006, 0.012), "handle_half_width": (0.005, 0.008),
                           "taper": (0.4, 0.6)},
          choices={"material": ("metal", "wood", "plastic")})
def spoon(p: Params, a: Assembly) -> None:
    lb = p["length"] * p["bowl_frac"]
    lh = p["length"] - lb
    mat = a.material(p["material"])
    straight_handle(a, mat, 0.0, lh, p["handle_half_width"], FLAT_CUTLERY_STYLE[p["material"]], HANDLE_GRASPS,
                    taper=p["taper"])
    spoon_bowl(a, "bowl", mat, lh + lb / 2 - 0.1 * lb, lb / 2, p["bowl_width"] / 2, p["bowl_depth"], 4)


@category("fork", ranges={"length": (0.17, 0.21), "head_width": (0.020, 0.028), "tine_length": (0.030, 0.042),
                          "palm_length": (0.016, 0.024), "handle_half_width": (0.005, 0.008),
                          "taper": (0.45, 0.65)},
          choices={"material": ("metal", "plastic", "wood"), "tines": ("3", "4")})
def fork(p: Params, a: Assembly) -> None:
    lh = p["length"] - p["tine_length"] - p["palm_length"]
    mat = a.material(p["material"])
    info = straight_handle(a, mat, 0.0, lh, p["handle_half_width"], FLAT_CUTLERY_STYLE[p["material"]],
                           HANDLE_GRASPS, taper=p["taper"])
    thickness = 2 * min(info.half_height, 0.003)
    neck, hw, x_palm = p["handle_half_width"] * p["taper"], p["head_width"] / 2, lh + p["palm_length"]
    palm = [(lh - 0.003, -neck), (lh - 0.003, neck), (x_palm, hw), (x_palm, -hw)]
    a.add_mesh("head", prism(palm, 0.0, thickness), mat)
    n = int(p["tines"])
    tine_w = p["head_width"] / (n + (n - 1) * FORK_TINE_GAP)
    for i in range(n):
        y = -hw + tine_w / 2 + i * tine_w * (1 + FORK_TINE_GAP)
        a.add("head", "box", (p["tine_length"] / 2, tine_w / 2, thickness / 2), mat,
              (x_palm + p["tine_length"] / 2, y, thickness / 2))
    for x in (x_palm - 0.4 * p["palm_length"], x_palm, x_palm + 0.25 * p["tine_length"],
              x_palm + 0.5 * p["tine_length"]):
        frac = min(1.0, (x - lh) / p["palm_length"])
        a.grasp("head", x, 0.0, thickness / 2, math.pi / 2, 2 * (neck + (hw - neck) * frac))
