"""Sweep YAML schema (``mimetic sweep``): which controller keys to vary, on which scenarios
and seeds, and how to search (a grid, random samples, or Ray Tune with Optuna).

Example (``scenarios/sweeps/balance_gains.yaml``)::

    name: balance_gains
    scenarios: [scenarios/punch_push.yaml]   # names (packaged) or paths (relative to this file)
    seeds: [0, 1, 2]
    grid:                                    # every combination, keys in this order
      balance.com_kp: [0.0, 0.3, 0.6]
      balance.capture_kp: [0.5, 1.25, 2.5]

or ``random: {samples: 20, seed: 0, ranges: {balance.com_kp: [0.0, 1.0]}}``, or
``tune: {metric: push_limit_min_Ns, mode: max, samples: 12, ranges: {...}}``. The keys are
dotted paths into the controller YAML (:class:`mimetic_control.config.ControllerConfig`); a
per-joint value takes the joint name as its last part (``smoothing.max_velocity.l_knee``).
Every key and every value is checked against the controller schema when the sweep file is
loaded, before anything runs: an unknown key, a section instead of a value, a value out of
range or of the wrong type raises :class:`~mimetic.errors.ConfigError` naming the sweep file,
the line and the key.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import re
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mimetic_control.config import ControllerConfig, load_config
from mimetic_scenarios.schema import DIRECTION_NAMES, PATTERN_NAMES, resolve_scenario_path

from mimetic.config import Config, JointValues, field, load
from mimetic.errors import ConfigError

__all__ = ["FIGURES", "KeyInfo", "RandomSearch", "SweepSpec", "TuneSearch", "apply_overrides",
           "key_info", "load_sweep", "points", "scenario_paths", "tune_figures"]

#: figures of a closed-loop run collected per sweep run (names of ``RunResult.metrics``)
FIGURES = ("fell", "fall_time_s", "min_com_margin_m", "min_cop_margin_m", "max_tilt_deg",
           "tracking_rmse_rad", "max_swing_foot_height_m", "single_support_s", "self_contacts",
           "joint_limit_violations", "nan_count", "qp_failures_unrecovered", "decision_errors")
_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")


def tune_figures() -> tuple[str, ...]:
    """Figures a ``tune`` search may optimise: the numeric run figures and the push limits
    of a ``push_sweep`` scenario: ``push_limit_<direction>_Ns`` (standing),
    ``push_limit_<pattern>.<direction>_Ns`` (pushed during a pattern) and
    ``push_limit_min_Ns`` (the smallest of them)."""
    keys = [*DIRECTION_NAMES, *(f"{p}.{d}" for p in PATTERN_NAMES for d in DIRECTION_NAMES)]
    push = tuple(f"push_limit_{k}_Ns" for k in keys) + ("push_limit_min_Ns",)
    return tuple(f for f in FIGURES if f != "fall_time_s") + push


@dataclass(frozen=True)
class KeyInfo:
    """A controller key of a sweep: its dotted path, value type and field metadata."""

    path: str
    kind: type  # float, int, bool or str
    meta: dict[str, Any]


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _unwrap(tp: Any) -> Any:
    """``X | None`` -> ``X``."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return args[0]
    return tp


@functools.cache
def key_info(path: str) -> KeyInfo:
    """Resolve a dotted controller key (``balance.com_kp``) against ControllerConfig.

    Raises:
        ConfigError: an unknown part (naming it and the valid names there), a section given
            where a value is expected, or a path going past a value.
    """
    parts = path.split(".")
    tp: Any = ControllerConfig
    meta: dict[str, Any] = {}
    done: list[str] = []
    for i, part in enumerate(parts):
        here = ".".join(done) or "the controller config"
        if dataclasses.is_dataclass(tp):
            names = [f.name for f in dataclasses.fields(tp)]
            if part not in names:
                raise ConfigError(f"unknown controller key {path!r}: {part!r} is not a key of "
                                  f"{here}; valid keys there: {', '.join(names)}")
            f = {x.name: x for x in dataclasses.fields(tp)}[part]
            tp, meta = _unwrap(_hints(tp)[part]), dict(f.metadata)
        elif isinstance(tp, type) and issubclass(tp, JointValues):
            if part not in tp.names:
                raise ConfigError(f"unknown controller key {path!r}: {part!r} is not a joint of "
                                  f"{here}; valid joint names: {', '.join(tp.names)}")
            tp = float
        else:
            raise ConfigError(f"unknown controller key {path!r}: {here} is a value, it has no "
                              f"key {'.'.join(parts[i:])!r}")
        done.append(part)
    if dataclasses.is_dataclass(tp):
        sub = ", ".join(f"{path}.{f.name}" for f in dataclasses.fields(tp))
        raise ConfigError(f"controller key {path!r} is a section, not a value: give one of "
                          f"{sub}")
    if isinstance(tp, type) and issubclass(tp, JointValues):
        tp = float  # one number for every joint
    if tp not in (float, int, bool, str):
        raise ConfigError(f"controller key {path!r} holds a list ({tp}); a sweep varies single "
                          "values")
    return KeyInfo(path=path, kind=tp, meta=meta)


