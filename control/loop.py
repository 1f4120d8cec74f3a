"""The MuJoCo closed loop: physics 1 kHz, whole-body controller 100 Hz, decisions every 30 ms.

:func:`run_closed_loop` wires a :class:`~mimetic_control.reference.ReferenceSource` to the
:class:`~mimetic_control.controller.WholeBodyController` and the simulated humanoid:

- every ``rates.decision_period_s`` the reference source is asked for ``(q_ref, support)``;
  ``None`` (no decision ready: late) or -- with ``realtime_decisions`` -- a call slower than
  the period (wall clock) means the last reference is reused (a late answer is applied at the
  next decision tick). A call that *raises* is counted (``decision_errors``, the first message
  in ``first_decision_error``) and the last reference is reused; a source with a true
  ``finished`` attribute (a live stream that has ended) ends the run at that decision tick
  (``ended_by_reference_s``); a support label other than
  ``double``/``left``/``right`` raises :class:`~mimetic.errors.DataFormatError`;
- every WBC tick the measured state is read (:mod:`mimetic_control.measurement`), the
  controller computes the joint targets, they go to the position servos (``ctrl``);
- the physics substeps of a tick run in one ``mj_step(m, d, substeps)`` call (nothing is done
  between them); after them the self-contacts of any two non-adjacent robot bodies are checked
  on a metric-only model (:mod:`mimetic_control.self_contact`), once per WBC tick
  (``self_contact_sample_hz`` in the metrics);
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
from mimetic_control.self_contact import SelfContactMonitor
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
    model_hook: Callable[[mujoco.MjModel], None] | None = None,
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
        model_hook: changes the simulated robot before the run (the plant only: the
            controller keeps its nominal model), e.g. randomised masses, friction and servo
            gains (:func:`mimetic_scenarios.runner.varied_model`).
    """
    m, d = robot_model.load_mujoco()
    m.opt.timestep = cfg.physics_dt
    if model_hook is not None:
        model_hook(m)
        # the constants derived from masses and inertias (on scratch data: mj_setConst
        # leaves its data at qpos0, and d holds the robot's start state)
        mujoco.mj_setConst(m, mujoco.MjData(m))
        mujoco.mj_forward(m, d)
    sensors = MujocoSensors(m)
    sensors.set_velocity_filter(cfg.balance.velocity_filter_hz, cfg.wbc_dt)
    monitor = SelfContactMonitor(m, cfg.metrics.self_contact_tolerance_m)
    ctrl = WholeBodyController(cfg) if controller is None else controller
    if controller is not None:
        ctrl.reset()
    sched = ctrl.schedule
    trunk = sensors.root_body
    act = sensors.act_idx
    act_all = bool(np.array_equal(act, np.arange(m.nu)))
    act_sel = slice(0, m.nu) if act_all else act  # actuators in joint order: a slice
    n_ticks = int(round(duration * cfg.rates.wbc_hz))
    sub = cfg.substeps
    lo, hi = robot_model.joint_limits()
    rec = MetricsRecorder(n_ticks, cfg.wbc_dt, lo, hi, sensors.torque_limit,
                          joint_tol=cfg.metrics.joint_limit_tolerance_rad,
                          sat_frac=cfg.metrics.torque_saturation_frac,
                          foot_half=ctrl.prob.foot_half, cop_edge_m=cfg.metrics.cop_edge_m)
    meas = Measurement()
    q_ref, label = robot_model.STAND_POSE.copy(), "double"
    pending: tuple[np.ndarray, str] | None = None
    late = 0
    errors = 0
    first_error: str | None = None
    next_decision = 0.0
    next_frame = 0.0
    min_h = cfg.fall.min_trunk_height_m
    cos_max_tilt = math.cos(math.radians(cfg.fall.max_tilt_deg))
    pushes = sorted(pushes, key=lambda p: p.time)
    log: list[np.ndarray] = []
    mj_step = mujoco.mj_step
    check_self = monitor.check
    clock = time.perf_counter
    cpu = time.thread_time
    wbc_dt = cfg.wbc_dt
    decision_period = cfg.rates.decision_period_s
    wall0, cpu0 = clock(), cpu()
    sim_t = 0.0
    ended_at: float | None = None
    for k in range(n_ticks):
        t = k * wbc_dt
        sensors.read(d, meas)
        meas.t = t
        if measurement_hook is not None:
            measurement_hook(meas)
            meas.checked_finite = None  # the hook may have changed it
        # -- decision loop (30 ms)
        new_decision = False
        if t + 1e-9 >= next_decision:
            next_decision += decision_period
            if pending is not None:
                q_ref, label = pending
                pending = None
                new_decision = True
            t0 = clock()
            try:
                out = reference.reference(t)
            except Exception as exc:  # noqa: BLE001 - counted and reported, control goes on
                errors += 1
                if first_error is None:
                    first_error = f"t={t:.3f} s: {type(exc).__name__}: {exc}"
                out = None
            if out is not None:
                if realtime_decisions and clock() - t0 > decision_period:
                    late += 1
                    pending = (np.asarray(out[0], dtype=float), str(out[1]))
                else:
                    q_ref, label = np.asarray(out[0], dtype=float), str(out[1])
                    new_decision = True
            # a source whose input has ended (a live stream that stopped: BYE or its stop
            # timeout) ends the run here; metrics say when (``ended_by_reference_s``)
            if getattr(reference, "finished", False):
                ended_at = t
                break
        # -- WBC tick
        t0, c0 = clock(), cpu()
        q_cmd = ctrl.step(t, q_ref, label, meas, new_decision=new_decision)
        solve_s, solve_cpu = clock() - t0, cpu() - c0
        d.ctrl[act_sel] = q_cmd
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
        phase = sched.phase
        swing = OTHER[sched.stance] if phase == "single" and sched.stance else None
        rec.record(t, meas, sched.sides(), PHASE_CODES[phase], swing, ctrl.q_smooth, q_cmd,
                   d.actuator_force[act_sel], solve_s, solve_cpu)
        # -- physics: the substeps in one call (no per-step work)
        mj_step(m, d, sub)
        # -- self-contacts of any two non-adjacent bodies, once per WBC tick
        check_self(d.qpos)
        sim_t = (k + 1) * wbc_dt
        if frame_callback is not None and sim_t + 1e-9 >= next_frame:
            next_frame += 1.0 / frame_rate
            frame_callback(m, d)
        # -- fall detection (measured trunk)
        if d.xpos[trunk, 2] < min_h or d.xmat[trunk, 8] < cos_max_tilt \
                or not math.isfinite(d.qpos.sum()):
            rec.fell = True
            rec.fall_time = sim_t
            break
    rec.set_self_contacts(monitor.contacts, monitor.samples_with_contact, monitor.pairs)
    stats = ctrl.failsafe.finish()
    metrics = rec.summary(stats, sim_t)
    rec.wall_s = clock() - wall0
    rec.cpu_s = cpu() - cpu0
    metrics["rtf"] = float(sim_t / rec.wall_s) if rec.wall_s > 0 else 0.0
    metrics["self_contact_sample_hz"] = float(cfg.rates.wbc_hz)
    metrics["decision_errors"] = errors
    metrics["first_decision_error"] = first_error
    metrics["late_decisions"] = late
    metrics["ended_by_reference_s"] = ended_at
    metrics["aborted_lifts"] = sched.aborted_lifts
    metrics["emergency_landings"] = sched.emergency_landings
    rcv = ctrl.recovery  # push recovery by stepping (mimetic_control.stepping)
    metrics["recovery_triggers"] = rcv.triggers
    metrics["recovery_steps"] = rcv.steps
    metrics["return_steps"] = rcv.return_steps
    metrics["unrecovered_pushes"] = rcv.unrecovered
    metrics["smoother_errors"] = ctrl.smoother.errors
    return RunResult(metrics=metrics, recorder=rec, controller=ctrl, q_cmd_log=log)
