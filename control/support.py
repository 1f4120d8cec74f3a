"""Support sequencing: which feet carry the robot, and the feet and leg targets of each phase.

Phases (:data:`PHASE_CODES`): ``double`` -> (label says left/right) ``shift``: CoM moved over the
stance foot in double support (the swing leg's posture is frozen meanwhile: the reference
already lifts it but the foot is still a hard contact), until the label has asked for single
support for ``lift_delay_s`` and the planned CoM (by ``shift_margin_m``), the measured CoM and
the measured capture point (by half of it) are inside the stance sole -> ``single``: polygon
switched to the stance sole, the swing foot released (soft frame task) and following the
reference, at least ``swing_clearance_m`` high -> (label back to double, or the other foot, after
``min_single_s``; or at once if the measured capture point leaves the stance sole by
``emergency_capture_margin_m``) ``land``: swing foot brought down over ``land_time_s`` to its
lift-off placement (ended early when the foot's contact force exceeds ``touchdown_force_n``) ->
``settle``: foot hard again at its current planned pose, its target blended to the flat landing
pose, polygon of both soles, CoM back to the centre for ``settle_time_s`` -> ``double``. A shift
that does not reach the stance foot within ``shift_timeout_s`` is abandoned
(``aborted_lifts``). A :class:`~mimetic_control.scripted_step.ScriptedStep` (push recovery,
the step back to guard; :meth:`~SupportSchedule.begin_step`) replaces the reference's swing foot
and landing pose: at once from any phase, or after the weight shift. (All of these are fields
of the ``support`` section of
:class:`~mimetic_control.config.ControllerConfig`; times [s], lengths [m], forces [N].)

Leg posture: in ``single``/``land`` the legs follow the reference only while its label still asks
for this single support; once it has left the stance (the pattern ends, or a pattern switch cut
it -- the new pattern may already shift the weight onto the *other* foot) they hold their last
single-support reference until the swing foot is planted, then blend back to the reference over
the first half of ``settle``. (Following such a reference pulled the CoM off the stance sole
while the swing foot was still in the air: switch_storm seed 1, ``tests/test_control_switch.py``.)

:class:`SupportSchedule` owns this state and switches the QP's foot tasks and CoM polygon
(:class:`~mimetic_control.wbc.WBCProblem`). The whole-body controller
(:mod:`mimetic_control.controller`) calls it every WBC tick, in this order:
:meth:`~SupportSchedule.update` (phase transitions, planted-foot blend), then -- after its CoM
target -- :meth:`~SupportSchedule.posture` (the posture target, legs held or blended) and
:meth:`~SupportSchedule.place_swing_foot`; after a failed solve and the re-synchronisation of the
QP state, :meth:`~SupportSchedule.restart_feet`. Poses are (4, 4) homogeneous transforms in the
planned world [m].
"""

from __future__ import annotations

import numpy as np
import placo
from mimetic_control.config import ControllerConfig
from mimetic_control.geometry import signed_margin
from mimetic_control.measurement import Measurement
from mimetic_control.scripted_step import (
    ScriptedStep,
    descent_pose,
    smoothstep,
    swing_pose,
    tilt_compensated,
)
from mimetic_control.wbc import SIDES, WBCProblem
from mimetic_robot import model as robot_model

OTHER = {"left": "right", "right": "left"}
PHASE_CODES = {"double": 0, "shift": 1, "single": 2, "land": 3, "settle": 4}
LEGS = slice(0, 12)  # leg joints in JOINT_NAMES order


def flatten(T: np.ndarray) -> np.ndarray:
    """Pose (4, 4) on the floor: z = 0, roll = pitch = 0, yaw kept."""
    yaw = float(np.arctan2(T[1, 0], T[0, 0]))
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    out[:2, 3] = T[:2, 3]
    return out


