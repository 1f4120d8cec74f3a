"""Benchmark targets: every figure is flagged as meeting or missing its bound."""

from __future__ import annotations

import math

from mimetic_benchmarks.targets import Target, assess, attach, format_assessment


def test_pass_miss_and_missing_figures() -> None:
    result = {"a": {"median": 0.2}, "rtf": 4.0}
    targets = [Target("a.median", "<=", 0.3, "ms"), Target("rtf", ">=", 5.0, "x"),
               Target("absent.key", "<=", 1.0)]
    rows = assess(result, targets)
    assert [r["met"] for r in rows] == [True, False, False]
    assert math.isnan(rows[2]["value"])
    attach(result, targets)
    assert result["meets_targets"] is False
    text = format_assessment(rows)
    assert text.count("PASS") == 1 and text.count("MISS") == 2
    assert "2 of 3 targets missed" in text


def test_all_met() -> None:
    result = {"x": 1.0}
    attach(result, [Target("x", ">=", 1.0)])
    assert result["meets_targets"] is True
    assert "all targets met" in format_assessment(result["targets"])
