"""Push recovery by stepping: trigger, step choice, the steps, the way back to guard.

:class:`StepRecovery` runs once per WBC tick before the support schedule
(:class:`~mimetic_control.support.SupportSchedule`). States: ``idle`` -> (the measured capture
point, predicted ``stepping.predict_s`` ahead, less than ``trigger_margin_m`` inside the
support polygon) ``stepping``: the planner (:mod:`mimetic_control.step_planner`) picks the
swing foot, where and when it lands; the schedule takes it as a
:class:`~mimetic_control.support.ScriptedStep` (swing foot released at once, no weight shift);
at touchdown the capture point is checked again and another step taken while it is less than
``chain_margin_m`` inside (at most ``max_steps``; the default -1 cm: while it is outside) ->
``recovered``: feet planted, CoM re-centred, a new recovery once the capture point is less than
``recovered_margin_m`` inside; after ``return_delay_s`` in double support, once
the measured CoM moves slower than ``return_calm_mps``, the last stepped foot steps back to its
guard placement relative to the other (a slow step with the usual weight shift;
``return_step``) -> ``returning`` -> ``idle`` (never that calm within ``return_wait_s`` more:
``idle`` where the feet are). While not ``idle`` the reference pattern is abandoned: the
smoother is fed the guard pose (so the switch is jerk-limited) with a ``double`` label; the
reference is followed again once idle and its own label is ``double`` (the pattern is resumed
-- or replaced by whatever the decision loop says then).

Capture points are measured in the world and expressed in the planned world by the offset
between the measured and the planned support feet (as the balance feedback does), after the
controller has turned the measurement into the plan's heading
(:func:`~mimetic_control.geometry.in_plan_heading`: the robot yaws over a fight while the plan
keeps its heading).
"""

from __future__ import annotations

import math
import time

import numpy as np
from mimetic_control.config import ControllerConfig
from mimetic_control.geometry import convex_hull, foot_corners
from mimetic_control.measurement import Measurement
from mimetic_control.scripted_step import ScriptedStep
from mimetic_control.step_planner import Footstep, StepPlan, StepPlanner
from mimetic_control.support import OTHER, SupportSchedule, flatten
from mimetic_control.wbc import SIDES

STATES = ("idle", "stepping", "recovered", "returning")


def pose2d(T: np.ndarray) -> np.ndarray:
    """(x, y, yaw) of a (4, 4) pose."""
    return np.array([T[0, 3], T[1, 3], math.atan2(T[1, 0], T[0, 0])])


