"""The ``imitate`` scenario YAML: validation, source override, run folder outputs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest
from mimetic_scenarios.build import make_imitation
from mimetic_scenarios.run_cli import main as run_main
from mimetic_scenarios.schema import SCENARIO_DIR, load_scenario

from mimetic.errors import ConfigError, DataNotFoundError

GOOD = (SCENARIO_DIR / "imitate.yaml").read_text()


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "imitate.yaml"
    p.write_text(text)
    return p


def test_yaml_validation(tmp_path: Path) -> None:
    spec = load_scenario(SCENARIO_DIR / "imitate.yaml")
    assert spec.reference.kind == "imitate" and spec.imitate is not None
    assert spec.imitate.source.endswith("dataset-1_punch_normal_001.bvh")
    both = GOOD.replace("  # stream: {port: 47800, connect_s: 10.0}", "  stream: {port: 47800}")
    with pytest.raises(ConfigError, match="exactly one person"):
        load_scenario(_write(tmp_path, both))
    stream = both.replace("  source: bandai", "  # source: bandai")
    assert load_scenario(_write(tmp_path, stream)).imitate.stream.port == 47800
    no_block = GOOD.split("imitate:\n")[0]
    with pytest.raises(ConfigError, match="go together"):
        load_scenario(_write(tmp_path, no_block))
    with pytest.raises(ConfigError, match="perform"):
        load_scenario(_write(tmp_path, GOOD.replace("perform: generated", "perform: dance")))


def test_missing_source_names_mimetic_data(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("MIMETIC_DATA", str(tmp_path))
    spec = load_scenario(SCENARIO_DIR / "imitate.yaml")
    with pytest.raises(DataNotFoundError, match="MIMETIC_DATA"):
        make_imitation(spec, 0)
    with pytest.raises(ConfigError, match="udp:PORT"):
        make_imitation(spec, 0, source="udp:abc")


def test_run_folder_has_timeline(dataset, tmp_path: Path) -> None:
    dataset("bandai_namco_motion_1")
    out = tmp_path / "run"
    args = argparse.Namespace(scenario="imitate", seed=0, json_out=None, video=None,
                              viewer=False, out=str(out), duration=3.0, source=None)
    assert run_main(args) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["recognised_symbol"] in ("punch_left", "punch_right")
    assert m["performed"] and m["imitation"]["source"].endswith(".bvh")
    doc = json.loads((out / "imitation_timeline.json").read_text())
    assert doc["kind"] == "mimetic.imitation_timeline" and doc["windows"]
    assert doc["summary"]["performed"] == m["performed"]
    assert (out / "imitation_timeline.png").stat().st_size > 1000
