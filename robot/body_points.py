"""Forward kinematics of a joint configuration with a planted foot: where the body parts are.

The robot's patterns are joint trajectories; the controller keeps the supporting sole flat on
the floor. :class:`BodyPoints` answers "where would the head, the fists, the feet be" for a
joint configuration ``q (20,)`` [rad] standing on a given foot, without simulating: MuJoCo's
kinematics of the robot's MJCF with the trunk at the origin, then the rigid transform that
puts the supporting sole at its place in the guard stance (:data:`STAND_POSE`), flat on the
floor. ``"double"`` support plants the left sole (in double support the patterns keep both
soles at their guard places).

It serves three users: the support schedule of generated patterns (foot heights,
:mod:`mimetic_robot.support_schedule`), the person of the virtual fight (a second copy of the
humanoid's kinematics, placed facing the robot: :meth:`BodyPoints.place`), and its virtual
hit test. Positions are of the MJCF collision geoms' centres (:data:`PARTS`), in metres,
world frame (x forward, z up).
"""

from __future__ import annotations

import mujoco
import numpy as np
from mimetic_robot import model as robot_model

from mimetic.errors import DataFormatError

__all__ = ["PARTS", "BodyPoints"]

#: collision geoms whose centres :class:`BodyPoints` reports
PARTS: tuple[str, ...] = (
    "head", "torso", "pelvis", "l_fist", "r_fist", "l_forearm", "r_forearm", "l_upper_arm",
    "r_upper_arm", "l_thigh", "r_thigh", "l_shank", "r_shank", "l_sole", "r_sole",
)  # fmt: skip
_FOOT = {"double": "left_foot", "left": "left_foot", "right": "right_foot"}


class BodyPoints:
    """Kinematics of the robot's MJCF for body-part positions (see module doc)."""

    def __init__(self) -> None:
        self.model, self.data = robot_model.load_mujoco(scene=False)
        m = self.model
        self._geoms = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in PARTS])
        if (self._geoms < 0).any():
            raise DataFormatError("the robot's MJCF lacks a body-part geom", field="PARTS")
        self._bodies = {k: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, v)
                        for k, v in _FOOT.items()}
        # the qpos template of a trunk at the origin, upright: only the joints change
        self._qpos = robot_model.make_mujoco_qpos(
            m, np.asarray(robot_model.STAND_POSE, dtype=np.float64), base_pos=np.zeros(3),
            base_quat_wxyz=np.array([1.0, 0.0, 0.0, 0.0]))
        self._qidx = robot_model.mujoco_qpos_indices(m)
        self._fk(np.asarray(robot_model.STAND_POSE, dtype=np.float64))
        self._nominal = {k: (self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy())
                         for k, b in self._bodies.items()}
        self._z0 = robot_model.stand_height()

    def _fk(self, q: np.ndarray) -> None:
        self._qpos[self._qidx] = q
        self.data.qpos[:] = self._qpos
        mujoco.mj_kinematics(self.model, self.data)

    def points(self, q: np.ndarray, support: str = "double") -> np.ndarray:
        """``(len(PARTS), 3)`` world positions [m] of the body parts for ``q (20,)`` [rad]
        standing on ``support`` (``"double"``, ``"left"`` or ``"right"``)."""
        if support not in _FOOT:
            raise DataFormatError(f"unknown support {support!r}: expected double, left or "
                                  "right", field="support")
        self._fk(np.asarray(q, dtype=np.float64))
        b = self._bodies[support]
        p, R = self.data.xpos[b], self.data.xmat[b].reshape(3, 3)
        pn, Rn = self._nominal[support]
        Rw = Rn @ R.T
        tw = pn - Rw @ p + np.array([0.0, 0.0, self._z0])
        return self.data.geom_xpos[self._geoms] @ Rw.T + tw

    def trajectory(self, q: np.ndarray, support: np.ndarray | None = None) -> np.ndarray:
        """``(T, len(PARTS), 3)`` for a joint trajectory ``(T, 20)`` and supports ``(T,)``."""
        Q = np.asarray(q, dtype=np.float64)
        sup = np.full(Q.shape[0], "double") if support is None else np.asarray(support)
        return np.stack([self.points(Q[i], str(sup[i])) for i in range(Q.shape[0])])

    @staticmethod
    def place(points: np.ndarray, distance: float) -> np.ndarray:
        """Points of a body turned to face the robot (180 degrees about z) and moved
        ``distance`` [m] ahead of it along x: the opponent's body in the robot's world."""
        P = np.asarray(points, dtype=np.float64).copy()
        P[..., 0] = distance - P[..., 0]
        P[..., 1] = -P[..., 1]
        return P
