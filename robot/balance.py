"""The biped's balance feedback: the soft capture-point correction at touchdown (pushes) and the
ankle attitude feedback during stance.

Both act on the walking pattern, not on the footstep the planner chose: the capture-point
correction has a dead band so undisturbed walking (and so the identified footstep map, eq. 25)
is untouched.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from robot.gait import Gait
from robot.stride import StrideConfig


def capture_point_error(
    model: mujoco.MjModel, data: mujoco.MjData, pelvis: int, gait: Gait, td: object
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Measured minus planned capture point ``xi = c + c' / omega`` relative to the stance foot
    at touchdown ``td`` (a :class:`robot.biped.Touchdown`), in the stance heading frame with y
    mirrored on right touchdowns (so both sides share one nominal value) [m], (2,); and the CoM
    position and velocity errors in the same frame, (2,) [m] and (2,) [m/s]. ``pelvis`` is the
    body whose subtree is the whole robot."""
    mujoco.mj_subtreeVel(model, data)
    com = data.subtree_com[pelvis]
    vel = data.subtree_linvel[pelvis]
    plan = gait.steps[gait.k]
    pre = gait.preview
    omega = math.sqrt(9.81 / pre.config.com_height)
    ch, sh = math.cos(td.heading), math.sin(td.heading)
    cp, sp = math.cos(plan.yaw), math.sin(plan.yaw)
    mx, my = com[0] - td.x, com[1] - td.y
    px, py = pre.state[0, 0] - plan.x, pre.state[0, 1] - plan.y
    dc = np.array(
        [ch * mx + sh * my - (cp * px + sp * py), -sh * mx + ch * my - (-sp * px + cp * py)]
    )
    vx, vy = vel[0], vel[1]
    qx, qy = pre.state[1, 0], pre.state[1, 1]
    dv = np.array(
        [ch * vx + sh * vy - (cp * qx + sp * qy), -sh * vx + ch * vy - (-sp * qx + cp * qy)]
    )
    mirror = np.array([1.0, 1.0 if td.side == "left" else -1.0])
    return (dc + dv / omega) * mirror, dc * mirror, dv * mirror


def foothold_correction(
    cfg: StrideConfig,
    capture_offset: tuple[float, float],
    gait: Gait,
    td: object,
    error: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> tuple[float, float]:
    """The soft touchdown correction for pushes: the shift [m] of footstep k+1, (dx, dy).

    The capture-point ``error`` (:func:`capture_point_error`, less the gait's nominal
    ``capture_offset``) beyond ``cfg.dead_band`` shifts footstep k+1 by ``cfg.foothold_gain``
    times it, and the preview's CoM state moves ``cfg.state_blend`` of the way to the measured
    one (``gait.preview.state`` is updated in place). Within the dead band: no shift.
    """
    dxi, dc, dv = error
    dxi = dxi - np.array(capture_offset)
    norm = float(np.linalg.norm(dxi))
    if norm <= cfg.dead_band:
        return (0.0, 0.0)
    scale = (norm - cfg.dead_band) / norm
    mirror = 1.0 if td.side == "left" else -1.0
    plan = gait.steps[gait.k]
    cp, sp = math.cos(plan.yaw), math.sin(plan.yaw)

    def to_plan(v: np.ndarray) -> np.ndarray:
        x, y = float(v[0]), float(v[1]) * mirror
        return np.array([cp * x - sp * y, sp * x + cp * y])

    shift = tuple((cfg.foothold_gain * scale * to_plan(dxi)).tolist())
    pre = gait.preview
    pre.state[0] += cfg.state_blend * scale * to_plan(dc)
    pre.state[1] += cfg.state_blend * scale * to_plan(dv)
    return shift


def attitude_feedback(qpos: np.ndarray, gait: Gait, q: np.ndarray) -> None:
    """Tilt the stance ankle(s) of the joint targets ``q`` against the pelvis roll and pitch
    measured from ``qpos`` (in place).

    Open loop the servo-tracked robot rocks onto the outer edge of the stance sole (2-3 deg) and
    the swing foot lands yawed by +-0.04 rad alternately; half of the roll fed back to the stance
    ankle keeps the sole flat (gain 1 fell).
    """
    cfg = gait.config
    # From qpos, not xmat: after mj_step xmat is one physics step old, and a restored state
    # must give the same feedback as the original run.
    w, x, y, z = qpos[3:7]
    up_x, up_y = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x)  # pelvis z axis (world)
    yaw = gait.pelvis_target[1]
    c, s = math.cos(yaw), math.sin(yaw)
    up_forward = c * up_x + s * up_y  # in the heading frame
    up_left = -s * up_x + c * up_y
    roll = -math.asin(max(-1.0, min(1.0, up_left)))
    pitch = math.asin(max(-1.0, min(1.0, up_forward)))
    stance = gait.steps[gait.k].side
    sides = (stance,) if gait.swing_started() else ("left", "right")
    for side in sides:
        o = 3 if side == "left" else 9
        q[o + 5] -= cfg.roll_feedback * roll
        q[o + 4] -= cfg.pitch_feedback * pitch
