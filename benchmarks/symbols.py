"""``mimetic bench symbols``: HMM bank scoring, recognition step and Baum-Welch vs hmmlearn.

All measurements in one process, with ``time.perf_counter_ns`` after a warm-up:

(a) scoring one 6-frame window (20-D) against N = 8, 16, 64, 256 random 20-state
    left-to-right symbols with :class:`mimetic.symbols.hmm_bank.HMMBank` (free start), and the
    same with
    hmmlearn: ``GaussianHMM.score`` looped over N models holding identical parameters
    (``startprob_`` uniform = the same free start). The scores are checked to agree.
(b) one full recognition step on N = 16 symbols: bank scores, softmax weights, mu, Sigma and the
    compensated weights of the recognised point (Eq. 1-2, 7).
(c) Baum-Welch: 10 sequences x 80 frames, 20-D, 20 states, sampled from a random
    left-to-right model. Both fits start from the same time-split initialisation and run the
    same number of iterations (``tol=-inf``). Fairness settings for hmmlearn:
    ``init_params=""``, ``params="stmc"``, ``covars_prior=0``, ``covars_weight=1``,
    ``means_weight=0`` (plain maximum likelihood, no prior; hmmlearn's ``min_covar`` only
    affects its own initialisation, which is not used), default ``implementation="log"``
    (the ``"scaling"`` implementation is timed too, for information). Our ``min_var`` is set to
    1e-8 so the floor never binds. ``fit_loglik_rel_diff`` compares the final total
    log-likelihood of the training data under each fitted model.

The machine is shared: treat the numbers as orders of magnitude; the ratios are the point.
"""

from __future__ import annotations

import argparse
import logging
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from mimetic_benchmarks.targets import Target, attach, format_assessment

from mimetic.outputs import write_json
from mimetic.symbols.hmm import LeftRightHMM
from mimetic.symbols.hmm_bank import HMMBank
from mimetic.symbols.recognition import SparsenessCompensation, StepwiseRecogniser
from mimetic.symbols.space import ProtoSymbolSpace

S_STATES = 20
DIM = 20
WINDOW = 6


def random_model(rng: np.random.Generator, S: int = S_STATES, D: int = DIM) -> LeftRightHMM:
    stay = rng.uniform(0.6, 0.9, S)
    stay[-1] = 1.0
    means = np.cumsum(rng.normal(0, 0.5, (S, D)), axis=0)
    return LeftRightHMM.from_params(stay, means, rng.uniform(0.2, 1.0, (S, D)))


def time_us(fn: Callable[[], Any], reps: int, warmup: int) -> np.ndarray:
    for _ in range(warmup):
        fn()
    out = np.empty(reps)
    for i in range(reps):
        t0 = time.perf_counter_ns()
        fn()
        out[i] = (time.perf_counter_ns() - t0) / 1e3
    return out


def hmmlearn_models(models: list[LeftRightHMM]) -> list[Any]:
    from hmmlearn.hmm import GaussianHMM

    out = []
    for m in models:
        h = GaussianHMM(m.n_states_, covariance_type="diag", init_params="", params="")
        h.startprob_ = np.full(m.n_states_, 1.0 / m.n_states_)
        h.transmat_ = m.transmat_.copy()
        h.means_ = m.means_.copy()
        h.covars_ = m.vars_.copy()
        out.append(h)
    return out


