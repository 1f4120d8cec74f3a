"""Chaining recovery steps (control/stepping.py, ``stepping.chain_margin_m``): after a recovery
step's touchdown the robot steps again unless its capture point is well inside the new
polygon. With the old rule (another step only once the capture point is outside by the trigger
margin) a randomised robot of the 10-seed push table (seed 6) fell from a 2.4 N s forward push
that it survives at 2.2 and at 2.6: its first step landed "captured" by plan, the robot did not
settle, and the next trigger came 0.5 s later, when it already tipped. Real MuJoCo, placo, OSQP.
"""

from __future__ import annotations

from dataclasses import replace

from mimetic_control.config import load_config
from mimetic_control.loop import NAMED_DIRECTIONS, Push, run_closed_loop
from mimetic_control.reference import ConstantReference
from mimetic_robot import model as robot_model
from mimetic_scenarios.runner import push_start, varied_model
from mimetic_scenarios.schema import load_scenario, resolve_scenario_path


def _push(chain_margin_m: float) -> dict:
    sweep = load_scenario(resolve_scenario_path("push_sweep_seeds")).push_sweep
    assert sweep is not None
    cfg = load_config()
    cfg = replace(cfg, stepping=replace(cfg.stepping, chain_margin_m=chain_margin_m))
    t = push_start(cfg, sweep, None, 6)
    push = Push(time=t, direction=NAMED_DIRECTIONS["forward"], impulse=2.4, duration=0.1)
    return run_closed_loop(cfg, ConstantReference(robot_model.STAND_POSE), t + 2.1,
                           pushes=[push], model_hook=varied_model(sweep, 6)).metrics


def test_a_step_that_lands_just_inside_is_followed_by_the_next_one() -> None:
    shipped = load_config().stepping
    assert shipped.chain_margin_m > 0.0 > shipped.trigger_margin_m
    now = _push(shipped.chain_margin_m)
    assert not now["fell"] and now["recovery_triggers"] == 1 and now["recovery_steps"] >= 2
    assert now["self_contacts"] == 0 and now["joint_limit_violations"] == 0
    old = _push(shipped.trigger_margin_m)  # the old rule: only once it is outside
    assert old["fell"] and old["recovery_triggers"] >= 2
