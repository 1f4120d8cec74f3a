"""Expectations of a scenario (its ``expect:`` block) checked on a run's metrics.

Placeholder interface (issue 8 builds the block): :func:`evaluate_expectations` returns one
message per broken expectation, naming the metric, the bound and the value.
"""

from __future__ import annotations

from typing import Any

__all__ = ["evaluate_expectations"]


def evaluate_expectations(spec: Any, metrics: dict[str, Any]) -> list[str]:
    """Messages of the expectations of ``spec`` that ``metrics`` break (empty: all hold)."""
    return []
