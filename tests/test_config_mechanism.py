"""The one configuration mechanism (mimetic.config) for every config object.

Duplicate keys and empty files are errors with file, line and field; the same checks run when
a config is built in Python; per-joint values take their joint names from their type (the
robot's from mimetic_robot.model); fields shared by several configs are defined once; random
YAML-ish text raises ConfigError and nothing else.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mimetic_control.config import (
    DEFAULT_CONFIG_PATH,
    ControllerConfig,
    Rates,
    RobotJointValues,
    parse_config,
)
from mimetic_robot.model import JOINT_NAMES
from mimetic_scenarios.demo import DemoConfig
from mimetic_scenarios.imitation import ImitationConfig
from mimetic_scenarios.schema import ImitateSpec, ReferenceSpec, ScenarioSpec, load_scenario
from mimetic_scenarios.symbol_training import SymbolTrainingConfig

import mimetic.config as mc
from mimetic.config import Config, JointValues, field, load, parse
from mimetic.errors import ConfigError

CONTROLLER_TEXT = DEFAULT_CONFIG_PATH.read_text(encoding="utf-8")
SCENARIO = """\
name: kick
duration_s: 2.0
reference:
  kind: repeat
  patterns: [kick_left]
pushes:
  - {time: 1.0, direction: forward, impulse: 0.5}
