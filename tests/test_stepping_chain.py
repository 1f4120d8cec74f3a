"""After a recovery step (control/stepping.py): the next step, chained at touchdown
(``stepping.chain_margin_m``) or triggered again once recovered (``recovered_margin_m``).

A randomised robot of the 10-seed push table (seed 6) pushed forward with 2.4 N s: its first
step lands "captured" by plan, but the robot stands pitched on one sole's edge and does not
settle. With the old recovered margin (-2 cm, twice the trigger margin) the next trigger came
0.5 s later, when it already tipped, and it fell; with the shipped one (the trigger margin) a
second recovery steps in time; with chain_margin_m +1 cm the second step is chained at
touchdown. Real MuJoCo, placo, OSQP.
"""

from __future__ import annotations

from dataclasses import replace

from mimetic_control.config import load_config
from mimetic_control.loop import NAMED_DIRECTIONS, Push, run_closed_loop
from mimetic_control.reference import ConstantReference
from mimetic_robot import model as robot_model
from mimetic_scenarios.runner import push_start, varied_model
from mimetic_scenarios.schema import load_scenario, resolve_scenario_path


def _push(**stepping: float) -> dict:
    sweep = load_scenario(resolve_scenario_path("push_sweep_seeds")).push_sweep
    assert sweep is not None
    cfg = load_config()
    cfg = replace(cfg, stepping=replace(cfg.stepping, **stepping))
    t = push_start(cfg, sweep, None, 6)
    push = Push(time=t, direction=NAMED_DIRECTIONS["forward"], impulse=2.4, duration=0.1)
    return run_closed_loop(cfg, ConstantReference(robot_model.STAND_POSE), t + 2.1,
                           pushes=[push], model_hook=varied_model(sweep, 6)).metrics


def _clean(m: dict) -> bool:
    return (not m["fell"] and m["self_contacts"] == 0 and m["joint_limit_violations"] == 0
            and m["recovery_steps"] >= 2)


def test_a_recovered_robot_that_does_not_settle_steps_again_in_time() -> None:
    shipped = load_config().stepping
    assert shipped.recovered_margin_m == shipped.trigger_margin_m
    assert shipped.chain_margin_m == shipped.trigger_margin_m  # chaining: the old rule
    now = _push()
    assert _clean(now) and now["recovery_triggers"] == 2  # a second recovery, in time
    late = _push(recovered_margin_m=2 * shipped.trigger_margin_m)  # the rule before
    assert late["fell"] and late["recovery_triggers"] >= 2


def test_a_step_that_lands_just_inside_is_chained_at_touchdown() -> None:
    eager = _push(chain_margin_m=0.01)
    assert _clean(eager) and eager["recovery_triggers"] == 1
