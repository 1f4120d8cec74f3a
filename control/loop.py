"""The MuJoCo closed loop: physics 1 kHz, whole-body controller 100 Hz, decisions every 30 ms.

:func:`run_closed_loop` wires a :class:`~mimetic_control.reference.ReferenceSource` to the
:class:`~mimetic_control.controller.WholeBodyController` and the simulated humanoid:

- every ``rates.decision_period_s`` the reference source is asked for ``(q_ref, support)``;
  ``None`` (no decision ready: late), an exception, or -- with ``realtime_decisions`` -- a call
  slower than the period (wall clock) means the last reference is reused (a late answer is
  applied at the next decision tick);
- every WBC tick the measured state is read (:mod:`mimetic_control.measurement`), the
  controller computes the joint targets, they go to the position servos (``ctrl``);
- physics steps in between; robot self-contacts are counted after every physics step
  (exactly: a contact list whose every contact is with the floor is skipped cheaply);
- optional trunk pushes (:class:`Push`, force = impulse / duration, quantised to WBC ticks);
- fall detection (trunk height / tilt) ends the run cleanly;
- optional frame callback (video, viewer) at a chosen rate.

Rendering and the viewer live in :mod:`mimetic_control.render` (the caller sets MUJOCO_GL).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from mimetic_control.config import ControllerConfig
from mimetic_control.controller import WholeBodyController
from mimetic_control.measurement import Measurement, MujocoSensors
from mimetic_control.metrics import MetricsRecorder
from mimetic_control.reference import ReferenceSource
from mimetic_control.support import OTHER, PHASE_CODES
from mimetic_robot import model as robot_model

_D = 0.5 ** 0.5
NAMED_DIRECTIONS = {
    "forward": (1.0, 0.0, 0.0), "backward": (-1.0, 0.0, 0.0),
    "left": (0.0, 1.0, 0.0), "right": (0.0, -1.0, 0.0),
    "forward_left": (_D, _D, 0.0), "forward_right": (_D, -_D, 0.0),
    "backward_left": (-_D, _D, 0.0), "backward_right": (-_D, -_D, 0.0),
}
"""Unit push directions (world frame: x forward, y left): the four axes and the diagonals."""


@dataclass(frozen=True)
class Push:
    """A force on the trunk: ``impulse`` [N s] spread over ``duration`` [s] from ``time`` [s]
    along the unit ``direction`` (world frame)."""

    time: float
    direction: tuple[float, float, float]
    impulse: float
    duration: float = 0.1

    @property
    def force(self) -> np.ndarray:
        """Force vector [N]."""
        d = np.asarray(self.direction, dtype=float)
        return d / np.linalg.norm(d) * (self.impulse / self.duration)


@dataclass
class RunResult:
    """Outcome of a closed-loop run."""

    metrics: dict[str, Any]
    recorder: MetricsRecorder
    controller: WholeBodyController
    q_cmd_log: list[np.ndarray] = field(default_factory=list)


def run_closed_loop(
    cfg: ControllerConfig,
    reference: ReferenceSource,
    duration: float,
    *,
    pushes: Sequence[Push] = (),
    frame_callback: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None,
    frame_rate: float = 30.0,
    controller: WholeBodyController | None = None,
    measurement_hook: Callable[[Measurement], None] | None = None,
    log_commands: bool = False,
    realtime_decisions: bool = False,
) -> RunResult:
    """Run the closed loop for ``duration`` [s] of simulated time; return the metrics.

    Args:
        cfg: controller configuration (rates, gains, limits ...).
        reference: the decision loop's output (see :class:`ReferenceSource`).
        duration: simulated time [s].
        pushes: trunk pushes.
        frame_callback: called with (model, data) at ``frame_rate`` [Hz] (video / viewer).
        controller: a prebuilt controller (reset here); default: a new one.
        measurement_hook: test hook, may modify the measurement before the controller sees it.
        log_commands: keep every command sent to ``ctrl`` (tests).
        realtime_decisions: treat a decision that took longer than its period (wall clock)
            as late: the last reference is kept and the late answer applied at the next
            decision tick. Off by default so that headless runs are deterministic; a source
            that has nothing new returns ``None`` (always honoured).
    """
    m, d = robot_model.load_mujoco()
    m.opt.timestep = cfg.physics_dt
    sensors = MujocoSensors(m)
    sensors.set_velocity_filter(cfg.balance.velocity_filter_hz, cfg.wbc_dt)
    ctrl = WholeBodyController(cfg) if controller is None else controller
    if controller is not None:
        ctrl.reset()
    sched = ctrl.schedule
    trunk = sensors.root_body
    act = sensors.act_idx
    n_ticks = int(round(duration * cfg.rates.wbc_hz))
    sub = cfg.substeps
    lo, hi = robot_model.joint_limits()
    rec = MetricsRecorder(n_ticks, cfg.wbc_dt, lo, hi, sensors.torque_limit,
                          joint_tol=cfg.metrics.joint_limit_tolerance_rad,
                          sat_frac=cfg.metrics.torque_saturation_frac,
                          foot_half=ctrl.prob.foot_half)
    meas = Measurement()
    q_ref, label = robot_model.STAND_POSE.copy(), "double"
    pending: tuple[np.ndarray, str] | None = None
    late = 0
    next_decision = 0.0
    next_frame = 0.0
    min_h = cfg.fall.min_trunk_height_m
    max_tilt = np.radians(cfg.fall.max_tilt_deg)
    pushes = sorted(pushes, key=lambda p: p.time)
    log: list[np.ndarray] = []
    mj_step = mujoco.mj_step
    self_contacts = sensors.self_contact_count
    wbc_dt = cfg.wbc_dt
    decision_period = cfg.rates.decision_period_s
    wall0 = time.perf_counter()
    sim_t = 0.0
    for k in range(n_ticks):
        t = k * wbc_dt
        sensors.read(d, meas)
        meas.t = t
        if measurement_hook is not None:
            measurement_hook(meas)
        # -- decision loop (30 ms)
        new_decision = False
        if t + 1e-9 >= next_decision:
            next_decision += decision_period
            if pending is not None:
                q_ref, label = pending
                pending = None
                new_decision = True
            t0 = time.perf_counter()
            try:
                out = reference.reference(t)
            except Exception:  # noqa: BLE001 - a failing decision must not stop control
                out = None
            if out is not None:
                if realtime_decisions and time.perf_counter() - t0 > cfg.rates.decision_period_s:
                    late += 1
                    pending = (np.asarray(out[0], dtype=float), str(out[1]))
                else:
                    q_ref, label = np.asarray(out[0], dtype=float), str(out[1])
                    new_decision = True
        # -- WBC tick
        t0 = time.perf_counter()
        q_cmd = ctrl.step(t, q_ref, label, meas, new_decision=new_decision)
        solve_s = time.perf_counter() - t0
        d.ctrl[act] = q_cmd
        if log_commands:
            log.append(q_cmd.copy())
        # -- pushes (without any, xfrc_applied stays zero)
        if pushes:
            f = np.zeros(3)
            for p in pushes:
                if p.time - 1e-9 <= t < p.time + p.duration - 1e-9:
                    f += p.force
            d.xfrc_applied[trunk, :3] = f
        # -- metrics
        sides = sched.sides()
        swing = OTHER[sched.stance] if sched.phase == "single" and sched.stance else None
        rec.record(t, meas, sides, PHASE_CODES[sched.phase], swing, ctrl.q_smooth, q_cmd,
                   d.actuator_force[act], solve_s)
        # -- physics
        for _ in range(sub):  # self-contacts counted after every physics step
            mj_step(m, d)
            if d.ncon:
                n_self = self_contacts(d)
                if n_self:
                    rec.add_self_contacts(n_self)
        sim_t = (k + 1) * wbc_dt
        if frame_callback is not None and sim_t + 1e-9 >= next_frame:
            next_frame += 1.0 / frame_rate
            frame_callback(m, d)
        # -- fall detection (measured trunk)
        tilt = math.acos(min(max(float(d.xmat[trunk, 8]), -1.0), 1.0))
        if d.xpos[trunk, 2] < min_h or tilt > max_tilt or not np.isfinite(d.qpos).all():
            rec.fell = True
            rec.fall_time = sim_t
            break
    rec.wall_s = time.perf_counter() - wall0
    stats = ctrl.failsafe.finish()
    metrics = rec.summary(stats, sim_t)
    metrics["late_decisions"] = late
    metrics["aborted_lifts"] = sched.aborted_lifts
    metrics["emergency_landings"] = sched.emergency_landings
    metrics["smoother_errors"] = ctrl.smoother.errors
    return RunResult(metrics=metrics, recorder=rec, controller=ctrl, q_cmd_log=log)
