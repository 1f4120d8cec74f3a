"""Whole-body QP on placo: build the problem once (:func:`build_wbc`), solve it every tick.

Problem (placo ``KinematicsSolver`` on the ``HumanoidRobot``, dt = WBC period):

- hard: frame tasks of the feet in support (position + orientation), CoM-in-support-polygon
  constraint with ``support.com_margin_m`` (both soles' hull in double support, the stance sole
  in single support), joint limits (shrunk by ``limits.joint_margin_rad``), velocity limits
  (``limits.velocity_scale`` x the model's), self-collision avoidance over
  ``mimetic_robot.model.SELF_COLLISION_PAIRS`` + ``QP_EXTRA_PAIRS`` (arms vs legs) (margin,
  trigger);
- soft: CoM task (x, y) toward the balance target, trunk orientation task, swing-foot frame task
  (single support and landing), posture (joints task, grouped by per-joint weight) toward the
  smoothed reference, a small regularisation.

:class:`WBCProblem` holds the solver and every task handle, so tests can inspect the problem
without solving it. The support state machine lives in :mod:`mimetic_control.support`, the
measured-state feedback in :mod:`mimetic_control.balance`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import placo
from mimetic_control.config import ControllerConfig
from mimetic_control.geometry import hull_points
from mimetic_robot import model as robot_model

SIDES = ("left", "right")


@dataclass
class WBCProblem:
    """Everything built by :func:`build_wbc` (placo objects are owned by ``solver``)."""

    robot: placo.HumanoidRobot
    solver: placo.KinematicsSolver
    feet: dict[str, placo.FrameTask]
    com: placo.CoMTask
    com_polygon: placo.CoMPolygonConstraint
    trunk: placo.OrientationTask
    posture: list[tuple[placo.JointsTask, tuple[int, ...]]]
    self_collision: placo.AvoidSelfCollisionsKinematicsConstraint | None
    q_idx: np.ndarray  # placo q index of each joint (20,)
    config: ControllerConfig
    foot_half: tuple[float, float] = field(
        default=(robot_model.FOOT_SOLE_SIZE[0] / 2, robot_model.FOOT_SOLE_SIZE[1] / 2))
    foot_priority: dict[str, str] = field(default_factory=lambda: {"left": "hard",
                                                                    "right": "hard"})
    _polygons: dict[tuple, np.ndarray] = field(default_factory=dict, repr=False)
    _posture_last: list[float] | None = field(default=None, repr=False)
    _groups: list[tuple] | None = field(default=None, repr=False)

    def _posture_groups(self) -> list[tuple]:
        """(task, joint indices or None for all joints in order, joint names) per group."""
        if self._groups is None:
            names = robot_model.JOINT_NAMES
            self._groups = [(jt, None if list(idx) == list(range(len(names))) else idx,
                             tuple(names[i] for i in idx)) for jt, idx in self.posture]
        return self._groups

    # -- helpers -------------------------------------------------------------------------
    def joints(self) -> np.ndarray:
        """Current placo joint vector (20,) [rad] (a copy)."""
        return np.asarray(self.robot.state.q)[self.q_idx].copy()

    def set_foot_support(self, side: str, support: bool) -> None:
        """Make ``side``'s foot task hard (in support) or soft (swing)."""
        pr = "hard" if support else "soft"
        if self.foot_priority[side] == pr:
            return
        w = self.config.tasks.swing_foot.weight
        self.feet[side].configure(f"{side}_foot", pr, w, w)
        self.foot_priority[side] = pr

    def support_polygon(self, sides: tuple[str, ...]) -> np.ndarray:
        """CCW polygon (N, 2) [m] of the given feet's soles at their task targets
        (read-only; cached while the targets stay where they are)."""
        Ts = [self.feet[s].T_world_frame for s in sides]
        key = (tuple(sides), *((T[0, 3], T[1, 3], T[0, 0], T[1, 0]) for T in Ts))
        hit = self._polygons.get(key)
        if hit is not None:
            return hit
        hl, hw = self.foot_half
        pts: list[tuple[float, float]] = []
        for T in Ts:  # the corners as foot_corners computes them, in plain floats
            yaw = math.atan2(T[1, 0], T[0, 0])
            c, sn = math.cos(yaw), math.sin(yaw)
            cx, cy = float(T[0, 3]), float(T[1, 3])
            pts.extend((cx + c * lx - sn * ly, cy + sn * lx + c * ly)
                       for lx, ly in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)))
        poly = np.array(hull_points(pts), dtype=float)
        poly.flags.writeable = False
        if len(self._polygons) >= 64:
            self._polygons.clear()
        self._polygons[key] = poly
        return poly

    def set_polygon(self, polygon: np.ndarray) -> None:
        """Set the CoM polygon constraint's polygon from a CCW polygon (N, 2) [m].

        placo expects the vertices clockwise (a CCW list makes every CoM "outside" and the
        QP infeasible), so the order is reversed here."""
        self.com_polygon.polygon = [np.asarray(p, dtype=float) for p in polygon[::-1]]


