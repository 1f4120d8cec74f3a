"""Closed-form retargeting seeds for the default robot's arm and leg layout.

The IK of :mod:`mimetic_robot.retarget_ik` starts a chain from these on the first frame and
re-seeds it when a limb stays far off (local minimum at a joint limit). They assume the default
model: every limb hangs along -z at the zero pose, arms are pitch-roll-yaw-elbow and legs
yaw-roll-pitch-knee-pitch-roll (axes and signs as in :mod:`mimetic_robot.model`). Of the
candidate solutions the one with the smallest joint-limit violation, then the smallest step
from the previous angles, is kept and clipped to the limits. Angles in rad, directions are unit
vectors in the trunk frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from mimetic_robot.rotations import rot_x, rot_y, rot_z

__all__ = ["arm_seed", "leg_seed"]


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def arm_seed(
    du: np.ndarray, df: np.ndarray, prev: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Closed-form arm angles (pitch, roll, yaw, elbow) [rad] for upper-arm / forearm directions.

    Args:
        du, df: (3,) unit upper-arm and forearm directions in the trunk frame.
        prev: (4,) previous angles [rad] (tie-break; the yaw of a straight arm is kept).
        lo, hi: (4,) joint limits [rad].
    """
    r = math.asin(max(-1.0, min(1.0, float(du[1]))))
    p = math.atan2(-du[0], -du[2])
    cands = []
    for pp, rr in ((p, r), (_wrap(p + math.pi), _wrap(math.pi - r))):
        fl = (rot_y(pp) @ rot_x(rr)).T @ df
        e = -math.acos(max(-1.0, min(1.0, float(-fl[2]))))
        y = math.atan2(fl[1], fl[0]) if math.sin(-e) > 1e-3 else float(prev[2])
        q = np.array([pp, rr, y, e])
        cands.append(q)
    return _best(cands, prev, lo, hi)


def leg_seed(
    dt: np.ndarray, ds: np.ndarray, Rf: np.ndarray, prev: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Closed-form leg angles (yaw, roll, pitch, knee, ankle pitch, ankle roll) [rad].

    Args:
        dt, ds: (3,) unit thigh and shank directions in the trunk frame.
        Rf: (3, 3) foot orientation target in the trunk frame.
        prev: (6,) previous angles [rad] (the yaw of a straight leg is kept).
        lo, hi: (6,) joint limits [rad].
    """
    n = np.cross(dt, ds)
    sk = float(np.linalg.norm(n))
    if sk > 1e-3:
        a = n / sk
        roll = math.asin(max(-1.0, min(1.0, float(a[2]))))
        yaw = math.atan2(-a[0], a[1])
        v = (rot_z(yaw) @ rot_x(roll)).T @ dt
        pitch = math.atan2(-v[0], -v[2])
    else:
        yaw = float(prev[0])
        v = rot_z(yaw).T @ dt
        pitch = -math.asin(max(-1.0, min(1.0, float(v[0]))))
        roll = math.atan2(v[1], -v[2])
    M0 = rot_z(yaw) @ rot_x(roll) @ rot_y(pitch)
    w = M0.T @ ds
    knee = _wrap(math.atan2(-w[0], -w[2]))
    M = (M0 @ rot_y(knee)).T @ Rf
    ap = math.atan2(-M[2, 0], M[0, 0])
    Rx = rot_y(ap).T @ M
    ar = math.atan2(Rx[2, 1], Rx[1, 1])
    return _best([np.array([yaw, roll, pitch, knee, ap, ar])], prev, lo, hi)


def _best(
    cands: Sequence[np.ndarray], prev: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """The candidate with the least limit violation, then closest to ``prev``, clipped."""

    def cost(q: np.ndarray) -> tuple[float, float]:
        viol = float(np.sum(np.maximum(lo - q, 0.0) + np.maximum(q - hi, 0.0)))
        return (round(viol, 3), float(np.sum((q - prev) ** 2)))

    return np.clip(min(cands, key=cost), lo, hi)
