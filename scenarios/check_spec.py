"""Stored stability baselines (``scenarios/baselines/*.yaml``): the schema and the file text.

One file per entry: a scenario (or a push sweep) with a seed, the key figures of its reference
run, each with the tolerance written next to it, and the counters that must stay 0::

    name: kick_left-0
    scenario: kick_left        # a scenario name, or a YAML path relative to this file
    seed: 0
    duration_s: 5.0            # optional: shorter than the scenario's own duration
    quick: true                # part of ``mimetic check --quick``
    overrides:                 # optional: controller keys changed for this entry
      - {key: balance.max_correction_m, value: 0.1}
    counters: [self_contacts, joint_limit_violations, nan_count, qp_failures]
    figures:
      - {metric: min_com_margin_m, value: 0.01417, worse: lower, rel: 0.2, abs: 0.003}

A figure regresses when it is worse (``worse``: ``lower`` / ``higher`` values are worse, or
``both`` directions) than ``value`` by more than ``max(rel * |value|, abs)``: the *looser* of
the relative and the absolute tolerance. Why the looser: the stricter one would make a figure
that sits near zero (the CoP margin touches the sole's edge in most runs: ~1e-6 m) fail on
any numerical change, and a large figure (a 3.5 cm CoM margin) fail on a fraction of a
millimetre, which a library update may give; with the looser rule a change fails only when it
is large both in proportion and in the figure's unit. The simulation is deterministic for a
fixed seed (same machine and libraries: bit-identical figures), so the tolerances are for
other machines and library versions; the mutation check (:mod:`mimetic_benchmarks.mutations`)
shows that they still catch broken controllers.

A push-sweep entry names a scenario with a ``push_sweep`` block (or gives one here, replacing
the scenario's); its figures are ``push_limit_Ns.<key>`` with the keys of
:func:`mimetic_scenarios.runner.push_sweep` (``forward``, ``kick_left.forward``), and it lists no
counters (``counters: []``: the sweep reports only its limits).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mimetic_control.config import ControllerConfig
from mimetic_scenarios.expect import COUNTERS, FIGURES
from mimetic_scenarios.schema import DIRECTION_NAMES, PATTERN_NAMES, PushSweepSpec

from mimetic.config import Config, field, load
from mimetic.errors import ConfigError

BASELINE_DIR = Path(__file__).parent / "baselines"
PUSH_PREFIX = "push_limit_Ns."
#: counters that must stay 0 when an entry does not list its own
DEFAULT_COUNTERS = ("self_contacts", "joint_limit_violations", "nan_count", "qp_failures",
                    "qp_failures_unrecovered", "smoother_errors", "decision_errors")
#: (worse, rel, abs) of a figure added by ``--update`` (abs in the figure's unit)
DEFAULT_TOLERANCE: dict[str, tuple[str, float, float]] = {
    "min_com_margin_m": ("lower", 0.2, 0.003),
    "min_cop_margin_m": ("lower", 0.2, 0.003),
    "cop_edge_s": ("higher", 0.25, 0.1),
    "max_tilt_deg": ("higher", 0.2, 1.0),
    "max_swing_foot_height_m": ("lower", 0.2, 0.01),
    "single_support_s": ("both", 0.2, 0.1),
    "tracking_rmse_rad": ("higher", 0.2, 0.005),
    "max_ref_jerk": ("higher", 0.2, 50.0),
    "min_command_limit_margin_rad": ("lower", 0.2, 0.003),
}
PUSH_TOLERANCE = ("lower", 0.1, 0.1)  # a push limit [N s]: 10 % or 0.1 N s


def push_keys() -> tuple[str, ...]:
    """Every key a push sweep can report (standing directions, then ``pattern.direction``)."""
    return DIRECTION_NAMES + tuple(f"{p}.{d}" for p in PATTERN_NAMES for d in DIRECTION_NAMES)


@dataclass(frozen=True)
class FigureSpec(Config):
    """One stored figure and its tolerance (see the module doc)."""

    metric: str = field(doc="a figure of metrics.json, or push_limit_Ns.<key>")
    value: float = field(doc="the reference run's value [the metric's unit]")
    worse: str = field("lower", choices=("lower", "higher", "both"))
    rel: float = field(0.2, lo=0.0, hi=10.0, doc="relative tolerance (fraction of |value|)")
    abs: float = field(0.0, lo=0.0, hi=1e9, doc="absolute tolerance [the metric's unit]")

    def validate(self) -> tuple[str, str] | None:
        m = self.metric
        if m.startswith(PUSH_PREFIX):
            if m[len(PUSH_PREFIX):] not in push_keys():
                return ("metric", f"unknown push key {m[len(PUSH_PREFIX):]!r}: expected a "
                                  f"direction ({', '.join(DIRECTION_NAMES)}) or "
                                  "<pattern>.<direction>")
        elif m not in FIGURES:
            return ("metric", f"unknown figure {m!r}: expected one of {', '.join(FIGURES)} "
                              f"or {PUSH_PREFIX}<key>")
        return None

    def allowed(self) -> float:
        """Allowed worsening [the metric's unit]: the looser of ``rel`` and ``abs``."""
        return max(self.rel * abs(self.value), self.abs)

    def regressed(self, got: float) -> bool:
        """True if ``got`` is worse than the stored value by more than :meth:`allowed`."""
        if not math.isfinite(got):
            return True
        a = self.allowed()
        if self.worse == "lower":
            return got < self.value - a
        if self.worse == "higher":
            return got > self.value + a
        return abs(got - self.value) > a

    def bound_text(self) -> str:
        """The accepted range, e.g. ``>= 0.0113``."""
        a = self.allowed()
        if self.worse == "lower":
            return f">= {self.value - a:.4g}"
        if self.worse == "higher":
            return f"<= {self.value + a:.4g}"
        return f"in [{self.value - a:.4g}, {self.value + a:.4g}]"


@dataclass(frozen=True)
class OverrideSpec(Config):
    """One controller key changed for this entry (dotted path into the controller YAML)."""

    key: str = field(doc="e.g. balance.max_correction_m")
    value: float = field(doc="the new value (checked like the controller YAML)")


def apply_overrides(cfg: ControllerConfig, overrides: tuple[OverrideSpec, ...]
                    ) -> ControllerConfig:
    """``cfg`` with each override applied (the config's own checks run on the result).

    Raises:
        ConfigError: an unknown key, or a value out of the key's range.
    """
    for i, o in enumerate(overrides):
        parts = o.key.split(".")
        objs = [cfg]
        for name in parts[:-1]:
            child = getattr(objs[-1], name, None)
            if not dataclasses.is_dataclass(child):
                raise ConfigError(f"unknown controller key {o.key!r}",
                                  field=f"overrides[{i}].key")
            objs.append(child)
        if parts[-1] not in {f.name for f in dataclasses.fields(objs[-1])}:
            raise ConfigError(f"unknown controller key {o.key!r}", field=f"overrides[{i}].key")
        new: Any = dataclasses.replace(objs[-1], **{parts[-1]: o.value})
        for obj, name in zip(reversed(objs[:-1]), reversed(parts[:-1]), strict=True):
            new = dataclasses.replace(obj, **{name: new})
        cfg = new
    return cfg


@dataclass(frozen=True)
class BaselineSpec(Config):
    """One baseline entry (a file of ``scenarios/baselines``)."""

    name: str = field(doc="entry name (mimetic check --only NAME)")
    scenario: str = field(doc="scenario name or YAML path relative to this file")
    seed: int = field(0, lo=0, hi=2**31 - 1)
    duration_s: float | None = field(None, lo=0.01, hi=36000.0, unit="s")
    quick: bool = field(False, doc="part of mimetic check --quick")
    description: str = field("")
    push_sweep: PushSweepSpec | None = field(None, doc="replaces the scenario's push_sweep")
    overrides: tuple[OverrideSpec, ...] = field((), doc="controller keys changed")
    counters: tuple[str, ...] = field(DEFAULT_COUNTERS, choices=COUNTERS)
    figures: tuple[FigureSpec, ...] = field(())

    def validate(self) -> tuple[str, str] | None:
        seen: set[str] = set()
        for i, f in enumerate(self.figures):
            if f.metric in seen:
                return (f"figures[{i}].metric", f"figure {f.metric!r} given twice")
            seen.add(f.metric)
        return None


def load_baseline(path: str | Path) -> BaselineSpec:
    """Load and validate one baseline file (ConfigError with file, line and key)."""
    return load(BaselineSpec, path)


HEADER = """\
# Stability baseline of `mimetic check` (scenarios/check_spec.py explains every key).
# `value` is the figure of the reference run, stored by `mimetic check --update`; a figure
# regresses when it is worse (`worse`) by more than max(rel * |value|, abs) (abs in the
# figure's unit: the looser of the two). The counters must stay 0; a fall always fails.
# Edit tolerances by hand; values only with --update.
"""


def _num(x: float) -> str:
    return f"{x:.6g}" if x != 0 else "0.0"


def baseline_text(spec: BaselineSpec, values: dict[str, float]) -> str:
    """The YAML text of ``spec`` with the figure values replaced by ``values`` (metric ->
    value; figures not in it keep theirs). One flow mapping per figure: a table to read."""
    lines = [HEADER.rstrip("\n"), f"name: {spec.name}", f"scenario: {json.dumps(spec.scenario)}",
             f"seed: {spec.seed}"]
    if spec.description:
        lines.append(f"description: {json.dumps(spec.description)}")
    if spec.duration_s is not None:
        lines.append(f"duration_s: {_num(spec.duration_s)}")
    lines.append(f"quick: {'true' if spec.quick else 'false'}")
    if spec.push_sweep is not None:
        ps = spec.push_sweep
        lines.append(f"push_sweep: {{directions: [{', '.join(ps.directions)}], "
                     f"during: [{', '.join(ps.during)}], max_impulse: {_num(ps.max_impulse)}, "
                     f"tolerance: {_num(ps.tolerance)}, push_time: {_num(ps.push_time)}, "
                     f"duration: {_num(ps.duration)}, settle_s: {_num(ps.settle_s)}}}")
    if spec.overrides:
        lines.append("overrides:  # controller keys changed for this entry")
        lines += [f"  - {{key: {o.key}, value: {_num(o.value)}}}" for o in spec.overrides]
    note = "must stay 0" if spec.counters else "none checked"
    lines.append(f"counters: [{', '.join(spec.counters)}]  # {note}")
    lines.append("figures:" if spec.figures else "figures: []")
    for f in spec.figures:
        v = values.get(f.metric, f.value)
        lines.append(f"  - {{metric: {f.metric}, value: {_num(v)}, worse: {f.worse}, "
                     f"rel: {_num(f.rel)}, abs: {_num(f.abs)}}}")
    return "\n".join(lines) + "\n"
