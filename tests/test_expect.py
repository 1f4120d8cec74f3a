"""The ``expect:`` block of scenario YAML, and pushes that must lie inside the scenario.

``mimetic run`` exits 1 and names the broken expectation (a fall, a figure out of its bound),
0 when every expectation holds; a misspelt metric, an empty bound or a push after the end of the
scenario is a ConfigError naming file, line and field.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import pytest
from mimetic_scenarios.expect import COUNTERS, ExpectSpec, evaluate_expectations
from mimetic_scenarios.run_cli import main as run_main
from mimetic_scenarios.runner import run_scenario
from mimetic_scenarios.schema import SCENARIO_DIR, load_scenario

from mimetic.errors import ConfigError

STAND = """\
name: probe
duration_s: 2.5
reference:
  kind: stand
pushes:
  - {time: 1.0, direction: forward, impulse: IMPULSE, duration: 0.1}
"""


def _write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _line_of(text: str, needle: str) -> int:
    return 1 + next(i for i, li in enumerate(text.splitlines()) if needle in li)


def _args(path: Path, out: Path) -> argparse.Namespace:
    return argparse.Namespace(scenario=str(path), seed=0, json_out=None, video=None,
                              viewer=False, out=str(out), duration=None)


def test_unknown_metric_and_bad_bounds_name_the_field(tmp_path: Path) -> None:
    base = STAND.replace("IMPULSE", "1.0") + "expect:\n  min_com_margin_m: {min: 0.01}\n"
    text = base + "  min_com_margn_m: {min: 0.01}\n"
    with pytest.raises(ConfigError) as ei:
        load_scenario(_write(tmp_path, text))
    msg = str(ei.value)
    assert "expect.min_com_margn_m" in msg and "min_com_margin_m" in msg  # lists valid keys
    assert ei.value.line == _line_of(text, "min_com_margn_m")
    with pytest.raises(ConfigError, match=r"expect\.max_tilt_deg\.min.*give a bound"):
        load_scenario(_write(tmp_path, base + "  max_tilt_deg: {}\n"))
    with pytest.raises(ConfigError, match=r"expect\.max_tilt_deg\.max.*below min"):
        load_scenario(_write(tmp_path, base + "  max_tilt_deg: {min: 3, max: 1}\n"))
    with pytest.raises(ConfigError, match=r"expect\.self_contacts.*out of range.*\[0, "):
        load_scenario(_write(tmp_path, base + "  self_contacts: -1\n"))
    with pytest.raises(ConfigError, match=r"expect\.fell.*true/false"):
        load_scenario(_write(tmp_path, base + "  fell: no_thanks\n"))
    spec = load_scenario(_write(tmp_path, base + "  self_contacts: null\n  aborted_lifts: 2\n"))
    assert spec.expect.self_contacts is None and spec.expect.aborted_lifts == 2
    assert spec.expect.min_com_margin_m is not None and spec.expect.fell is False


def test_push_after_the_end_is_an_error(tmp_path: Path) -> None:
    text = STAND.replace("IMPULSE", "1.0")
    late = text.replace("time: 1.0", "time: 2.5")
    with pytest.raises(ConfigError) as ei:
        load_scenario(_write(tmp_path, late))
    assert "pushes[0].time" in str(ei.value) and "duration_s 2.5 s" in str(ei.value)
    assert ei.value.line == _line_of(late, "direction: forward")
    over = text.replace("time: 1.0", "time: 2.45")
    with pytest.raises(ConfigError, match=r"pushes\[0\]\.duration.*ends at 2\.55 s.*2\.5 s"):
        load_scenario(_write(tmp_path, over))
    edge = text.replace("time: 1.0", "time: 2.4")  # ends exactly at the end: fine
    assert load_scenario(_write(tmp_path, edge)).pushes[0].time == 2.4


def test_evaluate_names_metric_bound_and_value() -> None:
    path = SCENARIO_DIR / "stand.yaml"
    spec = load_scenario(path)
    m = run_scenario(spec, 0, duration=2.0, scenario_path=path).metrics
    assert evaluate_expectations(ExpectSpec(), m) == []
    broken = evaluate_expectations(ExpectSpec(fell=True, self_contacts=None), m)
    assert broken == ["fell: expected true, the robot did not fall"]
    m2 = dict(m, self_contacts=3, max_tilt_deg=12.5)
    exp = load_scenario(path).expect  # stand.yaml: max_tilt_deg <= 8
    msgs = evaluate_expectations(exp, dict(m2, sim_time_s=spec.duration_s))
    assert "self_contacts: expected at most 0, got 3" in msgs
    assert any(s.startswith("max_tilt_deg: expected <= 8, got 12.5") for s in msgs)
    del m2["decision_errors"]
    assert any("decision_errors" in s and "does not report" in s
               for s in evaluate_expectations(ExpectSpec(), m2))
    assert set(COUNTERS) >= {"self_contacts", "joint_limit_violations", "nan_count",
                             "qp_failures", "decision_errors"}


def test_shortened_run_checks_only_fair_bounds() -> None:
    spec = load_scenario(SCENARIO_DIR / "kick_left.yaml")  # swing peak >= 0.05, ss >= 2 s
    m = run_scenario(spec, 0, duration=0.5).metrics  # no kick yet
    assert m["single_support_s"] == 0.0
    assert evaluate_expectations(spec, m) == []
    assert any(s.startswith("min_com_margin_m") for s in evaluate_expectations(
        spec, dict(m, min_com_margin_m=0.001)))  # a lower bound of a shrinking figure holds
    full = dict(m, sim_time_s=spec.duration_s)  # the same numbers for the whole run: broken
    names = {s.split(":")[0] for s in evaluate_expectations(spec, full)}
    assert names == {"max_swing_foot_height_m", "single_support_s"}


def test_run_exits_1_naming_fell_on_a_far_too_large_push(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture) -> None:
    path = _write(tmp_path, STAND.replace("IMPULSE", "8.0"))
    assert run_main(_args(path, tmp_path / "run")) == 1
    err = capsys.readouterr().err
    assert "expectation broken: fell: expected false, the robot fell at" in err


def test_run_exits_1_on_a_broken_figure_and_0_when_all_hold(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture) -> None:
    ok = STAND.replace("IMPULSE", "0.5") + "expect:\n  max_tilt_deg: {max: 20.0}\n"
    assert run_main(_args(_write(tmp_path, ok), tmp_path / "a")) == 0
    assert "expectation broken" not in capsys.readouterr().err
    tight = STAND.replace("IMPULSE", "0.5") + "expect:\n  max_tilt_deg: {max: 0.01}\n"
    assert run_main(_args(_write(tmp_path, tight), tmp_path / "b")) == 1
    assert "expectation broken: max_tilt_deg: expected <= 0.01, got" in capsys.readouterr().err


def test_cli_exit_status_through_mimetic_run(tmp_path: Path) -> None:
    path = _write(tmp_path, STAND.replace("IMPULSE", "8.0"))
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    cp = subprocess.run([sys.executable, "-m", "mimetic.cli", "run", str(path), "--out",
                         str(tmp_path / "cli")], capture_output=True, text=True, env=env,
                        timeout=300, check=False)
    assert cp.returncode == 1, cp.stderr
    assert "fell" in cp.stderr
