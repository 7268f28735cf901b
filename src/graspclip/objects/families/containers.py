"""Containers standing upright: mug (more to come)."""

from __future__ import annotations

import math

import numpy as np

from ..assembly import Assembly
from ..model import GRIPPER_STROKE, MIN_JAW_CLEARANCE
from ..parts import disc, loop_handle, round_wall
from ..registry import Params, category

RIM_PINCH_DEPTH = 0.01  # m below the rim where a pinch closes on the wall
BOTTOM_WALL_RATIO = 1.5  # bottoms are a little thicker than walls
HANDLE_CLEAR_AZIMUTH = math.pi / 4  # pinches stay this far (rad) from a handle's direction


def fits_across(extent: float) -> bool:
    return extent <= GRIPPER_STROKE - MIN_JAW_CLEARANCE


def body_grasps(a: Assembly, part: str, r_mid: float, r_top: float, height: float, wall: float,
                n: int, handle_azimuths: tuple[float, ...] = ()) -> None:
    """Grasps on a round open body: across the whole body at mid-height where it fits the stroke,
    otherwise pinching the wall just below the rim, away from any handle."""
    if fits_across(2 * r_mid):
        for theta in np.linspace(math.pi / 4, 3 * math.pi / 4, n):
            a.grasp(part, 0.0, 0.0, height / 2, theta, 2 * r_mid)
        return
    azimuths = [az for az in np.linspace(0, 2 * math.pi, 4 * n, endpoint=False)
                if all(abs(math.remainder(az - h, 2 * math.pi)) >= HANDLE_CLEAR_AZIMUTH for h in handle_azimuths)]
    step = max(1, len(azimuths) // n)
    a.ring_pinches(part, r_top - wall / 2, height - RIM_PINCH_DEPTH, wall, azimuths[::step][:n])


@category("mug", ranges={"diameter": (0.07, 0.09), "height": (0.09, 0.11), "wall": (0.004, 0.006),
                         "flare": (0.0, 0.12), "handle_reach": (0.025, 0.035), "handle_radius": (0.005, 0.007),
                         "handle_span": (0.55, 0.75)},
          choices={"material": ("ceramic", "ceramic", "plastic", "glass")})
def mug(p: Params, a: Assembly) -> None:
    r, h, wall = p["diameter"] / 2, p["height"], p["wall"]
    r_top = r * (1 + p["flare"])
    mat = a.material(p["material"])
    disc(a, "body", mat, r, 0.0, BOTTOM_WALL_RATIO * wall)
    round_wall(a, "body", mat, r, r_top, 0.0, h, wall)
    zc, half = 0.55 * h, p["handle_span"] * h / 2
    r_attach = r + (r_top - r) * zc / h - p["handle_radius"]
    loop_handle(a, mat, r_attach, zc - half, zc + half, p["handle_reach"], p["handle_radius"], 4)
    body_grasps(a, "body", (r + r_top) / 2, r_top, h, wall, 6, handle_azimuths=(0.0,))
