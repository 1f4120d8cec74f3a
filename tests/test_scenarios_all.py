"""Every scenario YAML: validates, runs headless, is deterministic for a seed, finite metrics."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import pytest
from mimetic_scenarios.run_cli import main as run_main
from mimetic_scenarios.runner import run_scenario
from mimetic_scenarios.schema import SCENARIO_DIR, load_scenario, resolve_scenario_path

from mimetic.errors import ConfigError

ALL = sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))
TIMING_KEYS = {"rtf", "wbc_solve_ms", "decision_step_us", "fight_wall_s"}
REQUIRED = ("fell", "self_contacts", "joint_limit_violations", "nan_count", "qp_failures",
            "qp_failures_unrecovered", "min_com_margin_m", "min_cop_margin_m", "cop_edge_s",
            "max_tilt_deg", "max_swing_foot_height_m", "single_support_s", "torque_saturation_frac",
            "tracking_rmse_rad", "max_jerk", "wbc_solve_ms", "rtf")


def test_registry_is_complete() -> None:
    expected = {"stand", "switch_storm", "guard", "punch_left", "punch_right", "duck",
                "leg_guard", "kick_left", "kick_right", "step_back", "idle_sway", "kick_push",
                "duck_deep"}
    assert expected <= set(ALL)


def _finite(x: object) -> bool:
    if isinstance(x, dict):
        return all(_finite(v) for v in x.values())
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return True
    if isinstance(x, int | float):
        return math.isfinite(x)
    if isinstance(x, list):
        return all(_finite(v) for v in x)
    return True


@pytest.mark.parametrize("name", ALL)
def test_scenario_runs_deterministic_and_finite(name: str, dataset) -> None:
    path = resolve_scenario_path(name)
    spec = load_scenario(path)
    if spec.reference.kind == "imitate" and spec.imitate is not None and spec.imitate.source:
        dataset(spec.imitate.source.split("/")[0])  # external person clip: skip if missing
    a = run_scenario(spec, 7, duration=2.0, scenario_path=path).metrics
    b = run_scenario(spec, 7, duration=2.0, scenario_path=path).metrics
    for k in REQUIRED:
        assert k in a, k
    assert _finite(a)
    strip = {k: v for k, v in a.items() if k not in TIMING_KEYS}
    assert strip == {k: v for k, v in b.items() if k not in TIMING_KEYS}
    assert not a["fell"]
    assert a["sim_time_s"] == pytest.approx(2.0)


def test_different_seeds_differ() -> None:
    path = resolve_scenario_path("switch_storm")
    spec = load_scenario(path)
    a = run_scenario(spec, 1, duration=1.5).metrics
    b = run_scenario(spec, 2, duration=1.5).metrics
    assert a["tracking_rmse_rad"] != b["tracking_rmse_rad"]


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return p


def test_bad_scenarios_name_key_and_line(tmp_path: Path) -> None:
    good = (SCENARIO_DIR / "stand.yaml").read_text()
    p = _write(tmp_path, good.replace("direction: left", "direction: sideways"))
    with pytest.raises(ConfigError) as ei:
        load_scenario(p)
    assert "pushes[2].direction" in str(ei.value) and str(p) in str(ei.value)
    assert ei.value.line == 1 + [i for i, li in enumerate(good.splitlines())
                                 if "direction: left" in li][0]
    p = _write(tmp_path, good.replace("impulse: 1.0", "impulse: -1.0", 1))
    with pytest.raises(ConfigError, match=r"pushes\[0\]\.impulse.*\[0\.0, 100\.0\]"):
        load_scenario(p)
    p = _write(tmp_path, good.replace("duration_s: 10.0", "duraton_s: 10.0"))
    with pytest.raises(ConfigError, match="unknown key 'duraton_s'"):
        load_scenario(p)
    kick = (SCENARIO_DIR / "kick_left.yaml").read_text()
    p = _write(tmp_path, kick.replace("[kick_left]", "[kick_middle]"))
    with pytest.raises(ConfigError, match=r"reference\.patterns\[0\].*kick_left"):
        load_scenario(p)
    p = _write(tmp_path, kick.replace("speed: [0.85, 1.15]", "speed: [1.2, 0.8]"))
    with pytest.raises(ConfigError, match=r"reference\.speed.*empty"):
        load_scenario(p)


def test_push_vector_direction(tmp_path: Path) -> None:
    good = (SCENARIO_DIR / "stand.yaml").read_text()
    spec = load_scenario(_write(tmp_path, good.replace("direction: left", "direction: [1, 1]")))
    assert spec.pushes[2].vector() == (1.0, 1.0, 0.0)


def test_runner_writes_run_folder(tmp_path: Path) -> None:
    out = tmp_path / "run"
    js = tmp_path / "m.json"
    args = argparse.Namespace(scenario="kick_left", seed=3, json_out=str(js), video=None,
                              viewer=False, out=str(out), duration=1.0)
    assert run_main(args) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m == json.loads(js.read_text())
    assert m["scenario"] == "kick_left" and m["seed"] == 3
    assert (out / "traces.png").stat().st_size > 1000
    assert (out / "config.yaml").exists() and (out / "scenario.yaml").exists()
    from mimetic_control.config import load_config

    assert load_config(out / "config.yaml") == load_config()
