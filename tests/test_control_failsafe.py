"""Fail-safe: NaNs and failed solves never reach the actuators; failures are held, counted and
recovered."""

from __future__ import annotations

import numpy as np
import pytest
from mimetic_control.config import load_config
from mimetic_control.controller import WholeBodyController
from mimetic_control.failsafe import FailSafe
from mimetic_control.loop import run_closed_loop
from mimetic_control.reference import ConstantReference
from mimetic_control.wbc import WBCProblem, solve_wbc
from mimetic_robot import model as robot_model


class NaNBurstReference:
    """STAND_POSE with NaNs in a few joints between t0 and t1 [s]."""

    def __init__(self, t0: float, t1: float) -> None:
        self.t0, self.t1 = t0, t1
        self.calls_with_nan = 0

    def reference(self, t: float) -> tuple[np.ndarray, str]:
        q = robot_model.STAND_POSE.copy()
        if self.t0 <= t < self.t1:
            q[[2, 9, 15]] = np.nan
            self.calls_with_nan += 1
        return q, "double"


class FailingSolve:
    """The QP solve step with injected failures: once armed with ``fail(n)``, the next ``n``
    calls raise (without solving, as an infeasible QP would) instead of calling
    :func:`solve_wbc`. Passed to :class:`WholeBodyController` as its ``solve`` seam."""

    def __init__(self) -> None:
        self.remaining = 0
        self.raised = 0

    def fail(self, n: int) -> None:
        self.remaining = n

    def __call__(self, prob: WBCProblem) -> np.ndarray:
        if self.remaining > 0:
            self.remaining -= 1
            self.raised += 1
            raise RuntimeError("injected solver failure")
        return solve_wbc(prob)


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def test_nan_reference_never_reaches_actuators(cfg) -> None:
    ref = NaNBurstReference(0.5, 0.8)
    res = run_closed_loop(cfg, ref, 1.5, log_commands=True)
    cmds = np.array(res.q_cmd_log)
    assert np.isfinite(cmds).all()
    assert ref.calls_with_nan > 0
    assert res.metrics["nan_count"] >= ref.calls_with_nan
    assert not res.metrics["fell"]
    assert res.metrics["qp_failures_unrecovered"] == 0


def test_nan_measurement_is_held_and_counted(cfg) -> None:
    state = {"n": 0}

    def hook(meas) -> None:
        if 0.5 <= meas.t < 0.55:
            meas.com[:] = np.nan
            state["n"] += 1

    res = run_closed_loop(cfg, ConstantReference(robot_model.STAND_POSE), 1.2,
                          measurement_hook=hook, log_commands=True)
    assert state["n"] > 0
    assert np.isfinite(np.array(res.q_cmd_log)).all()
    assert res.metrics["nan_count"] >= state["n"]
    assert res.metrics["qp_failures"] >= state["n"]
    assert res.metrics["qp_failures_unrecovered"] == 0
    assert not res.metrics["fell"]


def test_forced_solver_failure_is_held_and_recovered(cfg) -> None:
    solve = FailingSolve()
    ctrl = WholeBodyController(cfg, solve=solve)
    armed = {"done": False}

    def hook(meas) -> None:
        if meas.t >= 0.5 and not armed["done"]:
            solve.fail(5)
            armed["done"] = True

    res = run_closed_loop(cfg, ConstantReference(robot_model.STAND_POSE), 1.5,
                          controller=ctrl, measurement_hook=hook, log_commands=True)
    cmds = np.array(res.q_cmd_log)
    k = int(round(0.5 * cfg.rates.wbc_hz))
    # the 5 failed ticks send exactly the last safe command
    for i in range(k, k + 5):
        np.testing.assert_array_equal(cmds[i], cmds[k - 1])
    assert solve.raised == 5
    m = res.metrics
    assert m["qp_failures"] == 5
    assert m["resyncs"] == 5
    assert m["qp_failures_unrecovered"] == 0
    assert not m["fell"]
    assert ctrl.last_ok  # solving again at the end


def test_unrecovered_when_failing_beyond_the_limit() -> None:
    lo, hi = robot_model.joint_limits()
    fs = FailSafe(robot_model.STAND_POSE, lo, hi, max_step=0.5, max_consecutive=3)
    for _ in range(5):
        q, ok = fs.accept(None)
        assert not ok
        np.testing.assert_array_equal(q, robot_model.STAND_POSE)
    assert fs.stats.qp_failures == 5 and fs.stats.qp_failures_unrecovered == 1
    q, ok = fs.accept(robot_model.STAND_POSE + 0.01)
    assert ok
    fs.accept(None)
    assert fs.finish().qp_failures_unrecovered == 2  # still failing at the end


def test_garbage_solution_rejected() -> None:
    lo, hi = robot_model.joint_limits()
    fs = FailSafe(robot_model.STAND_POSE, lo, hi, max_step=0.5, max_consecutive=3)
    bad = robot_model.STAND_POSE.copy()
    bad[4] = np.inf
    q, ok = fs.accept(bad)
    assert not ok and np.isfinite(q).all() and fs.stats.nan_count == 1
    jump = robot_model.STAND_POSE + 2.0
    q, ok = fs.accept(jump)
    assert not ok
    np.testing.assert_array_equal(q, robot_model.STAND_POSE)
