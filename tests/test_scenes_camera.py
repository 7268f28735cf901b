"""Camera model vs the renderer, placement and textures of graspclip.scenes (no object library needed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from graspclip.scenes.camera import (backproject_heights, extrinsics_matrix, intrinsics_matrix, project,
                                     sample_camera_pose)
from graspclip.scenes.compose import CAMERA_NAME, TABLE_GEOM_NAME, compose_world
from graspclip.scenes.config import SceneConfig
from graspclip.scenes.placement import place_heavy, place_light
from graspclip.scenes.render import SceneRenderer
from graspclip.scenes.scene import Scene
from graspclip.scenes.textures import TABLE_TEXTURE_KINDS, table_texture

SPHERE_RADIUS = 0.004
N_SPHERES = 6


@pytest.fixture(scope="module")
def renderer():
    r = SceneRenderer(320, 320)
    yield r
    r.close()


def _sphere_world(seed: int, points: np.ndarray, config: SceneConfig):
    rng = np.random.default_rng(seed)
    bodies = "".join(
        f'<body name="s{i}" pos="{p[0]} {p[1]} {p[2]}"><geom name="s{i}" type="sphere" size="{SPHERE_RADIUS}" '
        f'rgba="1 0 0 1" contype="0" conaffinity="0"/></body>' for i, p in enumerate(points))
    world = compose_world(rng, config, sample_camera_pose(rng, config), [("", bodies)])
    model = mujoco.MjModel.from_xml_string(world.xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, CAMERA_NAME)
    k = intrinsics_matrix(float(model.cam_fovy[cam]), config.image_size, config.image_size)
    t = extrinsics_matrix(data.cam_xpos[cam], data.cam_xmat[cam])
    return model, data, cam, k, t


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_projection_lands_on_the_rendered_sphere(renderer, seed):
    config = SceneConfig()
    rng = np.random.default_rng(100 + seed)
    points = np.c_[rng.uniform(-0.2, 0.2, (N_SPHERES, 2)), rng.uniform(0.0, 0.15, N_SPHERES)]  # all in view
    model, data, cam, k, t = _sphere_world(seed, points, config)
    renderer.load(model)
    rgb, depth, geom_ids = renderer.render(data, cam)
    uv, z = project(points, k, t)
    for i in range(N_SPHERES):
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"s{i}")
        rows, cols = np.nonzero(geom_ids == g)
        assert len(rows) >= 4, "sphere not rendered"
        centroid = np.array([cols.mean() + 0.5, rows.mean() + 0.5])  # pixel centres
        assert np.linalg.norm(uv[i] - centroid) <= 1.0
        # The segmentation agrees with the colour image: the sphere's pixels are red.
        assert (rgb[rows, cols, 0].astype(int) - rgb[rows, cols, 1]).mean() > 60
        # The depth at the projected pixel is the sphere's near surface.
        assert depth[int(uv[i, 1]), int(uv[i, 0])] == pytest.approx(z[i] - SPHERE_RADIUS, abs=2e-3)
    table = geom_ids == mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, TABLE_GEOM_NAME)
    heights = backproject_heights(depth, k, t)
    assert table.mean() > 0.95
    assert np.abs(heights[table]).max() < 2e-3  # the table top is z = 0 everywhere in view


def test_unjittered_camera_axes_match_the_angle_convention():
    # World +x is image right and world +y image up, so CCW yaw from above is CCW on screen.
    config = SceneConfig(camera_pos_jitter_m=0, camera_tilt_jitter_deg=0, camera_roll_jitter_deg=0)
    pose = sample_camera_pose(np.random.default_rng(0), config)
    k = intrinsics_matrix(config.fovy_deg, 320, 320)
    t = extrinsics_matrix(pose.position, pose.rotation)
    uv, z = project(np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]]), k, t)
    assert np.allclose(uv[0], [160, 160])
    assert uv[1, 0] > 160 and abs(uv[1, 1] - 160) < 1e-9
    assert uv[2, 1] < 160 and abs(uv[2, 0] - 160) < 1e-9
    assert np.allclose(z, config.camera_height_m)
    # The workspace edge (0.3 m) lands on the image edge.
    assert project(np.array([[0.3, 0, 0]]), k, t)[0][0, 0] == pytest.approx(320, abs=1e-6)


def test_camera_jitter_stays_small_and_keeps_the_table_centre_in_view():
    config = SceneConfig()
    for seed in range(20):
        pose = sample_camera_pose(np.random.default_rng(seed), config)
        optical_axis = -pose.rotation[:, 2]
        tilt = math.degrees(math.acos(-optical_axis[2]))
        assert tilt <= config.camera_tilt_jitter_deg + 1e-9
        distance = np.linalg.norm(pose.position)
        assert distance == pytest.approx(config.camera_height_m, abs=2 * config.camera_pos_jitter_m)
        # Where the optical axis meets the table: within the position jitter of the table centre.
        hit = pose.position + optical_axis * (-pose.position[2] / optical_axis[2])
        assert np.linalg.norm(hit[:2]) <= 2 * config.camera_pos_jitter_m


def _footprints(poses, extents):
    """(polygon, AABB half sizes) of each spawned footprint, from the pose's yaw (shapely)."""
    from shapely.geometry import Polygon

    out = []
    for p, (hx, hy, _) in zip(poses, extents):
        w, _, _, z = p.quaternion
        yaw = 2 * math.atan2(z, w)
        c, s = math.cos(yaw), math.sin(yaw)
        corners = [(p.position[0] + c * u - s * v, p.position[1] + s * u + c * v)
                   for u, v in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))]
        out.append((Polygon(corners), (abs(c) * hx + abs(s) * hy, abs(s) * hx + abs(c) * hy)))
    return out


