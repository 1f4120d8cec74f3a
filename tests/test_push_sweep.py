"""The push sweep (:func:`mimetic_scenarios.runner.push_sweep`): bisection on the trunk push,
standing and in the middle of a kick's single-support phase. Real closed-loop runs, coarse
tolerances (the full table is ``mimetic run scenarios/push_sweep.yaml``)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mimetic_control.config import DEFAULT_CONFIG_PATH, load_config, packaged_config
from mimetic_control.loop import run_closed_loop
from mimetic_control.support import PHASE_CODES
from mimetic_robot import model as robot_model
from mimetic_scenarios.build import controller_config
from mimetic_scenarios.runner import (
    pattern_reference,
    push_sweep,
    push_sweep_seeds,
    push_table_text,
    push_window,
    run_scenario,
    survives_push,
    varied_model,
)
from mimetic_scenarios.schema import PushSweepSpec, load_scenario, resolve_scenario_path

from mimetic.errors import ConfigError

SINGLE = PHASE_CODES["single"]


def _bracket(log: list[dict[str, Any]], key: str, value: float, tol: float) -> None:
    """The bisection's invariant on the runs it made: ``value`` survived (or is 0), a push at
    most ``tol`` larger fell."""
    runs = [r for r in log if r["key"] == key]
    assert value == 0.0 or any(r["survived"] and r["impulse"] == value for r in runs)
    assert any(not r["survived"] and value < r["impulse"] <= value + tol + 1e-12
               for r in runs)


def test_standing_forward_limit() -> None:
    # the soles-only limit: stepping (issue 11, tests/test_stepping.py) switched off
    cfg = load_config(DEFAULT_CONFIG_PATH.parent / "stepping_off.yaml")
    sweep = PushSweepSpec(directions=("forward",), max_impulse=2.0, tolerance=0.2,
                          settle_s=1.5)
    log: list[dict[str, Any]] = []
    table = push_sweep(cfg, sweep, log=log)
    assert list(table) == ["forward"]
    assert 1.0 <= table["forward"] <= 1.6  # ~1.31 N s at 0.05 N s resolution
    _bracket(log, "forward", table["forward"], 0.2)
    assert all(r["push_time"] == 1.0 and r["sim_s"] > 0 for r in log)


def test_mid_kick_push_is_in_single_support_and_weaker_than_standing() -> None:
    cfg = load_config(DEFAULT_CONFIG_PATH.parent / "stepping_off.yaml")  # the soles only
    t = push_window(cfg, "kick_left", 0.1)
    res = run_closed_loop(cfg, pattern_reference("kick_left"), t + 0.5)
    k0 = int(round(t / cfg.wbc_dt))
    assert np.all(res.recorder.phase[k0:k0 + 10] == SINGLE)  # the whole 0.1 s push
    sweep = PushSweepSpec(directions=("left",), during=("stand", "kick_left"),
                          max_impulse=3.2, tolerance=0.4, settle_s=1.5)
    log: list[dict[str, Any]] = []
    table = push_sweep(cfg, sweep, log=log)
    assert list(table) == ["left", "kick_left.left"]
    assert table["left"] >= 2.0  # ~2.47 standing
    assert 0.2 <= table["kick_left.left"] < table["left"] - 0.8  # ~0.72 on one foot
    _bracket(log, "kick_left.left", table["kick_left.left"], 0.4)
    assert {r["push_time"] for r in log if r["key"] == "kick_left.left"} == {t}
    text = push_table_text(table, 0.1)
    assert "stand" in text.splitlines()[1] and "kick_left" in text.splitlines()[1]
    assert text.splitlines()[2].split() == ["left", f"{table['left']:.3f}",
                                            f"{table['kick_left.left']:.3f}"]


def test_kick_push_scenario_pushes_land_in_single_support() -> None:
    path = resolve_scenario_path("kick_push")
    spec = load_scenario(path)
    cfg = load_config()
    assert spec.pushes[0].time == pytest.approx(push_window(cfg, "kick_left", 0.1))
    res = run_scenario(spec, 0, scenario_path=path)
    assert not res.metrics["fell"]
    for p in spec.pushes:
        k0 = int(round(p.time / cfg.wbc_dt))
        n = int(round(p.duration / cfg.wbc_dt))
        assert np.all(res.recorder.phase[k0:k0 + n] == SINGLE), p


def test_sweep_spec_and_window_errors() -> None:
    with pytest.raises(ConfigError, match=r"during\[1\].*unknown value 'kick_middle'"):
        PushSweepSpec(during=("stand", "kick_middle"))
    with pytest.raises(ConfigError, match=r"push_sweep\.during.*single-support phase of "
                                          r"kick_left lasts .* shorter than the 2\.0 s push"):
        push_window(load_config(), "kick_left", 2.0)
    shipped = load_scenario(resolve_scenario_path("push_sweep")).push_sweep
    assert shipped is not None and len(shipped.directions) == 8
    assert shipped.during[:3] == ("stand", "kick_left", "kick_right")


def test_a_scenario_names_a_packaged_controller(tmp_path: Path) -> None:
    # `controller: stepping_off` is the YAML shipped in mimetic_control, found from a scenario
    # anywhere (installed, ../control/configs/ does not exist); a path stays a path
    src = resolve_scenario_path("push_sweep_stepping_off")
    spec = load_scenario(src)
    assert spec.controller == "stepping_off"
    moved = tmp_path / "elsewhere.yaml"
    moved.write_text(src.read_text())
    off = controller_config(load_scenario(moved), moved)
    assert not off.stepping.enabled and off == load_config(
        DEFAULT_CONFIG_PATH.parent / "stepping_off.yaml")
    assert packaged_config("default") == DEFAULT_CONFIG_PATH
    for not_packaged in ("../control/configs/stepping_off.yaml", "stepping_off.yaml",
                         "no_such_config", ""):
        assert packaged_config(not_packaged) is None
    mine = tmp_path / "mine.yaml"
    text = DEFAULT_CONFIG_PATH.read_text()
    mine.write_text(text.replace("stepping:" + text.split("stepping:", 1)[1].split("\n")[0]
                                 + "\n  enabled: true", "stepping:\n  enabled: false", 1))
    by_path = dataclasses.replace(spec, controller="mine.yaml")
    assert not controller_config(by_path, moved).stepping.enabled
    with pytest.raises(ConfigError, match="no_such_config"):
        controller_config(dataclasses.replace(spec, controller="no_such_config"), moved)


def test_seeded_sweep_varies_the_pattern_and_the_push_start() -> None:
    cfg = load_config(DEFAULT_CONFIG_PATH.parent / "stepping_off.yaml")  # shorter runs
    sweep = PushSweepSpec(directions=("forward", "left"), during=("stand", "kick_left"),
                          max_impulse=3.2, tolerance=0.8, settle_s=1.0, seeds=(0, 4, 7))
    log: list[dict[str, Any]] = []
    res = push_sweep_seeds(cfg, sweep, log=log)
    # seed 0 is the nominal sweep, unchanged
    assert res["by_seed"][0] == push_sweep(cfg, dataclasses.replace(sweep, seeds=(0,)))
    starts = {(r["seed"], r["key"].partition(".")[0] if "." in r["key"] else "stand"):
              r["push_time"] for r in log}
    assert starts[0, "stand"] == 1.0 and starts[0, "kick_left"] == push_window(
        cfg, "kick_left", 0.1)
    # another seed: another demonstration of the kick (another single-support phase) and a
    # push start moved by at most jitter_s, the push inside the phase
    for seed in (4, 7):
        assert starts[seed, "stand"] != 1.0 and abs(starts[seed, "stand"] - 1.0) <= 0.05 + 1e-9
        assert starts[seed, "kick_left"] != starts[0, "kick_left"]
        varied, nominal = pattern_reference("kick_left", seed), pattern_reference("kick_left")
        assert not all(np.allclose(varied.reference(t)[0], nominal.reference(t)[0])
                       for t in np.arange(0.0, 3.0, 0.03))
        t = starts[seed, "kick_left"]
        run = run_closed_loop(cfg, pattern_reference("kick_left", seed), t + 0.2)
        k0 = int(round(t / cfg.wbc_dt))
        assert np.all(run.recorder.phase[k0:k0 + 10] == SINGLE)
    # every direction of a seed is pushed in the same situation
    assert len({(r["seed"], r["push_time"]) for r in log}) == 2 * len(sweep.seeds)
    for k in res["min"]:
        vals = [t[k] for t in res["by_seed"].values()]
        assert res["min"][k] == min(vals) <= res["median"][k] <= res["max"][k] == max(vals)
    with pytest.raises(ConfigError, match=r"seeds.*each once"):
        PushSweepSpec(seeds=(1, 1))


def test_a_varied_seed_randomises_the_simulated_robot_within_its_bounds() -> None:
    sweep = PushSweepSpec(mass_scale=0.05, friction_scale=0.2, servo_scale=0.1)
    assert varied_model(sweep, 0) is None  # seed 0: the nominal robot
    nominal, _ = robot_model.load_mujoco()
    models = []
    for seed in (3, 3, 5):
        m, _ = robot_model.load_mujoco()
        hook = varied_model(sweep, seed)
        assert hook is not None
        hook(m)
        models.append(m)
        k = m.body_mass[1:] / nominal.body_mass[1:]
        assert np.all(np.abs(k - 1) <= 0.05 + 1e-12) and np.ptp(k) > 0.01
        np.testing.assert_allclose(m.body_inertia[1:], nominal.body_inertia[1:] * k[:, None])
        f = m.geom_friction[:, 0] / nominal.geom_friction[:, 0]
        assert np.allclose(f, f[0]) and abs(f[0] - 1) <= 0.2
        g = m.actuator_gainprm[:, 0] / nominal.actuator_gainprm[:, 0]
        assert np.all(np.abs(g - 1) <= 0.1 + 1e-12)
        np.testing.assert_allclose(m.actuator_biasprm[:, 1:3],
                                   nominal.actuator_biasprm[:, 1:3] * g[:, None])
    assert np.array_equal(models[0].body_mass, models[1].body_mass)  # the same seed, the same
    again, _ = robot_model.load_mujoco()
    hook(again)  # one hook (a bisection's every run) gives the same robot every time
    assert np.array_equal(again.body_mass, models[2].body_mass)
    assert np.array_equal(again.actuator_gainprm, models[2].actuator_gainprm)
    assert not np.array_equal(models[0].body_mass, models[2].body_mass)
    # the plant changed, the controller did not: the same commands differ in the closed loop
    cfg = load_config()
    runs = [run_closed_loop(cfg, pattern_reference("punch_left"), 1.0, log_commands=True,
                            model_hook=h) for h in (None, varied_model(sweep, 3))]
    diff = np.abs(np.array(runs[0].q_cmd_log) - np.array(runs[1].q_cmd_log)).max()
    assert 1e-4 < diff < 0.2  # [rad]: the feedback answers another robot, a little
    assert not runs[1].metrics["fell"]


def test_first_fall_pushes_every_step_up_to_the_first_fall() -> None:
    cfg = load_config(DEFAULT_CONFIG_PATH.parent / "stepping_off.yaml")
    sweep = PushSweepSpec(directions=("forward",), max_impulse=2.0, tolerance=0.25,
                          settle_s=1.0, method="first_fall")
    log: list[dict[str, Any]] = []
    table = push_sweep(cfg, sweep, log=log)
    got = [(r["impulse"], r["survived"]) for r in log]
    # 0.25, 0.5, ... each survived up to the limit, the next one fell, nothing after it
    k = round(table["forward"] / 0.25)
    assert got == [(0.25 * (i + 1), i < k) for i in range(k + 1)]
    assert 1.0 <= table["forward"] <= 1.5  # ~1.31 N s standing on the soles
    with pytest.raises(ConfigError, match=r"method.*unknown value 'scan'"):
        PushSweepSpec(method="scan")


def test_a_survived_push_with_a_self_contact_is_not_clean() -> None:
    """``push_sweep.clean`` (default true): a push the robot stands through while its limbs
    touch does not count as survived. The nominal robot standing, 3.15 N s backward: no fall,
    but self-contacts during the recovery steps."""
    cfg = load_config()
    log: list[dict[str, Any]] = []
    backward = (-1.0, 0.0, 0.0)
    assert survives_push(cfg, backward, 3.15625, log=log, clean=False)
    assert not survives_push(cfg, backward, 3.15625, log=log)
    assert [r["fell"] for r in log] == [False, False]
    assert all(r["self_contacts"] > 0 for r in log)
    assert [r["survived"] for r in log] == [True, False]
    assert PushSweepSpec(directions=("forward",)).clean
