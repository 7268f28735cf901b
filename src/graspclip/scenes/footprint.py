"""Top-view footprints of objects (the table area they cover) and their rasterisation.

The half-extent rectangle of a pan (a round body with a long handle) or a hammer (a T) covers
far more table than the object does, which makes light-clutter scenes with 5-6 objects hard to
lay out without overlaps. The footprint here is the union of the objects' geoms projected onto
the table, read from a standalone compile of the instance's own MJCF (so it needs nothing but
the documented ``inst.mjcf``), and cached per instance.
"""

from __future__ import annotations

import math

import numpy as np

FOOTPRINT_PREFIX = "fp"  # name prefix for the standalone compile
SIMPLIFY_M = 0.001  # outline tolerance: far below the placement grid, and fewer vertices to rotate
BUFFER_SEGMENTS = 2  # segments per quarter circle when growing the outline (rounded corners)
_BOX_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


def instance_footprint(inst):
    """A shapely (Multi)Polygon, object frame metres: the union of the geoms' top-view hulls."""
    import mujoco
    from shapely.geometry import MultiPoint
    from shapely.ops import unary_union

    assets, body = inst.mjcf(FOOTPRINT_PREFIX)
    model = mujoco.MjModel.from_xml_string(f"<mujoco><asset>{assets}</asset><worldbody>{body}</worldbody></mujoco>")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, FOOTPRINT_PREFIX)
    # Geom poses relative to the object's body frame (its MJCF may give the body a pose).
    body_rot = data.xmat[root].reshape(3, 3)
    body_pos = data.xpos[root]
    hulls = []
    for g in range(model.ngeom):
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        corners_geom = centre + _BOX_CORNERS * half
        world = corners_geom @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
        local = (world - body_pos) @ body_rot
        hulls.append(MultiPoint(local[:, :2]).convex_hull)
    return unary_union(hulls).simplify(SIMPLIFY_M)


def rectangle_footprint(hx: float, hy: float):
    from shapely.geometry import box

    return box(-hx, -hy, hx, hy)


def rasterize(footprint, yaw: float, cell: float, grow: float) -> np.ndarray:
    """Boolean mask of ``footprint`` turned by ``yaw`` and grown by ``grow`` metres, on ``cell``-sized
    cells, odd-sized with the object origin at the centre cell; rows run along +y, columns +x."""
    import shapely
    from shapely import affinity

    shape = affinity.rotate(footprint, math.degrees(yaw), origin=(0, 0)).buffer(grow, quad_segs=BUFFER_SEGMENTS)
    x0, y0, x1, y1 = shape.bounds
    reach = max(abs(x0), abs(x1), abs(y0), abs(y1))
    n = int(math.ceil(reach / cell))
    offsets = np.arange(-n, n + 1) * cell
    xs, ys = np.meshgrid(offsets, offsets)  # ys varies along rows
    return shapely.contains_xy(shape, xs, ys)
