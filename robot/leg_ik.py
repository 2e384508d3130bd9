"""Closed-form inverse kinematics of a 6-DOF leg with intersecting hip and ankle axes.

The leg is hip yaw (z) -> roll (x) -> pitch (y) meeting at the hip point, a knee (y), and ankle
pitch (y) -> roll (x) meeting at the ankle point, with thigh length ``A`` and shank length ``B``
(robot/biped.xml). For such a leg the ankle-to-hip vector seen from the foot fixes the knee and
both ankle angles, and the remaining hip rotation ``Rz Rx Ry`` is read off a rotation matrix, so
the solution is exact (Kajita et al., *Introduction to Humanoid Robotics*, sec. 2.5).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.angles import wrap


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def leg_ik(
    hip: np.ndarray,
    pelvis_rot: np.ndarray,
    ankle: np.ndarray,
    foot_rot: np.ndarray,
    thigh: float,
    shank: float,
) -> np.ndarray:
    """Joint angles reaching an ankle pose from a hip pose.

    Args:
        hip: (3,) world position of the hip point [m].
        pelvis_rot: (3, 3) world rotation of the pelvis (the hip yaw axis is its z axis).
        ankle: (3,) world position of the ankle point [m].
        foot_rot: (3, 3) world rotation of the foot.
        thigh, shank: link lengths ``A``, ``B`` [m].

    Returns:
        (6,) [hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll] [rad]. An unreachable
        ankle is clamped to the fully stretched leg along the same direction.
    """
    r = foot_rot.T @ (hip - ankle)  # ankle -> hip in the foot frame
    c = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    cos_knee = (c * c - thigh * thigh - shank * shank) / (2.0 * thigh * shank)
    knee = math.acos(min(1.0, max(-1.0, cos_knee)))
    ankle_roll = math.atan2(r[1], r[2])
    # v = Ry(-q5) (A Ry(-q4) e_z + B e_z) lies in the foot's x-z plane after undoing the roll.
    psi = math.atan2(r[0], math.sqrt(r[1] * r[1] + r[2] * r[2]))
    gamma = math.atan2(-thigh * math.sin(knee), thigh * math.cos(knee) + shank)
    ankle_pitch = gamma - psi
    m = pelvis_rot.T @ foot_rot @ rot_x(-ankle_roll) @ rot_y(-(knee + ankle_pitch))
    # m = Rz(q1) Rx(q2) Ry(q3): m[0,1] = -s1 c2, m[1,1] = c1 c2, m[2,1] = s2, m[2,0] = -c2 s3.
    hip_yaw = math.atan2(-m[0, 1], m[1, 1])
    hip_roll = math.atan2(m[2, 1], math.hypot(m[0, 1], m[1, 1]))
    hip_pitch = math.atan2(-m[2, 0], m[2, 2])
    return np.array([hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll])


def leg_ik_level(
    hip: tuple[float, float, float],
    pelvis_yaw: float,
    ankle: tuple[float, float, float],
    foot_yaw: float,
    thigh: float,
    shank: float,
) -> tuple[float, float, float, float, float, float]:
    """:func:`leg_ik` for a level pelvis and a flat foot (both rotate about z only) [rad].

    Then ``Rz(q1) Rx(q2) Ry(q3) = Rz(foot_yaw - pelvis_yaw) Rx(-q6) Ry(-(q4 + q5))``, so the hip
    angles follow from the ankle angles without any matrix: the gait's fast path (a few us).
    """
    dx, dy, dz = hip[0] - ankle[0], hip[1] - ankle[1], hip[2] - ankle[2]
    c, s = math.cos(foot_yaw), math.sin(foot_yaw)
    rx, ry, rz = c * dx + s * dy, -s * dx + c * dy, dz
    length2 = rx * rx + ry * ry + rz * rz
    cos_knee = (length2 - thigh * thigh - shank * shank) / (2.0 * thigh * shank)
    knee = math.acos(min(1.0, max(-1.0, cos_knee)))
    ankle_roll = math.atan2(ry, rz)
    psi = math.atan2(rx, math.sqrt(ry * ry + rz * rz))
    gamma = math.atan2(-thigh * math.sin(knee), thigh * math.cos(knee) + shank)
    ankle_pitch = gamma - psi
    hip_yaw = wrap(foot_yaw - pelvis_yaw)
    return (hip_yaw, -ankle_roll, -(knee + ankle_pitch), knee, ankle_pitch, ankle_roll)
