"""The library in MuJoCo: models compile, names parse to parts, masses match, objects rest stably."""

import math
import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco's import picks a GL backend
mujoco = pytest.importorskip("mujoco")

from graspclip.objects import library, parse_geom_name  # noqa: E402
from graspclip.objects.mjcf import CONDIM  # noqa: E402
from graspclip.objects.preview import contact_sheet, side_by_side  # noqa: E402

LIB = library()
SETTLE_S = 1.0
# The object frame is the resting pose (objects.stability), so a settled object barely moves:
# far stricter than "does not tip over" (10 deg, within its footprint).
MAX_TILT_DEG = 1.0
MAX_DRIFT_M = 0.002


@pytest.fixture(scope="module")
def scene():
    sbs = side_by_side(LIB)
    model = mujoco.MjModel.from_xml_string(sbs.xml)
    return sbs, model


def test_geoms_named_by_part_and_assets_prefixed(scene):
    sbs, model = scene
    seen = {p: {} for p in sbs.prefixes}
    for g in range(model.ngeom):
        name = model.geom(g).name
        if name == "table":
            continue
        prefix, part, k = parse_geom_name(name)
        inst = LIB[sbs.prefixes.index(prefix)]
        assert part in inst.parts, name
        assert model.body(model.geom_bodyid[g]).name == prefix
        assert model.geom_condim[g] == CONDIM
        seen[prefix].setdefault(part, []).append(k)
    for prefix, inst in zip(sbs.prefixes, LIB):
        assert set(seen[prefix]) == set(inst.parts), prefix
        for ks in seen[prefix].values():
            assert sorted(ks) == list(range(len(ks)))  # k = 0, 1, ... per part
    for kind, count in ((mujoco.mjtObj.mjOBJ_MESH, model.nmesh), (mujoco.mjtObj.mjOBJ_MATERIAL, model.nmat)):
        names = [mujoco.mj_id2name(model, kind, i) for i in range(count)]
        assert all(n.split("/")[0] in sbs.prefixes for n in names)


def test_mass_and_mesh_placement_match_mujoco(scene):
    sbs, model = scene
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for prefix, inst, pos in zip(sbs.prefixes, LIB, sbs.positions):
        body = model.body(prefix)
        assert body.mass[0] == pytest.approx(inst.mass, rel=1e-3), prefix
        assert 0.001 < inst.mass < 5.0
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body.id]
        for g, piece in zip(geoms, inst.pieces):
            if piece.kind != "mesh":
                continue
            m = model.geom_dataid[g]
            verts = model.mesh_vert[model.mesh_vertadr[m]:model.mesh_vertadr[m] + model.mesh_vertnum[m]]
            world = verts @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
            lo, hi = piece.bounds()
            offset = np.array([pos[0], pos[1], 0.0])
            assert world.min(axis=0) == pytest.approx(lo + offset, abs=1e-5), model.geom(g).name
            assert world.max(axis=0) == pytest.approx(hi + offset, abs=1e-5), model.geom(g).name


def test_objects_rest_stably_on_the_table(scene):
    sbs, model = scene
    data = mujoco.MjData(model)
    for _ in range(int(SETTLE_S / model.opt.timestep)):
        mujoco.mj_step(model, data)
    for prefix, inst, pos in zip(sbs.prefixes, LIB, sbs.positions):
        body = model.body(prefix).id
        up = data.xmat[body].reshape(3, 3)[:, 2]
        tilt = math.degrees(math.acos(np.clip(up[2], -1, 1)))
        assert tilt < MAX_TILT_DEG, f"{prefix} tipped {tilt:.1f} deg"
        drift = np.linalg.norm(data.xpos[body][:2] - pos)
        assert drift < MAX_DRIFT_M, f"{prefix} slid {drift:.4f} m"
        assert abs(data.xpos[body][2]) < 0.01, f"{prefix} sank or floats: z = {data.xpos[body][2]:.3f}"
        assert np.linalg.norm(data.cvel[body]) < 0.05, f"{prefix} is still moving"


@pytest.mark.slow
def test_contact_sheet_renders(tmp_path):
    from PIL import Image

    path = contact_sheet(tmp_path / "sheet.png", LIB[:4], cell=64, cols=2, settle_s=0.0)
    img = np.asarray(Image.open(path).convert("RGB"))
    assert img.shape == (128, 128, 3)
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 20  # objects and grasps, not a blank table
