"""LeftRightHMM and HMMBank: exactness, training, structure."""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest

from mimetic.errors import DataFormatError, NotFittedError
from mimetic.symbols.hmm import LeftRightHMM
from mimetic.symbols.hmm_bank import HMMBank


def random_model(rng: np.random.Generator, S: int = 5, D: int = 3, *, spread: float = 1.0,
                 var: tuple[float, float] = (0.3, 1.5)) -> LeftRightHMM:
    stay = rng.uniform(0.4, 0.9, S)
    stay[-1] = 1.0
    return LeftRightHMM.from_params(stay, rng.normal(0, spread, (S, D)),
                                    rng.uniform(*var, (S, D)))


def brute_force_loglik(model: LeftRightHMM, X: np.ndarray, start: np.ndarray) -> float:
    """Sum over every state path (S^T of them) of P(path) P(X | path)."""
    S = model.n_states_
    A = model.transmat_
    logb = np.array([[-0.5 * np.sum(np.log(2 * np.pi * model.vars_[j])
                                    + (x - model.means_[j]) ** 2 / model.vars_[j])
                      for j in range(S)] for x in X])
    total = 0.0
    for path in itertools.product(range(S), repeat=X.shape[0]):
        p = start[path[0]] * np.exp(logb[0, path[0]])
        for t in range(1, X.shape[0]):
            p *= A[path[t - 1], path[t]] * np.exp(logb[t, path[t]])
        total += p
    return float(np.log(total))


def hmmlearn_model(model: LeftRightHMM, startprob: np.ndarray):
    hmm = pytest.importorskip("hmmlearn.hmm")
    h = hmm.GaussianHMM(model.n_states_, covariance_type="diag", init_params="", params="")
    h.startprob_ = startprob
    h.transmat_ = model.transmat_.copy()
    h.means_ = model.means_.copy()
    h.covars_ = model.vars_.copy()
    return h


def test_forward_matches_brute_force_enumeration():
    rng = np.random.default_rng(0)
    m = random_model(rng, S=3, D=2)
    X = rng.normal(0, 1, (4, 2))
    fixed = np.array([1.0, 0, 0])
    free = np.full(3, 1 / 3)
    assert m.score(X) == pytest.approx(brute_force_loglik(m, X, fixed), rel=1e-12)
    assert m.score(X, free_start=True) == pytest.approx(brute_force_loglik(m, X, free),
                                                        rel=1e-12)
    # and fixed != free (the test can tell the two apart)
    assert abs(m.score(X) - m.score(X, free_start=True)) > 1e-6


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_loglik_equals_hmmlearn_fixed_and_free_start(seed):
    rng = np.random.default_rng(seed)
    S, D = 8, 6
    m = random_model(rng, S=S, D=D)
    fixed = np.zeros(S)
    fixed[0] = 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        h_fixed = hmmlearn_model(m, fixed)
        h_free = hmmlearn_model(m, np.full(S, 1.0 / S))
        for T in (1, 6, 40):
            X = rng.normal(0, 1.5, (T, D))
            assert m.score(X) == pytest.approx(h_fixed.score(X), rel=1e-8)
            assert m.score(X, free_start=True) == pytest.approx(h_free.score(X), rel=1e-8)


def test_bank_equals_single_model_scores_and_batches():
    rng = np.random.default_rng(4)
    models = [random_model(rng, S=6, D=4) for _ in range(5)]
    models.append(random_model(rng, S=3, D=4))  # different state count (padded in the bank)
    bank = HMMBank(models)
    assert bank.n_symbols == 6 and bank.dim == 4
    wins = rng.normal(0, 1, (7, 6, 4))
    batch = bank.score(wins)
    for b, w in enumerate(wins):
        single = np.array([m.score(w, free_start=True) / 6 for m in models])
        np.testing.assert_allclose(bank.score(w), single, rtol=1e-10)
        np.testing.assert_allclose(batch[b], single, rtol=1e-10)
        fixed = np.array([m.score(w) / 6 for m in models])
        np.testing.assert_allclose(bank.score(w, free_start=False), fixed, rtol=1e-10)
    # sequences of different lengths
    seqs = [rng.normal(0, 1, (n, 4)) for n in (1, 3, 25, 9, 25)]
    tot = bank.score_sequences(seqs)
    ref = np.array([[m.score(x) for m in models] for x in seqs])
    np.testing.assert_allclose(tot, ref, rtol=1e-10)


