"""The whole-body controller: reference in, measured state in, safe joint targets out.

Per WBC tick (:meth:`WholeBodyController.step`):

1. reference check (a NaN reference is counted and replaced by the last finite one), Ruckig
   smoothing (:mod:`mimetic_control.smoothing`);
2. measurement check (a non-finite measurement is counted, the last safe command is held);
   the measurement turned into the plan's heading (:class:`mimetic_control.geometry.
   PlanHeading`: the robot yaws over a fight, the plan keeps its heading);
3. push recovery by stepping (:mod:`mimetic_control.stepping`): when the measured capture point
   leaves the support polygon, a planned step; while it lasts the reference is replaced by the
   guard pose (through the smoother) and its labels by the step's; at a recovery step's
   touchdown the QP state is re-synchronised to the measured robot;
4. support sequencing from the reference's ``support`` labels: phases ``double`` / ``shift`` /
   ``single`` / ``land`` / ``settle``, the leg posture held or blended around a lift, the swing
   foot and landing targets (:mod:`mimetic_control.support`);
5. targets: CoM = phase's nominal point + balance correction from the measured CoM / capture
   point (:mod:`mimetic_control.balance`), trunk orientation against the measured tilt,
   posture = smoothed reference, swing foot = the reference's foot pose relative to the stance
   foot (forward kinematics of the reference on a second placo model), lifted to at least
   ``support.swing_clearance_m``;
6. QP solve (:mod:`mimetic_control.wbc`); the result goes through the fail-safe
   (:mod:`mimetic_control.failsafe`); on failure the last safe command is held and the QP is
   re-synchronised to the measured state.

Nominal CoM (before the balance correction): sagittal always the stance's centre (as at
STAND_POSE); lateral in double support the reference's own weight shift limited to
``double_lateral_limit_m`` around the centre, over the stance sole otherwise; it moves with
limited speed/acceleration (``shift_speed_mps``, ``shift_accel_mps2``).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from mimetic_control.balance import BalanceFeedback
from mimetic_control.config import ControllerConfig
from mimetic_control.failsafe import FailSafe
from mimetic_control.geometry import PlanHeading, signed_margin
from mimetic_control.measurement import Measurement
from mimetic_control.reference import SUPPORT_LABELS
from mimetic_control.smoothing import RuckigSmoother
from mimetic_control.stepping import StepRecovery
from mimetic_control.support import SupportSchedule
from mimetic_control.wbc import SIDES, WBCProblem, build_wbc, set_posture, solve_wbc
from mimetic_robot import model as robot_model

from mimetic.errors import DataFormatError

#: one QP solve: problem in, joint targets (20,) [rad] out (raises on an infeasible problem)
SolveFn = Callable[[WBCProblem], np.ndarray]


def _inside(point: np.ndarray, polygon: np.ndarray, margin: float) -> np.ndarray:
    """``point`` moved toward the polygon's centroid until it is ``margin`` [m] inside."""
    if signed_margin(point, polygon) >= margin:
        return point
    c = polygon.mean(axis=0)
    if signed_margin(c, polygon) <= margin:
        return c
    lo, hi = 0.0, 1.0  # bisection on the segment centroid -> point
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        if signed_margin(c + mid * (point - c), polygon) >= margin:
            lo = mid
        else:
            hi = mid
    return c + lo * (point - c)


