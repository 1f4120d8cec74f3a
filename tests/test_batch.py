"""``python -m mimetic_scenarios.batch``: many seeds as Ray tasks, the table and the verdict."""

from __future__ import annotations

import json
from pathlib import Path

from mimetic_scenarios.batch import main


def test_batch_runs_seeds_on_ray(tmp_path: Path) -> None:
    out = tmp_path / "batch.json"
    rc = main(["guard", "--seeds", "2", "--duration", "0.5", "--jobs", "2",
               "--json", str(out)])
    assert rc == 0
    data = json.loads(out.read_text())
    row = data["table"]["guard"]
    assert row["runs"] == 2 and row["passed"] == 2 and row["falls"] == 0
    assert sorted(r["seed"] for r in data["runs"]) == [0, 1]
    # each seed is its own run: the procedural demonstrations differ
    assert len({r["tracking_rmse_rad"] for r in data["runs"]}) == 2
