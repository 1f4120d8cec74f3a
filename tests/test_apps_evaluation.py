"""``mimetic eval symbols``: synthetic dataset, exactness of the fast LOO, real mimesis_mdb."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from mimetic.cli.commands import eval_symbols_main as main
from mimetic.datasets.dataset import SequenceDataset, load_dataset
from mimetic.errors import ConfigError
from mimetic.evaluation.perturb import time_warp
from mimetic.evaluation.symbols import (
    evaluate_symbols,
    parse_perturb,
    resample,
    time_normalised_mean,
)

KEYS = {"n_symbols", "loo_accuracy", "window_accuracy", "window_frames", "confusion",
        "mds_stress", "generation_rmse", "cv", "perturb", "n_sequences", "quirks"}


def synthetic(n_per: int = 4, seed: int = 0, subjects: int = 1) -> SequenceDataset:
    """Three sinusoid patterns in 4-D with random speed, phase jitter and noise [rad]."""
    rng = np.random.default_rng(seed)
    seqs, labels, subs, names = [], [], [], []
    base = {"wave": (1.0, 0.0, 0.3), "circle": (0.5, 1.2, -0.2), "nod": (1.5, 2.5, 0.0)}
    for c, (freq, phase, off) in base.items():
        for i in range(n_per):
            T = int(rng.integers(36, 48))
            t = np.linspace(0.0, 1.0, T)[:, None]
            k = np.arange(4)[None, :]
            x = (off + 0.6 * np.sin(2 * np.pi * freq * t + phase + 0.7 * k)
                 + 0.02 * rng.standard_normal((T, 4)))
            seqs.append(x)
            labels.append(c)
            subs.append(f"s{i % subjects}")
            names.append(f"{c}/{c}{i}")
    return SequenceDataset(sequences=seqs, labels=labels, subjects=subs, names=names, dt=0.03)


def test_helpers() -> None:
    x = np.arange(10.0)[:, None] * np.ones((1, 2))
    np.testing.assert_allclose(resample(x, 19)[:, 0], np.linspace(0, 9, 19))
    np.testing.assert_allclose(time_normalised_mean([x, 2 * x[::3]], 4)[:, 0],
                               [0.0, 4.5, 9.0, 13.5])
    rng = np.random.default_rng(3)
    for strength in (0.1, 0.5, 1.5):
        w = time_warp(x, rng, strength)
        assert w.shape[1] == 2 and w.shape[0] >= 2
        assert np.all(np.diff(w[:, 0]) > 0)  # monotone
        assert w[0, 0] == pytest.approx(0.0) and w[-1, 0] == pytest.approx(9.0)
    np.testing.assert_array_equal(time_warp(x, rng, 0.0), x)
    assert parse_perturb(None) is None and parse_perturb("0.05").warp == 0.0
    p = parse_perturb("0.05, 0.2")
    assert (p.noise, p.warp) == (0.05, 0.2)
    for bad in ("a", "1,2,3", "-1", "nan"):
        with pytest.raises(ConfigError):
            parse_perturb(bad)


def test_synthetic_dataset_is_recognised_perfectly() -> None:
    ds = synthetic()
    r = evaluate_symbols(ds, n_states=10, window_frames=6, seed=0)
    assert KEYS <= set(r)
    assert r["n_symbols"] == 3 and r["n_sequences"] == 12 and r["cv"] == "sequence"
    assert r["loo_accuracy"] == 1.0
    assert r["window_accuracy"] == 1.0
    conf = np.asarray(r["confusion"]["matrix"])
    assert r["confusion"]["labels"] == ["circle", "nod", "wave"]
    np.testing.assert_array_equal(conf, np.diag([4, 4, 4]))
    assert r["n_windows"] == sum(s.shape[0] - 5 for s in ds.sequences)
    assert set(r["generation_rmse"]["per_symbol"]) == {"circle", "nod", "wave"}
    # better than the constant pattern at each symbol's mean pose (0.6 rad sinusoids)
    for c, seqs in ds.by_label().items():
        ref = time_normalised_mean(seqs)
        const = float(np.sqrt(np.mean((ref - ref.mean(axis=0)) ** 2)))
        assert 0.0 < r["generation_rmse"]["per_symbol"][c] < const, c
    assert 0.0 < r["generation_rmse"]["demo_spread_mean"] < 0.1
    assert np.isfinite(r["mds_stress"]) and r["mds_stress"] >= 0.0
    assert r["timing_s"]["hmm_fits"] == 3 + 12  # only the held-out class is retrained


def test_fast_loo_equals_refitting_every_symbol() -> None:
    from mimetic.symbols.hmm import LeftRightHMM
    from mimetic.symbols.hmm_bank import HMMBank

    ds = synthetic(n_per=3, seed=5)
    # make it hard enough that some folds can err: heavy perturbation
    pert = parse_perturb("0.3,0.8")
    r = evaluate_symbols(ds, n_states=4, perturb=pert, seed=1)
    from mimetic.evaluation.symbols import perturb_sequence

    classes = list(ds.classes)
    conf = np.zeros((3, 3), dtype=int)
    for i in range(len(ds)):
        models = [LeftRightHMM(4).fit([s for j, s in enumerate(ds.sequences)
                                       if ds.labels[j] == c and j != i]) for c in classes]
        x = perturb_sequence(ds.sequences[i], np.random.default_rng([1, i]), pert)
        pred = int(np.argmax(HMMBank(models).score(x, free_start=False)))
        conf[classes.index(ds.labels[i]), pred] += 1
    np.testing.assert_array_equal(np.asarray(r["confusion"]["matrix"]), conf)


def test_window_scores_match_the_stepwise_recogniser() -> None:
    from mimetic.symbols.recognition import StepwiseRecogniser
    from mimetic.symbols.space import ProtoSymbolSpace

    ds = synthetic(n_per=3)
    space = ProtoSymbolSpace.fit(ds.by_label(), dt=ds.dt, n_states=5,
                                 rng=np.random.default_rng(0))
    rec = StepwiseRecogniser(space, span=6, step=1)
    x = ds.sequences[4]
    for s0 in range(0, x.shape[0] - 6, 5):
        w = x[s0:s0 + 6]
        assert rec.recognise_window(w).best == int(np.argmax(space.bank.score(w,
                                                                              free_start=True)))


def test_subject_cv_and_errors() -> None:
    ds = synthetic(n_per=4, subjects=2)
    r = evaluate_symbols(ds, cv="subject", n_states=5)
    assert r["cv"] == "subject" and r["n_folds"] == 2 and r["loo_accuracy"] == 1.0
    with pytest.raises(ConfigError, match="needs sequences of at least 2 subjects"):
        evaluate_symbols(synthetic(n_per=2), cv="subject", n_states=3)
    with pytest.raises(ConfigError, match="at least 2 classes"):
        evaluate_symbols(ds.subset([0, 1]), n_states=3)


def test_cli_writes_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ds = synthetic(n_per=3)
    root = tmp_path / "data"
    for seq, lab, nm in zip(ds.sequences, ds.labels, ds.names, strict=True):
        (root / lab).mkdir(parents=True, exist_ok=True)
        np.savez(root / f"{nm}.npz", q=seq, dt=np.float64(ds.dt))
    out = tmp_path / "r.json"
    args = argparse.Namespace(data=str(root), json_out=str(out), cv="sequence", states=4,
                              window_frames=6, perturb="0.01,0.1", seed=0)
    assert main(args) == 0
    r = json.loads(out.read_text())
    assert KEYS <= set(r) and r["perturb"] == {"noise": 0.01, "warp": 0.1}
    text = capsys.readouterr().out
    assert "loo_accuracy" in text and "confusion" in text


def test_real_mimesis_targets(dataset) -> None:
    ds = load_dataset(dataset("mimesis_mdb"))
    r = evaluate_symbols(ds, seed=0)
    assert r["n_symbols"] == 7 and r["n_sequences"] == 109
    assert r["loo_accuracy"] == 1.0
    assert r["window_accuracy"] >= 0.99
    assert r["n_windows"] == sum(s.shape[0] - 5 for s in ds.sequences)
    kinds = {q["kind"] for q in r["quirks"]}
    assert {"extra_pose_row", "sampling_time_header", "duplicate", "jump"} <= kinds
