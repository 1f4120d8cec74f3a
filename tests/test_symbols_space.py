"""Pseudo-distance, MDS, proto-symbol space, recognition, compensation, generation."""

from __future__ import annotations

import numpy as np
import pytest

from mimetic.symbols.distance import kl_divergence_matrix, pseudo_distance
from mimetic.symbols.generation import MotionGenerator, mean_state_sequence, triple_average
from mimetic.symbols.hmm import LeftRightHMM
from mimetic.symbols.mds import classical_mds, pairwise_distances
from mimetic.symbols.recognition import SparsenessCompensation, StepwiseRecogniser
from mimetic.symbols.space import ProtoSymbolSpace

S, D = 6, 5


def make_model(rng: np.random.Generator, center: np.ndarray, var: float = 0.05) -> LeftRightHMM:
    stay = np.full(S, 0.75)
    stay[-1] = 1.0
    means = center + np.cumsum(rng.normal(0, 0.6, (S, D)), axis=0)
    return LeftRightHMM.from_params(stay, means, np.full((S, D), var))


@pytest.fixture(scope="module")
def truth():
    rng = np.random.default_rng(100)
    centers = rng.normal(0, 2.0, (4, D))
    return [make_model(rng, c) for c in centers]


@pytest.fixture(scope="module")
def space(truth):
    rng = np.random.default_rng(101)
    data = {f"sym{i}": [m.sample(22, rng)[0] for _ in range(6)] for i, m in enumerate(truth)}
    return ProtoSymbolSpace.fit(data, dt=0.03, n_states=S, n_dims=3, n_iter=15)


# -- pseudo-distance ------------------------------------------------------------------------


def test_pseudo_distance_properties(truth):
    rng = np.random.default_rng(1)
    base = truth[0]
    near = LeftRightHMM.from_params(np.diag(base.transmat_), base.means_ + 0.1, base.vars_)
    far = LeftRightHMM.from_params(np.diag(base.transmat_), base.means_ + 1.0, base.vars_)
    models = [base, near, far]
    seqs = [[m.sample(20, rng)[0] for _ in range(5)] for m in models]
    Dm = pseudo_distance(models, seqs)
    assert Dm.shape == (3, 3)
    np.testing.assert_array_equal(Dm, Dm.T)
    np.testing.assert_array_equal(np.diag(Dm), 0.0)
    assert (Dm >= 0).all()
    assert Dm[0, 2] > Dm[0, 1] > 0
    raw = kl_divergence_matrix(models, seqs)
    np.testing.assert_allclose(Dm, np.maximum(0.5 * (raw + raw.T), 0))
    # samples can be added, and are seeded
    a = pseudo_distance(models, seqs, n_samples=2, rng=np.random.default_rng(5))
    b = pseudo_distance(models, seqs, n_samples=2, rng=np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)


# -- MDS --------------------------------------------------------------------------------------


def test_mds_recovers_euclidean_configuration():
    rng = np.random.default_rng(2)
    X = rng.normal(0, 1, (7, 3))
    d = pairwise_distances(X)
    res = classical_mds(d, 3)
    np.testing.assert_allclose(pairwise_distances(res.coords), d, atol=1e-8)
    assert res.stress < 1e-8
    assert res.eigenvalues.shape == (7,)
    assert np.all(np.diff(res.eigenvalues) <= 1e-12)
    assert np.abs(res.eigenvalues[3:]).max() < 1e-8
    # lower dimension: positive stress; extra dimensions are zero
    assert classical_mds(d, 1).stress > 0.05
    assert np.allclose(classical_mds(d, 9).coords[:, 7:], 0.0)


def test_mds_negative_eigenvalues_reported():
    d = np.array([[0, 1, 1, 3.0], [1, 0, 1, 1], [1, 1, 0, 1], [3, 1, 1, 0]])  # not Euclidean
    res = classical_mds(d, 3)
    assert res.eigenvalues.min() < 0
    assert np.isfinite(res.coords).all() and res.stress > 0


# -- space, recognition -------------------------------------------------------------------------


def test_space_fit_and_classify(space, truth):
    rng = np.random.default_rng(3)
    assert space.names == ("sym0", "sym1", "sym2", "sym3")
    assert space.coords.shape == (4, 3) and space.distance.shape == (4, 4)
    assert np.isfinite(space.stress)
    for i, m in enumerate(truth):
        assert space.classify(m.sample(22, rng)[0]) == i


def test_recogniser_ranks_generating_symbol_first(space, truth):
    rng = np.random.default_rng(4)
    rec = StepwiseRecogniser(space, span=0.18, step=0.03)
    assert rec.span_frames == 6 and rec.step_frames == 1
    hits = 0
    trials = 0
    for i, m in enumerate(truth):
        for _ in range(10):
            X = m.sample(22, rng)[0]
            t0 = rng.integers(0, 22 - 6)
            r = rec.recognise_window(X[t0:t0 + 6])
            hits += r.best == i
            trials += 1
            assert r.weights.sum() == pytest.approx(1.0)
            assert np.allclose(r.point, r.weights @ space.coords)
            assert np.allclose(r.cov, r.cov.T) and np.linalg.eigvalsh(r.cov).min() > -1e-12
    assert hits / trials > 0.9


