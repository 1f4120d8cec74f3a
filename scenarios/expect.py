"""Expectations of a scenario (its ``expect:`` block) checked on a run's metrics.

Example (every key is a metric of ``metrics.json``; an unknown key is an error naming it)::

    expect:
      fell: false                        # the default
      self_contacts: 0                   # a counter: its maximum (the default for the
                                         # safety counters, see below)
      aborted_lifts: 2                   # ... at most 2
      min_com_margin_m: {min: 0.005}     # a figure: {min: x}, {max: y} or both [its unit]
      max_tilt_deg: {max: 10.0}
      max_swing_foot_height_m: {min: 0.03}

A run shortened below the scenario's ``duration_s`` (``mimetic run --duration``, an imitation
clip that ends early) checks only the bounds a shorter run cannot pass unfairly: the upper
bounds of the figures that only grow during a run (``max_tilt_deg`` ...), the lower bounds of
those that only shrink (``min_com_margin_m`` ...), the fall and the counters; the rest (a
swing-foot peak >= z, a tracking RMSE) need the whole run.

Without the block -- and for every key the block leaves out -- a run must not fall and the
safety counters must stay 0: ``self_contacts``, ``joint_limit_violations``, ``nan_count``,
``qp_failures``, ``qp_failures_unrecovered``, ``smoother_errors``, ``decision_errors``. ``null``
switches one of these off (``self_contacts: null``: not checked). A metric the run does not
report (a misspelt metric cannot get this far) breaks its expectation rather than pass
unseen.

:func:`evaluate_expectations` returns one message per broken expectation, naming the metric,
the bound and the value; ``mimetic run`` prints them and exits 1.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass
from typing import Any

from mimetic.config import Config, field

__all__ = ["COUNTERS", "FIGURES", "Bound", "ExpectSpec", "evaluate_expectations"]


@dataclass(frozen=True)
class Bound(Config):
    """Allowed range of a figure (inclusive; in the metric's unit). ``{min: x, max: x}``
    asks for equality."""

    min: float | None = field(None, doc="lowest allowed value")
    max: float | None = field(None, doc="highest allowed value")

    def validate(self) -> tuple[str, str] | None:
        if self.min is None and self.max is None:
            return ("min", "give a bound: {min: x}, {max: y} or both")
        if self.min is not None and self.max is not None and self.max < self.min:
            return ("max", f"max {self.max} is below min {self.min}: no value can pass")
        return None


def _count(default: int | None, doc: str) -> Any:
    return field(default, lo=0, hi=10**12, doc=f"maximum: {doc}")


def _figure(doc: str) -> Any:
    return field(None, doc=doc)


@dataclass(frozen=True)
class ExpectSpec(Config):
    """The ``expect:`` block (field names = metric names of ``metrics.json``, see
    :mod:`mimetic_control.metrics`)."""

    fell: bool | None = field(False, doc="expected value of 'fell'")
    # counters: maximum allowed (None: not checked)
    self_contacts: int | None = _count(0, "robot-robot contacts")
    self_contact_steps: int | None = _count(None, "WBC ticks with a self-contact")
    joint_limit_violations: int | None = _count(0, "(tick, joint) samples beyond a limit")
    nan_count: int | None = _count(0, "non-finite references / measurements")
    qp_failures: int | None = _count(0, "failed QP solves")
    qp_failures_unrecovered: int | None = _count(0, "QP failures that were not recovered")
    resyncs: int | None = _count(None, "fail-safe re-synchronisations")
    smoother_errors: int | None = _count(0, "Ruckig calls that returned an error")
    decision_errors: int | None = _count(0, "reference source calls that raised")
    late_decisions: int | None = _count(None, "decisions slower than their period")
    aborted_lifts: int | None = _count(None, "weight shifts abandoned")
    emergency_landings: int | None = _count(None, "swing feet brought down early")
    pattern_switches: int | None = _count(None, "reference pattern switches")
    # figures: {min, max}
    min_com_margin_m: Bound | None = _figure("CoM inside the support polygon [m]")
    min_cop_margin_m: Bound | None = _figure("CoP inside the soles in contact [m]")
    cop_edge_s: Bound | None = _figure("time the CoP is on a sole edge (a foot rolls) [s]")
    max_tilt_deg: Bound | None = _figure("trunk tilt [deg]")
    max_swing_foot_height_m: Bound | None = _figure("swing-foot peak [m]")
    min_swing_foot_height_m_single: Bound | None = _figure("lowest swing sole in single "
                                                           "support [m]")
    single_support_s: Bound | None = _figure("time in single support [s]")
    torque_saturation_frac: Bound | None = _figure("fraction of saturated torque samples")
    tracking_rmse_rad: Bound | None = _figure("measured vs smoothed reference [rad]")
    max_jerk: Bound | None = _figure("jerk of the servo command [rad/s^3]")
    max_ref_jerk: Bound | None = _figure("jerk of the smoothed reference [rad/s^3]")
    min_command_limit_margin_rad: Bound | None = _figure("commands inside the joint "
                                                         "limits [rad]")
    sim_time_s: Bound | None = _figure("simulated time [s]")


#: figures that can only grow (MAX) or only shrink (MIN) as a run goes on: on a shortened run
#: their upper (MAX) / lower (MIN) bounds still say something about the full run
GROWING = ("max_tilt_deg", "max_swing_foot_height_m", "single_support_s", "max_jerk",
           "max_ref_jerk", "sim_time_s", "cop_edge_s")
SHRINKING = ("min_com_margin_m", "min_cop_margin_m", "min_swing_foot_height_m_single",
             "min_command_limit_margin_rad")

#: counter fields (an int maximum) and figure fields (a Bound) of :class:`ExpectSpec`
_HINTS = typing.get_type_hints(ExpectSpec)
COUNTERS = tuple(k for k, tp in _HINTS.items() if tp == int | None)
FIGURES = tuple(k for k, tp in _HINTS.items() if tp == Bound | None)


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def evaluate_expectations(spec: Any, metrics: dict[str, Any]) -> list[str]:
    """Messages of the expectations of ``spec`` (a ScenarioSpec, its ``expect`` block or an
    :class:`ExpectSpec`) that ``metrics`` break (empty: all hold)."""
    exp = spec if isinstance(spec, ExpectSpec) else getattr(spec, "expect", None)
    if exp is None:
        exp = ExpectSpec()
    full = getattr(spec, "duration_s", None)
    sim = metrics.get("sim_time_s")
    short = (_number(full) and _number(sim) and sim < full - 1e-6
             and not metrics.get("fell"))
    broken = []
    for f in dataclasses.fields(ExpectSpec):
        want = getattr(exp, f.name)
        if want is None:
            continue
        name = f.name
        if name not in metrics:
            broken.append(f"{name}: expected {_describe(name, want)}, but the run does not "
                          "report this metric")
            continue
        got = metrics[name]
        if name == "fell":
            if bool(got) != want:
                when = metrics.get("fall_time_s")
                at = f" at {when:.2f} s" if _number(when) else ""
                broken.append(f"fell: expected {str(want).lower()}, the robot "
                              f"{'fell' + at if got else 'did not fall'}")
            continue
        if not _number(got):
            broken.append(f"{name}: expected {_describe(name, want)}, got {got!r}")
            continue
        if name in COUNTERS:
            if got > want:
                broken.append(f"{name}: expected at most {want}, got {got}")
            continue
        if short and name not in GROWING + SHRINKING:
            continue
        if want.min is not None and got < want.min and not (short and name in GROWING):
            broken.append(f"{name}: expected >= {want.min:g}, got {got:.6g}")
        if want.max is not None and got > want.max and not (short and name in SHRINKING):
            broken.append(f"{name}: expected <= {want.max:g}, got {got:.6g}")
    return broken


def _describe(name: str, want: Any) -> str:
    if isinstance(want, bool):
        return str(want).lower()
    if isinstance(want, Bound):
        parts = ([f">= {want.min:g}"] if want.min is not None else []) + (
            [f"<= {want.max:g}"] if want.max is not None else [])
        return " and ".join(parts)
    return f"at most {want}"
