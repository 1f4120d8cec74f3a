"""The self-collision probe: a reference that drives the robot's limbs into each other on purpose.

:class:`ProbeReference` plays fixed keyframe poses (minimum-jerk in joint space, like the motion
library) whose targets put two robot bodies 12-25 mm *inside* each other:

1. ``arms_cross`` (double support): forearms and fists crossed in front of the trunk -- fist
   against fist and against the other forearm, upper arms against the torso (pairs the physics
   collides, ``SELF_COLLISION_PAIRS``);
2. ``heel_to_hand`` (single support on the right foot): the left heel raised behind the body
   and the left fist reaching back to the sole, as in a quadriceps stretch -- a pair the physics
   does *not* collide (``QP_EXTRA_PAIRS``: only the QP guards it, only the all-pairs metric of
   :mod:`mimetic_control.self_contact` sees it);
3. ``knees_together`` (still on the right foot): the left knee brought in against the stance
   knee, the foot behind and out -- shank against shank.

With the QP's self-collision avoidance the robot stops short of every contact; without it the
limbs meet (``scenarios/self_contact_probe.yaml``, ``tests/test_control_self_contact.py``).
The weight shift before single support is the motion library's (``legs_from_stance``: pelvis
6 cm over the stance foot, 8 mm lower); the support label switches in the middle of a hold,
before the foot lifts and after it is down again, as in the library's kicks. Poses were found by
a search over the joint limits for a 12 mm penetration of the target pair at the smallest joint
change from the guard pose (angles [rad]).
"""

from __future__ import annotations

import numpy as np
from mimetic_robot import model as robot_model
from mimetic_robot.motions import legs_from_stance

_J = {n: i for i, n in enumerate(robot_model.JOINT_NAMES)}
_SHIFT_RIGHT = np.array([0.008, 0.0, -0.06, 0.0])  # drop, lean, side, back (motion library)

ARMS_CROSS = {"l_shoulder_pitch": -1.2, "l_shoulder_roll": -0.35, "l_shoulder_yaw": -1.55,
              "l_elbow": -1.225, "r_shoulder_pitch": -1.2, "r_shoulder_roll": 0.35,
              "r_shoulder_yaw": 1.55, "r_elbow": -1.225}
HEEL_UP = {"l_hip_pitch": -0.1, "l_knee": 1.3, "l_ankle_pitch": -0.3}
KNEES_TOGETHER = {"l_hip_yaw": 0.28, "l_hip_roll": -0.45, "l_hip_pitch": -0.17, "l_knee": 1.41,
                  "l_ankle_pitch": -0.23, "l_ankle_roll": -0.39}
HEEL_TO_HAND = {"l_hip_yaw": -0.36, "l_hip_roll": 0.35, "l_hip_pitch": 0.43, "l_knee": 2.05,
                "l_ankle_pitch": 0.15, "l_ankle_roll": 0.19, "l_shoulder_pitch": 0.7,
                "l_shoulder_roll": 0.22, "l_shoulder_yaw": -0.74, "l_elbow": -0.73}


def _pose(base: np.ndarray, joints: dict[str, float] | None = None) -> np.ndarray:
    q = np.array(base, dtype=float)
    for name, v in (joints or {}).items():
        q[_J[name]] = v
    return q


def probe_keyframes() -> list[tuple[float, str, np.ndarray]]:
    """The probe as ``(duration [s], support label, pose (20,) [rad] reached at its end)``."""
    guard = robot_model.STAND_POSE.copy()
    shifted = guard.copy()
    shifted[:12] = legs_from_stance(_SHIFT_RIGHT)
    heel_up = _pose(shifted, HEEL_UP)
    return [
        (0.5, "double", guard),
        (0.8, "double", _pose(guard, ARMS_CROSS)),          # 1. arms cross the trunk
        (0.5, "double", _pose(guard, ARMS_CROSS)),
        (0.8, "double", guard),
        (0.7, "double", shifted),                            # weight over the right foot
        (0.15, "double", shifted),
        (0.25, "right", shifted),                            # label first, then the lift
        (0.6, "right", heel_up),
        (0.9, "right", _pose(shifted, HEEL_TO_HAND)),        # 2. heel behind, fist to sole
        (0.6, "right", _pose(shifted, HEEL_TO_HAND)),
        (0.8, "right", heel_up),
        (0.7, "right", _pose(shifted, KNEES_TOGETHER)),      # 3. knee to the stance knee
        (0.5, "right", _pose(shifted, KNEES_TOGETHER)),
        (0.7, "right", heel_up),
        (0.5, "right", shifted),                             # foot down
        (0.15, "right", shifted),
        (0.15, "double", shifted),                           # label back after landing
        (0.8, "double", guard),
        (0.5, "double", guard),
    ]


class ProbeReference:
    """Plays :func:`probe_keyframes` once, then holds the guard pose (a
    :class:`~mimetic_control.reference.ReferenceSource`)."""

    def __init__(self) -> None:
        keys = probe_keyframes()
        self.pattern = "probe"
        self._t_end = np.cumsum([k[0] for k in keys])
        self._labels = [k[1] for k in keys]
        self._q = [robot_model.STAND_POSE.copy()] + [k[2] for k in keys]

    @property
    def duration(self) -> float:
        """Length [s] of the keyframe sequence."""
        return float(self._t_end[-1])

    def reference(self, t: float) -> tuple[np.ndarray, str]:
        """Pose and support label at time ``t`` [s] (minimum-jerk between keyframes)."""
        i = int(np.searchsorted(self._t_end, t, side="right"))
        if i >= len(self._t_end):
            return self._q[-1], "double"
        t0 = 0.0 if i == 0 else float(self._t_end[i - 1])
        s = min(max((t - t0) / (float(self._t_end[i]) - t0), 0.0), 1.0)
        w = s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
        a, b = self._q[i], self._q[i + 1]
        return a + w * (b - a), self._labels[i]