def test_run_over_stream_matches_windows(space, truth):
    rng = np.random.default_rng(5)
    stream = np.concatenate([truth[0].sample(22, rng)[0], truth[3].sample(22, rng)[0]])
    rec = StepwiseRecogniser(space, span=6, step=2)
    tr = rec.run(stream)
    assert len(tr) == (44 - 6) // 2 + 1
    np.testing.assert_allclose(tr.times, (np.arange(len(tr)) * 2 + 5) * 0.03)
    r3 = rec.recognise_window(stream[6:12])
    np.testing.assert_allclose(tr.points[3], r3.point)
    np.testing.assert_allclose(tr.covs[3], r3.cov, atol=1e-12)
    assert tr.best[0] == 0 and tr.best[-1] == 3
    # online push gives the same windows
    rec.reset()
    outs = [rec.push(f) for f in stream[:12]]
    got = [o for o in outs if o is not None]
    assert len(got) == 4
    np.testing.assert_allclose(got[-1].point, r3.point)


def test_compensation_weights_favour_nearest_symbol(space, truth):
    rng = np.random.default_rng(6)
    rec = StepwiseRecogniser(space, span=6, step=1)
    traces = [rec.run(m.sample(22, rng)[0]) for m in truth for _ in range(3)]
    comp = SparsenessCompensation.from_trace(space, traces)
    assert comp.means.shape == (4, 3) and comp.covs.shape == (4, 3, 3)
    for j in range(4):
        w = comp.weights(space.coords[j])
        assert w.sum() == pytest.approx(1.0) and int(np.argmax(w)) == j
    # a symbol with < 2 points falls back to its own coordinate
    only0 = SparsenessCompensation.from_points(space, space.coords[[0, 0]] + 0.01,
                                               np.array([0, 0]))
    np.testing.assert_allclose(only0.means[2], space.coords[2])
    assert np.isfinite(only0.weights(np.full(3, 1e3))).all()  # far point: log space


# -- generation ---------------------------------------------------------------------------------


def test_mean_state_sequence_is_monotone_and_complete(truth):
    q = mean_state_sequence(truth[0], np.random.default_rng(7), 10, align="time")
    assert q[0] == 0 and q[-1] == S - 1 and q.min() >= 0
    assert set(np.diff(q)) <= {-1, 0, 1}  # Eq. 9 may step back as sequences end
    qm = mean_state_sequence(truth[0], np.random.default_rng(7), 10, monotone=True,
                             align="time")
    assert (np.diff(qm) >= 0).all() and (qm >= q).all()


def test_phase_aligned_state_sequence_keeps_expected_duration(truth):
    m = truth[0]
    expected = float(np.sum(1.0 / (1.0 - m.stay_[:-1]))) + 1.0  # mean frames to the end
    rng = np.random.default_rng(3)
    phase = [len(mean_state_sequence(m, rng, 10)) for _ in range(200)]
    time = [len(mean_state_sequence(m, rng, 10, align="time")) for _ in range(200)]
    assert abs(np.mean(phase) / expected - 1.0) < 0.05
    assert np.mean(time) > 1.1 * np.mean(phase)  # Eq. 9 frame by frame: the longest sample
    q = mean_state_sequence(m, rng, 10)
    assert q[0] == 0 and q[-1] == S - 1 and (np.diff(q) >= 0).all()


def test_triple_average_close_to_state_means(truth):
    m = truth[1]
    rng = np.random.default_rng(8)
    out = triple_average(m, rng, n_q=20, n_o=50, n_t=5, n_frames=40)
    assert out.shape == (40, D)
    # the "state means sequence": means along the expected left-to-right path
    q = mean_state_sequence(m, np.random.default_rng(9), 400)
    ref = np.stack([np.interp(np.linspace(0, 1, 40), np.linspace(0, 1, len(q)),
                              m.means_[q][:, d]) for d in range(D)], axis=1)
    spread = np.abs(np.diff(m.means_, axis=0)).mean()
    assert np.abs(out - ref).mean() < 0.5 * spread
    # seeded
    a = triple_average(m, np.random.default_rng(1), n_frames=10)
    b = triple_average(m, np.random.default_rng(1), n_frames=10)
    np.testing.assert_array_equal(a, b)


def test_motion_generator_mixes_patterns(space, truth):
    rng = np.random.default_rng(10)
    rec = StepwiseRecogniser(space, span=6, step=1)
    comp = SparsenessCompensation.from_trace(
        space, [rec.run(m.sample(22, rng)[0]) for m in truth for _ in range(3)])
    gen = MotionGenerator(space, comp, rng=np.random.default_rng(11), n_frames=30)
    assert gen.patterns.shape == (4, 30, D)
    out = gen.generate(space.coords[2])
    w = comp.weights(space.coords[2])
    np.testing.assert_allclose(out, np.tensordot(w, gen.patterns, axes=1))
    assert np.abs(out - gen.patterns[2]).mean() < np.abs(out - gen.patterns[0]).mean()
    assert gen.duration(space.coords[2]) > 0
