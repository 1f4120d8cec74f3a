"""The retargeting IK of one frame: placo tasks that put the robot's limbs along the person's.

:class:`FrameRetargeter` builds placo's :class:`KinematicsSolver` on the robot and solves one
frame of limb directions (from :mod:`mimetic_robot.person_geometry`) at a time; the whole-motion
and online retargeting of :mod:`mimetic_robot.retarget` build on it. Per frame:

1. **Targets.** The robot's trunk is held at the origin (floating base masked); elbow, hand,
   knee and ankle targets are the robot's own shoulder / hip centres plus the person's
   directions times the robot's limb lengths (measured from the MJCF by forward kinematics).
   Eight soft position tasks (weight 1); each foot gets a very weak axis-alignment task
   (sole normal = world up, expressed in the trunk frame; weight ``foot_weight``), which
   alone fixes the two ankle joints of each leg and never trades off limb directions; a
   prior holds each hip and shoulder yaw at 0 with a weight that grows as the person's knee /
   elbow straightens (``yaw_weight`` + ``yaw_straight_weight * exp(-(bend / yaw_bend)^2)``):
   a straight limb leaves its yaw free and Kinect noise would otherwise spin it to its limits;
   a bent limb (> 0.3 rad) is biased by well under 0.01 rad. Weights refer to squared errors
   in m (positions) and rad (axes, joints).
2. **Solve.** placo's :class:`KinematicsSolver` with joint limits on, warm-started from the
   previous frame's solution, ``iterations`` QP steps a frame. On the first frame, and
   whenever a limb stays far off (local minimum at a joint limit), the chain is re-seeded
   with a closed-form solution of the default robot's arm (pitch-roll-yaw-elbow) and leg
   (yaw-roll-pitch-knee-pitch-roll) layout, and the better of the two results is kept.
   Seeds: :mod:`mimetic_robot.retarget_seeds`.

The limb error of a frame is ``1 - cos`` per limb (:mod:`mimetic_robot.retarget_result`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from mimetic_robot import model as robot_model
from mimetic_robot.person_geometry import LIMB_INDEX, LIMBS, REQUIRED_JOINTS, unit
from mimetic_robot.retarget_config import RetargetConfig
from mimetic_robot.retarget_seeds import arm_seed, leg_seed

from mimetic.errors import ModelFileError

__all__ = ["ROBOT_POINTS", "FrameRetargeter"]

#: Robot frame (placo / MJCF body) standing for each canonical joint: shoulder = centre of the
#: 3 shoulder axes, elbow = elbow axis, wrist = fist centre, hip = centre of the 3 hip axes,
#: knee = knee axis, ankle = ankle axes.
ROBOT_POINTS: dict[str, str] = {
    "l_shoulder": "l_shoulder_roll_link",
    "l_elbow": "l_forearm_link",
    "l_wrist": "left_hand",
    "r_shoulder": "r_shoulder_roll_link",
    "r_elbow": "r_forearm_link",
    "r_wrist": "right_hand",
    "l_hip": "l_thigh_link",
    "l_knee": "l_shank_link",
    "l_ankle": "l_ankle_pitch_link",
    "r_hip": "r_thigh_link",
    "r_knee": "r_shank_link",
    "r_ankle": "r_ankle_pitch_link",
}

#: q slices of the chains of :data:`LIMBS` pairs: left arm, right arm, left leg, right leg.
_CHAIN_SLICES = (slice(12, 16), slice(16, 20), slice(0, 6), slice(6, 12))


class FrameRetargeter:
    """placo IK retargeting of one frame's limb directions onto the robot (module docstring).

    Args:
        config: parameters (default :class:`RetargetConfig`).
        robot: a placo robot of the default model (default :func:`mimetic_robot.model.load_placo`
            without collision pairs); its state is used as the solver's working copy.

    Raises:
        ModelFileError: the robot lacks a frame of :data:`ROBOT_POINTS`.
    """

    def __init__(self, config: RetargetConfig | None = None, robot: object | None = None):
        import placo

        self.config = config or RetargetConfig()
        self.robot = robot if robot is not None else robot_model.load_placo(collision_pairs=False)
        r = self.robot
        frames = set(r.frame_names())
        for f in list(ROBOT_POINTS.values()) + ["left_foot", "right_foot"]:
            if f not in frames:
                raise ModelFileError(
                    f"robot has no frame {f!r} (needed by retargeting); frames: "
                    + ", ".join(sorted(frames)),
                    path=str(robot_model.MJCF_PATH),
                )
        self.joint_names = tuple(robot_model.JOINT_NAMES)
        self.qidx = np.array([r.get_joint_offset(n) for n in self.joint_names])
        self.lower, self.upper = robot_model.joint_limits()
        # zero pose, trunk at the origin: robot geometry
        q = np.array(r.state.q, dtype=float)
        q[:7] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        q[self.qidx] = 0.0
        r.state.q = q
        r.update_kinematics()
        pts = {k: r.get_T_world_frame(f)[:3, 3].copy() for k, f in ROBOT_POINTS.items()}
        self.points0 = np.array([pts[k] for k in REQUIRED_JOINTS])
        self.limb_length = np.array(
            [np.linalg.norm(pts[c] - pts[p]) for _, p, c in LIMBS], dtype=float
        )
        dirs0 = np.array([(pts[c] - pts[p]) / np.linalg.norm(pts[c] - pts[p]) for _, p, c in LIMBS])
        # closed-form seeds assume every limb hangs along -z at the zero pose (default robot)
        self.seeds_ok = bool(np.allclose(dirs0, [0.0, 0.0, -1.0], atol=1e-6))
        hips = 0.5 * (pts["l_hip"] + pts["r_hip"])
        self.trunk_from_hips = -hips  # trunk origin relative to mid-hips, trunk frame [m]
        self.leg_length = float(np.mean(self.limb_length[4:8]) * 2.0)
        # solver
        s = placo.KinematicsSolver(r)
        s.mask_fbase(True)
        s.enable_joint_limits(True)
        s.enable_velocity_limits(False)
        if self.config.regularization > 0:
            s.add_regularization_task(self.config.regularization)
        self.solver = s
        self.tasks = []
        for _, _, c in LIMBS:
            frame = ROBOT_POINTS[c]
            t = s.add_position_task(frame, pts[c].copy())
            t.configure(f"pos_{c}", "soft", 1.0)
            self.tasks.append(t)
        # one yaw prior per chain (l arm, r arm, l leg, r leg), weighted per frame by the bend
        self.yaw_tasks = []
        for name in ("l_shoulder_yaw", "r_shoulder_yaw", "l_hip_yaw", "r_hip_yaw"):
            jt = s.add_joints_task()
            jt.set_joints({name: 0.0})
            jt.configure(f"prior_{name}", "soft", self.config.yaw_weight)
            self.yaw_tasks.append(jt)
        self.foot_tasks = []
        for side, frame in (("l", "left_foot"), ("r", "right_foot")):
            t = s.add_axisalign_task(frame, np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0]))
            t.configure(f"flat_{side}", "soft", self.config.foot_weight)
            self.foot_tasks.append(t)
        self._frames = [ROBOT_POINTS[j] for j in REQUIRED_JOINTS]
        self._started = False
        self._q = np.zeros(len(self.joint_names))
        #: placo solves that raised or returned NaN (iterate dropped, last good q kept)
        self.solver_failures = 0

    # -- state --------------------------------------------------------------------------------
    def reset(self, q0: np.ndarray | None = None) -> None:
        """Forget the warm start (next frame is solved from a closed-form seed or ``q0``)."""
        self._started = False
        if q0 is not None:
            self._set_q(np.asarray(q0, dtype=float))

    def _set_q(self, q: np.ndarray) -> None:
        self.robot.state.q[self.qidx] = q
        self.robot.update_kinematics()

    def _get_q(self) -> np.ndarray:
        return np.array(self.robot.state.q[self.qidx], dtype=float)

    def robot_points(self) -> np.ndarray:
        """Current robot positions (12, 3) [m] of :data:`REQUIRED_JOINTS` in the trunk frame."""
        r = self.robot
        return np.array([r.get_T_world_frame(f)[:3, 3] for f in self._frames])

    def robot_directions(self) -> np.ndarray:
        """Current robot limb directions (8, 3) in the trunk frame."""
        p = self.robot_points()
        return unit(p[LIMB_INDEX[:, 1]] - p[LIMB_INDEX[:, 0]])

    # -- one frame ----------------------------------------------------------------------------
    def _targets(self, dirs: np.ndarray) -> np.ndarray:
        """Target points (8, 3) [m] of the distal joints, chained from the robot's roots."""
        root = self.points0
        L = self.limb_length
        out = np.empty((8, 3))
        for k in (0, 2, 4, 6):  # proximal limb of each chain, then its distal limb
            out[k] = root[LIMB_INDEX[k, 0]] + L[k] * dirs[k]
            out[k + 1] = out[k] + L[k + 1] * dirs[k + 1]
        return out

    def _iterate(self, n: int) -> None:
        """Run up to ``n`` warm-started solver iterations.

        placo raises ``RuntimeError`` (e.g. "QPError: NaN in the QP solution") on degenerate
        problems such as a perfectly planar, noise-free pose; the iterate is then dropped and
        the last good configuration kept, so a failed solve never reaches the output.
        """
        s, tol = self.solver, self.config.tolerance
        for _ in range(n):
            q_prev = self._get_q()
            try:
                s.solve(True)
            except RuntimeError:
                self.solver_failures += 1
                self._set_q(q_prev)
                break
            self.robot.update_kinematics()
            if not np.isfinite(self._get_q()).all():
                self.solver_failures += 1
                self._set_q(q_prev)
                break
            if max(t.error_norm() for t in self.tasks) < tol:
                break

    def _seed(self, dirs: np.ndarray, Rf: np.ndarray, chains: Sequence[int]) -> None:
        """Set the chains (0 l arm, 1 r arm, 2 l leg, 3 r leg) to closed-form seeds."""
        q = self._get_q()
        lo, hi = self.lower, self.upper
        for c in chains:
            if c < 2:
                sl = slice(12 + 4 * c, 16 + 4 * c)
                q[sl] = arm_seed(dirs[2 * c], dirs[2 * c + 1], q[sl], lo[sl], hi[sl])
            else:
                sl = slice(6 * (c - 2), 6 * (c - 1))
                q[sl] = leg_seed(dirs[2 * c], dirs[2 * c + 1], Rf[c - 2], q[sl], lo[sl], hi[sl])
        self._set_q(q)

    def solve_frame(
        self, dirs: np.ndarray, foot_R: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """Solve one frame.

        Args:
            dirs: (8, 3) person limb directions in the trunk frame (unit, :data:`LIMBS` order).
            foot_R: (3, 3) foot orientation target in the trunk frame (both feet).

        Returns:
            (q (20,) [rad] in JOINT_NAMES order, limb error (8,) ``1 - cos``, clamped flag).
        """
        cfg = self.config
        for t, x in zip(self.tasks, self._targets(dirs), strict=True):
            t.target_world = x
        for t in self.foot_tasks:
            t.targetAxis_world = foot_R[:, 2]
        cos_bend = np.sum(dirs[0::2] * dirs[1::2], axis=1).clip(-1.0, 1.0)
        bend = np.arccos(cos_bend)
        w = cfg.yaw_weight + cfg.yaw_straight_weight * np.exp(-((bend / cfg.yaw_bend) ** 2))
        for t, wk in zip(self.yaw_tasks, w, strict=True):
            t.configure(t.name, "soft", float(wk))
        Rf = (foot_R, foot_R)
        if not self._started:
            if self.seeds_ok:
                self._seed(dirs, Rf, range(4))
            self._iterate(cfg.first_iterations)
            self._started = True
        else:
            self._iterate(cfg.iterations)
        err = 1.0 - np.sum(self.robot_directions() * dirs, axis=1)
        if self.seeds_ok and err.max() > cfg.reseed_error:
            bad = [c for c in range(4) if max(err[2 * c], err[2 * c + 1]) > cfg.reseed_error]
            q_keep, e_keep = self._get_q(), err
            self._seed(dirs, Rf, bad)
            e_seed = 1.0 - np.sum(self.robot_directions() * dirs, axis=1)
            if e_seed.sum() < e_keep.sum() - cfg.reseed_error:  # the seed is clearly better
                self._iterate(cfg.reseed_iterations)
                err = 1.0 - np.sum(self.robot_directions() * dirs, axis=1)
            if err is e_keep or err.sum() > e_keep.sum():
                self._set_q(q_keep)
                err = e_keep
        q = np.clip(self._get_q(), self.lower, self.upper)
        at_limit = (q - self.lower < cfg.limit_margin) | (self.upper - q < cfg.limit_margin)
        clamped = False
        for c, sl in enumerate(_CHAIN_SLICES):
            if at_limit[sl].any() and max(err[2 * c], err[2 * c + 1]) > cfg.clamp_error:
                clamped = True
        return q, np.maximum(err, 0.0), clamped
