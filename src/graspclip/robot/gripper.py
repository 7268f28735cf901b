"""The simulated parallel-jaw gripper: MJCF of a Robotiq 2F-85-like hand on an x-y-z-yaw base.

Gripper frame (the frame of :class:`graspclip.robot.transforms.GripperPose`): x is the closing
axis (the fingers move along +-x), z the approach axis pointing *out of the palm towards the
object*, y = z x x. The origin is the tool centre point (TCP): midway between the fingertips,
in the plane of the fingertips. A top-down grasp therefore has z pointing down.

The base rides on three slide joints and a yaw hinge driven by stiff position actuators (a
position-controlled arm). A mocap base would be simpler but moves by teleporting, with zero
velocity, so friction never drags a held object along: lifted objects stay on the table.
The two fingers are slide joints coupled by an equality constraint (the 2F-85's linkage keeps
them symmetric about the TCP) and driven by one position actuator whose force is capped
(``forcerange``): commanding a target beyond "closed" squeezes with exactly
:data:`GRIP_FORCE_N` per pad, whatever the object's width.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..objects.mjcf import SOLIMP as OBJECT_SOLIMP
from ..scenes import Attachment

# ---- geometry (metres) ------------------------------------------------------------------------
STROKE_M = 0.085  # maximum opening between the pads (Robotiq 2F-85)
PAD_WIDTH_M = 0.022  # pad size across the closing axis (the grasp rectangle's "height" / jaw size)
PAD_LENGTH_M = 0.038  # pad size along the approach axis, from the fingertip up
FINGER_THICKNESS_M = 0.012  # finger size along the closing axis (outside the opening)
FINGER_LENGTH_M = 0.08  # fingertip to palm: how deep the fingers reach past the palm
PALM_SIZE_M = (STROKE_M + 2 * FINGER_THICKNESS_M + 0.01, 0.05, 0.05)  # along x, y, z
WRIST_RADIUS_M, WRIST_LENGTH_M = 0.035, 0.08  # a stub of the arm, drawn (and colliding) above the palm

# ---- dynamics ---------------------------------------------------------------------------------
GRIP_FORCE_N = 80.0  # squeeze of each pad on the object (the 2F-85 grips with 20-235 N)
CLOSE_SPEED_M_S = 0.1  # finger closing speed before contact (2F-85: 20-150 mm/s)
# Joint damping that gives that speed under the full force: F = d * v. At rest (squeezing)
# damping costs nothing, so the object feels the whole force.
FINGER_DAMPING = GRIP_FORCE_N / CLOSE_SPEED_M_S
FINGER_KP = 40000.0  # N/m: with the overdrive below the force cap is reached whatever the object's width
CLOSE_OVERDRIVE_M = 0.02  # the "closed" command lies this far beyond touching fingers (10 mm per finger)
FINGER_MASS_KG = 0.08
FINGER_LIMIT_SOLREF = "0.004 1"  # a hard stop at "closed": MuJoCo's default limit lets the full force push past it
PAD_FRICTION = 1.2  # silicone-like pads (above every object material's, so nothing grips better)
PAD_CONDIM = 4  # sliding and torsional friction: a pinched handle resists twisting
PAD_TORSIONAL_FRICTION = 0.03  # m; a soft pad's contact patch resists twist (a pan held by its handle)
# Pad contacts as stiff as the robot phase's step allows (time constant = 2 steps of
# controller.ROBOT_TIMESTEP_S), with the objects' impedance. Softer, the squeeze drives the pads
# 1.5-4 mm into a light part (the lighter, the deeper), more than a 2-4 mm thin handle or blade
# lying flat is tall: the pads ride over it and close on nothing (issue 15). Damping ratio 1.5, not 1:
# critically damped, pads holding a heavy part by a round handle (a mug, a rolling pin) chatter in
# a limit cycle (opening swinging 0.8 mm, contact lost for 1 step in 25), so an object held all the
# way up could be judged not held at the last step (issue 15, n2 18 and n4-light 24).
PAD_SOLREF = "0.002 1.5"
PAD_SOLIMP = OBJECT_SOLIMP
# A higher priority makes MuJoCo use the pads' own contact parameters against any object, not
# their average with the object's (objects.mjcf: a 0.01 s time constant).
PAD_PRIORITY = 1
# Collision bits: the hand collides with the table and the objects (contype/conaffinity 1) but
# not with itself (finger vs finger, finger vs palm).
HAND_CONTYPE, HAND_CONAFFINITY = 2, 1

# ---- names ------------------------------------------------------------------------------------
PREFIX = "gripper"
BASE_BODY = f"{PREFIX}/base"
HAND_BODY = f"{PREFIX}/hand"
BASE_AXES = ("x", "y", "z", "yaw")  # base joints and actuators: f"{PREFIX}/{axis}"
LEFT_JOINT, RIGHT_JOINT = f"{PREFIX}/left/slide", f"{PREFIX}/right/slide"
FINGER_ACTUATOR = f"{PREFIX}/fingers"
FINGER_GEOM_PREFIXES = (f"{PREFIX}/left/", f"{PREFIX}/right/")
# Where the base sits at joint positions 0: far off to the side while the scene settles and is
# photographed, outside the camera's view and far enough that no light's shadow reaches the table.
PARK_POSITION = (3.0, 0.0, 0.5)
BASE_KP = 50000.0  # N/m: a 1.6 kg pot sags 0.3 mm
BASE_KV = 1000.0  # N s/m, about critical damping with the armature below
BASE_ARMATURE = 2.0  # kg of reflected inertia on each slide: keeps the stiff loop stable at 2 ms steps
YAW_KP, YAW_KV, YAW_ARMATURE = 500.0, 10.0, 0.05  # N m/rad, N m s/rad, kg m^2


@dataclass(frozen=True)
class GripperSpec:
    """What the planner needs to know about the hand (all metres)."""

    stroke: float = STROKE_M
    pad_width: float = PAD_WIDTH_M
    pad_length: float = PAD_LENGTH_M
    finger_thickness: float = FINGER_THICKNESS_M
    finger_length: float = FINGER_LENGTH_M
    palm_size: tuple[float, float, float] = PALM_SIZE_M


SPEC = GripperSpec()


def opening_to_ctrl(width_m: float) -> float:
    """Actuator command for an opening ``width_m`` between the pads (each finger moves half)."""
    return width_m / 2


def closed_ctrl() -> float:
    return -CLOSE_OVERDRIVE_M / 2


def _finger(side: str, sign: float) -> str:
    """One finger: a slide joint along ``sign`` * x (outwards), the finger link and its pad.

    At joint position q the pad's inner face sits at x = sign * q, so the opening is 2 q.
    """
    t, w = FINGER_THICKNESS_M, PAD_WIDTH_M
    link_len = FINGER_LENGTH_M - PAD_LENGTH_M
    cx = sign * t / 2
    common = f'contype="{HAND_CONTYPE}" conaffinity="{HAND_CONAFFINITY}"'
    return f"""
        <body name="{PREFIX}/{side}" gravcomp="1">
          <joint name="{PREFIX}/{side}/slide" type="slide" axis="{sign:g} 0 0" range="0 {STROKE_M / 2:.6g}"
                 limited="true" solreflimit="{FINGER_LIMIT_SOLREF}" damping="{FINGER_DAMPING:.6g}" armature="0.01"/>
          <geom name="{PREFIX}/{side}/pad" type="box" size="{t / 2:.6g} {w / 2:.6g} {PAD_LENGTH_M / 2:.6g}"
                pos="{cx:.6g} 0 {-PAD_LENGTH_M / 2:.6g}" mass="{FINGER_MASS_KG / 2:.6g}" rgba="0.15 0.15 0.15 1"
                friction="{PAD_FRICTION:g} {PAD_TORSIONAL_FRICTION:g} 0.0001" condim="{PAD_CONDIM}"
                solref="{PAD_SOLREF}" solimp="{PAD_SOLIMP}" priority="{PAD_PRIORITY}" {common}/>
          <geom name="{PREFIX}/{side}/link" type="box" size="{t / 2:.6g} {w / 2:.6g} {link_len / 2:.6g}"
                pos="{cx:.6g} 0 {-(PAD_LENGTH_M + link_len / 2):.6g}" mass="{FINGER_MASS_KG / 2:.6g}"
                rgba="0.6 0.6 0.62 1" {common}/>
        </body>"""


def gripper_attachment() -> Attachment:
    """The gripper as MJCF to compose into a scene (:meth:`SceneGenerator.generate_world`)."""
    px, py, pz = PALM_SIZE_M
    palm_z = -(FINGER_LENGTH_M + pz / 2)
    wrist_z = -(FINGER_LENGTH_M + pz + WRIST_LENGTH_M / 2)
    common = f'contype="{HAND_CONTYPE}" conaffinity="{HAND_CONAFFINITY}"'
    slides = "".join(
        f'\n      <joint name="{PREFIX}/{axis}" type="slide" axis="{vec}" armature="{BASE_ARMATURE:g}"/>'
        for axis, vec in (("x", "1 0 0"), ("y", "0 1 0"), ("z", "0 0 1")))
    # gravcomp: the arm carries the hand's own weight, so only a payload makes it sag.
    body = f"""<body name="{BASE_BODY}" pos="{' '.join(f'{v:g}' for v in PARK_POSITION)}" gravcomp="1">{slides}
      <joint name="{PREFIX}/yaw" type="hinge" axis="0 0 1" armature="{YAW_ARMATURE:g}"/>
      <geom name="{PREFIX}/wrist" type="cylinder" size="{WRIST_RADIUS_M:g} {WRIST_LENGTH_M / 2:g}"
            pos="0 0 {-wrist_z:.6g}" mass="0.5" rgba="0.55 0.57 0.6 1" {common}/>
      <body name="{HAND_BODY}" quat="0 1 0 0" gravcomp="1">
        <geom name="{PREFIX}/palm" type="box" size="{px / 2:.6g} {py / 2:.6g} {pz / 2:.6g}" pos="0 0 {palm_z:.6g}"
              mass="0.4" rgba="0.2 0.2 0.22 1" {common}/>{_finger("left", -1.0)}{_finger("right", 1.0)}
      </body>
    </body>"""
    base_actuators = "".join(
        f'\n    <position name="{PREFIX}/{axis}" joint="{PREFIX}/{axis}" kp="{BASE_KP:g}" kv="{BASE_KV:g}"/>'
        for axis in ("x", "y", "z"))
    sections = f"""<equality>
    <joint name="{PREFIX}/couple" joint1="{RIGHT_JOINT}" joint2="{LEFT_JOINT}" polycoef="0 1 0 0 0"
           solref="0.005 1"/>
  </equality>
  <actuator>{base_actuators}
    <position name="{PREFIX}/yaw" joint="{PREFIX}/yaw" kp="{YAW_KP:g}" kv="{YAW_KV:g}"/>
    <position name="{FINGER_ACTUATOR}" joint="{LEFT_JOINT}" kp="{FINGER_KP:g}" ctrllimited="true"
              ctrlrange="{closed_ctrl():.6g} {STROKE_M / 2:.6g}" forcelimited="true"
              forcerange="{-2 * GRIP_FORCE_N:g} {2 * GRIP_FORCE_N:g}"/>
  </actuator>"""
    return Attachment(body=body, sections=sections)