class StepRecovery:
    """The stepping state machine of one controller (see the module docstring).

    Counters (kept over :meth:`reset`, for metrics.json): ``triggers`` (recoveries started),
    ``steps`` (recovery steps taken), ``return_steps``, ``unrecovered`` (recoveries that ran
    out of ``max_steps`` with the capture point still outside), ``plan_s`` (wall time of each
    planning [s]); ``log``: (time [s], first planned step) of every step taken (the landing
    may be re-planned during the swing).
    """

    def __init__(self, cfg: ControllerConfig, schedule: SupportSchedule, omega: float) -> None:
        self.cfg = cfg
        self.sc = cfg.stepping
        self.schedule = schedule
        self.omega = omega
        self.planner = StepPlanner(cfg.stepping, omega, schedule.prob.foot_half)
        self.triggers = 0
        self.steps = 0
        self.return_steps = 0
        self.unrecovered = 0
        self.plan_s: list[float] = []
        self.log: list[tuple[float, Footstep]] = []
        self.reset()

    def reset(self) -> None:
        """Idle; the guard placement of each foot relative to the other from the current
        (reset) planned feet."""
        feet = self.schedule.prob.feet
        T = {s: flatten(np.asarray(feet[s].T_world_frame)) for s in SIDES}
        self.guard_rel = {s: np.linalg.inv(T[s]) @ T[OTHER[s]] for s in SIDES}
        self.state = "idle"
        self.t_state = 0.0
        self.holding = False
        self.taken = 0
        self.last_side: str | None = None
        self.plan: StepPlan | None = None
        self.xi_prev: tuple[float, float] | None = None
        self.ticks = 0

    # ------------------------------------------------------------------ per tick
    def update(self, t: float, meas: Measurement, ref_label: str) -> None:
        """Advance to ``t`` [s]: trigger and take steps, step back to guard, release the
        reference (``ref_label``: the reference's own support label)."""
        if not self.sc.enabled:
            return
        sched = self.schedule
        busy = sched.step is not None or sched.pending_step is not None
        if self.state == "stepping":
            if busy and sched.step is not None:
                self._replan(t, meas)
                return
            if sched.phase == "settle" and t - sched.phase_t0 < self.sc.double_support_s:
                return  # the new foot carries for a moment before the next step
            if self._maybe_step(t, meas):
                return
            self._set("recovered", t)
        elif self._maybe_step(t, meas):
            return
        elif self.state == "recovered" and sched.phase == "double":
            waited = t - self.t_state - self.sc.return_delay_s
            v = meas.com_vel
            calm = math.hypot(float(v[0]), float(v[1])) < self.sc.return_calm_mps
            if waited >= 0.0 and (calm or waited >= self.sc.return_wait_s
                                  or not self.sc.return_step):
                if not (calm and self._return_step(t)):
                    self._set("idle", t)
        elif self.state == "returning" and not busy and sched.phase == "double":
            self._set("idle", t)
        if self.state == "idle" and self.holding and ref_label == "double":
            self.holding = False

    def label(self, ref_label: str) -> str:
        """The support label the schedule gets: the reference's when it is followed;
        otherwise the stance of a step in progress, or ``double``."""
        if not self.holding:
            return ref_label
        sched = self.schedule
        step = sched.step or sched.pending_step
        if step is not None:
            return OTHER[step.side]
        return "double"

    # ------------------------------------------------------------------ internals
    def _set(self, state: str, t: float) -> None:
        self.state = state
        self.t_state = t

    def _capture_point(self, meas: Measurement, sides: tuple[str, ...]) -> tuple[float, float]:
        """Measured capture point (x, y) [m] in the planned world (the support feet's offset;
        the controller has turned the measurement into the plan's heading); plain floats:
        this runs every tick."""
        feet = self.schedule.prob.feet
        om = self.omega
        c, v = meas.com, meas.com_vel
        x = float(c[0]) + float(v[0]) / om
        y = float(c[1]) + float(v[1]) / om
        k = 1.0 / len(sides)
        for s in sides:
            T = feet[s].T_world_frame
            f = meas.foot_pos[s]
            x += k * (float(T[0, 3]) - float(f[0]))
            y += k * (float(T[1, 3]) - float(f[1]))
        return x, y

    def _maybe_step(self, t: float, meas: Measurement) -> bool:
        sched = self.schedule
        phase = sched.phase
        if phase in ("single", "land") and sched.step is None and sched.stance is not None:
            sides: tuple[str, ...] = (sched.stance,)
        elif phase in ("double", "shift", "settle"):
            sides = SIDES
        else:
            return False
        if self.state == "stepping" and self.taken >= self.sc.max_steps:
            self.unrecovered += 1
            return False
        x, y = self._capture_point(meas, sides)
        # the capture point's own measured rate sees what the LIP cannot: a push going on
        # (only standing in double support: right after a touchdown the rate is the
        # landing's, in single support (a kick) the pattern's; and only from a push's speed)
        om = self.omega
        xw = float(meas.com[0]) + float(meas.com_vel[0]) / om
        yw = float(meas.com[1]) + float(meas.com_vel[1]) / om
        prev, self.xi_prev = self.xi_prev, (xw, yw)
        poly = sched.prob.support_polygon(sides)
        pl = self.planner
        ahead = (x, y)
        if prev is not None and self.state == "idle" and phase == "double":
            vx, vy = (xw - prev[0]) / self.cfg.wbc_dt, (yw - prev[1]) / self.cfg.wbc_dt
            if vx * vx + vy * vy >= self.sc.trigger_rate_mps ** 2:  # a push, not a pattern
                ahead = (x + vx * self.sc.predict_s, y + vy * self.sc.predict_s)
        m_now = pl.predicted_margin(x, y, poly)
        m_ahead = m_now if ahead == (x, y) else pl.predicted_margin(*ahead, poly)
        # during a step back to guard its own weight shift moves the capture point (another
        # trigger margin further out); once recovered, recovered_margin_m (shipped: the
        # trigger margin; a recovered robot often stands pitched on one sole's edge with the
        # other foot unloaded, and with twice the margin the trigger came when it already
        # tipped: about half the falls from forward / backward pushes <= 2.5 N s over 20
        # randomised robots); after a recovery step's touchdown, chain_margin_m (below)
        need = self.sc.trigger_margin_m
        if self.state == "recovered":
            need = self.sc.recovered_margin_m
        elif self.state == "returning":
            need += self.sc.trigger_margin_m
        elif self.state == "stepping":
            # after a recovery step's touchdown: the next step unless the capture point is
            # chain_margin_m inside (> 0: one just inside may not settle, and a late trigger
            # comes when the robot already tips: holes in the survived impulses)
            need = self.sc.chain_margin_m
        if min(m_now, m_ahead) >= need:
            return False
        xi = np.array(ahead if m_ahead < m_now else (x, y))
        feet = sched.prob.feet
        pose = {s: pose2d(np.asarray(feet[s].T_world_frame)) for s in SIDES}
        if len(sides) == 2 and self.state == "stepping" and self.last_side is not None:
            st = self.last_side  # the foot that just landed carries, the other one steps
            plan = self.planner.plan(xi, st, pose[st], pose[OTHER[st]][:2])
        elif len(sides) == 2:
            # a foot carrying (almost) nothing cannot be the stance: the robot already tips
            # over the other one, which must stay down
            f = {s: meas.foot_force.get(s, 0.0) for s in SIDES}
            total = max(f["left"] + f["right"], 1e-6)
            light = [s for s in SIDES if f[s] < self.sc.stance_load_fraction * total]
            if light:
                st = OTHER[light[0]]
                plan = self.planner.plan(xi, st, pose[st], pose[OTHER[st]][:2])
            else:
                plan = self.planner.plan_from_double(xi, pose["left"], pose["right"])
        else:
            st = sides[0]
            c, s = math.cos(pose[st][2]), math.sin(pose[st][2])
            lateral = (-s * (xi[0] - pose[st][0]) + c * (xi[1] - pose[st][1])) * (
                1.0 if st == "right" else -1.0)  # toward the swing foot's side
            if lateral < 0.0:
                # falling away from the swing foot, which may not cross over: the schedule's
                # emergency landing puts it down where it lifted off, then a step from there
                return False
            plan = self.planner.plan(xi, st, pose[st], pose[OTHER[st]][:2])
        self.plan_s.append(plan.solve_s)
        self.plan = plan
        step = plan.first
        self.log.append((t, step))
        T = np.eye(4)
        c, s = math.cos(step.yaw), math.sin(step.yaw)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:2, 3] = step.position
        land = max(2.0 * self.cfg.wbc_dt, self.sc.land_fraction * step.duration_s)
        hull = convex_hull(np.vstack([sched.prob.support_polygon(SIDES),
                                      foot_corners(T[:2, 3], step.yaw, *sched.prob.foot_half)]))
        sched.begin_step(ScriptedStep(side=step.side, target=T,
                                      swing_s=max(step.duration_s - land, self.cfg.wbc_dt),
                                      land_s=land, clearance_m=self.sc.clearance_m,
                                      polygon=hull))
        if self.state != "stepping":
            self.triggers += 1
            self.taken = 0
        self.taken += 1
        self.steps += 1
        self.last_side = step.side
        self.holding = True
        self._set("stepping", t)
        return True

    def _replan(self, t: float, meas: Measurement) -> None:
        """During a recovery step's swing, every ``replan_every`` ticks: where it lands, from
        the capture point measured now (its timing kept: the planner's closed form)."""
        sched = self.schedule
        step = sched.step
        self.ticks += 1
        if (sched.phase != "single" or step is None or self.sc.replan_every == 0
                or self.ticks % self.sc.replan_every or self.plan is None):
            return
        st = OTHER[step.side]
        elapsed = t - step.t0
        total = step.swing_s + step.land_s
        if elapsed >= step.swing_s - self.cfg.wbc_dt:
            return
        t0 = time.perf_counter()
        xi = self._capture_point(meas, (st,))
        # the planner's QP with the timing kept, in closed form (StepPlanner.landing)
        x, y = self.planner.landing(xi, st, pose2d(np.asarray(sched.prob.feet[st].T_world_frame)),
                                    max(total - elapsed, 1e-3))
        step.target[0, 3] = x
        step.target[1, 3] = y
        self.plan_s.append(time.perf_counter() - t0)

    def _return_step(self, t: float) -> bool:
        """Step the last stepped foot back to its guard placement (False: already there)."""
        if not self.sc.return_step or self.last_side is None:
            return False
        sw = self.last_side
        st = OTHER[sw]
        feet = self.schedule.prob.feet
        T_st = flatten(np.asarray(feet[st].T_world_frame))
        target = flatten(T_st @ self.guard_rel[st])
        now = np.asarray(feet[sw].T_world_frame)
        if float(np.hypot(*(target[:2, 3] - now[:2, 3]))) <= self.sc.return_tolerance_m:
            return False
        land = self.cfg.support.land_time_s
        self.schedule.begin_step(ScriptedStep(
            side=sw, target=target, swing_s=self.sc.return_swing_s, land_s=land,
            clearance_m=self.cfg.support.swing_clearance_m, recovery=False), shift=True)
        self.return_steps += 1
        self.holding = True
        self.last_side = None
        self._set("returning", t)
        return True