"""


def _error(cls: type, text: str, path: str = "cfg.yaml") -> ConfigError:
    with pytest.raises(ConfigError) as ei:
        parse(cls, text, path=path)
    return ei.value


# -- duplicate keys --------------------------------------------------------------------------

def test_duplicate_top_level_key_names_file_line_and_key() -> None:
    text = SCENARIO + "duration_s: 3.0\n"
    e = _error(ScenarioSpec, text)
    assert e.path == "cfg.yaml" and e.line == 8 and e.field == "duration_s"
    assert "duplicate key 'duration_s'" in str(e) and "line 2" in str(e)
    assert str(e).startswith("cfg.yaml:8, field 'duration_s'")


def test_duplicate_nested_key_in_list_item() -> None:
    text = SCENARIO.replace("{time: 1.0,", "{time: 1.0, impulse: 0.1,")
    e = _error(ScenarioSpec, text)
    assert e.field == "pushes[0].impulse" and e.line == 7


def test_duplicate_controller_key_has_line() -> None:
    text = CONTROLLER_TEXT.replace("rates:\n", "rates:\n  wbc_hz: 50\n", 1)
    with pytest.raises(ConfigError) as ei:
        parse_config(text, path="c.yaml")
    line = next(i for i, li in enumerate(text.splitlines(), 1) if "wbc_hz: 100" in li)
    assert ei.value.line == line and ei.value.field == "rates.wbc_hz"


def test_merge_keys_and_distinct_keys_are_not_duplicates() -> None:
    text = SCENARIO + "description: &d x\ncontroller: default\n"
    assert parse(ScenarioSpec, text).description == "x"
    # a YAML merge may be overridden by an explicit key (not a duplicate)
    merged = ("name: m\nduration_s: 1.0\nreference:\n  <<: {kind: stand, variation: 0.5}\n"
              "  variation: 1.5\n")
    assert parse(ScenarioSpec, merged).reference.variation == 1.5


# -- empty files, every message names file, line and field -----------------------------------

@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n"])
def test_empty_file_says_empty(tmp_path: Path, text: str) -> None:
    p = tmp_path / "empty.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError) as ei:
        load(ScenarioSpec, p)
    assert "empty file" in str(ei.value) and "missing key" not in str(ei.value)
    assert ei.value.path == str(p) and ei.value.line == 1 and ei.value.field == "<root>"


@pytest.mark.parametrize("bad", [
    SCENARIO + "extra: 1\n",                                # unknown key
    SCENARIO.replace("duration_s: 2.0\n", ""),               # missing key
    SCENARIO.replace("2.0", "-2.0"),                         # out of range
    SCENARIO.replace("kind: repeat", "kind: dance"),         # not a choice
    SCENARIO.replace("[kick_left]", "kick_left"),            # wrong type
    SCENARIO.replace("forward", "up"),                       # validate()
    SCENARIO + "  - [1, 2\n",                                # garbled
    SCENARIO + "name: twice\n",                              # duplicate
    "~\n",                                                   # null
])
def test_every_error_names_file_line_and_field(bad: str) -> None:
    e = _error(ScenarioSpec, bad, path="s.yaml")
    assert e.path == "s.yaml" and e.line is not None and e.field is not None
    assert str(e).startswith(f"s.yaml:{e.line}, field ")


# -- the same checks in Python ---------------------------------------------------------------

@pytest.mark.parametrize("cls,kw,name", [
    (DemoConfig, {"seed": -1}, "seed"),
    (DemoConfig, {"n_test": 0}, "n_test"),
    (DemoConfig, {"span": 0.0}, "span"),
    (DemoConfig, {"amplitude": (1.2, 0.8)}, "amplitude"),     # validate()
    (DemoConfig, {"speed": (1.0,)}, "speed"),                 # length
    (ImitationConfig, {"n_train": 1}, "n_train"),
    (ImitationConfig, {"perform": "dance"}, "perform"),       # choices
    (ImitationConfig, {"hysteresis": 2.5}, "hysteresis"),     # type
    (ImitationConfig, {"dt": float("nan")}, "dt"),
    (ImitationConfig, {"idle": ("guard", "moonwalk")}, "idle[1]"),
    (Rates, {"physics_hz": 1000.0, "wbc_hz": 30.0, "decision_period_s": 0.03}, "wbc_hz"),
])
def test_python_construction_runs_the_field_checks(cls: type, kw: dict, name: str) -> None:
    with pytest.raises(ConfigError) as ei:
        cls(**kw)
    assert ei.value.field == name
    assert cls.__name__ in str(ei.value)


def test_python_construction_stores_values_as_yaml_would() -> None:
    cfg = ImitationConfig(amplitude=[0.9, 1.1], dt=1, idle=["guard"])  # type: ignore[arg-type]
    assert cfg.amplitude == (0.9, 1.1) and isinstance(cfg.amplitude, tuple)
    assert cfg.dt == 1.0 and isinstance(cfg.dt, float)
    assert cfg.idle == ("guard",)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.seed = 2  # type: ignore[misc]
    assert hash(cfg) == hash(ImitationConfig(amplitude=(0.9, 1.1), dt=1.0, idle=("guard",)))


def test_nested_config_must_be_a_config_object() -> None:
    ref = ReferenceSpec(kind="stand")
    assert ScenarioSpec(name="x", duration_s=1.0, reference=ref).reference is ref
    with pytest.raises(ConfigError) as ei:
        ScenarioSpec(name="x", duration_s=1.0, reference={"kind": "stand"})  # type: ignore
    assert ei.value.field == "reference"


def test_yaml_parsing_is_not_checked_twice_and_keeps_its_messages() -> None:
    text = CONTROLLER_TEXT.replace("wbc_hz: 100", "wbc_hz: 30")
    with pytest.raises(ConfigError) as ei:
        parse_config(text, path="c.yaml")
    assert ei.value.field == "rates.wbc_hz" and ei.value.path == "c.yaml"
    assert "Rates" not in str(ei.value)  # the YAML message, not the Python one
    assert isinstance(parse_config(CONTROLLER_TEXT), ControllerConfig)


# -- per-joint values: the names come with the type ------------------------------------------

def test_robot_joint_values_take_the_robot_joint_order() -> None:
    assert RobotJointValues.names is JOINT_NAMES
    assert not hasattr(mc, "JOINT_NAMES")  # no copy of the joint list in the mechanism
    cfg = parse_config(CONTROLLER_TEXT)
    assert isinstance(cfg.tasks.posture.joint_weights, RobotJointValues)
    assert tuple(cfg.tasks.posture.joint_weights.as_dict()) == JOINT_NAMES


class _ArmValues(JointValues):
    names = ("shoulder", "elbow")


@dataclass(frozen=True)
class _Arm(Config):
    gains: _ArmValues = field(lo=0.0, unit="N*m/rad")


def test_validator_reads_joint_names_from_the_type() -> None:
    arm = parse(_Arm, "gains: {default: 1.0, elbow: 2.0}\n")
    assert arm.gains == (1.0, 2.0) and arm.gains.as_dict() == {"shoulder": 1.0, "elbow": 2.0}
    e = _error(_Arm, "gains: {l_knee: 1.0, default: 0.0}\n")
    assert e.field == "gains.l_knee" and "shoulder, elbow" in str(e)
    assert _Arm(gains=(3, 4)).gains == _ArmValues((3.0, 4.0))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="expected 2 values"):
        _Arm(gains=(1.0, 2.0, 3.0))  # type: ignore[arg-type]


# -- shared fields are defined once ----------------------------------------------------------

def _meta(cls: type, name: str) -> object:
    return {f.name: f for f in dataclasses.fields(cls)}[name].metadata


def test_demo_and_imitation_share_the_training_fields() -> None:
    shared = [f.name for f in dataclasses.fields(SymbolTrainingConfig)]
    assert {"seed", "n_train", "amplitude", "speed", "variation", "n_states", "n_dims",
            "n_iter", "dt", "span"} <= set(shared)
    for cls in (DemoConfig, ImitationConfig):
        assert issubclass(cls, SymbolTrainingConfig)
        for name in shared:
            assert _meta(cls, name) == _meta(SymbolTrainingConfig, name), (cls, name)
    assert DemoConfig().n_train == 8 and ImitationConfig().n_train == 16
    for name in ("hysteresis", "perform", "arm_swing", "min_var", "n_train"):
        assert _meta(ImitateSpec, name) == _meta(ImitationConfig, name)
        assert getattr(ImitateSpec(source="x"), name) == getattr(ImitationConfig(), name)


def test_scenario_files_still_load() -> None:
    from mimetic_scenarios.schema import SCENARIO_DIR

    for p in sorted(SCENARIO_DIR.glob("*.yaml")):
        assert isinstance(load_scenario(p), ScenarioSpec)


# -- property test: only ConfigError ---------------------------------------------------------

_TOKENS = [
    "name: x", "duration_s: 1.0", "duration_s:", "reference:", "kind: repeat", "kind: stand",
    "patterns: [kick_left]", "pushes:", "time: 1", "direction: [1, 0]", "impulse: 1",
    "imitate:", "source: a.bvh", "stream:", "port: 1", "rates:", "wbc_hz: 100", "default: 1",
    "- ", "-", ":", ": ", ",", "{", "}", "[", "]", "? ", "&a ", "*a", "<<: *a", "&b [*b]",
    "!!int ", "!!str ", "!!binary ", "!!python/name:os.system ", "!!timestamp ", "'", '"',
    "#", "---", "...", "%YAML 1.1", "1e999", "-.inf", ".nan", "~", "null", "true", "0x1F",
    "2001-13-45", "9" * 400, "é", "\t", "\n", "\n  ", "\n    ", " ", "\r\n", "\x00", "\ufeff",
]
_yamlish = st.lists(st.sampled_from(_TOKENS), max_size=40).map("".join)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_yamlish)
def test_property_yamlish_text_raises_only_config_error(text: str) -> None:
    for cls in (ScenarioSpec, ControllerConfig):
        try:
            parse(cls, text, path="fuzz.yaml")
        except ConfigError as exc:
            assert exc.path == "fuzz.yaml" and exc.field is not None and exc.line is not None


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 60), _yamlish)
def test_property_spliced_controller_text_raises_only_config_error(at: int, junk: str) -> None:
    lines = CONTROLLER_TEXT.splitlines(keepends=True)
    text = "".join(lines[:at]) + junk + "\n" + "".join(lines[at:])
    try:
        parse_config(text, path="fuzz.yaml")
    except ConfigError as exc:
        assert exc.path == "fuzz.yaml"