def test_bank_far_window_underflow_fallback_is_exact():
    rng = np.random.default_rng(5)
    models = [random_model(rng, S=10, D=20, var=(1e-3, 2e-3)) for _ in range(3)]
    bank = HMMBank(models)
    # frames jump between far-apart states: probability-domain mass underflows
    w = np.stack([models[0].means_[0], models[0].means_[9] + 5.0, models[0].means_[0],
                  models[1].means_[5] - 4.0, models[0].means_[9], models[2].means_[0]])
    got = bank.score(w)
    ref = np.array([m.score(w, free_start=True) / 6 for m in models])
    assert np.isfinite(got).all()
    np.testing.assert_allclose(got, ref, rtol=1e-10)
    long = np.concatenate([w] * 5)  # 30 frames: exercises the periodic rescaling
    ref = np.array([m.score(long, free_start=True) / 30 for m in models])
    np.testing.assert_allclose(bank.score(long), ref, rtol=1e-10)
    seqs = [w, long, models[1].sample(9, rng)[0]]
    ref = np.array([[m.score(x) for m in models] for x in seqs])
    np.testing.assert_allclose(bank.score_sequences(seqs), ref, rtol=1e-10)


def test_occupancy_free_start_mode():
    rng = np.random.default_rng(6)
    models = [random_model(rng, S=4, D=2) for _ in range(2)]
    bank = HMMBank(models, free_start_mode="occupancy")
    w = rng.normal(0, 1, (5, 2))
    uni = HMMBank(models).score(w)
    occ = bank.score(w)
    assert np.isfinite(occ).all() and not np.allclose(uni, occ)


def sample_set(model: LeftRightHMM, rng: np.random.Generator, n: int, T: int):
    return [model.sample(T, rng)[0] for _ in range(n)]


def test_structural_zeros_survive_training():
    rng = np.random.default_rng(7)
    true = random_model(rng, S=6, D=3)
    m = LeftRightHMM(6, n_iter=15).fit(sample_set(true, rng, 6, 50))
    A = m.transmat_
    band = np.eye(6, dtype=bool) | np.eye(6, k=1, dtype=bool)
    assert (A[~band] == 0.0).all()
    assert A[-1, -1] == 1.0
    np.testing.assert_allclose(A.sum(axis=1), 1.0)
    assert m.startprob_[0] == 1.0 and (m.startprob_[1:] == 0.0).all()
    assert np.isfinite(m.means_).all() and (m.vars_ >= m.min_var).all()
    assert m.n_iter_ >= 1 and np.isfinite(m.loglik_)
    # EM never decreases the likelihood
    assert all(b >= a - 1e-6 for a, b in itertools.pairwise(m.history_))


def test_sample_then_fit_recovers_model():
    rng = np.random.default_rng(8)
    S, D = 5, 4
    means = np.cumsum(rng.normal(0, 3, (S, D)), axis=0)  # well separated states
    stay = np.array([0.8, 0.85, 0.75, 0.8, 1.0])
    true = LeftRightHMM.from_params(stay, means, np.full((S, D), 0.05))
    # demonstrations end a few frames after reaching the last state (expected 20 frames)
    seqs = sample_set(true, rng, 40, 24)
    m = LeftRightHMM(S, n_iter=30, tol=1e-8).fit(seqs)
    np.testing.assert_allclose(m.means_, means, atol=0.15)
    np.testing.assert_allclose(np.diag(m.transmat_)[:-1], stay[:-1], atol=0.08)
    np.testing.assert_allclose(m.vars_, 0.05, rtol=0.5)


def _fit_both(seqs, S, n_iter=8):
    hmm = pytest.importorskip("hmmlearn.hmm")
    m0 = LeftRightHMM(S, n_iter=0, min_var=1e-10).fit(seqs)
    ours = LeftRightHMM(S, n_iter=n_iter, tol=-np.inf, min_var=1e-10).fit(seqs)
    h = hmm.GaussianHMM(S, "diag", init_params="", params="stmc", n_iter=n_iter, tol=-np.inf,
                        covars_prior=0.0, covars_weight=1, means_weight=0)
    h.startprob_, h.transmat_ = m0.startprob_.copy(), m0.transmat_.copy()
    h.means_, h.covars_ = m0.means_.copy(), m0.vars_.copy()
    X = np.concatenate(seqs)
    lengths = [len(s) for s in seqs]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        h.fit(X, lengths)
        ref = h.score(X, lengths)
    return ours, h, ref


@pytest.mark.parametrize("lengths", [(30, 30, 30, 30, 30), (30, 25, 30, 18, 22, 7)])
def test_fit_matches_hmmlearn_equal_and_ragged_lengths(lengths):
    rng = np.random.default_rng(12)
    true = random_model(rng, S=6, D=3)
    seqs = [true.sample(T, rng)[0] for T in lengths]
    ours, h, ref = _fit_both(seqs, 6)
    assert ours.loglik_ == pytest.approx(ref, rel=1e-8)
    np.testing.assert_allclose(ours.means_, h.means_, atol=1e-6)
    np.testing.assert_allclose(ours.transmat_, h.transmat_, atol=1e-8)


