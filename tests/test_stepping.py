"""Push recovery by stepping (control/stepping.py, support.py's scripted steps, the step
planner): real closed-loop MuJoCo runs with real placo and OSQP, one push each.

Without stepping the standing robot survives about 1.3 N s forward (issue 11); these pushes
are past that, so a test passes only if the step really carries the robot."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import mujoco
import numpy as np
import pytest
from mimetic_control.config import (
    DEFAULT_CONFIG_PATH,
    ControllerConfig,
    load_config,
    parse_config,
)
from mimetic_control.controller import WholeBodyController
from mimetic_control.geometry import PlanHeading, heading_offset, in_plan_heading, yaw_of
from mimetic_control.loop import NAMED_DIRECTIONS, Push, RunResult, run_closed_loop
from mimetic_control.measurement import Measurement
from mimetic_control.reference import ConstantReference
from mimetic_control.step_planner import Footstep
from mimetic_robot import model as robot_model
from mimetic_scenarios.runner import pattern_reference, push_window

from mimetic.errors import ConfigError

DEFAULT = load_config().stepping
COUNTERS = ("self_contacts", "joint_limit_violations", "nan_count", "qp_failures_unrecovered")


def config(**stepping: object) -> ControllerConfig:
    cfg = load_config()
    return dataclasses.replace(cfg, stepping=dataclasses.replace(cfg.stepping, **stepping))


def push_run(direction: str, impulse: float, cfg: ControllerConfig, *, pattern: str | None = None,
             settle: float = 2.0) -> tuple[RunResult, list[tuple[float, Footstep]]]:
    """One pushed run; also (time, first planned step) of every recovery step taken."""
    ctrl = WholeBodyController(cfg)
    if pattern is None:
        ref, t_push = ConstantReference(robot_model.STAND_POSE), 1.0
    else:
        ref, t_push = pattern_reference(pattern), push_window(cfg, pattern, 0.1)
    push = Push(time=t_push, direction=NAMED_DIRECTIONS[direction], impulse=impulse)
    res = run_closed_loop(cfg, ref, t_push + 0.1 + settle, pushes=[push], controller=ctrl)
    return res, list(ctrl.recovery.log)


def feet_rel(res: RunResult) -> np.ndarray:
    """Planned right foot relative to the left (x, y) [m] at the end of the run."""
    f = res.controller.prob.feet
    return np.asarray(f["right"].T_world_frame)[:2, 3] - np.asarray(f["left"].T_world_frame)[:2, 3]


def test_forward_push_recovered_by_a_step() -> None:
    res, _ = push_run("forward", 2.0, load_config(), settle=2.0)
    m = res.metrics
    assert not m["fell"], m
    assert m["recovery_triggers"] == 1 and 1 <= m["recovery_steps"] <= DEFAULT.max_steps
    for k in COUNTERS:
        assert m[k] == 0, (k, m[k])
    # a re-centred stance (the shipped return_step: false): the stepped foot ahead, the
    # planned CoM between the feet, the reference followed again
    rel = feet_rel(res)
    assert abs(rel[0]) > 0.05 and -0.2 < rel[1] < -DEFAULT.min_width_m
    f = res.controller.prob.feet
    mid = 0.5 * (np.asarray(f["left"].T_world_frame)[:2, 3]
                 + np.asarray(f["right"].T_world_frame)[:2, 3])
    com = np.asarray(res.controller.prob.robot.com_world())[:2]
    assert np.hypot(*(com - mid)) < 0.02
    assert res.controller.recovery.state == "idle" and not res.controller.recovery.holding
    # without stepping the same push throws it over
    off, _ = push_run("forward", 2.0, config(enabled=False), settle=1.0)
    assert off.metrics["fell"] and off.metrics["recovery_steps"] == 0


def test_return_step_back_to_guard() -> None:
    res, _ = push_run("forward", 2.0, config(return_step=True), settle=3.0)
    m = res.metrics
    assert not m["fell"] and m["return_steps"] == 1, m
    for k in COUNTERS:
        assert m[k] == 0, (k, m[k])
    np.testing.assert_allclose(feet_rel(res), [0.0, -DEFAULT.nominal_width_m], atol=0.015)


def test_the_step_back_waits_until_the_robot_is_calm() -> None:
    # pushed backward mid-duck: two recovery steps leave the robot rocking; stepping back
    # after return_delay_s alone (0.3 s) took it down at 3.1 s, once the CoM is calm it holds
    res, _ = push_run("backward", 2.5, config(return_step=True), pattern="duck", settle=3.0)
    m = res.metrics
    assert not m["fell"] and m["return_steps"] == 1, m
    for k in COUNTERS:
        assert m[k] == 0, (k, m[k])


@pytest.mark.parametrize("direction,sign", [("forward", 1.0), ("backward", -1.0)])
def test_the_step_goes_where_the_push_goes(direction: str, sign: float) -> None:
    res, firsts = push_run(direction, 1.8, load_config(), settle=1.0)
    assert not res.metrics["fell"]
    t, step = firsts[0]
    assert 1.0 <= t <= 1.15  # during the 0.1 s push or just after it
    feet0 = {"left": 0.056, "right": -0.056}
    assert sign * step.position[0] > 0.05             # a real step, the right way
    assert step.position[1] * np.sign(feet0[step.side]) > 0.02  # on its own side
    assert DEFAULT.step_time_min_s <= step.duration_s <= DEFAULT.step_time_max_s


def test_mid_punch_push_abandons_and_resumes_the_pattern() -> None:
    res, firsts = push_run("forward", 2.0, load_config(), pattern="punch_left", settle=2.5)
    m = res.metrics
    assert not m["fell"] and m["recovery_steps"] >= 1 and firsts
    for k in COUNTERS:
        assert m[k] == 0, (k, m[k])
    rec = res.controller.recovery
    assert rec.state == "idle" and not rec.holding  # the reference is followed again


def test_mid_kick_push_toward_the_stance_side_lands_the_kick() -> None:
    # on the right foot (kick_left), pushed to the right: the left foot may not cross over,
    # so no recovery step -- the schedule's emergency landing puts it down and the robot stays
    res, _ = push_run("right", 0.9, load_config(), pattern="kick_left", settle=1.5)
    assert not res.metrics["fell"]
    assert res.metrics["recovery_steps"] == 0


def test_no_step_without_a_push() -> None:
    for pattern in ("kick_left", "duck"):
        ref = pattern_reference(pattern)
        res = run_closed_loop(load_config(), ref, 6.0)
        assert not res.metrics["fell"]
        assert res.metrics["recovery_triggers"] == 0, pattern


def test_stepping_block_is_validated() -> None:
    base = DEFAULT_CONFIG_PATH.read_text()
    bad = base.replace("  step_time_max_s: 0.5", "  step_time_max_s: 0.1")
    assert bad != base
    with pytest.raises(ConfigError, match=r"x\.yaml:\d+.*stepping\.step_time_max_s"):
        parse_config(bad, path="x.yaml")
    bad = base.replace("  cop_fraction: 0.5", "  cop_fraction: 1.5")
    with pytest.raises(ConfigError, match=r"stepping\.cop_fraction.*out of range"):
        parse_config(bad, path="x.yaml")


def test_stepping_off_config_is_the_default_but_for_stepping() -> None:
    off = load_config(DEFAULT_CONFIG_PATH.parent / "stepping_off.yaml")
    on = load_config()
    assert not off.stepping.enabled and on.stepping.enabled
    assert dataclasses.replace(off, stepping=on.stepping) == on


# ---------------------------------------------------------------- a robot that has turned
# Over a fight every kick yaws the robot a few degrees about its stance foot (about 55 deg
# after 26 s of the counter fight, seed 2) while the plan keeps its heading. Compared with the
# plan by translation only, the measured capture point swung behind the heel: a false
# stepping trigger without any push, two steps aimed the wrong way, a fall (that fight).


def turned_at_start(angle_deg: float) -> Callable[[mujoco.MjModel, mujoco.MjData], None]:
    """A per-tick frame callback that turns the simulated robot (MuJoCo) by ``angle_deg``
    about the vertical through its CoM once, at the first tick (it stands still there)."""
    done = [False]
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)

    def turn(m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if done[0]:
            return
        done[0] = True
        root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, robot_model.TRUNK_FRAME)
        cx, cy = d.subtree_com[root][:2]
        x, y = d.qpos[0] - cx, d.qpos[1] - cy
        d.qpos[0:2] = (cx + c * x - s * y, cy + s * x + c * y)
        w, qx, qy, qz = d.qpos[3:7]
        hw, hz = math.cos(0.5 * a), math.sin(0.5 * a)
        d.qpos[3:7] = (hw * w - hz * qz, hw * qx - hz * qy, hw * qy + hz * qx, hw * qz + hz * w)
        mujoco.mj_forward(m, d)

    return turn


def turned_run(angle_deg: float, cfg: ControllerConfig, duration: float, *,
               pattern: str | None = None, push: Push | None = None
               ) -> tuple[RunResult, list[tuple[float, Footstep]]]:
    ctrl = WholeBodyController(cfg)
    ref = ConstantReference(robot_model.STAND_POSE) if pattern is None else \
        pattern_reference(pattern)
    res = run_closed_loop(cfg, ref, duration, pushes=[] if push is None else [push],
                          controller=ctrl, frame_callback=turned_at_start(angle_deg),
                          frame_rate=cfg.rates.wbc_hz)
    return res, list(ctrl.recovery.log)


def test_a_turned_robot_kicks_without_stepping() -> None:
    # turned 60 deg: translated only, the capture point at the end of the kick leaves the
    # feet (a step at 0.5 s, a fall at 1.1 s); turned into the plan's heading, nothing
    res, log = turned_run(60.0, load_config(), 4.0, pattern="kick_right")
    m = res.metrics
    assert not m["fell"] and m["recovery_triggers"] == 0, (m["fell"], log)
    assert m["max_tilt_deg"] < 5.0


def test_a_turned_robot_steps_the_way_it_is_pushed() -> None:
    # turned 150 deg, pushed forward in its own frame with more than its soles can take: one
    # step, forward in the plan (translated only, the steps went sideways and it fell)
    a = math.radians(150.0)
    push = Push(time=1.0, direction=(math.cos(a), math.sin(a), 0.0), impulse=2.0)
    res, log = turned_run(150.0, load_config(), 2.5, push=push)
    m = res.metrics
    assert not m["fell"] and m["recovery_triggers"] == 1, (m["fell"], log)
    t, step = log[0]
    assert 1.0 <= t <= 1.15
    stance = np.asarray(res.controller.prob.feet[step.stance].T_world_frame)[:2, 3]
    assert step.position[0] - stance[0] > 0.05 and abs(step.position[1] - stance[1]) < 0.15


def test_in_plan_heading_turns_the_measured_robot_onto_the_plan() -> None:
    rng = np.random.default_rng(3)
    a = 0.9  # the measured robot is turned by 0.9 rad from the plan's heading
    c, s = math.cos(a), math.sin(a)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    planned = {"left": np.eye(4), "right": np.eye(4)}
    planned["left"][:3, 3] = (0.01, 0.056, 0.0)
    planned["right"][:3, 3] = (0.01, -0.056, 0.0)
    shift = np.array([0.7, -0.4, 0.0])  # and it has walked away
    base_rot = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(0.1), -math.sin(0.1)],
                         [0.0, math.sin(0.1), math.cos(0.1)]])  # rolled 0.1 rad
    com, vel = np.array([0.03, 0.02, 0.25]), np.array([0.3, -0.2, 0.01])
    meas = Measurement(
        base_pos=rz @ np.array([0.0, 0.0, 0.3]) + shift, base_rot=rz @ base_rot,
        base_quat=np.array([math.cos(0.5 * a), 0.0, 0.0, math.sin(0.5 * a)]),
        com=rz @ com + shift, com_vel=rz @ vel, cop=(rz @ [0.01, 0.02, 0.0] + shift)[:2],
        q=rng.normal(size=robot_model.N_JOINTS), foot_force={"left": 20.0, "right": 20.0},
        foot_pos={k: rz @ T[:3, 3] + shift for k, T in planned.items()},
        foot_rot={k: rz @ T[:3, :3] for k, T in planned.items()})
    assert heading_offset(meas, planned, ("left", "right")) == pytest.approx(-a)
    heading = PlanHeading()
    out = heading.turn(meas, planned, ("left", "right"))
    assert heading.offset == pytest.approx(-a)
    assert out is not meas and meas.com_vel is not out.com_vel
    np.testing.assert_allclose(meas.com_vel, rz @ vel)  # the input is left alone
    mid = 0.5 * (out.foot_pos["left"] + out.foot_pos["right"])
    for k, T in planned.items():  # feet, CoM, CoP as planned, relative to the feet' centre
        np.testing.assert_allclose(out.foot_pos[k] - mid, T[:3, 3] - (0.01, 0.0, 0.0),
                                   atol=1e-12)
        np.testing.assert_allclose(out.foot_rot[k], T[:3, :3], atol=1e-12)
        assert yaw_of(out.foot_rot[k]) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(out.com - mid, com - (0.01, 0.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(out.com_vel, vel, atol=1e-12)
    np.testing.assert_allclose(out.cop - mid[:2], [0.0, 0.02], atol=1e-12)
    np.testing.assert_allclose(out.base_rot, base_rot, atol=1e-12)  # the roll, unmixed
    np.testing.assert_allclose(out.base_quat, [1.0, 0.0, 0.0, 0.0], atol=1e-12)
    assert out.q is meas.q and out.foot_force == meas.foot_force
    # a single support foot sets the heading; a robot on the plan's heading stays put
    assert heading_offset(meas, planned, ("right",)) == pytest.approx(-a)
    again = PlanHeading().turn(out, planned, ("left",))
    np.testing.assert_allclose(again.com, out.com, atol=1e-12)
    same = dataclasses.replace(meas, foot_rot={k: T[:3, :3] for k, T in planned.items()})
    assert PlanHeading().turn(same, planned, ("left", "right")) is same
    # a foot pivoting on its toe (pitched 10 deg) and twisted: the offset is held
    pitch = np.array([[math.cos(0.17), 0.0, math.sin(0.17)], [0.0, 1.0, 0.0],
                      [-math.sin(0.17), 0.0, math.cos(0.17)]])
    toe = dataclasses.replace(meas, foot_rot={"left": rz @ pitch, "right": rz})
    twisted = dataclasses.replace(toe, foot_rot={"left": toe.foot_rot["left"],
                                                 "right": np.eye(3)})
    assert heading.turn(twisted, planned, ("left", "right")).com == pytest.approx(out.com)
    assert heading.offset == pytest.approx(-a)
    np.testing.assert_allclose(in_plan_heading(meas, -a, ("left", "right")).com, out.com)
