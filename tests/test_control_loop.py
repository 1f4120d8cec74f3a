"""Closed-loop stability on shortened runs (the 10-seed, full-length numbers are in the
benchmarks / scenario batch): no fall, no self-contact, no joint-limit violation, no NaN,
QP failures recovered, CoM inside the support polygon, real single support for kicks."""

from __future__ import annotations

import numpy as np
import pytest
from mimetic_control.config import load_config
from mimetic_control.loop import run_closed_loop
from mimetic_control.reference import ConstantReference
from mimetic_robot import model as robot_model
from mimetic_scenarios.batch import check_targets
from mimetic_scenarios.runner import run_scenario, survives_push
from mimetic_scenarios.schema import load_scenario, resolve_scenario_path

from mimetic.errors import DataFormatError


@pytest.fixture(scope="module")
def cfg():
    return load_config()


@pytest.mark.parametrize("direction", [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                                       (0.0, -1.0, 0.0)])
def test_one_newton_second_push_survived(cfg, direction) -> None:
    assert survives_push(cfg, direction, 1.0, push_time=0.5, duration=0.1, settle_s=1.5)


def test_a_huge_push_is_detected_as_a_fall(cfg) -> None:
    """The fall detector works (so the survival test above can fail)."""
    assert not survives_push(cfg, (1.0, 0.0, 0.0), 6.0, push_time=0.5, settle_s=1.5)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "seed", "duration"), [
    ("kick_left", 0, 5.0), ("kick_right", 1, 5.0), ("leg_guard", 2, 5.0), ("duck", 0, 3.0),
    ("switch_storm", 0, 6.0),
])
def test_stability_targets_short(cfg, name: str, seed: int, duration: float) -> None:
    path = resolve_scenario_path(name)
    m = run_scenario(load_scenario(path), seed, duration=duration, cfg=cfg).metrics
    assert check_targets(name, m) == [], m
    if name != "switch_storm" and name != "duck":
        assert m["single_support_s"] > 0.5
        assert m["min_swing_foot_height_m_single"] > 0.0


class FlakyReference:
    """STAND_POSE, except that the decision calls numbered in ``fail`` raise."""

    def __init__(self, fail: set[int], label: str = "double") -> None:
        self.fail, self.label, self.calls = fail, label, 0

    def reference(self, t: float) -> tuple[np.ndarray, str]:
        k = self.calls
        self.calls += 1
        if k in self.fail:
            raise ValueError(f"decoder lost sync (call {k})")
        return robot_model.STAND_POSE.copy(), self.label


def test_a_raising_reference_is_counted_and_reported(cfg) -> None:
    """Not turned silently into "no decision": counted, the first message kept, control goes
    on with the last reference."""
    ref = FlakyReference({3, 4, 10})
    m = run_closed_loop(cfg, ref, 1.0).metrics
    assert m["decision_errors"] == 3
    assert m["first_decision_error"].startswith("t=0.090 s: ValueError: decoder lost sync (call 3)")
    assert not m["fell"] and m["nan_count"] == 0
    clean = run_closed_loop(cfg, ConstantReference(robot_model.STAND_POSE), 0.3).metrics
    assert clean["decision_errors"] == 0 and clean["first_decision_error"] is None


def test_an_unknown_support_label_is_an_error(cfg) -> None:
    with pytest.raises(DataFormatError, match=r"unknown support label 'both' at t = 0\.000 s: "
                                              r"expected one of double, left, right"):
        run_closed_loop(cfg, FlakyReference(set(), label="both"), 0.2)
