"""Chaining recovery steps (control/stepping.py, ``stepping.chain_margin_m``): after a recovery
step's touchdown the robot steps again unless its capture point is that far inside the new
polygon. With the shipped value (-1 cm, the trigger margin: another step only once the capture
point is outside) a randomised robot of the 10-seed push table (seed 6) falls from a 2.4 N s
forward push that it survives at 2.2 and at 2.6: its first step lands "captured" by plan, the
robot does not settle, and the next trigger comes 0.5 s later, when it already tips; with +1 cm
it steps again at once and stays up. (+1 cm is not shipped: it costs a quarter of the mid-kick
forward limit, 2.0 -> 1.47 N s.) Real MuJoCo, placo, OSQP.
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
    assert shipped.chain_margin_m == shipped.trigger_margin_m  # the rule before the knob
    eager = _push(0.01)
    assert not eager["fell"] and eager["recovery_triggers"] == 1 and eager["recovery_steps"] >= 2
    assert eager["self_contacts"] == 0 and eager["joint_limit_violations"] == 0
    late = _push(shipped.chain_margin_m)  # another step only once it is outside
    assert late["fell"] and late["recovery_triggers"] >= 2
