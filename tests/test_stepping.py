"""Push recovery by stepping (control/stepping.py, support.py's scripted steps, the step
planner): real closed-loop MuJoCo runs with real placo and OSQP, one push each.

Without stepping the standing robot survives about 1.3 N s forward (issue 11); these pushes
are past that, so a test passes only if the step really carries the robot."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from mimetic_control.config import (
    DEFAULT_CONFIG_PATH,
    ControllerConfig,
    load_config,
    parse_config,
)
from mimetic_control.controller import WholeBodyController
from mimetic_control.loop import NAMED_DIRECTIONS, Push, RunResult, run_closed_loop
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
