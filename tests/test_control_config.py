"""Controller YAML validation: messages name file, key path, line and expected range."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mimetic_control.config import DEFAULT_CONFIG_PATH, ControllerConfig, load_config, parse_config
from mimetic_robot.model import JOINT_NAMES

from mimetic.config import to_dict
from mimetic.errors import ConfigError

TEXT = DEFAULT_CONFIG_PATH.read_text(encoding="utf-8")


def _line_of(text: str, needle: str) -> int:
    for i, line in enumerate(text.splitlines(), 1):
        if needle in line:
            return i
    raise AssertionError(needle)


def test_default_config_loads_and_is_frozen() -> None:
    cfg = load_config()
    assert isinstance(cfg, ControllerConfig)
    assert cfg.substeps == 10
    assert len(cfg.smoothing.max_velocity) == len(JOINT_NAMES)
    with pytest.raises(AttributeError):
        cfg.rates.wbc_hz = 5.0  # type: ignore[misc]


def test_joint_names_come_from_robot_model() -> None:
    from mimetic_control.config import RobotJointValues

    cfg = load_config()
    assert type(cfg.smoothing.max_velocity) is RobotJointValues
    assert RobotJointValues.names is JOINT_NAMES
    assert list(cfg.smoothing.max_velocity.as_dict()) == list(JOINT_NAMES)


def test_out_of_range_names_file_key_line_and_range(tmp_path: Path) -> None:
    bad = TEXT.replace("  posture:\n    weight: 1.0", "  posture:\n    weight: -3.0")
    p = tmp_path / "bad.yaml"
    p.write_text(bad)
    with pytest.raises(ConfigError) as ei:
        load_config(p)
    msg = str(ei.value)
    assert str(p) in msg
    assert "tasks.posture.weight" in msg
    assert f":{_line_of(bad, 'weight: -3.0')}" in msg
    assert re.search(r"\[0\.0, 1000000\.0\]", msg)
    assert ei.value.line == _line_of(bad, "weight: -3.0")


def test_self_contact_tolerance_is_validated() -> None:
    assert load_config().metrics.self_contact_tolerance_m == pytest.approx(0.001)
    bad = TEXT.replace("self_contact_tolerance_m: 0.001", "self_contact_tolerance_m: 0.5")
    with pytest.raises(ConfigError) as ei:
        parse_config(bad, path="cfg.yaml")
    assert "metrics.self_contact_tolerance_m" in str(ei.value)
    assert re.search(r"\[0\.0, 0\.02\]", str(ei.value))
    assert ei.value.line == _line_of(bad, "self_contact_tolerance_m: 0.5")
    # the CoP gain is gone (it made the push limits worse, issue 8): an old YAML is told so
    old = TEXT.replace("  capture_kp: 1.25", "  capture_kp: 1.25\n  cop_kp: 0.0", 1)
    with pytest.raises(ConfigError, match=r"unknown key 'cop_kp'"):
        parse_config(old, path="cfg.yaml")


def test_unknown_key_lists_valid_keys() -> None:
    bad = TEXT.replace("  margin_m: 0.005", "  margn_m: 0.005")
    with pytest.raises(ConfigError) as ei:
        parse_config(bad, path="cfg.yaml")
    msg = str(ei.value)
    assert "self_collision.margn_m" in msg and "margin_m" in msg
    assert ei.value.line == _line_of(bad, "margn_m")


def test_missing_key() -> None:
    bad = "\n".join(li for li in TEXT.splitlines() if not li.strip().startswith("com_kp:"))
    with pytest.raises(ConfigError, match=r"missing key 'balance\.com_kp'"):
        parse_config(bad, path="cfg.yaml")


def test_wrong_type() -> None:
    bad = TEXT.replace("wbc_hz: 100", "wbc_hz: fast")
    with pytest.raises(ConfigError, match=r"rates\.wbc_hz.*expected a number"):
        parse_config(bad)
    bad = TEXT.replace("  enabled: true", "  enabled: 3")
    with pytest.raises(ConfigError, match=r"self_collision\.enabled.*true/false"):
        parse_config(bad)


def test_unknown_joint_lists_valid_joints() -> None:
    bad = TEXT.replace("  max_velocity:\n    default: 3.0",
                       "  max_velocity:\n    default: 3.0\n    l_knew: 2.0")
    with pytest.raises(ConfigError) as ei:
        parse_config(bad, path="x.yaml")
    msg = str(ei.value)
    assert "smoothing.max_velocity.l_knew" in msg
    assert "l_knee" in msg and "r_elbow" in msg
    assert ei.value.line == _line_of(bad, "l_knew")


def test_per_joint_override() -> None:
    txt = TEXT.replace("  max_velocity:\n    default: 3.0",
                       "  max_velocity:\n    default: 3.0\n    l_knee: 1.5")
    cfg = parse_config(txt)
    assert cfg.smoothing.max_velocity[JOINT_NAMES.index("l_knee")] == 1.5
    assert cfg.smoothing.max_velocity[0] == 3.0


def test_cross_field_check() -> None:
    bad = TEXT.replace("trigger_m: 0.03", "trigger_m: 0.001")
    with pytest.raises(ConfigError, match="trigger_m must exceed margin_m"):
        parse_config(bad)


def test_garbled_yaml_has_line() -> None:
    with pytest.raises(ConfigError) as ei:
        parse_config(TEXT + "\nfoo: [1, 2\n", path="g.yaml")
    assert "invalid YAML" in str(ei.value) and ei.value.line is not None


def test_resolved_roundtrip() -> None:
    cfg = load_config()
    again = parse_config(yaml.safe_dump(to_dict(cfg)))
    assert again == cfg


# -- property tests: the parser raises ConfigError and nothing else ------------------------
_scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                     st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8))
_values = st.recursive(_scalars, lambda c: st.one_of(st.lists(c, max_size=3),
                                                     st.dictionaries(st.text(max_size=6), c,
                                                                     max_size=3)),
                       max_leaves=6)


def _paths(d: dict, prefix: tuple = ()) -> list[tuple]:
    out = []
    for k, v in d.items():
        out.append(prefix + (k,))
        if isinstance(v, dict):
            out.extend(_paths(v, prefix + (k,)))
    return out


BASE = yaml.safe_load(TEXT)
PATHS = _paths(BASE)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(max_size=200))
def test_property_garbled_text(text: str) -> None:
    try:
        parse_config(text, path="fuzz.yaml")
    except ConfigError:
        pass


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(PATHS), _values, st.booleans())
def test_property_random_values(path: tuple, value: object, delete: bool) -> None:
    import copy

    data = copy.deepcopy(BASE)
    node = data
    for k in path[:-1]:
        node = node[k]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    try:
        text = yaml.safe_dump(data)
    except yaml.YAMLError:
        return
    try:
        cfg = parse_config(text, path="fuzz.yaml")
    except ConfigError as exc:
        assert "fuzz.yaml" in str(exc)
    else:
        assert isinstance(cfg, ControllerConfig)
