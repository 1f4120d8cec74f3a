"""Recognition across people on PRECOG's strikes (real data; retargeted, leave-one-subject-out).

Target (issue): whole-segment accuracy >= 0.90 with one proto-symbol per strike class; the
6-frame window accuracy is reported (measured 0.937 / 0.737 with the defaults, see
``docs/precog-eval.md``). The retargeting cache goes to ``tmp_path`` (a cold run:
about 10 s of retargeting, then about 6 s of evaluation).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from mimetic.datasets.dataset import load_dataset, loader_for
from mimetic.evaluation.symbols import evaluate_symbols

STRIKES = {"right_punch", "left_punch", "front_right_kick", "front_left_kick",
           "side_right_kick", "side_left_kick", "back_fist", "elbow_strike"}


def test_precog_cross_subject(dataset, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    root = dataset("precog")
    monkeypatch.setenv("MIMETIC_CACHE", str(tmp_path / "cache"))
    assert loader_for(root) == "precog"
    ds = load_dataset(root)
    assert set(ds.classes) == STRIKES and ds.dim == 20
    assert len(ds) == 350  # 70 recordings x 5 strikes (Seq2_10, Seq4_10 hold no skeleton)
    assert len(set(ds.subjects)) == 12
    assert {q.kind for q in ds.quirks} == {"no_skeleton"}
    r = evaluate_symbols(ds, cv="subject")
    assert r["n_folds"] == 12 and r["n_symbols"] == 8 and r["n_states"] == 12
    assert r["loo_accuracy"] >= 0.90
    assert 0.6 <= r["window_accuracy"] < r["loo_accuracy"]
    assert r["n_windows"] == sum(s.shape[0] - 5 for s in ds.sequences)
    assert sum(map(sum, r["confusion"]["matrix"])) == 350
    assert sorted(f["subject"] for f in r["per_fold"]) == sorted(set(ds.subjects))
    assert min(f["accuracy"] for f in r["per_fold"]) >= 0.7
