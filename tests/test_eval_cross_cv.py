"""``--cv subject``: leave-one-subject-out folds, per-fold figures, CLI options."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

import mimetic.cli.commands as commands
import mimetic.evaluation.symbols as ev
from mimetic.cli import build_parser
from mimetic.datasets.dataset import SequenceDataset
from mimetic.evaluation.symbols import auto_states, evaluate_symbols, format_report


def multi_subject(n_subjects: int = 3, per: int = 2, seed: int = 0) -> SequenceDataset:
    """Three classes of 2-D trajectories; each subject adds its own offset [rad]."""
    rng = np.random.default_rng(seed)
    seqs, labels, subjects, names = [], [], [], []
    for s in range(n_subjects):
        off = rng.normal(0.0, 0.05, 2)
        for c, (a, b) in enumerate(((1.0, 0.0), (0.0, 1.0), (-1.0, -1.0))):
            for r in range(per):
                T = int(rng.integers(18, 26))
                ph = np.linspace(0.0, 1.0, T)[:, None]
                x = ph * np.array([a, b]) + off + rng.normal(0.0, 0.02, (T, 2))
                seqs.append(x)
                labels.append(f"c{c}")
                subjects.append(f"subj{s}")
                names.append(f"subj{s}/c{c}/{r}")
    return SequenceDataset(sequences=seqs, labels=labels, subjects=subjects, names=names,
                           dt=0.03)


def test_subject_folds_never_train_on_the_held_out_subject(
        monkeypatch: pytest.MonkeyPatch) -> None:
    ds = multi_subject()
    owner = {id(s): subj for s, subj in zip(ds.sequences, ds.subjects, strict=True)}
    trained: list[set[str]] = []
    real_fit = ev._fit_symbol

    def spy(seqs, n_states, n_iter):  # type: ignore[no-untyped-def]
        trained.append({owner[id(s)] for s in seqs})
        return real_fit(seqs, n_states, n_iter)

    scored: list[str] = []
    real_windows = ev._windows

    def spy_windows(x, w):  # type: ignore[no-untyped-def]
        scored.append(owner.get(id(x), "?"))
        return real_windows(x, w)

    monkeypatch.setattr(ev, "_fit_symbol", spy)
    monkeypatch.setattr(ev, "_windows", spy_windows)
    r = evaluate_symbols(ds, cv="subject", n_states=4, n_iter=5)
    # 3 folds x 3 classes, each fitted on the two other subjects only
    assert r["n_folds"] == 3 and r["timing_s"]["hmm_fits"] == 9
    assert len(trained) == 9
    folds = [trained[k:k + 3] for k in range(0, 9, 3)]
    held = [f["subject"] for f in r["per_fold"]]
    assert held == ["subj0", "subj1", "subj2"]
    for subj, fits in zip(held, folds, strict=True):
        for who in fits:
            assert subj not in who and who == {"subj0", "subj1", "subj2"} - {subj}
    # the held-out subject's sequences are the ones scored in its fold
    assert scored == [s for s in ds.subjects if s == "subj0"] + \
        [s for s in ds.subjects if s == "subj1"] + [s for s in ds.subjects if s == "subj2"]
    assert [f["n_sequences"] for f in r["per_fold"]] == [6, 6, 6]
    assert r["loo_accuracy"] == 1.0
    assert np.mean([f["accuracy"] for f in r["per_fold"]]) == pytest.approx(r["loo_accuracy"])
    n_win = sum(f["n_windows"] for f in r["per_fold"])
    assert n_win == r["n_windows"] == sum(s.shape[0] - 5 for s in ds.sequences)
    text = format_report(r, data="synthetic")
    assert "per held-out subject" in text and "subj2" in text


def test_per_fold_reflects_a_bad_subject() -> None:
    ds = multi_subject(seed=1)
    # subject 1 performs class c0 as c1's trajectory: its c0 sequences must fail in its fold
    seqs = list(ds.sequences)
    for i, (lab, subj) in enumerate(zip(ds.labels, ds.subjects, strict=True)):
        if subj == "subj1" and lab == "c0":
            T = seqs[i].shape[0]
            seqs[i] = np.linspace(0.0, 1.0, T)[:, None] * np.array([0.0, 1.0])
    bad = SequenceDataset(sequences=seqs, labels=ds.labels, subjects=ds.subjects,
                          names=ds.names, dt=ds.dt)
    r = evaluate_symbols(bad, cv="subject", n_states=4, n_iter=5)
    acc = {f["subject"]: f["accuracy"] for f in r["per_fold"]}
    assert acc["subj1"] == pytest.approx(4 / 6) and acc["subj0"] == 1.0
    assert r["loo_accuracy"] == pytest.approx(16 / 18)


def test_auto_states() -> None:
    ds = multi_subject()
    med = int(np.median([s.shape[0] for s in ds.sequences]))
    assert auto_states(ds) == med // 3
    long = SequenceDataset(sequences=[np.zeros((90, 1)), np.ones((90, 1))], labels=["a", "b"],
                           subjects=["x", "y"], names=["a", "b"], dt=0.03)
    assert auto_states(long) == 20
    r = evaluate_symbols(ds, cv="subject", n_iter=3)
    assert r["n_states"] == med // 3 and r["n_iter"] == 3


def test_cli_options_reach_loader_and_evaluation(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    args = build_parser().parse_args(["eval", "symbols", "--data", str(tmp_path), "--cv",
                                      "subject", "--no-cache", "--roles", "split",
                                      "--min-frames", "8", "--iter", "4", "--states", "3",
                                      "--json", str(tmp_path / "r.json")])
    seen: dict[str, object] = {}
    ds = multi_subject()

    def fake_load(path, **options):  # type: ignore[no-untyped-def]
        seen.update(options)
        return ds

    monkeypatch.setattr(commands, "load_dataset", fake_load)
    assert commands.eval_symbols_main(args) == 0
    assert seen == {"cache": False, "roles": "split", "min_frames": 8}
    r = json.loads((tmp_path / "r.json").read_text())
    assert r["n_iter"] == 4 and r["n_states"] == 3 and len(r["per_fold"]) == 3
    assert "per held-out subject" in capsys.readouterr().out
    # old-style namespaces (no new options) still work
    old = argparse.Namespace(data=str(tmp_path), json_out=None, cv="sequence", states=3,
                             window_frames=6, perturb=None, seed=0)
    seen.clear()
    assert commands.eval_symbols_main(old) == 0 and seen == {"cache": True}
