"""Every YAML goes through one bounded loader (mimetic.config_yaml), and it refuses fast.

A "billion laughs" file of nested aliases, a recursive alias, a file over 1 MiB, a FIFO, an
empty file and a duplicate key are each one clear error naming the file -- for the scenario,
controller, training and sweep YAML alike and through the command line (exit 2, one line,
the file byte-identical afterwards). Before the bound, such a file ran at 100 % CPU and
3.9 GB after 60 s.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mimetic_control.config import load_config
from mimetic_scenarios.fight.training import FightTrainingConfig
from mimetic_scenarios.schema import ScenarioSpec, load_scenario
from mimetic_scenarios.sweep_spec import load_sweep

from mimetic.cli import main
from mimetic.config import load, load_yaml, parse
from mimetic.config_yaml import MAX_YAML_BYTES, MAX_YAML_NODES, compose_yaml
from mimetic.errors import ConfigError

LAUGHS = """\
name: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]
b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]
c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]
d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]
e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]
f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e]
g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f]
h: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g]
i: &i [*h, *h, *h, *h, *h, *h, *h, *h, *h]
duration_s: 1.0
reference: {kind: stand}
description: *i
"""
SCENARIO = "name: s\nduration_s: 1.0\nreference: {kind: stand}\n"


def _file(tmp_path: Path, text: str, name: str = "s.yaml") -> tuple[Path, bytes]:
    p = tmp_path / name
    p.write_text(text)
    return p, p.read_bytes()


def _cli(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str]:
    rc = main(argv)
    err = capsys.readouterr().err
    return rc, err


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("mimetic: error: "), err
    return lines[0]


@pytest.mark.parametrize("loader", [load_scenario, load_config, load_sweep,
                                    lambda p: load(FightTrainingConfig, p), load_yaml],
                         ids=["scenario", "controller", "sweep", "training", "free-form"])
def test_billion_laughs_fails_fast_everywhere(tmp_path: Path, loader) -> None:
    p, before = _file(tmp_path, LAUGHS)
    t0 = time.perf_counter()
    with pytest.raises(ConfigError) as ei:
        loader(p)
    elapsed = time.perf_counter() - t0
    assert elapsed < 2.0, elapsed  # measured ~2 ms; unbounded it never ends
    assert ei.value.path == str(p) and ei.value.line == 6  # the level past 100 000 nodes
    assert f"more than {MAX_YAML_NODES} nodes" in str(ei.value)
    assert p.read_bytes() == before


def test_billion_laughs_on_the_command_line(tmp_path: Path, capsys) -> None:
    p, before = _file(tmp_path, LAUGHS)
    rc, err = _cli(capsys, ["run", str(p), "--out", str(tmp_path / "run")])
    line = _one_line(err)
    assert rc == 2 and str(p) in line and "billion laughs" in line
    assert p.read_bytes() == before and not (tmp_path / "run").exists()
    rc, err = _cli(capsys, ["train", str(p), "--out", str(tmp_path / "model")])
    assert rc == 2 and "billion laughs" in _one_line(err) and not (tmp_path / "model").exists()


def test_aliases_within_the_bound_still_work() -> None:
    text = SCENARIO.replace("name: s", "name: &n s") + "description: *n\n"
    assert parse(ScenarioSpec, text).description == "s"

    def wide(n: int) -> str:  # 1 + 1001 + n * 1001 nodes and a few more
        return "a: &a [" + ", ".join(["1"] * 1000) + "]\nb: [" + ", ".join(["*a"] * n) + "]\n"

    _, data, _ = compose_yaml(wide(90))  # about 91 000 expanded nodes: below the bound
    assert len(data["b"]) == 90 and data["b"][0] is data["a"]
    with pytest.raises(ConfigError, match="more than 100000 nodes"):
        compose_yaml(wide(110))  # about 111 000


def test_recursive_alias_is_refused(tmp_path: Path) -> None:
    p, before = _file(tmp_path, SCENARIO + "description: &d [1, *d]\n")
    with pytest.raises(ConfigError, match="refers to its own anchor") as ei:
        load_scenario(p)
    assert ei.value.line == 4 and p.read_bytes() == before


def test_file_beyond_one_mib_is_refused(tmp_path: Path, capsys) -> None:
    p, before = _file(tmp_path, SCENARIO + "# " + "x" * MAX_YAML_BYTES + "\n")
    rc, err = _cli(capsys, ["run", str(p)])
    line = _one_line(err)
    assert rc == 2 and str(p) in line and "larger than 1048576 bytes (1 MiB)" in line
    assert p.read_bytes() == before
    with pytest.raises(ConfigError, match="at most 1048576"):
        parse(FightTrainingConfig, "# " + "x" * MAX_YAML_BYTES)


def test_fifo_and_folder_are_not_read(tmp_path: Path) -> None:
    fifo = tmp_path / "s.yaml"
    os.mkfifo(fifo)  # opening it for reading would block until a writer comes: never
    code = f"from mimetic.config import load_yaml\nload_yaml({str(fifo)!r})"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)  # raises (the test fails) if the loader blocks
    assert proc.returncode == 1 and "not a regular file" in proc.stderr
    assert "ConfigError" in proc.stderr and str(fifo) in proc.stderr
    with pytest.raises(ConfigError, match="not a regular file"):
        load_config(tmp_path)


@pytest.mark.parametrize("text", ["", "\n", "# only a comment\n"])
def test_empty_scenario_says_empty_file(tmp_path: Path, capsys, text: str) -> None:
    p, before = _file(tmp_path, text)
    rc, err = _cli(capsys, ["run", str(p)])
    line = _one_line(err)
    assert rc == 2 and f"{p}:1" in line and "empty file" in line and "missing key" not in line
    assert p.read_bytes() == before
    with pytest.raises(ConfigError, match="empty file"):
        load_yaml(p)
    assert load_yaml(p, allow_empty=True) is None


def test_duplicate_key_on_the_command_line(tmp_path: Path, capsys) -> None:
    p, before = _file(tmp_path, SCENARIO + "duration_s: 2.0\n")
    rc, err = _cli(capsys, ["run", str(p)])
    line = _one_line(err)
    assert rc == 2 and f"{p}:4" in line and "duplicate key 'duration_s'" in line
    assert p.read_bytes() == before
    with pytest.raises(ConfigError, match="duplicate key"):
        load_yaml(p)


def test_long_values_are_cut_in_messages(tmp_path: Path) -> None:
    big = "[" + ", ".join(["[1, 2, 3, 4, 5, 6, 7, 8]"] * 500) + "]"  # 12 kB of repr
    p, _ = _file(tmp_path, SCENARIO + f"description: {big}\n")
    with pytest.raises(ConfigError) as ei:
        load_scenario(p)
    assert "expected a string" in str(ei.value) and len(str(ei.value)) < 400
