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

Before each solve, :class:`NearPairs` leaves in placo's collision model only the pairs that
may be closer than the self-collision trigger (the others give no constraint row): the same QP,
without placo computing some 50 far pairs' distances every tick (it builds a new pinocchio
``GeometryData`` per solve, about 3 us a pair).

:class:`WBCProblem` holds the solver and every task handle, so tests can inspect the problem
without solving it. The support state machine lives in :mod:`mimetic_control.support`, the
measured-state feedback in :mod:`mimetic_control.balance`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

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
    #: pre-selection of the self-collision pairs (None without self-collision avoidance);
    #: after a solve the robot's collision model holds only the near pairs:
    #: ``near_pairs.distances()`` gives every pair's distance, ``near_pairs.restore()`` puts
    #: every pair back
    near_pairs: NearPairs | None = field(default=None, repr=False)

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


class NearPairs:
    """Hands placo's self-collision constraint only the pairs that can give it a row.

    Every solve, placo's ``AvoidSelfCollisionsConstraint`` computes the distance of every pair
    of the robot's collision model (building a new pinocchio ``GeometryData`` each time, about
    3 us a pair: the 59 pairs cost more than the rest of the QP) and adds one row per pair closer
    than its trigger, in the model's pair order. :meth:`update`, called just before the solve,
    leaves in the collision model only the pairs that may be closer than the trigger + ``slack``
    [m], in their original order: the constraint rows, hence the QP and its solution, are
    exactly those of the full list.

    Which pairs: a pair's distance is computed (a persistent ``GeometryData`` of the full list:
    the same pinocchio / coal call on the same configuration, so the same value as placo's)
    only while it is not certified far: a lower bound of its distance, ``d`` when computed
    minus what it may have lost since, stays at or above trigger + slack. A self-distance
    depends on the joint angles only, and turning joint ``j`` by ``dq_j`` moves a body beyond
    it (relative to the other body of the pair) by at most ``r_j |dq_j|``, ``r_j`` a bound on
    the distance from the joint's axis to the body's points (the lengths of the links in
    between + the geom's bounding sphere). So the pairs far apart are computed once in a while,
    the near ones every solve; any change of the placo state (integration, re-synchronisation)
    is seen as a joint-angle difference.
    """

    def __init__(self, robot: placo.HumanoidRobot, constraint: Any, slack: float = 1e-4) -> None:
        self.robot = robot
        self.constraint = constraint
        self.slack = float(slack)
        self._model = robot.model
        self._cm = robot.collision_model
        self.pairs = [(int(cp.first), int(cp.second)) for cp in self._cm.collisionPairs]
        self._objs = [pin.CollisionPair(i, j) for i, j in self.pairs]
        self._full = self._cm.copy()
        self._data = self._model.createData()
        self._gdata = pin.GeometryData(self._full)
        self._results = list(self._gdata.distanceResults)  # live views, refreshed per compute
        self._lip = _pair_lipschitz(self._model, self._full, self.pairs)  # (pairs, nq) [m/rad]
        self._active = set(range(len(self.pairs)))  # pairs our GeometryData computes
        #: a computed pair farther than trigger + slack + this [m] is no longer computed
        #: (until its certificate runs out); nearer ones stay active (no toggling every tick)
        self.hysteresis = 0.01
        self.reset()

    def reset(self) -> None:
        """Forget the certificates (every pair computed at the next update)."""
        self._q: np.ndarray | None = None
        self._bound = np.full(len(self.pairs), -np.inf)  # certified lower bounds of d [m]
        self._near: list[int] | None = None  # the pairs left in the collision model
        self.computed = 0  # pair distances computed so far (diagnostics)

    def distances(self) -> list[float]:
        """Distance [m] of every pair (full list, in order) at the robot's current state."""
        for k in range(len(self.pairs)):
            self._gdata.activateCollisionPair(k)
        self._active = set(range(len(self.pairs)))
        pin.computeDistances(self._model, self._data, self._full, self._gdata,
                             np.asarray(self.robot.state.q))
        return [r.min_distance for r in self._results]

    def update(self) -> int:
        """Keep only the possibly near pairs in the robot's collision model; returns their
        number."""
        q = np.array(self.robot.state.q)
        bound = self._bound
        if self._q is not None:
            bound -= self._lip @ np.abs(q - self._q)
        self._q = q
        lim = self.constraint.self_collisions_trigger + self.slack
        need = (bound < lim).nonzero()[0].tolist()
        near: list[int] = []
        if need:
            gd, active = self._gdata, self._active
            for k in need:
                if k not in active:
                    gd.activateCollisionPair(k)
                    active.add(k)
            pin.computeDistances(self._model, self._data, self._full, gd, q)
            res = self._results
            far = lim + self.hysteresis
            for k in need:
                d = res[k].min_distance
                bound[k] = d
                if d < lim:
                    near.append(k)
                elif d > far:  # far for a while: no longer computed
                    gd.deactivateCollisionPair(k)
                    active.discard(k)
            self.computed += len(need)
        if near != self._near:
            self._set(near)
        return len(near)

    def restore(self) -> None:
        """Every pair back in the robot's collision model (and the certificates dropped)."""
        self._set(list(range(len(self.pairs))))
        self.reset()

    def _set(self, keep: list[int]) -> None:
        """The robot's collision model = the pairs ``keep`` (increasing indices), in order."""
        cm = self._cm
        cm.removeAllCollisionPairs()
        for k in keep:
            cm.addCollisionPair(self._objs[k])
        self._near = keep