def _apply_limits(robot: placo.HumanoidRobot, cfg: ControllerConfig) -> None:
    lo, hi = robot_model.joint_limits()
    vmax = robot_model.velocity_limits() * cfg.limits.velocity_scale
    m = cfg.limits.joint_margin_rad
    for name, a, b, v in zip(robot_model.JOINT_NAMES, lo, hi, vmax, strict=True):
        robot.set_joint_limits(name, float(a + m), float(b - m))
        robot.set_velocity_limit(name, float(v))


def build_wbc(cfg: ControllerConfig, *, self_collision: bool | None = None,
              robot: placo.HumanoidRobot | None = None) -> WBCProblem:
    """Build the whole-body QP from the config (robot at STAND_POSE, both feet in support).

    Args:
        cfg: controller configuration.
        self_collision: override ``cfg.self_collision.enabled`` (benchmarks compare both).
        robot: an already loaded placo robot (default: ``mimetic_robot.model.load_placo()``).
    """
    use_sc = cfg.self_collision.enabled if self_collision is None else self_collision
    robot = robot_model.load_placo(collision_pairs=use_sc) if robot is None else robot
    if use_sc:  # arms against legs as well (not MJCF pairs: the physics does not collide them)
        cm = robot.collision_model
        have = {(p.first, p.second) for p in cm.collisionPairs}
        for i, j in robot_model.placo_collision_pairs(robot, robot_model.QP_EXTRA_PAIRS):
            if (i, j) not in have and (j, i) not in have:
                cm.addCollisionPair(pin.CollisionPair(i, j))
    _apply_limits(robot, cfg)
    robot.update_kinematics()
    solver = placo.KinematicsSolver(robot)
    solver.dt = cfg.wbc_dt
    solver.mask_fbase(False)
    solver.enable_joint_limits(cfg.limits.joint_limits)
    solver.enable_velocity_limits(cfg.limits.velocity_limits)

    feet = {}
    for s in SIDES:
        frame = robot_model.FOOT_FRAMES[s]
        t = solver.add_frame_task(frame, robot.get_T_world_frame(frame))
        t.configure(frame, "hard", 1.0, 1.0)
        feet[s] = t

    tc = cfg.tasks
    com = solver.add_com_task(np.asarray(robot.com_world()))
    com.mask.set_axises("xy")
    com.configure("com", "soft", tc.com.weight)

    trunk = solver.add_orientation_task(robot_model.TRUNK_FRAME, np.eye(3))
    trunk.configure("trunk", "soft", tc.trunk.weight)

    # posture: one joints task per distinct per-joint weight
    groups: dict[float, list[int]] = {}
    for i, w in enumerate(tc.posture.joint_weights):
        if w > 0:
            groups.setdefault(float(w), []).append(i)
    posture = []
    for w, idx in sorted(groups.items()):
        jt = solver.add_joints_task()
        jt.configure(f"posture_w{w:g}", "soft", tc.posture.weight * w)
        jt.set_joints({robot_model.JOINT_NAMES[i]: float(robot_model.STAND_POSE[i])
                       for i in idx})
        posture.append((jt, tuple(idx)))

    if tc.regularization > 0:
        solver.add_regularization_task(tc.regularization)

    sc = None
    if use_sc:
        sc = solver.add_avoid_self_collisions_constraint()
        sc.configure("self_collisions", "hard", 1.0)
        sc.self_collisions_margin = cfg.self_collision.margin_m
        sc.self_collisions_trigger = cfg.self_collision.trigger_m

    poly = solver.add_com_polygon_constraint([np.zeros(2)], cfg.support.com_margin_m)
    poly.configure("com_polygon", "hard", 1.0)
    prob = WBCProblem(robot=robot, solver=solver, feet=feet, com=com, com_polygon=poly,
                      trunk=trunk, posture=posture, self_collision=sc,
                      q_idx=robot_model.placo_q_indices(robot), config=cfg)
    prob.set_polygon(prob.support_polygon(SIDES))
    return prob


def set_posture(prob: WBCProblem, q_ref: np.ndarray) -> None:
    """Posture task targets from the (smoothed) reference (20,) [rad] (skipped when they are
    the targets already set)."""
    q = np.asarray(q_ref, dtype=float).tolist()
    if q == prob._posture_last:
        return
    prob._posture_last = q
    for jt, idx, names in prob._posture_groups():
        jt.set_joints(dict(zip(names, q if idx is None else [q[i] for i in idx], strict=True)))


def solve_wbc(prob: WBCProblem) -> np.ndarray:
    """One QP solve + integration of the placo state; returns the joint targets (20,) [rad].

    Raises whatever placo raises on an infeasible problem (the caller's fail-safe handles it).
    """
    prob.solver.solve(True)
    prob.robot.update_kinematics()
    return prob.joints()
