"""Every numeric command-line option is range-checked like its YAML field (mimetic.cli.options).

``--seed -1``, ``--duration -3 / nan / inf / 1e12 / 0`` and the other options out of range give
one line ``mimetic: error: option --X: value V out of range: expected ...`` and exit 2 before
any work (nothing is written; ``--duration 0`` no longer reports a pass), with the message of
the YAML field the option stands for.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from mimetic_scenarios.schema import ScenarioSpec
from mimetic_scenarios.symbol_training import SymbolTrainingConfig

import mimetic.config as mc
from mimetic.cli import build_parser, main
from mimetic.cli.options import check_numbers
from mimetic.config import parse
from mimetic.errors import ConfigError

SCENARIO = "name: s\nduration_s: {d}\nreference: {{kind: stand}}\n"


def _run(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str]:
    rc = main(argv)
    return rc, capsys.readouterr().err


CASES = [
    (["run", "stand", "--seed", "-1"], "--seed", "-1", "int in [0, 4294967295]"),
    (["run", "stand", "--seed", str(2**32)], "--seed", str(2**32), "int in [0, 4294967295]"),
    (["run", "stand", "--duration", "-3"], "--duration", "-3.0", "float in [0.01, 36000.0] [s]"),
    (["run", "stand", "--duration", "nan"], "--duration", "nan", "[0.01, 36000.0] [s]"),
    (["run", "stand", "--duration", "inf"], "--duration", "inf", "[0.01, 36000.0] [s]"),
    (["run", "stand", "--duration", "1e12"], "--duration", "1000000000000.0", "36000.0] [s]"),
    (["run", "stand", "--duration", "0"], "--duration", "0.0", "[0.01, 36000.0] [s]"),
    (["demo", "--duration", "0"], "--duration", "0.0", "[0.01, 36000.0] [s]"),
    (["demo", "--seed", "-1"], "--seed", "-1", "[0, 4294967295]"),
    (["plot", "space", "--seed", "-5"], "--seed", "-5", "[0, 4294967295]"),
    (["eval", "symbols", "--data", "D", "--states", "0"], "--states", "0", "int in [1, 500]"),
    (["eval", "symbols", "--data", "D", "--iter", "0"], "--iter", "0", "int in [1, 10000]"),
    (["eval", "symbols", "--data", "D", "--window-frames", "0"], "--window-frames", "0",
     "int in [1, 100000] [frames]"),
    (["eval", "symbols", "--data", "D", "--min-frames", "-2"], "--min-frames", "-2",
     "int in [1, 1000000] [frames]"),
    (["eval", "fight", "--data", "D", "--seed", "-1"], "--seed", "-1", "[0, 4294967295]"),
    (["sweep", "S.yaml", "--workers", "0"], "--workers", "0", "int in [1, 1024]"),
    (["retarget", "X.bvh", "--out", "Y.npz", "--rate", "0"], "--rate", "0.0",
     "float in [1.0, 1000.0] [Hz]"),
    (["retarget", "X.bvh", "--out", "Y.npz", "--rate", "nan"], "--rate", "nan", "[Hz]"),
    (["retarget", "X.txt", "--out", "Y.npz", "--person", "3"], "--person", "3", "int in [1, 2]"),
    (["stream", "serve", "F.npz", "--port", "0"], "--port", "0", "int in [1, 65535]"),
    (["stream", "serve", "F.npz", "--rate", "-30"], "--rate", "-30.0", "[1.0, 1000.0] [Hz]"),
    (["stream", "receive", "--port", "70000"], "--port", "70000", "int in [0, 65535]"),
    (["stream", "receive", "--seconds", "nan"], "--seconds", "nan", "float in (0.0, 86400.0] [s]"),
    (["stream", "receive", "--seconds", "inf"], "--seconds", "inf", "(0.0, 86400.0] [s]"),
    (["stream", "receive", "--seconds", "0"], "--seconds", "0.0", "(0.0, 86400.0] [s]"),
]


@pytest.mark.parametrize(("argv", "flag", "value", "expected"), CASES,
                         ids=[" ".join(c[0][:1] + c[0][-2:]) for c in CASES])
def test_out_of_range_is_one_line_and_exit_2(tmp_path: Path, capsys, monkeypatch,
                                             argv: list[str], flag: str, value: str,
                                             expected: str) -> None:
    monkeypatch.chdir(tmp_path)  # nothing may be written (runs/, space.png, ...)
    rc, err = _run(capsys, argv)
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1, err
    assert lines[0].startswith(f"mimetic: error: option {flag}: value {value} out of range: "
                               "expected "), lines[0]
    assert lines[0].endswith(expected), lines[0]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("cli", "yaml"), [("-3", "-3"), ("0", "0"), ("1e12", "1.0e+12"),
                                         ("nan", ".nan"), ("inf", ".inf")])
def test_duration_message_is_the_yaml_fields(capsys, cli: str, yaml: str) -> None:
    with pytest.raises(ConfigError) as ei:
        parse(ScenarioSpec, SCENARIO.format(d=yaml), path="s.yaml")
    yaml_msg = ei.value.detail  # "value -3.0 out of range: expected float in [...] [s]"
    rc, err = _run(capsys, ["run", "stand", "--duration", cli])
    assert rc == 2 and err.strip() == f"mimetic: error: option --duration: {yaml_msg}"


def test_range_comes_from_the_config_field(monkeypatch) -> None:
    """Narrowing the YAML field narrows the option: the two cannot drift."""
    args = build_parser().parse_args(["run", "stand", "--seed", "7"])
    check_numbers(args)  # in range
    assert args.seed == 7
    seed = next(f for f in dataclasses.fields(SymbolTrainingConfig) if f.name == "seed")
    monkeypatch.setattr(seed, "metadata", {**seed.metadata, "hi": 5})
    mc._schema.cache_clear()
    try:
        with pytest.raises(ConfigError, match=r"option --seed: value 7 out of range: expected "
                                              r"int in \[0, 5\]"):
            check_numbers(build_parser().parse_args(["run", "stand", "--seed", "7"]))
    finally:
        monkeypatch.undo()
        mc._schema.cache_clear()


@pytest.mark.parametrize(("argv", "text"), [
    (["run", "stand", "--duration", "abc"], "argument --duration: invalid float value: 'abc'"),
    (["run", "stand", "--seed", "1.5"], "argument --seed: invalid int value: '1.5'"),
    (["stream", "receive", "--port", "x"], "argument --port: invalid int value: 'x'"),
])
def test_unparsable_numbers_are_one_line(capsys, argv: list[str], text: str) -> None:
    with pytest.raises(SystemExit) as ei:
        main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert ei.value.code == 2 and len(err) == 1 and err[0].startswith("mimetic: error: ")
    assert text in err[0]


def test_values_in_range_pass_unchanged() -> None:
    args = build_parser().parse_args(["run", "stand", "--duration", "0.5", "--seed",
                                      str(2**32 - 1)])
    check_numbers(args)
    assert args.duration == 0.5 and isinstance(args.duration, float)
    assert args.seed == 2**32 - 1 and isinstance(args.seed, int)
    args = build_parser().parse_args(["stream", "receive", "--seconds", "2", "--port", "0"])
    check_numbers(args)
    assert args.seconds == 2.0 and args.port == 0