def bench_scoring(rng: np.random.Generator, quick: bool) -> dict[str, Any]:
    """Part (a)."""
    res: dict[str, Any] = {"score_us": {}, "score_p99_us": {}, "hmmlearn_score_us": {},
                           "hmmlearn_score_p99_us": {}, "score_speedup": {},
                           "score_max_abs_diff": {}}
    for N in (8, 16, 64, 256):
        models = [random_model(rng) for _ in range(N)]
        bank = HMMBank(models)
        win = models[0].sample(WINDOW, rng)[0] + rng.normal(0, 0.3, (WINDOW, DIM))
        reps = (300 if quick else 3000) if N < 256 else (100 if quick else 1000)
        t = time_us(lambda bank=bank, win=win: bank.score(win), reps, 50)
        hl = hmmlearn_models(models)
        hreps = {8: 20, 16: 20, 64: 5, 256: 2}[N] if quick else {8: 200, 16: 100, 64: 20,
                                                                 256: 5}[N]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            th = time_us(lambda hl=hl, win=win: [h.score(win) for h in hl], hreps, 2)
            ref = np.array([h.score(win) for h in hl]) / WINDOW
        key = str(N)
        res["score_us"][key] = float(np.median(t))
        res["score_p99_us"][key] = float(np.percentile(t, 99))
        res["hmmlearn_score_us"][key] = float(np.median(th))
        res["hmmlearn_score_p99_us"][key] = float(np.percentile(th, 99))
        res["score_speedup"][key] = float(np.median(th) / np.median(t))
        res["score_max_abs_diff"][key] = float(np.abs(bank.score(win) - ref).max())
    return res


def bench_step(rng: np.random.Generator, quick: bool, N: int = 16) -> dict[str, Any]:
    """Part (b): one full recognition step (scores, mu, Sigma, compensated weights)."""
    models = [random_model(rng) for _ in range(N)]
    coords = rng.normal(0, 1, (N, 3))
    space = ProtoSymbolSpace([f"s{i}" for i in range(N)], models, coords,
                             np.zeros((N, N)), np.zeros(N), 0.0, dt=0.03)
    rec = StepwiseRecogniser(space, span=WINDOW, step=1)
    stream = np.concatenate([m.sample(30, rng)[0] for m in models])
    comp = SparsenessCompensation.from_trace(space, rec.run(stream))
    win = stream[40:40 + WINDOW]

    def step() -> None:
        r = rec.recognise_window(win)
        comp.weights(r.point)

    t = time_us(step, 300 if quick else 3000, 50)
    return {"step_us": float(np.median(t)), "step_p99_us": float(np.percentile(t, 99)),
            "step_n_symbols": N}


def bench_fit(rng: np.random.Generator, quick: bool) -> dict[str, Any]:
    """Part (c): Baum-Welch vs hmmlearn from the same initialisation."""
    from hmmlearn.hmm import GaussianHMM

    true = random_model(rng)
    seqs = [true.sample(80, rng)[0] for _ in range(10)]
    X = np.concatenate(seqs)
    lengths = [len(s) for s in seqs]
    n_iter = 10
    init = LeftRightHMM(S_STATES, n_iter=0, min_var=1e-8).fit(seqs)

    def ours() -> LeftRightHMM:
        return LeftRightHMM(S_STATES, n_iter=n_iter, tol=-np.inf, min_var=1e-8).fit(seqs)

    def theirs(impl: str) -> Any:
        h = GaussianHMM(S_STATES, covariance_type="diag", init_params="", params="stmc",
                        n_iter=n_iter, tol=-np.inf, covars_prior=0.0, covars_weight=1,
                        means_weight=0, implementation=impl)
        h.startprob_ = init.startprob_.copy()
        h.transmat_ = init.transmat_.copy()
        h.means_ = init.means_.copy()
        h.covars_ = init.vars_.copy()
        return h.fit(X, lengths)

    reps = 2 if quick else 5
    hl_logger = logging.getLogger("hmmlearn")
    old_level = hl_logger.level
    hl_logger.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t_ours = time_us(ours, reps, 1)
            t_hl = time_us(lambda: theirs("log"), reps, 1)
            t_hls = time_us(lambda: theirs("scaling"), reps, 1)
            m = ours()
            h = theirs("log")
            ll_hl = float(h.score(X, lengths))
    finally:
        hl_logger.setLevel(old_level)
    ll_ours = float(m.loglik_)
    return {
        "fit_ms": float(np.median(t_ours) / 1e3),
        "hmmlearn_fit_ms": float(np.median(t_hl) / 1e3),
        "hmmlearn_scaling_fit_ms": float(np.median(t_hls) / 1e3),
        "fit_speedup": float(np.median(t_hl) / np.median(t_ours)),
        "fit_speedup_vs_scaling": float(np.median(t_hls) / np.median(t_ours)),
        "fit_loglik": ll_ours,
        "hmmlearn_fit_loglik": ll_hl,
        "fit_loglik_rel_diff": float(abs(ll_ours - ll_hl) / abs(ll_hl)),
        "fit_setup": {"n_sequences": 10, "frames": 80, "dim": DIM, "n_states": S_STATES,
                      "n_iter": n_iter},
    }


