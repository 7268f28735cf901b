"""Shared part builders: each adds a part's pieces to an Assembly and places the grasps it affords.

Categories are composed from these (a knife is a handle plus a flat blade, a mug a wall, a disc
and a loop handle); only their proportions, which live in each category's parameter ranges, differ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .assembly import ACROSS_X, Assembly
from .geometry import rot_z
from .materials import Material
from .meshes import bowl_cap, loft_x, outline_span, prism, wall_segment

# Handle cross-sections: polygon sides (a multiple of 4, so the flats sit at +-y and +-z exactly)
# and height / width ratio.
HANDLE_STYLES: dict[str, tuple[int, float]] = {
    "round": (16, 1.0),
    "oval": (12, 0.7),
    "flat": (4, 0.45),
    "faceted": (8, 1.0),
}
WALL_SEGMENTS = 20  # pieces in a round wall: smooth enough seen from above, cheap to collide
ARC_SEGMENTS = 8  # capsules in a loop handle


@dataclass(frozen=True)
class HandleInfo:
    z_centre: float  # height of the handle's axis
    half_height: float  # largest half height (z)


def straight_handle(a: Assembly, mat: Material, x0: float, x1: float, half_width: float, style: str,
                    n_grasps: int, taper: float = 1.0, bulge: float = 0.0, y: float = 0.0,
                    part: str = "handle", z_bottom: float = 0.0, grasp_to: float | None = None) -> HandleInfo:
    """A handle along x from the butt ``x0`` to ``x1`` where the working part joins, lying on z_bottom.

    ``taper`` scales the width at x1, ``bulge`` widens the middle (a palm swell); grasps run from
    x0 to ``grasp_to`` (default x1), e.g. stopping short of a head the handle runs into.
    """
    if style not in HANDLE_STYLES:
        raise ValueError(f"unknown handle style {style!r}; known: {sorted(HANDLE_STYLES)}")
    sides, ratio = HANDLE_STYLES[style]
    xs = (x0, (x0 + x1) / 2, x1)
    hws = (half_width, half_width * (1 + bulge) * (1 + taper) / 2, half_width * taper)
    hh_max = max(hws) * ratio
    zc = z_bottom + hh_max
    mesh = loft_x([(x, hw, hw * ratio) for x, hw in zip(xs, hws)], sides, z_centre=zc)
    a.add_mesh(part, mesh, mat, (0.0, y, 0.0))

    def width_at(x: float) -> float:
        return 2 * float(np.interp(x, xs, hws))

    a.grasps_along(part, (x0, y), (x1 if grasp_to is None else grasp_to, y), n_grasps, width_at, zc)
    return HandleInfo(zc, hh_max)


def flat_plate(a: Assembly, part: str, mat: Material, outline: Sequence[tuple[float, float]],
               thickness: float, n_grasps: int, grasp_x: tuple[float, float] | None = None,
               z_bottom: float = 0.0) -> None:
    """A flat convex plate (blade, spatula head) lying on z_bottom, grasped across (along y).

    Grasps are centred on the plate's width at each abscissa in ``grasp_x`` (default: the
    middle 70 % of its length).
    """
    a.add_mesh(part, prism(outline, z_bottom, z_bottom + thickness), mat)
    xs = [p[0] for p in outline]
    lo, hi = grasp_x if grasp_x is not None else (min(xs) + 0.15 * (max(xs) - min(xs)),
                                                  max(xs) - 0.15 * (max(xs) - min(xs)))
    for x in np.linspace(lo, hi, n_grasps):
        y0, y1 = outline_span(outline, x)
        a.grasp(part, x, (y0 + y1) / 2, z_bottom + thickness / 2, ACROSS_X, y1 - y0)


def spoon_bowl(a: Assembly, part: str, mat: Material, cx: float, half_x: float, half_y: float,
               depth: float, n_grasps: int) -> None:
    """A shallow elliptical bowl centred at x = cx, lowest point on the table, grasped across."""
    a.add_mesh(part, bowl_cap(half_x, half_y, depth), mat, (cx, 0.0, 0.0))
    for dx in np.linspace(-0.5 * half_x, 0.5 * half_x, n_grasps):
        extent = 2 * half_y * math.sqrt(1 - (dx / half_x) ** 2)
        a.grasp(part, cx + dx, 0.0, depth * 0.6, ACROSS_X, extent)


def round_wall(a: Assembly, part: str, mat: Material, r_bottom: float, r_top: float, z0: float, z1: float,
               thickness: float, segments: int = WALL_SEGMENTS, centre=(0.0, 0.0)) -> None:
    """A round (possibly flared) open wall from convex segments, one mesh shared by all of them."""
    half = math.pi / segments
    # Outer radii are pushed out so the polygon's flats, not its corners, lie on the nominal circle.
    k = 1 / math.cos(half)
    mesh = wall_segment(r_bottom * k, r_top * k, z0, z1, thickness, half)
    for i in range(segments):
        a.add_mesh(part, mesh, mat, (centre[0], centre[1], 0.0), rot_z(2 * half * i))


def disc(a: Assembly, part: str, mat: Material, radius: float, z0: float, thickness: float,
         centre=(0.0, 0.0)) -> None:
    a.add(part, "cylinder", (radius, thickness / 2), mat, (centre[0], centre[1], z0 + thickness / 2))


def arc_points(cx: float, cz: float, rx: float, rz: float, psi0: float, psi1: float,
               n: int = ARC_SEGMENTS, y: float = 0.0) -> np.ndarray:
    """Points of an elliptical arc in the xz plane: (cx + rx cos psi, y, cz + rz sin psi)."""
    psi = np.linspace(psi0, psi1, n + 1)
    return np.stack([cx + rx * np.cos(psi), np.full_like(psi, y), cz + rz * np.sin(psi)], axis=1)


def loop_handle(a: Assembly, mat: Material, x_attach: float, z_low: float, z_high: float, reach: float,
                radius: float, n_grasps: int, direction: float = 1.0, part: str = "handle") -> None:
    """A D-shaped loop handle in the xz plane, from a wall at ``x_attach`` outwards along ``direction`` (+-1).

    Grasps close across the loop (along y) on its upper half, where a top-down gripper reaches it,
    from the outermost point inwards (not next to the wall, where the fingers would hit it).
    """
    cz, rz = (z_low + z_high) / 2, (z_high - z_low) / 2
    pts = arc_points(x_attach, cz, direction * reach, rz, -math.pi / 2, math.pi / 2)
    a.capsule_chain(part, pts, radius, mat)
    for psi in np.linspace(0.0, math.pi / 3, n_grasps):
        a.grasp(part, x_attach + direction * reach * math.cos(psi), 0.0, cz + rz * math.sin(psi),
                ACROSS_X, 2 * radius)


def tuft_grid(a: Assembly, part: str, mat: Material, x0: float, x1: float, half_width: float, z0: float,
              length: float, radius: float, rows: int, cols: int) -> None:
    """Bristle tufts: a rows x cols grid of upright cylinders standing on z0 (a toothbrush head)."""
    for x in np.linspace(x0, x1, cols):
        for y in np.linspace(-half_width, half_width, rows):
            a.add(part, "cylinder", (radius, length / 2), mat, (x, y, z0 + length / 2))