def test_light_placement_is_upright_apart_and_inside_the_workspace():
    config = SceneConfig()
    extents = [(0.12, 0.012, 0.01), (0.05, 0.04, 0.05), (0.08, 0.02, 0.008), (0.1, 0.015, 0.01), (0.06, 0.06, 0.04),
               (0.15, 0.02, 0.01)]
    for seed in range(10):
        poses = place_light(np.random.default_rng(seed), extents, config)
        prints = _footprints(poses, extents)
        for i, (poly, (ex, ey)) in enumerate(prints):
            x, y = poses[i].position[:2]
            # Even the object's top stays in view (perspective shrinks the view higher up).
            half = config.workspace_m / 2 * (1 - 2 * extents[i][2] / config.camera_height_m)
            assert abs(x) + ex <= half + 1e-9 and abs(y) + ey <= half + 1e-9
            assert poses[i].position[2] == pytest.approx(config.drop_height_m)
            assert abs(poses[i].quaternion[1]) < 1e-12 and abs(poses[i].quaternion[2]) < 1e-12  # yaw only
            for other, _ in prints[i + 1:]:
                assert poly.distance(other) >= config.light_gap_m - 1e-9


def test_heavy_placement_piles_objects_up():
    config = SceneConfig()
    extents = [(0.12, 0.012, 0.01), (0.05, 0.04, 0.05), (0.08, 0.02, 0.008), (0.1, 0.015, 0.01), (0.06, 0.06, 0.04)]
    stacked = 0
    for seed in range(10):
        poses = place_heavy(np.random.default_rng(seed), extents, [False, True, False, False, True], config)
        heights = sorted(p.position[2] for p in poses)
        stacked += heights[-1] > 0.03  # something starts above another object
    assert stacked >= 8


@pytest.mark.parametrize("kind", TABLE_TEXTURE_KINDS)
def test_table_textures_are_random_and_tile(kind):
    a = table_texture(np.random.default_rng(0), kind)
    b = table_texture(np.random.default_rng(1), kind)
    assert a.shape == (256, 256, 3) and a.dtype == np.uint8
    assert not np.array_equal(a, b)
    if kind in ("wood", "gradient"):  # smooth patterns: opposite edges match, so no seams
        step = np.abs(a[0].astype(int) - a[-1]).mean()
        inner = np.abs(a[1].astype(int) - a[0]).mean()
        assert step < inner + 8


def test_config_round_trips_and_rejects_unknown_keys():
    config = SceneConfig(image_size=160, shadows=False)
    assert SceneConfig.from_dict(config.to_dict()) == config
    with pytest.raises(ValueError):
        SceneConfig.from_dict({"image_size": 160, "bogus": 1})
    assert config.fovy_deg == pytest.approx(math.degrees(2 * math.atan(0.3 / 0.8)))


def test_scene_metadata_round_trip_is_json_safe():
    import json

    scene = Scene(seed=3, clutter="heavy", config=SceneConfig(), intrinsics=np.eye(3), extrinsics=np.eye(4),
                  objects=[], part_names=("handle", "blade"))
    d = json.loads(json.dumps(scene.to_dict()))
    back = Scene.from_dict(d)
    assert back.to_dict() == scene.to_dict() and back.rgb is None