TARGETS = (
    Target("score_speedup.16", ">=", 10.0, "x", "bank vs hmmlearn's per-model loop, 16 symbols"),
    Target("score_us.256", "<=", 3000.0, "us", "256 symbols scored well inside the 30 ms "
           "decision period"),
    Target("step_us", "<=", 1000.0, "us", "a recognition step uses < 1/30 of the 30 ms period"),
    Target("fit_speedup", ">=", 1.0, "x", "Baum-Welch no slower than hmmlearn (log)"),
    Target("score_max_abs_diff.16", "<=", 1e-6, "", "the same scores as hmmlearn"),
    Target("fit_loglik_rel_diff", "<=", 1e-6, "", "the same fitted likelihood as hmmlearn"),
)


def run(quick: bool = False, seed: int = 0) -> dict[str, Any]:
    """Run all parts and return the result dict (JSON-ready)."""
    rng = np.random.default_rng(seed)
    out: dict[str, Any] = {"quick": bool(quick), "window_frames": WINDOW, "dim": DIM,
                           "n_states": S_STATES}
    out.update(bench_scoring(rng, quick))
    out.update(bench_step(rng, quick))
    out.update(bench_fit(rng, quick))
    attach(out, TARGETS)
    return out


def format_table(r: dict[str, Any]) -> str:
    """Readable summary of :func:`run`'s result."""
    lines = [f"HMM bank: one {r['window_frames']}-frame window, {r['dim']}-D, "
             f"{r['n_states']} states per symbol",
             f"{'N':>5} {'bank med':>10} {'bank p99':>10} {'hmmlearn':>11} {'speedup':>8} "
             f"{'max|diff|':>10}"]
    for k in r["score_us"]:
        lines.append(f"{k:>5} {r['score_us'][k]:>8.1f}us {r['score_p99_us'][k]:>8.1f}us "
                     f"{r['hmmlearn_score_us'][k]:>9.1f}us {r['score_speedup'][k]:>7.1f}x "
                     f"{r['score_max_abs_diff'][k]:>10.1e}")
    lines.append(f"recognition step (N={r['step_n_symbols']}: scores, mu, Sigma, compensated "
                 f"weights): median {r['step_us']:.1f} us, p99 {r['step_p99_us']:.1f} us")
    fs = r["fit_setup"]
    lines.append(f"Baum-Welch ({fs['n_sequences']} x {fs['frames']} frames, {fs['dim']}-D, "
                 f"{fs['n_states']} states, {fs['n_iter']} iterations): ours "
                 f"{r['fit_ms']:.1f} ms, hmmlearn {r['hmmlearn_fit_ms']:.1f} ms (log), "
                 f"{r['hmmlearn_scaling_fit_ms']:.1f} ms (scaling)")
    lines.append(f"fit_speedup {r['fit_speedup']:.2f}x (vs scaling "
                 f"{r['fit_speedup_vs_scaling']:.2f}x), fit_loglik_rel_diff "
                 f"{r['fit_loglik_rel_diff']:.2e}")
    if "targets" in r:
        lines.append(format_assessment(r["targets"]))
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    """Entry point of ``mimetic bench symbols [--json OUT] [--quick]``."""
    quick = bool(getattr(args, "quick", False))
    try:
        import hmmlearn  # noqa: F401
    except ImportError:
        print("mimetic bench symbols: hmmlearn (the reference) is not installed; "
              "install it with: pip install 'mimetic[bench]'")
        return 2
    result = run(quick=quick, seed=int(getattr(args, "seed", 0) or 0))
    print(format_table(result))
    out = getattr(args, "json_out", None)
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        write_json(out, result)
        print(f"wrote {out}")
    return 0
