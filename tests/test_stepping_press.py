"""The descent of a push-recovery step (control/scripted_step.py): deep enough for a tipped robot.

A pushed robot tips by 10-20 deg over its sole edges while the plan keeps its feet flat, so the
real floor is not where the plan has it. A recovery step's descent therefore goes on below the
plan's floor (``STEP_PRESS_M``) until the contact force ends it. With a 2 cm press the standing
robot falls from 2.9 N s pushed forward-left (every 0.05 N s from there to 3.5 falls); with the
shipped 6 cm it stays up to 3.15 N s (scan in the notes of issue 11). Real MuJoCo, placo, OSQP.
"""

from __future__ import annotations

import numpy as np
from mimetic_control.config import load_config
from mimetic_control.loop import NAMED_DIRECTIONS, Push, run_closed_loop
from mimetic_control.reference import ConstantReference
from mimetic_control.scripted_step import STEP_PRESS_M, ScriptedStep, descent_pose
from mimetic_robot import model as robot_model


def test_the_descent_presses_below_the_floor_until_the_end() -> None:
    step = ScriptedStep(side="left", target=np.eye(4), swing_s=0.1, land_s=0.05,
                        clearance_m=0.02)
    z = [float(descent_pose(step, t)[2, 3]) for t in np.linspace(0.0, 0.05, 11)]
    assert z[0] == 0.02 and abs(z[-1] + STEP_PRESS_M) < 1e-12
    assert all(b <= a for a, b in zip(z, z[1:], strict=False))  # monotonic descent
    assert STEP_PRESS_M >= 0.05  # deeper than a 10-20 deg tip lifts a foot off its floor


def test_a_diagonal_push_past_the_shallow_press_limit_is_stepped_out() -> None:
    cfg = load_config()
    push = Push(time=1.0, direction=NAMED_DIRECTIONS["forward_left"], impulse=3.0)
    res = run_closed_loop(cfg, ConstantReference(robot_model.STAND_POSE), 3.1, pushes=[push])
    m = res.metrics
    assert not m["fell"], m.get("fall_time_s")
    assert m["recovery_steps"] >= 1
    assert m["self_contacts"] == 0 and m["joint_limit_violations"] == 0 and m["nan_count"] == 0