def _replace(obj: Any, parts: list[str], value: Any) -> Any:
    name = parts[0]
    cur = getattr(obj, name)
    if len(parts) == 1:
        new = value
    elif isinstance(cur, JointValues):
        vals = list(cur)
        vals[cur.names.index(parts[1])] = value
        new = type(cur)(vals)
    else:
        new = _replace(cur, parts[1:], value)
    return dataclasses.replace(obj, **{name: new})  # the construction checks run again


def apply_overrides(cfg: ControllerConfig, overrides: dict[str, Any]) -> ControllerConfig:
    """``cfg`` with each dotted key set to its value (checked like a controller YAML).

    Raises:
        ConfigError: an unknown key, or a value the controller config refuses (naming it).
    """
    for path, value in overrides.items():
        key_info(path)
        try:
            cfg = _replace(cfg, path.split("."), value)
        except ConfigError as exc:
            raise ConfigError(f"value {value!r} for controller key {path!r}: {exc.detail}"
                              ) from None
    return cfg


def _check_key(path: Any, values: list[Any], kind: str) -> str | None:
    """Message for a bad swept key or value (None: fine); values are tried on the default
    controller config, so ranges and types are checked before anything runs."""
    if not isinstance(path, str):
        return f"expected a dotted controller key, got {path!r}"
    base = _default_config()  # its own errors name default.yaml
    try:
        info = key_info(path)
        if kind == "range" and (info.kind not in (float, int)):
            return (f"controller key {path!r} is a {info.kind.__name__}: a range needs a "
                    "number (use grid for other values)")
        for v in values:
            apply_overrides(base, {path: v})
    except ConfigError as exc:
        return exc.detail
    return None


@functools.cache
def _default_config() -> ControllerConfig:
    return load_config()


def _check_ranges(ranges: Any) -> tuple[str, str] | None:
    if not isinstance(ranges, dict) or not ranges:
        return ("ranges", "expected a mapping {controller.key: [low, high]} with at least "
                          "one key")
    for k, r in ranges.items():
        ok = (isinstance(r, list) and len(r) == 2 and all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in r))
        if not ok:
            return (f"ranges.{k}", f"expected [low, high] (two numbers), got {r!r}")
        if r[0] > r[1]:
            return (f"ranges.{k}", f"range {r} is empty: expected [low, high] with low <= high")
        problem = _check_key(k, list(r), "range")
        if problem:
            return (f"ranges.{k}", problem)
    return None


@dataclass(frozen=True)
class RandomSearch(Config):
    """``samples`` points drawn uniformly in ``ranges`` ({key: [low, high]}; integers for
    integer keys), from a generator seeded with ``seed``."""

    samples: int = field(lo=1, hi=100000)
    ranges: Any = field(doc="{controller.key: [low, high]}")
    seed: int = field(0, lo=0)

    def validate(self) -> tuple[str, str] | None:
        return _check_ranges(self.ranges)


@dataclass(frozen=True)
class TuneSearch(Config):
    """Ray Tune with OptunaSearch: ``samples`` trials in ``ranges``, each trial runs every
    scenario x seed and reports ``aggregate`` of ``metric`` over them, to ``mode``."""

    metric: str = field(doc="a figure, see tune_figures()")
    mode: str = field(choices=("max", "min"))
    samples: int = field(lo=1, hi=100000)
    ranges: Any = field(doc="{controller.key: [low, high]}")
    aggregate: str = field("mean", choices=("mean", "min", "max"))
    seed: int = field(0, lo=0)

    def validate(self) -> tuple[str, str] | None:
        if self.metric not in tune_figures():
            base = [f for f in tune_figures() if not f.startswith("push_limit_")]
            return ("metric", f"unknown figure {self.metric!r}: expected one of "
                              f"{', '.join(base)}, push_limit_min_Ns, "
                              "push_limit_<direction>_Ns or push_limit_<pattern>.<direction>_Ns")
        return _check_ranges(self.ranges)