def test_estep_underflow_falls_back_to_exact_log_space(monkeypatch):
    # tight, far-apart states and a frame in the last state's region right after the start:
    # the scaled pass underflows and the block must be redone exactly in log space
    import mimetic.symbols.hmm_passes as H

    rng = np.random.default_rng(13)
    S, D = 5, 20
    means = np.arange(S)[:, None] * np.full((S, D), 3.0)
    m = LeftRightHMM.from_params(np.array([0.7, 0.7, 0.7, 0.7, 1.0]), means,
                                 np.full((S, D), 1e-2))
    X = m.sample(12, rng)[0]
    X[1] = means[-1]
    logB = m.log_emissions(X)[:, None, :]
    log_stay, log_next = H.log_transitions(m.stay_)
    log_start = np.log(np.maximum(m.startprob_, 1e-300))
    log_start[1:] = -np.inf
    lengths = np.array([12])
    pad = np.zeros((12, 1), dtype=bool)
    calls = []
    orig = H._estep_block_log
    monkeypatch.setattr(H, "_estep_block_log", lambda *a, **k: calls.append(1) or orig(*a, **k))
    ll, gamma, xs, xn = H.estep_block(logB, lengths, pad, m.stay_, log_stay, log_next,
                                      log_start, xi=True)
    assert calls, "the underflow fallback was not used"
    assert ll == pytest.approx(m.score(X), rel=1e-12)
    assert np.isfinite(gamma).all() and np.allclose(gamma.sum(axis=-1), 1.0)
    assert np.isfinite(xs).all() and np.isfinite(xn).all()


def test_fit_matches_hmmlearn_same_init():
    hmm = pytest.importorskip("hmmlearn.hmm")
    rng = np.random.default_rng(9)
    true = random_model(rng, S=6, D=3)
    seqs = sample_set(true, rng, 5, 30)
    m0 = LeftRightHMM(6, n_iter=0, min_var=1e-10).fit(seqs)
    ours = LeftRightHMM(6, n_iter=8, tol=-np.inf, min_var=1e-10).fit(seqs)
    h = hmm.GaussianHMM(6, "diag", init_params="", params="stmc", n_iter=8, tol=-np.inf,
                        covars_prior=0.0, covars_weight=1, means_weight=0)
    h.startprob_, h.transmat_ = m0.startprob_.copy(), m0.transmat_.copy()
    h.means_, h.covars_ = m0.means_.copy(), m0.vars_.copy()
    X = np.concatenate(seqs)
    lengths = [len(s) for s in seqs]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        h.fit(X, lengths)
        ref = h.score(X, lengths)
    assert ours.loglik_ == pytest.approx(ref, rel=1e-8)
    np.testing.assert_allclose(ours.means_, h.means_, atol=1e-6)
    np.testing.assert_allclose(ours.transmat_, h.transmat_, atol=1e-8)


def test_sequences_shorter_than_n_states_train_without_nan():
    rng = np.random.default_rng(10)
    true = random_model(rng, S=4, D=3)
    seqs = [true.sample(T, rng)[0] for T in (3, 5, 2, 1)]
    m = LeftRightHMM(10, n_iter=10).fit(seqs)
    for a in (m.means_, m.vars_, m.transmat_, m.occupancy_):
        assert np.isfinite(a).all()
    assert np.isfinite(m.loglik_)
    assert np.isfinite(m.score(seqs[0]))


def test_sample_path_is_left_to_right():
    rng = np.random.default_rng(11)
    m = random_model(rng, S=6, D=2)
    X, q = m.sample(200, rng)
    assert X.shape == (200, 2) and q.shape == (200,)
    assert q[0] == 0 and set(np.diff(q)) <= {0, 1} and q.max() <= 5
    # seeded: same generator state -> same sample
    a = m.sample(30, np.random.default_rng(3))[0]
    b = m.sample(30, np.random.default_rng(3))[0]
    np.testing.assert_array_equal(a, b)


def test_not_fitted_errors():
    m = LeftRightHMM(4)
    with pytest.raises(NotFittedError):
        m.score(np.zeros((3, 2)))
    with pytest.raises(NotFittedError):
        m.sample(3, np.random.default_rng(0))
    with pytest.raises(NotFittedError):
        HMMBank([m])


def test_from_params_rejects_non_left_to_right():
    A = np.full((3, 3), 1 / 3)
    with pytest.raises(DataFormatError, match="left-to-right"):
        LeftRightHMM.from_params(A, np.zeros((3, 2)), np.ones((3, 2)))


