"""A pattern switch cutting a single-support phase short: the CoM stays over the stance sole.

Regression of switch_storm seed 1 (measured CoM 1.4 cm outside the stance sole at t = 35.7 s):
a kick was cut 10 ms after lift-off by a switch to the other kick. The controller kept single
support for ``min_single_s`` and landed over ``land_time_s`` as it should, but the legs' posture
task already followed the new pattern, whose double-support weight shift pulled the pelvis
toward the *other* foot; the hard CoM constraint then held the planned CoM at the stance sole's
inner edge (pulling the swing leg inward) and the measured CoM, lagging it, left the sole.
The legs now hold their last single-support reference until the swing foot is planted.
"""

from __future__ import annotations

import numpy as np
import pytest
from mimetic_control import controller as controller_mod
from mimetic_control.config import load_config
from mimetic_control.controller import WholeBodyController
from mimetic_control.loop import run_closed_loop
from mimetic_control.reference import Segment, SegmentReference
from mimetic_control.support import LEGS
from mimetic_robot import model as robot_model
from mimetic_robot import motions
from mimetic_scenarios.batch import check_targets
from mimetic_scenarios.runner import run_scenario
from mimetic_scenarios.schema import load_scenario, resolve_scenario_path


def _cut_kick_reference(cut_after_label_s: float) -> tuple[SegmentReference, float]:
    """kick_right cut ``cut_after_label_s`` [s] after its label asks for single support (the
    controller lifts 0.2 s after the label), then a kick_left (weight onto the right foot)."""
    rng = np.random.default_rng(0)
    kr = motions.sample_demonstration("kick_right", rng)
    kl = motions.sample_demonstration("kick_left", rng)
    t_label = float(np.argmax(kr.support == "left")) * kr.dt
    t_cut = t_label + cut_after_label_s
    first = [Segment(0.0, t_cut, "kick_right", kr.q, kr.dt, kr.support)]

    def nxt(start: float) -> Segment:
        if first:
            return first.pop()
        return Segment(start, len(kl.q) * kl.dt, "kick_left", kl.q, kl.dt, kl.support)

    return SegmentReference(nxt, robot_model.STAND_POSE), t_cut


def test_lift_cut_by_a_switch_keeps_the_com_over_the_stance_sole(monkeypatch) -> None:
    cfg = load_config()
    ctrl = WholeBodyController(cfg)
    log: list[tuple[str, str, str | None, np.ndarray]] = []
    orig = controller_mod.set_posture

    def spy(prob, q):  # noqa: ANN001 - test spy
        sched = ctrl.schedule
        log.append((sched.phase, sched.label, sched.stance, np.array(q)))
        orig(prob, q)

    monkeypatch.setattr(controller_mod, "set_posture", spy)
    ref, t_cut = _cut_kick_reference(0.25)  # (without the fix: margin -0.7 cm)
    m = run_closed_loop(cfg, ref, t_cut + 1.5, controller=ctrl).metrics
    assert check_targets("cut_kick", m) == [], m
    assert m["min_com_margin_m"] >= 0.0
    assert m["single_support_s"] > 0.0
    # the switch came during single support, and from then until the foot was planted the
    # legs' posture target did not move
    held = [q[LEGS] for ph, lab, st, q in log if ph in ("single", "land") and lab != st]
    assert len(held) > 20
    for q in held[1:]:
        np.testing.assert_array_equal(q, held[0])


@pytest.mark.slow
def test_switch_storm_seed1_window() -> None:
    """The first 36 s of switch_storm seed 1 (the lift cut at 35.2 s)."""
    path = resolve_scenario_path("switch_storm")
    m = run_scenario(load_scenario(path), 1, duration=36.0, scenario_path=path).metrics
    assert check_targets("switch_storm", m) == [], m
    assert m["min_com_margin_m"] >= 0.0
