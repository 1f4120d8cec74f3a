"""``mimetic check``: the stored stability baselines, rerun and compared.

The quick set passes on the project as it is (and stays within its simulation budget); a
figure moved beyond its tolerance, a broken counter or a fall fails naming the figure, the
baseline, the value and the tolerance; ``--update`` rewrites a baseline only when asked; bad
baseline files are errors naming file, line and field.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import pytest
from mimetic_control.config import load_config
from mimetic_scenarios.check import check_entry, load_entries, main, run_check, updated_spec
from mimetic_scenarios.check_spec import (
    BASELINE_DIR,
    FigureSpec,
    OverrideSpec,
    apply_overrides,
    baseline_text,
    load_baseline,
)

from mimetic.errors import ConfigError

SMALL = """\
name: small
scenario: stand
seed: 0
duration_s: 1.5
quick: true
figures: []
"""


def test_quick_check_passes(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "check.json"
    args = argparse.Namespace(quick=True, update=False, only=None, json_out=str(out))
    assert main(args) == 0, capsys.readouterr().err
    res = json.loads(out.read_text())
    assert res["passed"] and res["quick"]
    names = {e["name"] for e in res["entries"]}
    assert {"quick-kick_left-0", "quick-stand-0", "quick-push_forward"} <= names
    assert all(e["passed"] and e["figures"] for e in res["entries"])
    assert res["sim_s"] < 60.0  # the budget of the quick set [simulated s]
    printed = capsys.readouterr().out
    assert "min_com_margin_m" in printed and "push_limit_Ns.forward" in printed


def test_every_baseline_file_is_valid_and_filled() -> None:
    entries = load_entries()
    assert len(entries) >= 20
    for p, spec in entries:
        assert spec.figures, f"{p}: no figures (run mimetic check --update --only {spec.name})"
        assert load_baseline(p) == spec


def test_regression_names_figure_baseline_value_and_tolerance(tmp_path: Path) -> None:
    p = tmp_path / "small.yaml"
    p.write_text(SMALL)
    spec = load_baseline(p)
    res = check_entry(spec, p)
    assert not res.regressions and not res.rows  # no figures stored yet
    filled = updated_spec(res)
    margin = next(f for f in filled.figures if f.metric == "min_com_margin_m")
    assert margin.value == res.values["min_com_margin_m"]
    assert margin.allowed() == max(0.2 * margin.value, 0.003)  # the looser of the two
    assert not check_entry(filled, p).regressions  # deterministic: the same run passes
    # the stored margin 1 cm better than this run: a regression beyond max(20 %, 3 mm)
    better = dataclasses.replace(margin, value=margin.value + 0.01)
    worse = dataclasses.replace(filled, figures=tuple(
        better if f.metric == "min_com_margin_m" else f for f in filled.figures))
    msgs = check_entry(worse, p).regressions
    assert len(msgs) == 1 and msgs[0].startswith("min_com_margin_m: baseline ")
    assert f"now {margin.value:.6g}" in msgs[0] and "tolerance max(20%, 0.003)" in msgs[0]
    # within the tolerance: passes
    near = dataclasses.replace(margin, value=margin.value + 0.5 * margin.allowed())
    ok = dataclasses.replace(filled, figures=tuple(
        near if f.metric == "min_com_margin_m" else f for f in filled.figures))
    assert not check_entry(ok, p).regressions


def test_fall_and_counters_fail(tmp_path: Path) -> None:
    p = tmp_path / "fall.yaml"
    p.write_text(SMALL.replace("scenario: stand", "scenario: push.yaml"))
    (tmp_path / "push.yaml").write_text(
        "name: push\nduration_s: 2.5\nreference: {kind: stand}\n"
        "pushes:\n  - {time: 0.5, direction: left, impulse: 9.0, duration: 0.1}\n")
    res = check_entry(load_baseline(p), p)
    assert res.regressions and res.regressions[0].startswith("fell (at ")
    assert run_check([(p, load_baseline(p))], update=True) == 1  # no reference from a fall
    assert "figures: []" in p.read_text()
    # a counter that is not 0 in a real run (a kick switches patterns)
    p.write_text(SMALL.replace("scenario: stand", "scenario: kick_left")
                 + "counters: [self_contacts, pattern_switches]\n")
    res = check_entry(load_baseline(p), p)
    assert len(res.regressions) == 1
    assert res.regressions[0].startswith("pattern_switches = ")
    assert res.regressions[0].endswith("(must stay 0)")


def test_update_only_when_asked(tmp_path: Path) -> None:
    p = tmp_path / "small.yaml"
    p.write_text(SMALL)
    assert run_check([(p, load_baseline(p))]) == 0  # nothing stored: nothing to compare
    assert p.read_text() == SMALL
    assert run_check([(p, load_baseline(p))], update=True) == 0
    stored = load_baseline(p)
    assert stored.figures and stored.name == "small" and stored.duration_s == 1.5
    text = p.read_text()
    # a tampered value regresses and the check does not touch the file
    f0 = stored.figures[0]
    tampered = text.replace(f"value: {f0.value:.6g},", f"value: {f0.value + 1e3:.6g},")
    p.write_text(tampered)
    assert run_check([(p, load_baseline(p))]) == 1
    assert p.read_text() == tampered
    assert run_check([(p, load_baseline(p))], update=True) == 0
    assert p.read_text() == text  # rewritten from the (deterministic) run
    assert not list(tmp_path.glob(".*part"))  # atomic: no temporary left


def test_bad_baseline_files(tmp_path: Path) -> None:
    p = tmp_path / "b.yaml"
    p.write_text(SMALL + "tolerance: 3\n")
    with pytest.raises(ConfigError, match=r"b\.yaml:7, field 'tolerance': unknown key"):
        load_baseline(p)
    p.write_text(SMALL.replace("figures: []", "figures:\n  - {metric: min_com_margn_m, "
                                              "value: 0.01}"))
    with pytest.raises(ConfigError, match=r"figures\[0\]\.metric.*unknown figure"):
        load_baseline(p)
    p.write_text(SMALL.replace("figures: []", "figures:\n  - {metric: push_limit_Ns.upward, "
                                              "value: 1.0}"))
    with pytest.raises(ConfigError, match=r"unknown push key 'upward'"):
        load_baseline(p)
    p.write_text(SMALL.replace("figures: []", "figures: []\ncounters: [self_contact]"))
    with pytest.raises(ConfigError, match=r"counters\[0\].*self_contacts"):
        load_baseline(p)
    with pytest.raises(ConfigError, match=r"--only.*no baseline entry named 'nope'"):
        load_entries(only=["nope"])
    cfg = load_config()
    with pytest.raises(ConfigError, match=r"unknown controller key 'balance\.kp'"):
        apply_overrides(cfg, (OverrideSpec(key="balance.kp", value=1.0),))
    with pytest.raises(ConfigError, match=r"max_correction_m"):
        apply_overrides(cfg, (OverrideSpec(key="balance.max_correction_m", value=5.0),))
    new = apply_overrides(cfg, (OverrideSpec(key="balance.max_correction_m", value=0.1),))
    assert new.balance.max_correction_m == 0.1 and new.tasks == cfg.tasks


def test_baseline_text_round_trips(tmp_path: Path) -> None:
    for p, spec in load_entries():
        q = tmp_path / p.name
        q.write_text(baseline_text(spec, {}))
        assert load_baseline(q) == spec
    assert BASELINE_DIR.is_dir()
    f = FigureSpec(metric="max_tilt_deg", value=4.0, worse="higher", rel=0.2, abs=1.0)
    assert f.allowed() == 1.0 and f.regressed(5.01) and not f.regressed(4.99)
    assert f.bound_text() == "<= 5"
