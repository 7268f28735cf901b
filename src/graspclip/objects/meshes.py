"""Procedural convex meshes: lofts, revolutions, prisms, bowls and wall segments.

MuJoCo collides with (and, given only vertices, renders) the convex hull of a mesh, so every
generator here produces a convex point set; concave objects are built from several of them.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .geometry import Mesh

DEFAULT_SIDES = 16


def polygon_angles(sides: int) -> np.ndarray:
    """Vertex angles of a regular polygon with a flat facet at the bottom (-z or -y), so prisms do not roll."""
    return -math.pi / 2 + math.pi / sides + 2 * math.pi * np.arange(sides) / sides


def flat_radius(sides: int) -> float:
    """Circumradius of a polygon whose flats are at distance 1 (it encloses the unit circle)."""
    return 1.0 / math.cos(math.pi / sides)


def loft_x(sections: Sequence[tuple[float, float, float]], sides: int = DEFAULT_SIDES, z_centre: float = 0.0) -> Mesh:
    """Cross-sections ``(x, half_width_y, half_height_z)`` along +x, each a polygon around (y=0, z=z_centre).

    The polygon's flats (not corners) touch the ellipse of the given half sizes, so a 4-sided loft is a
    tapered box with exactly those half sizes.
    """
    ang, k = polygon_angles(sides), flat_radius(sides)
    pts = [(x, k * hw * math.cos(a), z_centre + k * hh * math.sin(a))
           for x, hw, hh in sections for a in ang]
    return Mesh(pts)


def revolve_z(profile: Sequence[tuple[float, float]], sides: int = DEFAULT_SIDES) -> Mesh:
    """A solid of revolution about +z from ``(z, radius)`` pairs (radius 0 allowed at the ends)."""
    ang = polygon_angles(sides)
    pts = []
    for z, r in profile:
        pts += [(0.0, 0.0, z)] if r <= 0 else [(r * math.cos(a), r * math.sin(a), z) for a in ang]
    return Mesh(pts)


def prism(outline: Sequence[tuple[float, float]], z0: float, z1: float) -> Mesh:
    """The outline (x, y) extruded from z0 to z1 (the outline's convex hull, in effect)."""
    return Mesh([(x, y, z) for z in (z0, z1) for x, y in outline])


def bowl_cap(half_x: float, half_y: float, depth: float, rings: int = 5, sides: int = DEFAULT_SIDES) -> Mesh:
    """The lower half of an ellipsoid, flat top at z = depth and lowest point at z = 0 (a spoon bowl)."""
    pts = [(0.0, 0.0, 0.0)]
    for i in range(1, rings + 1):
        phi = (math.pi / 2) * i / rings  # 0 at the bottom, pi/2 at the rim
        rx, ry, z = half_x * math.sin(phi), half_y * math.sin(phi), depth * (1 - math.cos(phi))
        pts += [(rx * math.cos(a), ry * math.sin(a), z) for a in polygon_angles(sides)]
    return Mesh(pts)


def wall_segment(r_bottom: float, r_top: float, z0: float, z1: float, thickness: float, half_angle: float) -> Mesh:
    """One segment of a (possibly flared) round wall, centred on azimuth 0; rotate copies about z for a ring.

    The segment spans azimuths [-half_angle, half_angle]; its inner face is ``thickness`` inside the
    outer radii, so neighbours meet without gaps.
    """
    pts = []
    for z, r in ((z0, r_bottom), (z1, r_top)):
        for rr in (r, r - thickness):
            pts += [(rr * math.cos(a), rr * math.sin(a), z) for a in (-half_angle, half_angle)]
    return Mesh(pts)


def outline_span(outline: Sequence[tuple[float, float]], x: float) -> tuple[float, float]:
    """(y_min, y_max) of a convex outline at abscissa ``x`` (where a grasp across it must close)."""
    pts = np.asarray(outline, float)
    ys = []
    for (xa, ya), (xb, yb) in zip(pts, np.roll(pts, -1, axis=0)):
        if min(xa, xb) <= x <= max(xa, xb) and xa != xb:
            ys.append(ya + (yb - ya) * (x - xa) / (xb - xa))
    if not ys:
        raise ValueError(f"x = {x} is outside the outline")
    return min(ys), max(ys)
