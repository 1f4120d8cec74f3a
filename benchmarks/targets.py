"""Targets of the benchmarks, and whether a run meets each of them.

A :class:`Target` names one figure of a benchmark's result by its dotted key
(``"decision.short_circuit.decision_step_us.median"``), a comparison and a bound.
:func:`assess` reads the figures, :func:`format_assessment` prints one line per target with
``PASS`` or ``MISS``, and :func:`attach` stores ``targets`` (each with its value and verdict)
and ``meets_targets`` in the result's JSON, so a script can test one key.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["Target", "assess", "attach", "format_assessment"]


@dataclass(frozen=True)
class Target:
    """``value(key) op bound``: ``op`` is ``">="`` or ``"<="``; ``why`` says where the bound
    comes from; ``unit`` is the figure's unit (for printing)."""

    key: str
    op: str
    bound: float
    unit: str = ""
    why: str = ""

    def value(self, result: dict[str, Any]) -> float:
        """The figure this target reads (NaN when the run did not produce it)."""
        node: Any = result
        for part in self.key.split("."):
            if not isinstance(node, dict) or part not in node:
                return math.nan
            node = node[part]
        return float(node)

    def met(self, value: float) -> bool:
        """True when ``value`` meets the target (a missing / NaN figure never does)."""
        if not math.isfinite(value):
            return False
        return value >= self.bound if self.op == ">=" else value <= self.bound


def assess(result: dict[str, Any], targets: Sequence[Target]) -> list[dict[str, Any]]:
    """One row per target: key, value, op, bound, unit, met, why."""
    rows = []
    for t in targets:
        v = t.value(result)
        rows.append({"key": t.key, "value": v, "op": t.op, "bound": t.bound, "unit": t.unit,
                     "met": t.met(v), "why": t.why})
    return rows


def attach(result: dict[str, Any], targets: Sequence[Target]) -> list[dict[str, Any]]:
    """Assess ``targets`` and store them in ``result`` (``targets``, ``meets_targets``)."""
    rows = assess(result, targets)
    result["targets"] = rows
    result["meets_targets"] = all(r["met"] for r in rows)
    return rows


def format_assessment(rows: Sequence[dict[str, Any]]) -> str:
    """``PASS``/``MISS`` table of :func:`assess`'s rows."""
    width = max((len(r["key"]) for r in rows), default=10)
    lines = [f"{'target':<{width}}  {'value':>10}  {'bound':>12}  verdict"]
    for r in rows:
        bound = f"{r['op']} {r['bound']:g} {r['unit']}".rstrip()
        lines.append(f"{r['key']:<{width}}  {r['value']:>10.4g}  {bound:>12}  "
                     f"{'PASS' if r['met'] else 'MISS'}")
    n_miss = sum(not r["met"] for r in rows)
    lines.append("all targets met" if not n_miss else f"{n_miss} of {len(rows)} targets missed")
    return "\n".join(lines)
