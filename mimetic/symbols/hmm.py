"""Left-to-right Gaussian HMMs: the proto-symbols of the mimesis model (paper Appendix A).

A proto-symbol is a continuous HMM whose states are visited left to right: from state ``j`` the
model either stays (``a_jj``) or moves to ``j+1`` (``a_j,j+1 = 1 - a_jj``); the last state is
absorbing; a sequence starts in state 1 (index 0 here). Every other transition and start
probability is a *structural zero* and stays exactly zero through training. The outputs are
Gaussian with diagonal covariance (paper Eq. 8 with the diagonal approximation).

Implementation choices (see ``../shared/design/ARCHITECTURE.md``, "The symbol level (proto-symbol
space), precise choices"); the scaled / log-space forward-backward passes, banded transitions,
matmul emissions and padded batches of the E-step are in :mod:`mimetic.symbols.hmm_passes`.

- **Time-split initialisation** (:mod:`mimetic.symbols.hmm_init`). Each demonstration is split
  evenly in time over the states; the means and variances of those segments start EM (k-means
  breaks left-to-right models).
- **Short sequences.** A sequence shorter than ``n_states`` cannot reach the last states. This
  is *handled*, not an error: such states simply get no posterior mass from that sequence; a
  state that gets no mass from any sequence keeps its initial parameters (the time split maps
  at least one frame of every sequence to every state, so the start is always defined).
  Training never produces NaN.
- **Variance floor.** ``vars_ >= max(min_var, rel_var_floor * var(data))`` per dimension.

The batched scorer for many symbols at once is
:class:`~mimetic.symbols.hmm_bank.HMMBank`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from mimetic.errors import DataFormatError, NotFittedError
from mimetic.symbols.checks import check_sequence, check_sequences
from mimetic.symbols.hmm_init import time_split_init
from mimetic.symbols.hmm_passes import (
    emission_params,
    estep_block,
    forward_block,
    log_transitions,
    pad_block,
    padded_blocks,
)

__all__ = ["LeftRightHMM"]


class LeftRightHMM:
    """Left-to-right Gaussian HMM with diagonal covariance (one proto-symbol).

    Args:
        n_states: number of states ``S``.
        n_iter: maximum number of Baum-Welch iterations.
        tol: stop when the total training log-likelihood improves by less than
            ``tol`` *per training frame* between two iterations [nats/frame].
        min_var: absolute variance floor [data units^2].
        rel_var_floor: relative floor: variances are also kept >= ``rel_var_floor`` times the
            per-dimension variance of all training data (0 disables).

    Learned attributes (after :meth:`fit` or :meth:`from_params`):
        startprob_ (S,): ``[1, 0, ..., 0]``.
        transmat_ (S, S): banded (self and next only; last state absorbing).
        means_ (S, D), vars_ (S, D): Gaussian output parameters.
        occupancy_ (S,): expected fraction of training frames spent in each state.
        loglik_: total log-likelihood of the training data under the final parameters [nats].
        n_iter_: EM iterations performed. history_: total log-likelihood at each E-step.
        n_features_in_: ``D``.
    """

    def __init__(
        self,
        n_states: int = 20,
        *,
        n_iter: int = 20,
        tol: float = 1e-4,
        min_var: float = 1e-4,
        rel_var_floor: float = 0.0,
    ) -> None:
        self.n_states = n_states
        self.n_iter = n_iter
        self.tol = tol
        self.min_var = min_var
        self.rel_var_floor = rel_var_floor

    # -- scikit-learn style helpers ------------------------------------------------------------
    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """Hyper-parameters as a dict (scikit-learn convention)."""
        return {
            "n_states": self.n_states,
            "n_iter": self.n_iter,
            "tol": self.tol,
            "min_var": self.min_var,
            "rel_var_floor": self.rel_var_floor,
        }

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"LeftRightHMM({args})"

    @property
    def is_fitted(self) -> bool:
        """True once the model has parameters."""
        return hasattr(self, "means_")

    def _check_fitted(self) -> None:
        if not self.is_fitted:
            raise NotFittedError(
                "this LeftRightHMM is not fitted yet; call fit(sequences) or from_params() first"
            )

    def _check_hyper(self) -> None:
        if not isinstance(self.n_states, (int, np.integer)) or self.n_states < 1:
            raise DataFormatError(f"must be an int >= 1, got {self.n_states!r}", field="n_states")
        if not isinstance(self.n_iter, (int, np.integer)) or self.n_iter < 0:
            raise DataFormatError(f"must be an int >= 0, got {self.n_iter!r}", field="n_iter")
        if not (self.min_var > 0 and np.isfinite(self.min_var)):
            raise DataFormatError(f"must be > 0, got {self.min_var!r}", field="min_var")
        if not (self.rel_var_floor >= 0 and np.isfinite(self.rel_var_floor)):
            raise DataFormatError(
                f"must be >= 0, got {self.rel_var_floor!r}", field="rel_var_floor"
            )

    # -- construction from parameters ---------------------------------------------------------
    @classmethod
    def from_params(
        cls,
        transmat: np.ndarray,
        means: np.ndarray,
        variances: np.ndarray,
        *,
        occupancy: np.ndarray | None = None,
        **hyper: Any,
    ) -> LeftRightHMM:
        """A fitted model with given parameters.

        Args:
            transmat: ``(S, S)`` left-to-right (only ``a_jj`` and ``a_j,j+1`` may be non-zero,
                rows sum to 1, last row ``[0..0, 1]``); or ``(S,)`` self-transition
                probabilities ``a_jj`` (the last is forced to 1).
            means, variances: ``(S, D)``; variances > 0.
            occupancy: ``(S,)`` state-occupancy distribution (default: expected time in each
                state of a sequence started in state 1, normalised).
            **hyper: hyper-parameters passed to ``__init__``.

        Raises:
            DataFormatError: inconsistent shapes, non-finite values, a non left-to-right
                transition matrix or non-positive variances.
        """
        means = np.array(means, dtype=np.float64)
        variances = np.array(variances, dtype=np.float64)
        if means.ndim != 2 or not np.isfinite(means).all():
            raise DataFormatError("expected a finite (S, D) array", field="means")
        S, D = means.shape
        if variances.shape != (S, D) or not np.isfinite(variances).all():
            raise DataFormatError(f"expected a finite ({S}, {D}) array", field="vars")
        if (variances <= 0).any():
            raise DataFormatError("expected variances > 0", field="vars")
        tm = np.array(transmat, dtype=np.float64)
        if tm.shape == (S,):
            stay = tm.copy()
        elif tm.shape == (S, S):
            stay = np.diag(tm).copy()
            band = np.diag(stay) + np.diag(1.0 - stay[:-1], 1) if S > 1 else np.ones((1, 1))
            if not np.isfinite(tm).all() or np.abs(tm - band).max() > 1e-8:
                raise DataFormatError(
                    "expected a left-to-right matrix (only self and next transitions, rows "
                    "summing to 1, last state absorbing)",
                    field="transmat",
                )
        else:
            raise DataFormatError(f"expected shape ({S}, {S}) or ({S},)", field="transmat")
        if not np.isfinite(stay).all() or (stay < 0).any() or (stay > 1).any():
            raise DataFormatError("self-transition probabilities must be in [0, 1]",
                                  field="transmat")
        stay[-1] = 1.0
        model = cls(n_states=S, **hyper)
        model._set_params(stay, means, variances)
        if occupancy is None:
            occupancy = model._default_occupancy()
        else:
            occupancy = np.array(occupancy, dtype=np.float64)
            if occupancy.shape != (S,) or not np.isfinite(occupancy).all() or (
                occupancy < 0).any() or occupancy.sum() <= 0:
                raise DataFormatError(f"expected ({S},) non-negative, not all zero",
                                      field="occupancy")
            if abs(occupancy.sum() - 1.0) > 1e-12:
                occupancy = occupancy / occupancy.sum()
        model.occupancy_ = occupancy
        model.loglik_ = float("nan")
        model.n_iter_ = 0
        model.history_ = []
        return model

    def _set_params(self, stay: np.ndarray, means: np.ndarray, variances: np.ndarray) -> None:
        S, D = means.shape
        self.stay_ = stay
        self.startprob_ = np.zeros(S)
        self.startprob_[0] = 1.0
        tm = np.diag(stay)
        if S > 1:
            tm[np.arange(S - 1), np.arange(1, S)] = 1.0 - stay[:-1]
        self.transmat_ = tm
        self.means_ = means
        self.vars_ = variances
        self.n_features_in_ = D
        self.n_states_ = S

    def _default_occupancy(self) -> np.ndarray:
        # expected frames in state j: 1/(1-a_jj); the absorbing last state counts as the
        # average of the others (it has no finite duration).
        stay = self.stay_
        S = stay.shape[0]
        dur = 1.0 / np.maximum(1.0 - stay[:-1], 1e-6) if S > 1 else np.ones(0)
        last = dur.mean() if S > 1 else 1.0
        occ = np.concatenate([dur, [last]])
        return occ / occ.sum()

    # -- emissions ------------------------------------------------------------------------------
    def _log_emissions(self, X: np.ndarray) -> np.ndarray:
        """``(T, S)`` log-densities of the frames ``X (T, D)`` under each state."""
        W2, W1, c = emission_params(self.means_, self.vars_, self.means_.mean(axis=0))
        Xc = X - self.means_.mean(axis=0)
        return (Xc * Xc) @ W2 + Xc @ W1 + c

    # -- training ---------------------------------------------------------------------------
    def fit(self, sequences: Sequence[np.ndarray]) -> LeftRightHMM:
        """Baum-Welch on several demonstrations of one motion.

        Args:
            sequences: list of ``(T_i, D)`` arrays (any ``T_i >= 1``; see the module notes
                about sequences shorter than ``n_states``).

        Returns:
            self.

        Raises:
            DataFormatError: empty list, NaN/inf, ragged or mismatched dimensions (names the
                sequence and frame), or invalid hyper-parameters.
        """
        self._check_hyper()
        seqs = check_sequences(sequences, "sequences")
        S = int(self.n_states)
        D = seqs[0].shape[1]
        allX = np.concatenate(seqs, axis=0)
        n_frames = allX.shape[0]
        offset = allX.mean(axis=0)
        floor = np.maximum(self.min_var, self.rel_var_floor * allX.var(axis=0))

        means, variances, stay = time_split_init(seqs, S, offset, floor)

        lengths_all = np.array([s.shape[0] for s in seqs], dtype=np.int64)
        blocks = []
        for idx in padded_blocks(lengths_all, S + D):
            X, lengths = pad_block(seqs, idx, offset)
            T, M = X.shape[:2]
            flat = X.reshape(T * M, D)
            pad = np.arange(T)[:, None] >= lengths[None, :]
            blocks.append((T, M, lengths, flat, flat * flat, pad))
        log_start = np.full(S, -np.inf)
        log_start[0] = 0.0

        history: list[float] = []
        n_done = 0
        for _ in range(int(self.n_iter)):
            log_stay, log_next = log_transitions(stay)
            W2, W1, c = emission_params(means, variances, np.zeros(D))
            g = np.zeros(S)
            sx = np.zeros((S, D))
            sxx = np.zeros((S, D))
            xs = np.zeros(S)
            xn = np.zeros(max(S - 1, 0))
            total = 0.0
            for T, M, lengths, flat, flat2, pad in blocks:
                logB = (flat2 @ W2 + flat @ W1 + c).reshape(T, M, S)
                ll, gamma, bxs, bxn = estep_block(logB, lengths, pad, stay, log_stay,
                                                  log_next, log_start, xi=True)
                total += ll
                gflat = gamma.reshape(T * M, S)
                g += gflat.sum(axis=0)
                sx += gflat.T @ flat
                sxx += gflat.T @ flat2
                xs += bxs
                xn += bxn
            history.append(total)
            n_done += 1
            # M-step (states without posterior mass keep their parameters)
            ok = g > 1e-10
            if ok.any():
                gm = g[ok][:, None]
                means[ok] = sx[ok] / gm
                variances[ok] = np.maximum(sxx[ok] / gm - means[ok] ** 2, floor)
            if S > 1:
                den = xs[:-1] + xn
                okt = den > 1e-300
                stay[:-1][okt] = xs[:-1][okt] / den[okt]
            if len(history) >= 2 and (history[-1] - history[-2]) < self.tol * n_frames:
                break

        self._set_params(stay, means + offset, variances)
        # final pass: log-likelihood and state occupancy under the final parameters
        log_stay, log_next = log_transitions(stay)
        W2, W1, c = emission_params(means, variances, np.zeros(D))
        total = 0.0
        occ = np.zeros(S)
        for T, M, lengths, flat, flat2, pad in blocks:
            logB = (flat2 @ W2 + flat @ W1 + c).reshape(T, M, S)
            ll, gamma, _, _ = estep_block(logB, lengths, pad, stay, log_stay, log_next,
                                          log_start, xi=False)
            total += ll
            occ += gamma.sum(axis=(0, 1))
        self.loglik_ = total
        self.occupancy_ = occ / occ.sum() if occ.sum() > 0 else self._default_occupancy()
        self.n_iter_ = n_done
        self.history_ = history
        return self

    # -- scoring ------------------------------------------------------------------------------
    def score(self, X: np.ndarray, *, free_start: bool = False) -> float:
        """Total log-likelihood ``log P(X | model)`` [nats].

        Args:
            X: ``(T, D)`` observation sequence.
            free_start: False: start in state 1 (whole motions). True: uniform start over all
                states (windows cut from the middle of a motion).

        Raises:
            NotFittedError: before fit. DataFormatError: bad ``X``.
        """
        self._check_fitted()
        X = check_sequence(X, "X", dim=self.n_features_in_)
        S = self.n_states_
        logB = self._log_emissions(X)[:, None, :]
        log_stay, log_next = log_transitions(self.stay_)
        if free_start:
            log_start = np.full(S, -np.log(S))
        else:
            log_start = np.full(S, -np.inf)
            log_start[0] = 0.0
        L, _ = forward_block(logB, None, log_start, log_stay, log_next)
        return float(L[0])

    # -- sampling -----------------------------------------------------------------------------
    def sample_states(self, n_frames: int, rng: np.random.Generator) -> np.ndarray:
        """A state path of ``n_frames`` frames started in state 1 (``(T,)`` int indices)."""
        self._check_fitted()
        S = self.n_states_
        p_leave = np.maximum(1.0 - self.stay_[:-1], 1e-12)
        dur = rng.geometric(p_leave) if S > 1 else np.zeros(0, dtype=np.int64)
        dur = np.minimum(dur, n_frames)
        ends = np.cumsum(dur)
        return np.searchsorted(ends, np.arange(n_frames), side="right").astype(np.int64)

    def sample(self, n_frames: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Draw one sequence.

        Args:
            n_frames: number of frames ``T``.
            rng: the random generator (the only source of randomness).

        Returns:
            ``(X (T, D), states (T,) int)``; the path starts in state 1 and, once the last
            state is reached, stays there.
        """
        self._check_fitted()
        if not isinstance(n_frames, (int, np.integer)) or n_frames < 1:
            raise DataFormatError(f"must be an int >= 1, got {n_frames!r}", field="n_frames")
        states = self.sample_states(int(n_frames), rng)
        noise = rng.standard_normal((int(n_frames), self.n_features_in_))
        X = self.means_[states] + np.sqrt(self.vars_[states]) * noise
        return X, states