@dataclass(frozen=True)
class SweepSpec(Config):
    """Root of a sweep YAML (see the module doc)."""

    name: str = field(doc="names the default output folder runs/sweep-<name>")
    scenarios: tuple[str, ...] = field(doc="scenario names or YAML paths (relative to the file)")
    seeds: tuple[int, ...] = field((0,), lo=0, hi=2**31 - 1)
    description: str = field("")
    controller: str = field("", doc="base controller YAML (relative to the file); "
                                    "empty: each scenario's own")
    duration_s: float | None = field(None, lo=0.01, hi=36000.0, unit="s")
    grid: Any = field(None, doc="{controller.key: [value, ...]}")
    random: RandomSearch | None = field(None)
    tune: TuneSearch | None = field(None)

    def validate(self) -> tuple[str, str] | None:
        if not _NAME.match(self.name):
            return ("name", f"expected letters, digits, '_', '-' or '.', got {self.name!r}")
        if not self.scenarios:
            return ("scenarios", "expected at least one scenario name or path")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            return ("seeds", f"expected at least one seed, each once, got {list(self.seeds)}")
        given = [k for k in ("grid", "random", "tune") if getattr(self, k) is not None]
        if len(given) != 1:
            return ("grid", "give exactly one search: grid, random or tune"
                            + (f" (got {', '.join(given)})" if given else ""))
        if self.grid is not None:
            if not isinstance(self.grid, dict) or not self.grid:
                return ("grid", "expected a mapping {controller.key: [value, ...]}")
            for k, vals in self.grid.items():
                if not isinstance(vals, list) or not vals:
                    return (f"grid.{k}", f"expected a non-empty list of values, got {vals!r}")
                if len({repr(v) for v in vals}) != len(vals):
                    return (f"grid.{k}", f"a value is given twice in {vals!r}")
                problem = _check_key(k, vals, "grid")
                if problem:
                    return (f"grid.{k}", problem)
        return None

    @property
    def keys(self) -> tuple[str, ...]:
        """The swept controller keys, in file order."""
        block = self.grid if self.grid is not None else (self.random or self.tune).ranges
        return tuple(block)


def load_sweep(path: str | Path) -> SweepSpec:
    """Load and check a sweep YAML (keys and values against the controller schema)."""
    return load(SweepSpec, path)


def points(spec: SweepSpec) -> list[dict[str, Any]]:
    """The override sets of a grid (every combination) or random search (``samples`` draws);
    empty for ``tune`` (Optuna proposes them while it runs)."""
    if spec.grid is not None:
        keys = list(spec.grid)
        return [dict(zip(keys, combo, strict=True))
                for combo in itertools.product(*(spec.grid[k] for k in keys))]
    if spec.random is None:
        return []
    rng = np.random.default_rng(spec.random.seed)
    out = []
    for _ in range(spec.random.samples):
        p: dict[str, Any] = {}
        for k, (lo, hi) in spec.random.ranges.items():
            if key_info(k).kind is int:
                p[k] = int(rng.integers(int(lo), int(hi) + 1))
            else:
                p[k] = round(float(rng.uniform(lo, hi)), 6)
        out.append(p)
    return out


def scenario_paths(spec: SweepSpec, sweep_path: Path) -> list[tuple[str, Path]]:
    """(label, path) of each scenario: a ``.yaml`` entry relative to the sweep file, a bare
    name from the packaged scenarios.

    Raises:
        ConfigError: a scenario file that does not exist (naming the entry).
    """
    out = []
    for i, entry in enumerate(spec.scenarios):
        p = Path(entry)
        if p.suffix in (".yaml", ".yml"):
            p = p if p.is_absolute() else sweep_path.parent / p
        else:
            p = resolve_scenario_path(entry)
        if not p.is_file():
            raise ConfigError(f"scenario {entry!r} not found (looked for {p}); give a packaged "
                              "scenario name or a YAML path relative to the sweep file",
                              path=sweep_path, field=f"scenarios[{i}]")
        out.append((entry, p))
    return out