class SupportSchedule:
    """The support-phase state machine of one controller (see the module docstring).

    State: ``phase`` (a key of :data:`PHASE_CODES`), ``stance`` (the supporting foot in
    ``shift``/``single``/``land``/``settle``, else None), ``phase_t0`` [s] (when the phase began),
    the lift-off, landing and planted-foot poses, the held leg postures; counters
    ``aborted_lifts`` and ``emergency_landings`` (kept over :meth:`reset`, for metrics.json).

    Args:
        cfg: controller configuration (``support`` section, ``wbc_dt``).
        prob: the whole-body QP whose foot tasks and CoM polygon are switched here.
        ref_robot: placo model of the smoothed reference (the caller updates its kinematics
            every tick before :meth:`update`): the reference's swing-foot pose.
        omega: capture-point natural frequency sqrt(g / h) [1/s].
    """

    def __init__(self, cfg: ControllerConfig, prob: WBCProblem,
                 ref_robot: placo.HumanoidRobot, omega: float) -> None:
        self.cfg = cfg
        self.prob = prob
        self.ref_robot = ref_robot
        self.omega = omega
        self.aborted_lifts = 0
        self.emergency_landings = 0
        self.land_time = cfg.support.land_time_s
        self.land_clearance = cfg.support.swing_clearance_m

    def reset(self) -> None:
        """Both feet in support at their current placo poses (flattened), phase ``double``."""
        p = self.prob
        for s in SIDES:
            p.feet[s].T_world_frame = flatten(
                p.robot.get_T_world_frame(robot_model.FOOT_FRAMES[s]))
            p.set_foot_support(s, True)
        p.set_polygon(p.support_polygon(SIDES))
        self.phase = "double"
        self.stance: str | None = None
        self.phase_t0 = 0.0
        self.t = 0.0
        self.label = "double"
        self.lift_rel: np.ndarray | None = None
        self.plant: tuple[str, np.ndarray, np.ndarray] | None = None
        self.plant_b: tuple[str, np.ndarray, np.ndarray] | None = None
        self.resync_request = False
        self.shift_q: np.ndarray | None = None
        self.land_from: np.ndarray | None = None
        self.land_to: np.ndarray | None = None
        self.swing_target: np.ndarray | None = None
        self.stance_legs: np.ndarray | None = None
        self.settle_legs: np.ndarray | None = None
        self.meas = Measurement()
        self.step: ScriptedStep | None = None          # the scripted step in progress
        self.pending_step: ScriptedStep | None = None  # ... after the weight shift

    def sides(self) -> tuple[str, ...]:
        """Feet currently carrying the robot (hard foot tasks)."""
        if self.phase in ("single", "land") and self.stance is not None:
            return (self.stance,)
        return SIDES

    def polygon(self) -> np.ndarray:
        """Current support polygon (CCW, (N, 2) [m]) at the planned feet."""
        return self.prob.support_polygon(self.sides())

    # ------------------------------------------------------------------ per tick
    def update(self, t: float, label: str, meas: Measurement, q_smooth: np.ndarray) -> None:
        """Advance to time ``t`` [s] with the reference's support ``label`` ("double", "left"
        or "right"), the measured state and the smoothed reference (20,) [rad]: phase
        transitions, then (in ``settle``) the planted foot's target blend."""
        self.t = t
        self.label = label
        self.meas = meas
        self._update_phase(label, meas, q_smooth)
        if self.phase == "settle":
            self._update_plant()

    def posture(self, q_smooth: np.ndarray) -> np.ndarray:
        """Posture target (20,) [rad] from the smoothed reference ``q_smooth``: the swing leg
        frozen during ``shift``, the legs held in ``single``/``land`` once the label has left
        the stance, blended back to the reference during ``settle``."""
        sc = self.cfg.support
        q_post = q_smooth
        if self.phase == "shift" and self.pending_step is not None:
            # the shift before a step back to guard: from a wide stance the legs must bend
            q_post = q_smooth.copy()
            q_post[LEGS] = self.prob.joints()[LEGS]
        elif self.phase == "shift" and self.shift_q is not None:
            # the swing leg keeps its posture from the start of the shift until lift-off: the
            # reference already lifts it, but the foot is still a hard contact
            q_post = q_smooth.copy()
            legs = slice(6, 12) if self.stance == "left" else slice(0, 6)
            q_post[legs] = self.shift_q[legs]
        elif self.phase in ("single", "land") and self.step is not None:
            # a scripted step: the legs' posture = the plan's own (no pull to the reference)
            q_post = q_smooth.copy()
            q_post[LEGS] = self.prob.joints()[LEGS]
            self.settle_legs = q_post[LEGS].copy()
        elif self.phase in ("single", "land"):
            # the legs follow the reference only while it asks for this single support: once
            # its label has left the stance (the pattern ends, or a switch cut it), its legs
            # already shift the weight back to the centre or onto the *other* foot, which
            # would pull the CoM off the stance sole while the swing foot is still in the air;
            # they hold their last single-support reference until the foot is planted
            if self.label == self.stance or self.stance_legs is None:
                self.stance_legs = q_smooth[LEGS].copy()
            else:
                q_post = q_smooth.copy()
                q_post[LEGS] = self.stance_legs
            self.settle_legs = q_post[LEGS].copy()
        elif self.phase == "settle" and self.settle_legs is not None:
            # foot planted: the legs' posture blends back to the reference
            half = max(0.5 * sc.settle_time_s, self.cfg.wbc_dt)
            s = smoothstep((self.t - self.phase_t0) / half)
            q_post = q_smooth.copy()
            q_post[LEGS] = (1.0 - s) * self.settle_legs + s * q_smooth[LEGS]
            if s >= 1.0:
                self.settle_legs = None
        return q_post

    def place_swing_foot(self) -> None:
        """Swing-foot task target: the reference's foot (at least ``swing_clearance_m`` high) in
        ``single``, the descent to the landing pose in ``land``."""
        sc = self.cfg.support
        p = self.prob
        if self.phase == "single" and self.step is not None:
            T = self._tilt_compensated(swing_pose(self.step, self.t))
            self.swing_target = T
            p.feet[self.step.side].T_world_frame = T
        elif self.phase == "single":
            sw = OTHER[self.stance]
            T = self._reference_swing(self.stance)
            T[2, 3] = max(T[2, 3], sc.swing_clearance_m + 0.01)
            self.swing_target = T
            p.feet[sw].T_world_frame = T
        elif self.phase == "land" and self.step is not None:
            # a scripted step presses on into the floor until the contact is felt
            T = descent_pose(self.step, self.t - self.phase_t0)
            p.feet[self.step.side].T_world_frame = self._tilt_compensated(T)
        elif self.phase == "land":
            sw = OTHER[self.stance]
            s = smoothstep((self.t - self.phase_t0) / self.land_time)
            T = self.land_to.copy()
            T[:3, 3] = (1 - s) * self.land_from[:3, 3] + s * self.land_to[:3, 3]
            # stay above the floor until the last part of the descent
            T[2, 3] = max(T[2, 3], (1 - s) * self.land_clearance)
            p.feet[sw].T_world_frame = T

    def restart_feet(self) -> None:
        """After the QP state was re-synchronised to the measured robot: the support feet's hard
        tasks restart satisfied (targets = the re-synchronised feet), the planted foot's target
        blends back to its flat placement (``settle``), the CoM polygon follows."""
        p = self.prob
        sides = self.sides()
        # targets = the re-synchronised feet (flattened later by the plant blend, so the feet
        # do not need to jump)
        for s in sides:
            T_now = np.asarray(p.robot.get_T_world_frame(robot_model.FOOT_FRAMES[s])).copy()
            T_flat = np.asarray(p.feet[s].T_world_frame).copy()
            p.feet[s].T_world_frame = T_now
            if self.plant is None or self.plant[0] == s:
                self.plant = (s, T_now, T_flat)
        if self.phase == "double" and self.plant is not None:
            self._enter("settle")  # run the blend of the feet targets
        p.set_polygon(p.support_polygon(sides))

    def _tilt_compensated(self, T: np.ndarray) -> np.ndarray:
        """:func:`~mimetic_control.scripted_step.tilt_compensated` with the stance foot and
        the trunk as planned and as measured now."""
        st, meas = self.stance, self.meas
        if st is None or st not in meas.foot_pos:
            return T
        T_bm = np.eye(4)
        T_bm[:3, :3] = meas.base_rot
        T_bm[:3, 3] = meas.base_pos
        return tilt_compensated(T, np.asarray(self.prob.feet[st].T_world_frame),
                                meas.foot_pos[st], np.asarray(self.prob.robot.get_T_world_frame(
                                    robot_model.TRUNK_FRAME)), T_bm)

    def begin_step(self, step: ScriptedStep, *, shift: bool = False) -> None:
        """Take ``step`` now (push recovery: from any phase, no weight shift first -- the
        swing foot is released at once) or, ``shift``, after the usual weight shift onto the
        other foot (the caller's label then asks for that single support)."""
        if shift:
            self.pending_step = step
            return
        p = self.prob
        st = OTHER[step.side]
        self.plant = self.plant_b = None  # planted feet keep their current hard targets
        if not (self.phase in ("single", "land") and self.stance == st):
            p.set_foot_support(step.side, False)
        step.t0 = self.t
        step.start = np.asarray(p.feet[step.side].T_world_frame).copy()
        self.stance = st
        self.step = step
        self.pending_step = None
        self.stance_legs = None
        self.settle_legs = None
        p.set_polygon(step.polygon if step.polygon is not None else p.support_polygon((st,)))
        self._enter("single")

    # ------------------------------------------------------------------ phases
    def _enter(self, phase: str) -> None:
        self.phase = phase
        self.phase_t0 = self.t

    def _stance_margin_ok(self, meas: Measurement) -> bool:
        p = self.prob
        st = self.stance
        poly = p.support_polygon((st,))
        c_plan = np.asarray(p.robot.com_world())[:2]
        m_plan = signed_margin(c_plan, poly)
        rel = meas.com[:2] - meas.foot_pos[st][:2] + p.feet[st].T_world_frame[:2, 3]
        m_meas = signed_margin(rel, poly)
        need = self.cfg.support.shift_margin_m
        return m_plan >= need and m_meas >= 0.5 * need and \
            self._capture_margin(meas) >= 0.5 * need

    def _capture_margin(self, meas: Measurement) -> float:
        """Signed margin [m] of the measured capture point in the stance sole (single)."""
        st = self.stance
        rel = meas.com[:2] - meas.foot_pos[st][:2] + meas.com_vel[:2] / self.omega
        return signed_margin(self.prob.feet[st].T_world_frame[:2, 3] + rel,
                             self.prob.support_polygon((st,)))

    def _reference_swing(self, stance: str) -> np.ndarray:
        """World pose (4, 4) of the swing foot in the (smoothed) reference, relative to the
        stance foot's target."""
        r = self.ref_robot
        T_rel = np.asarray(r.get_T_a_b(robot_model.FOOT_FRAMES[stance],
                                       robot_model.FOOT_FRAMES[OTHER[stance]]))
        return np.asarray(self.prob.feet[stance].T_world_frame) @ T_rel

    def _update_phase(self, label: str, meas: Measurement, q_smooth: np.ndarray) -> None:
        sc = self.cfg.support
        p = self.prob
        dt_phase = self.t - self.phase_t0
        if self.phase == "double":
            if label in ("left", "right"):
                self.stance = label
                self.shift_q = q_smooth.copy()
                self.settle_legs = None
                self._enter("shift")
        elif self.phase == "shift":
            if label != self.stance:
                self._enter("settle")
            elif dt_phase >= sc.lift_delay_s and self._stance_margin_ok(meas):
                sw = OTHER[self.stance]
                st_T = np.asarray(p.feet[self.stance].T_world_frame)
                self.lift_rel = np.linalg.inv(st_T) @ np.asarray(p.feet[sw].T_world_frame)
                p.set_polygon(p.support_polygon((self.stance,)))
                p.set_foot_support(sw, False)
                self.swing_target = np.asarray(p.feet[sw].T_world_frame).copy()
                self.stance_legs = None
                self._enter("single")
                if self.pending_step is not None and self.pending_step.side == sw:
                    self.step, self.pending_step = self.pending_step, None
                    self.step.t0 = self.t
                    self.step.start = self.swing_target.copy()
            elif dt_phase > sc.shift_timeout_s:
                self.aborted_lifts += 1
                self.pending_step = None  # a step back to guard waiting for it is dropped
                self._enter("settle")
        elif self.phase == "single" and self.step is not None:
            if dt_phase >= self.step.swing_s:
                self.land_from = np.asarray(p.robot.get_T_world_frame(
                    robot_model.FOOT_FRAMES[self.step.side])).copy()
                self.land_to = self.step.target.copy()
                self.land_time = self.step.land_s
                self.land_clearance = self.step.clearance_m
                self._enter("land")
        elif self.phase == "single":
            emergency = self._capture_margin(meas) < -sc.emergency_capture_margin_m
            if emergency or (label != self.stance and dt_phase >= sc.min_single_s):
                sw = OTHER[self.stance]
                self.land_from = np.asarray(
                    p.robot.get_T_world_frame(robot_model.FOOT_FRAMES[sw])).copy()
                self.land_to = self._landing_pose()
                self.land_time = sc.emergency_land_time_s if emergency else sc.land_time_s
                self.land_clearance = sc.swing_clearance_m
                self.emergency_landings += int(emergency)
                self._enter("land")
        elif self.phase == "land":
            sw = OTHER[self.stance]
            early = 0.5 if self.step is None else 0.2
            touched = dt_phase >= early * self.land_time and \
                meas.foot_force.get(sw, 0.0) >= sc.touchdown_force_n
            late = self.land_time * (1.0 if self.step is None else 2.0)
            if dt_phase >= late or touched:
                # plant the foot where the plan has it now (a hard task must start satisfied:
                # with velocity limits a jump of the target would be infeasible), then move the
                # target to the flat landing pose during settle
                T_now = np.asarray(p.robot.get_T_world_frame(robot_model.FOOT_FRAMES[sw]))
                # (even after an early touchdown the target stays the lift-off placement:
                # landing "where touched" let the feet drift apart over many kicks)
                self.plant = (sw, T_now.copy(), self.land_to.copy())
                p.feet[sw].T_world_frame = T_now
                p.set_foot_support(sw, True)
                p.set_polygon(p.support_polygon(SIDES))
                self.resync_request = self.step is not None and self.step.recovery
                self.step = None
                self._enter("settle")
        elif self.phase == "settle" and dt_phase >= sc.settle_time_s:
            self._finish_plant()
            self.stance = None
            self._enter("double")

    def _finish_plant(self) -> None:
        for pl in (self.plant, self.plant_b):
            if pl is not None:
                side, _, T_to = pl
                self.prob.feet[side].T_world_frame = T_to
        self.plant = self.plant_b = None

    def _update_plant(self) -> None:
        """Blend a just-planted foot's hard target to its flat landing pose."""
        half = max(0.5 * self.cfg.support.settle_time_s, self.cfg.wbc_dt)
        s = smoothstep((self.t - self.phase_t0) / half)
        for pl in (self.plant, self.plant_b):
            if pl is not None:
                side, T_from, T_to = pl
                self.prob.feet[side].T_world_frame = placo.interpolate_frames(T_from, T_to, s)
        if s >= 1.0:
            self.plant = self.plant_b = None

    def replant(self) -> None:
        """After a scripted step's touchdown and the re-synchronisation of the QP state to the
        measured robot: both feet's hard targets restart where the re-synchronised feet are,
        and blend to their flat placements on the floor during ``settle``."""
        p = self.prob
        plants = []
        for s in SIDES:
            T_now = np.asarray(p.robot.get_T_world_frame(robot_model.FOOT_FRAMES[s])).copy()
            p.feet[s].T_world_frame = T_now
            plants.append((s, T_now, flatten(T_now)))
        self.plant, self.plant_b = plants
        self.resync_request = False
        p.set_polygon(p.support_polygon(SIDES))

    def _landing_pose(self) -> np.ndarray:
        """Where the swing foot lands: back at its lift-off placement relative to the stance
        foot, flat on the floor. (The motion library's single-support patterns all return
        the foot there; landing wherever the reference foot happens to be when the pattern is
        cut short made the double-support polygon lopsided.)"""
        st_T = np.asarray(self.prob.feet[self.stance].T_world_frame)
        if self.lift_rel is None:
            return flatten(self._reference_swing(self.stance))
        rel = self.lift_rel.copy()
        rel[2, 3] = 0.0
        return flatten(st_T @ rel)