class WholeBodyController:
    """Reference + measurement -> joint position targets, with support switching and
    fail-safe. One instance per run; the QP is built once and reused.

    Args:
        cfg: controller configuration.
        self_collision: override ``cfg.self_collision.enabled``
            (see :func:`mimetic_control.wbc.build_wbc`).
        solve: the QP solve step, called once per tick with the problem
            (default :func:`mimetic_control.wbc.solve_wbc`). This is the failure-injection
            seam: a wrapper that raises ``RuntimeError`` / ``ValueError`` (or returns a
            non-finite or jumping command) exercises the fail-safe exactly as an infeasible
            QP does (``tests/test_control_failsafe.py``).

    The support state machine is :attr:`schedule`
    (:class:`~mimetic_control.support.SupportSchedule`).
    """

    def __init__(self, cfg: ControllerConfig, *, self_collision: bool | None = None,
                 solve: SolveFn | None = None) -> None:
        self.cfg = cfg
        self.prob: WBCProblem = build_wbc(cfg, self_collision=self_collision)
        self._dt = cfg.wbc_dt  # [s]
        self.solve: SolveFn = solve_wbc if solve is None else solve
        self.ref_robot = robot_model.load_placo(collision_pairs=False)
        self.ref_q_idx = robot_model.placo_q_indices(self.ref_robot)
        self._foot_frames = (robot_model.FOOT_FRAMES["left"], robot_model.FOOT_FRAMES["right"])
        sm = cfg.smoothing
        self.smoother = RuckigSmoother(cfg.wbc_dt, sm.max_velocity, sm.max_acceleration,
                                       sm.max_jerk)
        self.balance = BalanceFeedback(cfg)
        self.schedule = SupportSchedule(cfg, self.prob, self.ref_robot, self.balance.omega)
        self.recovery = StepRecovery(cfg, self.schedule, self.balance.omega)
        self.heading = PlanHeading()  # the measurement turned into the plan's heading
        lo, hi = robot_model.joint_limits()
        self.failsafe = FailSafe(robot_model.STAND_POSE, lo, hi,
                                 cfg.failsafe.max_command_step_rad,
                                 cfg.failsafe.max_consecutive_failures)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to STAND_POSE, both feet in support at their current placo poses."""
        p = self.prob
        q = np.array(p.robot.state.q, dtype=float)
        q[0:7] = (0.0, 0.0, robot_model.stand_height(), 0.0, 0.0, 0.0, 1.0)
        q[p.q_idx] = robot_model.STAND_POSE
        p.robot.state.q = q
        p.robot.update_kinematics()
        self.schedule.reset()
        self.recovery.reset()
        self.heading.reset()
        self.t = 0.0
        self.com_offset = np.asarray(p.robot.com_world())[:2] - self._feet_center(SIDES)
        self.com_nominal = np.asarray(p.robot.com_world())[:2].copy()
        self.com_vel_nominal = np.zeros(2)
        self.yaw0 = 0.0
        self.smoother.reset(robot_model.STAND_POSE)
        self.q_ref_last = robot_model.STAND_POSE.copy()
        self.q_ref_prev_decision = robot_model.STAND_POSE.copy()
        self.dq_ref = np.zeros(robot_model.N_JOINTS)
        self.ddq_ref = np.zeros(robot_model.N_JOINTS)
        self.q_smooth = robot_model.STAND_POSE.copy()
        self.failsafe.q_safe = robot_model.STAND_POSE.copy()
        self._zero = np.zeros(robot_model.N_JOINTS)
        self.last_ok = True
        self._ref_q = np.array(self.ref_robot.state.q, dtype=float)
        self._q_ref_seen: object = None
        self._q_ref_finite = True
        self._q_ref_new = False

    def _feet_center(self, sides: tuple[str, ...]) -> np.ndarray:
        if len(sides) == 1:
            return np.array(self.prob.feet[sides[0]].T_world_frame[:2, 3])
        a = self.prob.feet[sides[0]].T_world_frame[:2, 3]
        b = self.prob.feet[sides[1]].T_world_frame[:2, 3]
        return 0.5 * (a + b)

    def resync(self, meas: Measurement) -> None:
        """Re-synchronise the QP state to the measured robot (after a failed solve)."""
        self._sync_plan(meas)
        # hard foot tasks restart satisfied at the re-synchronised feet
        self.schedule.restart_feet()
        self.failsafe.stats.resyncs += 1

    def _sync_plan(self, meas: Measurement, sides: tuple[str, ...] | None = None) -> None:
        """The placo state = the measured robot, placed at the planned support feet (default:
        the feet in support now)."""
        p = self.prob
        q = np.array(p.robot.state.q, dtype=float)
        # express the measured robot in the planned world: align the measured support feet
        sides = self.schedule.sides() if sides is None else sides
        offset = np.zeros(3)
        offset[:2] = self._feet_center(sides) - np.mean(
            [meas.foot_pos[s][:2] for s in sides], axis=0)
        q[0:3] = meas.base_pos + offset
        w, x, y, z = meas.base_quat
        q[3:7] = (x, y, z, w)
        q[p.q_idx] = meas.q
        p.robot.state.q = q
        p.robot.update_kinematics()

    def _update_ref_robot(self) -> None:
        r = self.ref_robot
        q = self._ref_q
        q[self.ref_q_idx] = self.q_smooth
        r.state.q = q
        r.update_kinematics()

    def _reference_com(self, fl: list, fr: list) -> np.ndarray:
        """Planned-world CoM (2,) [m] of the smoothed reference in double support: its CoM
        relative to its two feet, placed on the planned support feet ``fl``, ``fr`` (their
        task targets as nested lists; the motion library's own weight shift, already
        smooth)."""
        r = self.ref_robot
        com = r.com_world().tolist()
        a = r.get_T_world_frame(self._foot_frames[0]).tolist()
        b = r.get_T_world_frame(self._foot_frames[1]).tolist()
        return np.array([
            0.5 * (fl[0][3] + fr[0][3]) + (com[0] - 0.5 * (a[0][3] + b[0][3])),
            0.5 * (fl[1][3] + fr[1][3]) + (com[1] - 0.5 * (a[1][3] + b[1][3]))])

    # ------------------------------------------------------------------ targets
    def _set_targets(self, meas: Measurement) -> None:
        p = self.prob
        sc = self.cfg.support
        sched = self.schedule
        phase, stance = sched.phase, sched.stance
        single = phase in ("shift", "single", "land") and stance is not None
        # plain floats from here (numpy scalars cost several times more per operation)
        fl = p.feet["left"].T_world_frame.tolist()
        fr = p.feet["right"].T_world_frame.tolist()
        off = self.com_offset.tolist()
        if single and sched.step is not None and self.recovery.state == "stepping":
            # a recovery step: toward the middle of the stance foot and the landing point
            st_T = fl if stance == "left" else fr
            tgt = sched.step.target
            desired = np.array([0.5 * (st_T[0][3] + float(tgt[0, 3])) + off[0],
                                0.5 * (st_T[1][3] + float(tgt[1, 3]))])
        elif single:
            # over the stance sole's centre (sagittal offset as at STAND_POSE), a few mm inward
            st_T = fl if stance == "left" else fr
            w = 0.003 if stance == "left" else -0.003
            desired = np.array([st_T[0][3] + off[0] - st_T[0][1] * w,
                                st_T[1][3] - st_T[1][1] * w])
        else:
            # double support: sagittal fixed (centred), lateral = the reference's own weight
            # shift, kept inside the two soles' polygon
            cx = 0.5 * (fl[0][3] + fr[0][3]) + off[0]
            cy = 0.5 * (fl[1][3] + fr[1][3]) + off[1]
            desired = self._reference_com(fl, fr)
            desired[0] = cx
            lim = sc.double_lateral_limit_m
            desired[1] = min(max(desired[1], cy - lim), cy + lim)
            desired = _inside(desired, p.support_polygon(SIDES), sc.shift_margin_m)
        # nominal CoM: velocity- and acceleration-limited approach of the desired point
        dt = self._dt
        nom = self.com_nominal.tolist()
        vel = self.com_vel_nominal.tolist()
        des = desired.tolist()
        dx, dy = des[0] - nom[0], des[1] - nom[1]
        n = math.hypot(dx, dy)
        a = sc.shift_accel_mps2
        if n < 1e-6:
            vx = vy = 0.0
        else:
            sp = min(sc.shift_speed_mps, math.sqrt(2.0 * a * n))
            vx, vy = dx / n * sp, dy / n * sp
        dvx, dvy = vx - vel[0], vy - vel[1]
        nv = math.hypot(dvx, dvy)
        if nv > a * dt:
            dvx *= a * dt / nv
            dvy *= a * dt / nv
        vel = (vel[0] + dvx, vel[1] + dvy)
        nom = (nom[0] + vel[0] * dt, nom[1] + vel[1] * dt)
        self.com_vel_nominal = np.array(vel)
        self.com_nominal = np.array(nom)

        mf = meas.foot_pos
        if single and phase != "shift":  # the sides carrying the robot: the stance foot
            mfx, mfy = mf[stance][:2].tolist()
            pfx, pfy = st_T[0][3], st_T[1][3]
        else:
            ml, mr = mf["left"].tolist(), mf["right"].tolist()
            mfx, mfy = 0.5 * (ml[0] + mr[0]), 0.5 * (ml[1] + mr[1])
            pfx, pfy = 0.5 * (fl[0][3] + fr[0][3]), 0.5 * (fl[1][3] + fr[1][3])
        c_plan = p.robot.com_world().tolist()
        mc = meas.com.tolist()
        mv = meas.com_vel.tolist()
        kx, ky = self.balance.com_correction_xy(mc[0] - mfx, mc[1] - mfy, mv[0], mv[1],
                                                c_plan[0] - pfx, c_plan[1] - pfy)
        p.com.target_world = np.array([nom[0] + kx, nom[1] + ky, c_plan[2]])
        p.trunk.R_world_frame = self.balance.trunk_target(meas.base_rot, self.yaw0)
        set_posture(p, sched.posture(self.q_smooth))
        sched.place_swing_foot()

    # ------------------------------------------------------------------ tick
    def step(self, t: float, q_ref: np.ndarray, label: str, meas: Measurement,
             *, new_decision: bool = False) -> np.ndarray:
        """One WBC tick at time ``t`` [s]: returns the joint targets (20,) [rad] to send.

        ``q_ref`` (20,) [rad] and ``label`` are the latest decision (held between decisions;
        the same array may be passed again, but not modified in place: a new decision is a new
        array); ``new_decision`` marks the tick a new decision arrived (for its velocity
        estimate). A NaN in ``q_ref`` is counted every tick it is passed and the last finite
        reference is used instead.

        Raises:
            DataFormatError: ``label`` is not one of :data:`SUPPORT_LABELS`.
        """
        self.t = t
        fs = self.failsafe
        if new_decision or q_ref is not self._q_ref_seen:  # checked once per decision
            self._q_ref_seen = q_ref
            self._q_ref_finite = bool(np.isfinite(q_ref).all())
            self._q_ref_new = True
        if not self._q_ref_finite:
            fs.nan()
            new_decision = False
        elif self._q_ref_new:
            self._q_ref_new = False
            q_ref = np.array(q_ref, dtype=float)
            if new_decision:
                period = self.cfg.rates.decision_period_s
                dq = (q_ref - self.q_ref_prev_decision) / period
                self.ddq_ref = (dq - self.dq_ref) / period
                self.dq_ref = dq
                self.q_ref_prev_decision = q_ref
            self.q_ref_last = q_ref
        q_ref = self.q_ref_last
        if label not in SUPPORT_LABELS:
            raise DataFormatError(f"unknown support label {label!r} at t = {t:.3f} s: expected "
                                  f"one of {', '.join(SUPPORT_LABELS)}", field="support")
        rec = self.recovery
        finite = meas.finite()
        if finite:  # the measured robot turned into the plan's heading (it yaws in a fight)
            sides = self.schedule.sides()
            meas = self.heading.turn(meas, {s: self.prob.feet[s].T_world_frame for s in sides},
                                     sides)
            rec.update(t, meas, label)
        if rec.holding:  # the pattern abandoned for a recovery: the guard pose, smoothed
            self.q_smooth = self.smoother.update(robot_model.STAND_POSE, self._zero,
                                                 self._zero)
        else:
            self.q_smooth = self.smoother.update(q_ref, self.dq_ref, self.ddq_ref)
        label = rec.label(label)
        self._update_ref_robot()

        if not finite:
            fs.nan()
            q, ok = fs.accept(None)
            self.last_ok = ok
            return q

        self.schedule.update(t, label, meas, self.q_smooth)
        if self.schedule.resync_request:  # a recovery step landed: the plan = the robot again
            self._sync_plan(meas, (self.schedule.stance,))
            self.schedule.replant()
            self.com_nominal = np.asarray(self.prob.robot.com_world())[:2].copy()
            self.com_vel_nominal = np.zeros(2)
        self._set_targets(meas)
        q_new: np.ndarray | None
        try:
            q_new = self.solve(self.prob)
        except (RuntimeError, ValueError):
            q_new = None
        q_cmd, ok = fs.accept(q_new)
        if not ok:
            self.resync(meas)
        self.last_ok = ok
        return q_cmd
