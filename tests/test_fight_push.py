"""Pushes in the virtual fight (issue 11): the fight scenario takes ``pushes:`` like every
scenario (the same schema and checks), ``mimetic run`` hands them to the closed loop, and
``metrics.json`` lists each push with what it did to the robot.

The closed-loop test runs a 4.5 s fight through the real command (model saved once by the
fixture, the one ``fight_push.yaml`` trains on the fly) with one 2 N s forward push while the
robot ducks the person's first punch (seed 0: the punch starts at 2.1 s, the duck at about
2.4 s): the robot must stay up, the push must have reached it (the measured CoM velocity
jumps by about impulse / mass) and the stepping recovery must have answered it.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest
from mimetic_benchmarks.fight_eval import fight_setup
from mimetic_robot import model as robot_model
from mimetic_scenarios.build import make_pushes
from mimetic_scenarios.fight.run import fight_model
from mimetic_scenarios.schema import SCENARIO_DIR, load_scenario

from mimetic.cli import main
from mimetic.errors import ConfigError

FIGHT_PUSH = SCENARIO_DIR / "fight_push.yaml"
VIRTUAL_FIGHT = SCENARIO_DIR / "virtual_fight.yaml"


def _fight_yaml(tmp_path: Path, pushes: str, *, duration: float = 30.0, model: str = "") -> Path:
    p = tmp_path / "fight.yaml"
    p.write_text(f"name: fight_push_test\nduration_s: {duration}\nreference:\n  kind: fight\n"
                 f"fight:\n  strategy: short_circuit\n  model: {json.dumps(model)}\n"
                 f"pushes:\n{pushes}")
    return p


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    fight = load_scenario(FIGHT_PUSH).fight
    assert fight is not None
    out = tmp_path_factory.mktemp("fight_model") / "model"
    fight_model(fight).save(out)
    return out


def test_shipped_fight_push_scenario() -> None:
    spec = load_scenario(FIGHT_PUSH)
    plain = load_scenario(VIRTUAL_FIGHT)
    assert spec.reference.kind == "fight" and spec.fight is not None and plain.fight
    # the virtual fight's robot and model; the person throws punches only
    assert replace(spec.fight, person=plain.fight.person) == plain.fight
    assert set(spec.fight.person.attacks) == {"punch_left", "punch_right"}
    assert not plain.pushes and len(spec.pushes) >= 5
    assert len({str(p.direction) for p in spec.pushes}) >= 4  # several directions
    assert all(1.0 <= p.impulse <= 2.5 for p in spec.pushes)
    assert sum(p.impulse > 1.41 for p in spec.pushes) >= 3  # beyond the no-step limits
    times = [p.time for p in spec.pushes]
    assert times == sorted(times) and times[-1] + spec.pushes[-1].duration <= spec.duration_s
    loop = make_pushes(spec)  # what the fight's closed loop gets
    assert [p.time for p in loop] == times
    assert spec.expect.fell is False


@pytest.mark.parametrize(("push", "where", "what"), [
    ("{time: 30.0, direction: forward, impulse: 2.0}", "pushes[1].time", "duration_s 30"),
    ("{time: 29.95, direction: forward, impulse: 2.0}", "pushes[1].duration", "30.05"),
    ("{time: 3.0, direction: upward, impulse: 2.0}", "pushes[1].direction", "upward"),
    ("{time: 3.0, direction: forward, impulse: -1.0}", "pushes[1].impulse", "-1"),
])
def test_bad_fight_push_names_the_field(tmp_path: Path, push: str, where: str,
                                        what: str) -> None:
    good = "  - {time: 1.0, direction: left, impulse: 1.5}\n"
    with pytest.raises(ConfigError) as exc:  # the bad push is the second one
        load_scenario(_fight_yaml(tmp_path, good + f"  - {push}\n"))
    assert exc.value.field == where, str(exc.value)
    assert what in str(exc.value) and "fight.yaml" in str(exc.value)
    assert len(load_scenario(_fight_yaml(tmp_path, good)).pushes) == 1


def test_pushed_fight_stays_up_and_the_push_lands(tmp_path: Path, model_dir: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    impulse = 2.0
    path = _fight_yaml(tmp_path, f"  - {{time: 2.6, direction: forward, impulse: {impulse}, "
                                 "duration: 0.1}\n", duration=4.5, model=str(model_dir))
    out = tmp_path / "run"
    code = main(["run", str(path), "--seed", "0", "--out", str(out)])
    printed = capsys.readouterr()
    assert code == 0, printed.err  # the expect defaults: no fall, the safety counters 0
    m = json.loads((out / "metrics.json").read_text())
    assert not m["fell"] and m["self_contacts"] == 0
    (first,) = m["pushes"]
    assert first["applied"] and first["direction"] == "forward"
    assert first["attack"] is not None or first["robot"] != "guard"  # during the exchange
    mass = float(robot_model.load_mujoco()[0].body_mass.sum())
    assert first["com_dv_mps"] > 0.6 * impulse / mass  # it reached the robot
    assert first["recovery_steps"] >= 1 and m["recovery_triggers"] >= 1
    assert '"pushes": 1, "during_attack_or_reply": 1' in printed.out  # the summary line


def test_fight_eval_runs_the_scenarios_controller(tmp_path: Path) -> None:
    """``python -m mimetic_benchmarks.fight_eval --scenario F`` runs F's ``controller:`` (it
    ran the packaged default whatever the scenario said)."""
    p = _fight_yaml(tmp_path, "  - {time: 2.0, direction: forward, impulse: 1.0}\n")
    p.write_text(p.read_text() + "controller: stepping_off\n")
    spec, fight, pushes, cfg = fight_setup(p)
    assert spec.name == "fight_push_test" and fight.strategy == "short_circuit"
    assert not cfg.stepping.enabled and len(pushes) == 1
    assert fight_setup(p, no_pushes=True)[2] == []
    assert fight_setup(FIGHT_PUSH)[3].stepping.enabled  # fight_push.yaml: the default
