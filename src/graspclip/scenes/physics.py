"""Drop and settle: set the spawn poses, step until every body is (nearly) still, read the poses."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .placement import SpawnPose

STEPS_PER_CHECK = 5  # velocities are checked every few steps: checking is cheap but not free


@dataclass(frozen=True)
class BodyState:
    position: np.ndarray  # (3,)
    quaternion: np.ndarray  # (4,) w x y z
    tilt_deg: float  # angle between the body z-axis and world z


@dataclass(frozen=True)
class SettleResult:
    steps: int
    settled: bool  # False if the time limit came first (the scene is used anyway)
    bodies: list[BodyState]


def free_joint_qpos_address(model, body_id: int) -> int:
    import mujoco

    jnt = int(model.body_jntadr[body_id])
    if jnt < 0 or model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
        raise ValueError(f"body {body_id} has no free joint; scene objects must be free bodies")
    return int(model.jnt_qposadr[jnt])


def body_states(model, data, body_ids: Sequence[int]) -> list[BodyState]:
    states = []
    for b in body_ids:
        z_axis_z = float(data.xmat[b].reshape(3, 3)[2, 2])
        tilt = math.degrees(math.acos(min(1.0, max(-1.0, z_axis_z))))
        states.append(BodyState(data.xpos[b].copy(), data.xquat[b].copy(), tilt))
    return states


def _dof_address(model, body_id: int) -> int:
    return int(model.jnt_dofadr[int(model.body_jntadr[body_id])])


def drop_and_settle(model, data, body_ids: Sequence[int], poses: Sequence[SpawnPose], max_time: float,
                    min_time: float, speed: float, radii: Sequence[float]) -> SettleResult:
    """Place each body at its spawn pose (at rest) and simulate for at most ``max_time`` seconds.

    Stops early once no point of any body moves faster than ``speed`` m/s, bounded by
    ``|v| + |w| * radius`` with the body's ``radii`` (so a long tool turning slowly counts as
    moving, a small one not), but not before ``min_time``: bodies spawned at rest are "still"
    before they have fallen.
    """
    import mujoco

    mujoco.mj_resetData(model, data)
    dofs = []
    for b, pose in zip(body_ids, poses):
        adr = free_joint_qpos_address(model, b)
        data.qpos[adr:adr + 3] = pose.position
        data.qpos[adr + 3:adr + 7] = pose.quaternion / np.linalg.norm(pose.quaternion)
        dofs.append(_dof_address(model, b))
    data.qvel[:] = 0.0
    # Free joint velocities: 3 linear then 3 angular per body.
    lin = np.array([[d, d + 1, d + 2] for d in dofs], int).reshape(-1, 3)
    ang = lin + 3
    radius = np.asarray(radii, float)
    max_steps = int(round(max_time / model.opt.timestep))
    min_steps = int(round(min_time / model.opt.timestep))
    steps, settled = 0, False
    while steps < max_steps:
        n = min(STEPS_PER_CHECK, max_steps - steps)
        mujoco.mj_step(model, data, nstep=n)
        steps += n
        if steps >= min_steps and (len(dofs) == 0 or float(np.max(
                np.linalg.norm(data.qvel[lin], axis=1) + np.linalg.norm(data.qvel[ang], axis=1) * radius)) < speed):
            settled = True
            break
    mujoco.mj_forward(model, data)  # positions, camera and geom poses consistent with qpos
    return SettleResult(steps, settled, body_states(model, data, body_ids))
