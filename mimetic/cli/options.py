"""Checks the command line runs before a command's module is imported: numbers and outputs.

Numbers: an option declared with :func:`number` carries where its range comes from -- a config
field ``"module:Class.field"`` (the same field as the YAML key, checked by
:func:`mimetic.config.check_option`: same range, same message, no drift) or, for an option
with no YAML counterpart, a range given here (:data:`RANGES`). :func:`check_numbers` checks every
value given on the command line (defaults are not re-checked) and raises
:class:`~mimetic.errors.ConfigError` (``option --duration: value -3.0 out of range: expected
float in [0.01, 36000.0] [s]``).

Outputs: a sub-command lists in ``outputs`` the options that name a file it writes and in
``inputs`` the options that name what it reads; :func:`check_outputs` applies
:func:`mimetic.outputs.check_output_file` to each before any work starts.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from mimetic.config import check_option, check_value, spec
from mimetic.outputs import check_output_file

__all__ = ["RANGES", "number", "check_numbers", "check_outputs", "input_paths"]

#: ranges of options that have no YAML field: name -> (type, field metadata)
RANGES: dict[str, tuple[type, dict[str, Any]]] = {
    "window_frames": (int, spec(lo=1, hi=100_000, unit="frames")),
    "min_frames": (int, spec(lo=1, hi=1_000_000, unit="frames")),
    "workers": (int, spec(lo=1, hi=1024)),
    "person": (int, spec(lo=1, hi=2)),
    "rate": (float, spec(lo=1.0, hi=1000.0, unit="Hz")),
    "send_port": (int, spec(lo=1, hi=65535)),
    "seconds": (float, spec(gt=0.0, hi=86400.0, unit="s")),
    "max_per_subject": (int, spec(lo=1, hi=100_000)),
}

#: options whose range is a config field (``module:Class.field``)
SEED = "mimetic_scenarios.symbol_training:SymbolTrainingConfig.seed"
DURATION = "mimetic_scenarios.schema:ScenarioSpec.duration_s"
STATES = "mimetic_scenarios.symbol_training:SymbolTrainingConfig.n_states"
ITER = "mimetic_scenarios.symbol_training:SymbolTrainingConfig.n_iter"
PORT = "mimetic_scenarios.schema:ImitateStreamSpec.port"


def number(p: argparse.ArgumentParser, flag: str, source: str, **kw: Any) -> None:
    """``p.add_argument(flag, **kw)`` and record that its value is checked against ``source``
    (a ``module:Class.field`` reference or a key of :data:`RANGES`)."""
    action = p.add_argument(flag, **kw)
    rules = dict(p.get_default("number_checks") or ())
    rules[action.dest] = (flag, source, action.default)
    p.set_defaults(number_checks=tuple(rules.items()))


def check_numbers(args: argparse.Namespace) -> None:
    """Check every numeric option given on the command line (module doc); stores the checked
    value back (an ``int`` stays an ``int``, a ``float`` a ``float``)."""
    for dest, (flag, source, default) in getattr(args, "number_checks", None) or ():
        value = getattr(args, dest, None)
        if value is None or value == default:
            continue
        if source in RANGES:
            tp, meta = RANGES[source]
            value = check_value(value, tp, meta, flag)
        else:
            module, _, attr = source.partition(":")
            cls_name, _, field_name = attr.rpartition(".")
            cls = getattr(importlib.import_module(module), cls_name)
            value = check_option(value, cls, field_name, flag)
        setattr(args, dest, value)


def input_paths(args: argparse.Namespace) -> list[str]:
    """The input files and folders named by the command's ``inputs`` options."""
    out: list[str] = []
    for dest in getattr(args, "inputs", None) or ():
        value = getattr(args, dest, None)
        if value is None:
            continue
        out.extend(str(v) for v in (value if isinstance(value, list | tuple) else [value]))
    return out


def check_outputs(args: argparse.Namespace, extra_inputs: Iterable[str | Path] = ()) -> None:
    """:func:`mimetic.outputs.check_output_file` on every file named by ``outputs`` options."""
    inputs = [*input_paths(args), *extra_inputs]
    for dest, flag in getattr(args, "outputs", None) or ():
        value = getattr(args, dest, None)
        if value:
            check_output_file(value, option=flag, inputs=inputs,
                              force=bool(getattr(args, "force", False)))
