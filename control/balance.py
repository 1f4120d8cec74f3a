"""Balance feedback from the measured state (ankle / hip strategy through the QP targets).

The QP itself is kinematic: its floating base is whatever keeps the feet on their world
targets. Feeding the raw measured base (or joints) back into its state would make the
commands converge to the measured, compliance-sagged joints (the servos would lose their holding
torque and the robot would sink), so the measurement enters through the *targets* instead:

- **CoM target (ankle strategy).** With the measured CoM ``c`` and its velocity ``v`` expressed
  relative to the measured support feet, and the planned CoM ``c*`` relative to the planned feet,
  the capture point is ``xi = c + v / omega`` (``omega = sqrt(g / h)``). The CoM target becomes
  ``c* - com_kp (c - c*) - capture_kp (xi - c*)`` (clipped to ``max_correction_m``): a robot
  falling forward gets a kinematic target behind it, the position servos lean it back and the
  ankle torque moves the CoP forward to catch it. The hard support
  polygon constraint still applies to the corrected target, so the correction never asks for a
  CoM outside the feet. (The measured centre of pressure is *not* fed back: an extra term
  ``- cop_kp (p - c*)`` made the largest survived push smaller standing, for either sign of
  the gain, and helped only some kick pushes -- issue 8; the CoP is measured for the metrics.)
- **Trunk orientation target (hip strategy).** The measured trunk roll/pitch error is mirrored
  into the trunk task target with gain ``trunk_kp``: a trunk tilted forward gets an upright
  target tilted backward, the hips pull it back.

All quantities SI: m, m/s, rad.
"""

from __future__ import annotations

import math

import numpy as np
from mimetic_control.config import ControllerConfig

GRAVITY = 9.81  # m/s^2


def rot_xy(roll: float, pitch: float) -> np.ndarray:
    """Rotation matrix R = Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    return np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])


def roll_pitch(R: np.ndarray) -> tuple[float, float]:
    """Roll and pitch [rad] of a rotation (from where it sends the z axis)."""
    z = R[:, 2]
    pitch = float(np.arctan2(z[0], z[2]))
    roll = float(np.arctan2(-z[1], np.hypot(z[0], z[2])))
    return roll, pitch


class BalanceFeedback:
    """Computes the corrected CoM and trunk targets from measured vs planned state."""

    def __init__(self, cfg: ControllerConfig) -> None:
        b = cfg.balance
        self.com_kp = b.com_kp
        self.capture_kp = b.capture_kp
        self.max_corr = b.max_correction_m
        self.trunk_kp = b.trunk_kp
        self.omega = float(np.sqrt(GRAVITY / cfg.support.com_height_m))
        self.last_correction = (0.0, 0.0)
        self.last_capture_error = (0.0, 0.0)

    def com_correction_xy(self, cx: float, cy: float, vx: float, vy: float, px: float,
                          py: float) -> tuple[float, float]:
        """Correction (x, y) [m] to add to the planned CoM target, from the measured CoM
        ``(cx, cy)`` [m] and velocity ``(vx, vy)`` [m/s] relative to the measured support feet
        and the planned CoM ``(px, py)`` [m] relative to the planned feet."""
        ex, ey = cx - px, cy - py
        xx, xy = cx + vx / self.omega - px, cy + vy / self.omega - py  # capture-point error
        kx = -self.com_kp * ex - self.capture_kp * xx
        ky = -self.com_kp * ey - self.capture_kp * xy
        n = math.hypot(kx, ky)
        if n > self.max_corr:
            kx *= self.max_corr / n
            ky *= self.max_corr / n
        self.last_correction = (kx, ky)
        self.last_capture_error = (xx, xy)
        return kx, ky

    def trunk_target(self, R_meas: np.ndarray, yaw: float) -> np.ndarray:
        """Trunk orientation target (3, 3): upright at ``yaw`` [rad], tilted against the
        measured roll/pitch by ``trunk_kp``."""
        z0, z1, z2 = float(R_meas[0, 2]), float(R_meas[1, 2]), float(R_meas[2, 2])
        pitch = math.atan2(z0, z2)
        roll = math.atan2(-z1, math.hypot(z0, z2))
        lim = 0.3
        r = min(max(-self.trunk_kp * roll, -lim), lim)
        p = min(max(-self.trunk_kp * pitch, -lim), lim)
        cr, sr = math.cos(r), math.sin(r)
        cp, sp = math.cos(p), math.sin(p)
        if yaw == 0.0:
            return np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])
        cy, sy = math.cos(yaw), math.sin(yaw)
        rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
        return rz @ rot_xy(r, p)