# -- a fit never carries NaN or inf on (issue 12) ------------------------------------------------
#: three SBU "exchanging" pairs (both persons' raw joint positions [m], 90-D, the longest 45
#: frames): a 15-state fit on them overflows the scaled E-step (alpha * beta = inf * 0) at the
#: parameters of its 3rd iteration
_SBU_OVERFLOW = ("s01s02/07/002", "s02s06/07/001", "s04s06/07/002")


def _sbu_two_person_positions(root) -> list[np.ndarray]:
    from mimetic.mocap.registry import load_motion

    out = []
    for pid in _SBU_OVERFLOW:
        a, b = (load_motion(root / "Skeletons_Check" / pid / f"skeleton_{k}.mat") for k in "AB")
        out.append(np.hstack([a.positions.reshape(a.n_frames, -1),
                              b.positions.reshape(b.n_frames, -1)]))
    return out


def test_long_two_person_kinect_fit_overflow_is_exact_and_silent(dataset):
    import mimetic.symbols.hmm_passes as H

    seqs = _sbu_two_person_positions(dataset("sbu_kinect_interaction"))
    assert max(len(s) for s in seqs) == 45 and all(np.isfinite(s).all() for s in seqs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any RuntimeWarning fails the test
        m3 = LeftRightHMM(15, n_iter=3).fit(seqs)
        # the block of these sequences at those parameters: the scaled pass overflows
        offset = np.concatenate(seqs).mean(axis=0)
        idx = H.padded_blocks(np.array([len(s) for s in seqs]), 15 + 90)[0]
        X, lengths = H.pad_block(seqs, idx, offset)
        T, M, D = X.shape
        W2, W1, c = H.emission_params(m3.means_, m3.vars_, offset)
        logB = ((X * X).reshape(-1, D) @ W2 + X.reshape(-1, D) @ W1 + c).reshape(T, M, 15)
        pad = np.arange(T)[:, None] >= lengths[None, :]
        eB = np.exp(np.maximum(logB - logB.max(axis=-1, keepdims=True), H.EXP_CLIP))
        eB[pad] = 1.0
        with np.errstate(all="ignore"):
            alpha, beta, _ = H._scaled_fb_full(eB, np.eye(15)[0], m3.stay_, 1 - m3.stay_[:-1])
            assert alpha is not None and not np.isfinite(alpha * beta).all(), \
                "these sequences no longer overflow the scaled pass: pick others"
        log_stay, log_next = H.log_transitions(m3.stay_)
        log_start = np.where(np.arange(15) == 0, 0.0, -np.inf)
        got = H.estep_block(logB, lengths, pad, m3.stay_, log_stay, log_next, log_start, xi=True)
        ref = H._estep_block_log(logB, lengths, pad, log_stay, log_next, log_start, xi=True)
        for g, r in zip(got, ref, strict=True):
            assert np.all(np.isfinite(g))
            np.testing.assert_allclose(g, r, rtol=1e-9, atol=1e-12)
        # and the whole fit: finite, its likelihood that of the exact log-space scorer
        m = LeftRightHMM(15, n_iter=10).fit(seqs)
    for a in (m.means_, m.vars_, m.transmat_, m.occupancy_, m.history_):
        assert np.isfinite(a).all()
    assert np.all(np.diff(m.history_) > -1e-6 * abs(m.history_[-1]))
    assert m.loglik_ == pytest.approx(sum(m.score(s) for s in seqs), rel=1e-12)


@pytest.mark.parametrize("big", [1e200, 1e160])
def test_fit_on_overflowing_data_stops_naming_the_sequence(big):
    rng = np.random.default_rng(21)
    seqs = [rng.normal(0, 1, (20, 3)) for _ in range(3)]
    seqs[1][5, 2] = big
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(DataFormatError, match=r"frame 5 holds a value") as exc:
            LeftRightHMM(4).fit(seqs)
    assert exc.value.field == "sequences[1]"


def test_nonfinite_estep_statistics_stop_the_fit():
    from mimetic.symbols.hmm_finite import check_block, check_params

    idx = np.array([4, 7, 2])
    gamma = np.zeros((5, 3, 2))
    check_block("E-step statistics", [gamma, 0.0], idx, 3)  # finite: no error
    gamma[2, 1, 0] = np.nan
    with pytest.raises(DataFormatError, match=r"iteration 3.*sequences\[7\]") as exc:
        check_block("E-step statistics", [gamma, 0.0], idx, 3)
    assert exc.value.field == "sequences[7]"
    with pytest.raises(DataFormatError, match=r"sequences\[2\], sequences\[4\]"):
        check_block("E-step statistics", [np.zeros((5, 3, 2)), float("inf")], idx, 1)
    with pytest.raises(DataFormatError, match="M-step"):
        check_params(np.zeros((2, 2)), np.array([[1.0, np.inf], [1, 1]]), np.ones(2), 2)
