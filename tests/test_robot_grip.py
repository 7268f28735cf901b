"""The simulated pads pinch thin parts lying flat on the table and hold heavy parts by round handles
(issue 15): hand-made worlds of a table, one object and the gripper.

With soft pad contacts the squeeze drove the pads 1.5-4 mm into a light part, more than a 2-4 mm
handle or blade is tall, so the pads rode over it and closed on nothing (trials n1 20, n2 25/30/44,
n4-light 37 of results/sim_trials.jsonl). With critically damped pad contacts the pads holding a
heavy part by a round handle chattered, losing contact now and then, so a held mug or rolling pin
could be judged not held (n2 18, n4-light 24)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from scipy.spatial.transform import Rotation  # noqa: E402

from graspclip.objects.meshes import loft_x  # noqa: E402
from graspclip.objects.mjcf import CONDIM, SOLIMP, SOLREF  # noqa: E402
from graspclip.robot import controller  # noqa: E402
from graspclip.robot.controller import HOLD_TIME_S, ROBOT_TIMESTEP_S, SimRobot  # noqa: E402
from graspclip.robot.gripper import SPEC, gripper_attachment  # noqa: E402
from graspclip.robot.planner import GraspPlan  # noqa: E402
from graspclip.robot.transforms import PREGRASP_OFFSET_M, GripperPose, top_down_rotation  # noqa: E402

PLATE_WIDTH_M, PLATE_LENGTH_M = 0.010, 0.16
OPENING_M = 0.03


def _world(vertices: np.ndarray, density: float, extra: str = "") -> SimpleNamespace:
    """Table, one object (a convex mesh handle, like the library's handles and blades, plus any
    ``extra`` geoms) and the parked gripper, in the scenes' naming (``table``, ``obj0/{part}/k``); settled."""
    vertex = " ".join(f"{v:.6g}" for v in np.asarray(vertices).ravel())
    common = f'friction="0.6 0.01 0.0001" condim="{CONDIM}" solref="{SOLREF}" solimp="{SOLIMP}"'
    hand = gripper_attachment()
    xml = f"""<mujoco>
  <option timestep="0.004" integrator="implicitfast"/>
  <asset><mesh name="handle" vertex="{vertex}"/>{hand.assets}</asset>
  <worldbody>
    <geom name="table" type="box" size="0.6 0.6 0.02" pos="0 0 -0.02"/>
    <body name="obj0"><freejoint/>
      <geom name="obj0/handle/0" type="mesh" mesh="handle" density="{density:g}" {common}/>{extra.format(common=common)}
    </body>
    {hand.body}
  </worldbody>
  {hand.sections}
</mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, 50)
    return SimpleNamespace(model=model, data=data)


def _plate_world(thickness: float, density: float) -> SimpleNamespace:
    """A plate along x at the origin."""
    hx, hy, t = PLATE_LENGTH_M / 2, PLATE_WIDTH_M / 2, thickness
    return _world([(sx * hx, sy * hy, z) for sx in (-1, 1) for sy in (-1, 1) for z in (0, t)], density)


def _across_x(tip: float, opening: float, centre: float, top: float) -> GraspPlan:
    """Closing across a part along x at the origin (yaw 90 deg), fingertips at ``tip``."""
    yaw = math.pi / 2
    rot = top_down_rotation(yaw)
    x, y, z, w = Rotation.from_matrix(rot).as_quat()
    tcp = np.array([0.0, 0.0, tip])
    pose = GripperPose(tcp, np.array([w, x, y, z]), yaw, opening, tcp - PREGRASP_OFFSET_M * rot[:, 2], opening)
    return GraspPlan(pose, tip, centre, top, 0.0)


def _across_the_plate(thickness: float) -> GraspPlan:
    """Fingertips on the table, as the planner puts them."""
    return _across_x(0.0, OPENING_M, thickness / 2, thickness)


@pytest.mark.parametrize("thickness, density", [(0.0018, 7850.0),  # a steel blade (knife_03: 1.8 mm)
                                                (0.003, 1050.0)],  # a light plastic handle (spoon_01: 4.5 mm, 10 g)
                         ids=["steel-1.8mm", "plastic-3mm"])
def test_pads_pinch_a_thin_plate_lying_flat(thickness, density):
    world = _plate_world(thickness, density)
    robot = SimRobot(world, 1)
    done = robot.execute(_across_the_plate(thickness))
    assert done.held == (0,) and done.touched_parts[0] == ("handle",), done
    assert done.rise_m[0] > 0.14  # lifted with the hand (0.15 m), not dragged or tilted out


@pytest.mark.parametrize("radius, density, load_kg, offset", [(0.012, 700.0, 0.3, 0.10),  # rolling_pin_01's handle
                                                             (0.006, 1050.0, 0.3, 0.08)],  # a mug's handle
                         ids=["round-24mm", "round-12mm"])
def test_pads_hold_a_heavy_part_by_a_round_handle_without_chatter(monkeypatch, radius, density, load_kg, offset):
    """A round handle (straight_handle's 16-sided "round" loft with its palm swell) with a heavy body
    beside it (a roller, a mug's body), pinched across the swell and lifted: the pads stay on the
    handle at every step of the hold. Critically damped pad contacts chattered here (1 step in
    25-80 without contact, the opening swinging 1 mm)."""
    swell = 1.15 * radius
    mesh = loft_x([(-0.04, radius, radius), (0.0, swell, swell), (0.04, radius, radius)], 16, z_centre=swell)
    body = (f'<geom name="obj0/body/0" type="box" size="0.03 0.03 {swell:.6g}" pos="{offset:g} 0 {swell:.6g}" '
            f'mass="{load_kg:g}" {{common}}/>')
    world = _world(mesh.vertices, density, body)
    robot = SimRobot(world, 1)
    m, d = world.model, world.data
    pads = {m.geom("gripper/left/pad").id, m.geom("gripper/right/pad").id}
    steps = []  # (time, pad contacts, opening) at every step

    def frame(t: float) -> None:
        touching = sum(1 for c in d.contact[:d.ncon] if c.geom1 in pads or c.geom2 in pads)
        steps.append((t, touching, sum(d.qpos[q] for q in robot._fingers_qpos)))

    monkeypatch.setattr(controller, "FRAME_PERIOD_S", ROBOT_TIMESTEP_S)
    done = robot.execute(_across_x(max(0.0, swell - SPEC.pad_length / 2), 2 * swell + 0.02, swell, 2 * swell), frame)
    assert done.held == (0,) and "handle" in done.touched_parts[0], done
    hold = np.array([s for s in steps if s[0] > steps[-1][0] - HOLD_TIME_S])
    assert np.all(hold[:, 1] > 0), f"{int(np.sum(hold[:, 1] == 0))} of {len(hold)} hold steps without pad contact"
    assert np.ptp(hold[:, 2]) < 1e-4  # the opening rests
