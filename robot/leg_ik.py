"""Leg geometry of the robot (from the MJCF) and its analytic 6-DOF leg inverse kinematics.

:func:`leg_geometry` reads the hip centres, thigh and shank lengths and the ankle-to-sole offset
[m] from the compiled model; :func:`leg_ik` is Kajita's closed form for the yaw-roll-pitch hip,
knee and pitch-roll ankle of either leg (same axes and signs as the MJCF, see
:mod:`mimetic_robot.model`). The procedural motions (:mod:`mimetic_robot.motions`) solve both
legs with it every frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from mimetic_robot.description import FOOT_FRAMES, MJCF_PATH, mjcf_model
from mimetic_robot.rotations import rot_x, rot_y

from mimetic.errors import ModelFileError

__all__ = ["LegGeometry", "leg_geometry", "leg_ik"]


@dataclass(frozen=True)
class LegGeometry:
    """Leg dimensions read from the MJCF [m] (both legs mirror each other).

    Attributes:
        hip: side -> (3,) hip centre (hip yaw axis meets the roll and pitch axes) in the trunk
            frame.
        thigh: hip-pitch axis to knee axis length.
        shank: knee axis to ankle centre (ankle pitch and roll axes) length.
        ankle_to_foot: side -> (3,) foot frame origin (sole centre) in the ankle frame.
    """

    hip: dict[str, np.ndarray]
    thigh: float
    shank: float
    ankle_to_foot: dict[str, np.ndarray]


@lru_cache(maxsize=1)
def leg_geometry() -> LegGeometry:
    """The legs' dimensions (see :class:`LegGeometry`), from the robot MJCF."""
    import mujoco

    m = mjcf_model()

    def pos(body: str) -> np.ndarray:
        bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
        if bid < 0:
            raise ModelFileError(f"body {body!r} missing", path=str(MJCF_PATH))
        return np.array(m.body_pos[bid])

    hip, foot = {}, {}
    for side, s in (("left", "l"), ("right", "r")):
        hip[side] = pos(f"{s}_hip_yaw_link") + pos(f"{s}_hip_roll_link") + pos(f"{s}_thigh_link")
        foot[side] = pos(f"{s}_ankle_roll_link") + pos(FOOT_FRAMES[side])
    return LegGeometry(hip, float(-pos("l_shank_link")[2]), float(-pos("l_ankle_pitch_link")[2]),
                       foot)  # fmt: skip


def leg_ik(
    hip_pos: np.ndarray, trunk_rot: np.ndarray, foot_pos: np.ndarray, foot_rot: np.ndarray
) -> np.ndarray:
    """Analytic 6-DOF leg inverse kinematics (Kajita's closed form for a yaw-roll-pitch hip,
    knee, pitch-roll ankle; same axes and signs as the MJCF).

    Args:
        hip_pos: (3,) hip centre in the world [m] (``trunk_pos + trunk_rot @ hip``).
        trunk_rot: (3, 3) trunk orientation.
        foot_pos: (3,) foot frame (sole centre) in the world [m].
        foot_rot: (3, 3) foot orientation.

    Returns:
        (6,) hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll [rad] (either leg; the
        knee is clamped to straight when the foot is out of reach).
    """
    g = leg_geometry()
    a, b = g.thigh, g.shank
    off = g.ankle_to_foot["left"]  # identical on both sides (x, z only)
    ankle = foot_pos - foot_rot @ off
    r = foot_rot.T @ (hip_pos - ankle)
    c = float(np.linalg.norm(r))
    cos_knee = np.clip((c * c - a * a - b * b) / (2.0 * a * b), -1.0, 1.0)
    knee = float(np.arccos(cos_knee))
    alpha = float(np.arcsin(np.clip(a / max(c, 1e-9) * np.sin(np.pi - knee), -1.0, 1.0)))
    ankle_roll = float(np.arctan2(r[1], r[2]))
    ankle_pitch = float(-np.arctan2(r[0], np.sign(r[2]) * np.hypot(r[1], r[2]))) - alpha
    rot = trunk_rot.T @ foot_rot @ rot_x(-ankle_roll) @ rot_y(-ankle_pitch - knee)
    hip_yaw = float(np.arctan2(-rot[0, 1], rot[1, 1]))
    cz, sz = np.cos(hip_yaw), np.sin(hip_yaw)
    hip_roll = float(np.arctan2(rot[2, 1], -rot[0, 1] * sz + rot[1, 1] * cz))
    hip_pitch = float(np.arctan2(-rot[2, 0], rot[2, 2]))
    return np.array([hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll])