_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")


def _pair_lipschitz(model: pin.Model, geoms: pin.GeometryModel,
                    pairs: list[tuple[int, int]]) -> np.ndarray:
    """(pairs, nq) bounds [m/rad]: how fast each pair's distance can change per radian of each
    joint (0 for the free flyer and the joints that move both bodies alike).

    For a revolute joint ``j`` on the kinematic path between the pair's two parent joints, the
    body beyond ``j`` turns about ``j``'s axis; its points are at most ``reach(j, geom)`` from
    the axis: the joint-to-joint translations from ``j`` down to the geom's parent joint, the
    geom placement's translation and its bounding-sphere radius (triangle inequality; valid in
    every configuration). Raises ValueError for a joint that is not revolute (one dof)."""
    parents = list(model.parents)
    lengths = [float(np.linalg.norm(p.translation)) for p in model.jointPlacements]

    def chain(j: int) -> list[int]:  # joint j and its ancestors, j first, root (0) excluded
        out = []
        while j > 0:
            out.append(j)
            j = parents[j]
        return out

    def reach(g: int) -> dict[int, float]:  # joint -> bound on |point of geom - joint origin|
        go = geoms.geometryObjects[g]
        shape = go.geometry
        shape.computeLocalAABB()
        r = (float(np.linalg.norm(go.placement.translation))
             + float(np.linalg.norm(shape.aabb_center)) + float(shape.aabb_radius)
             + float(shape.getSweptSphereRadius()))
        out = {}
        for j in chain(int(go.parentJoint)):
            out[j] = r
            r += lengths[j]  # from j's parent joint to j
        return out

    lip = np.zeros((len(pairs), model.nq))
    for k, (a, b) in enumerate(pairs):
        ra, rb = reach(a), reach(b)
        for side, other in ((ra, rb), (rb, ra)):
            for j, r in side.items():
                if j in other:
                    continue  # moves both bodies alike
                if model.joints[j].shortname() not in _REVOLUTE:
                    raise ValueError(f"joint {model.names[j]!r} on a self-collision pair's "
                                     "path is not a one-dof revolute joint")
                lip[k, model.idx_qs[j]] = 1.01 * r + 1e-6  # rounding headroom
    return lip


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
                      q_idx=robot_model.placo_q_indices(robot), config=cfg,
                      near_pairs=None if sc is None else NearPairs(robot, sc))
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
    if prob.near_pairs is not None:
        prob.near_pairs.update()  # the far pairs give no row: not computed by placo
    prob.solver.solve(True)
    prob.robot.update_kinematics()
    return prob.joints()
