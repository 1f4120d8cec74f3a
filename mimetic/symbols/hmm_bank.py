"""HMMBank: score a window against every proto-symbol in one batched computation.

All models' states are stacked into one ``(N*S, D)`` set of Gaussians; the emission
log-densities of a window ``(W, D)`` for all ``N*S`` states are two matrix products
(``(x - o)^2 @ W2 + (x - o) @ W1 + c``, see :func:`mimetic.symbols.hmm_passes.emission_params`),
and the banded log-space forward pass then runs once over the window, vectorised across
``(N, S)``. The cost is linear in the number of symbols ``N``.

Models may have different numbers of states: shorter models are padded with unreachable states
(emission ``-inf``, no transition into them), which changes no likelihood.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np

from mimetic.errors import DataFormatError, NotFittedError
from mimetic.symbols.checks import check_sequences
from mimetic.symbols.hmm import LeftRightHMM
from mimetic.symbols.hmm_passes import (
    BLOCK_BUDGET,
    EXP_CLIP,
    emission_params,
    forward_block,
    log_transitions,
    logsumexp_last,
    padded_blocks,
)

__all__ = ["HMMBank", "START_MODES"]

_RESCALE = 8  # renormalise the forward variables every this many frames
_TINY = 1e-250  # below this, probability-domain mass is treated as underflowed

START_MODES = ("uniform", "occupancy", "fixed")


class HMMBank:
    """A fixed set of fitted :class:`~mimetic.symbols.hmm.LeftRightHMM` scored together.

    Args:
        models: the fitted symbols (same feature dimension ``D``; state counts may differ).
        free_start_mode: start distribution used when ``free_start=True``: ``"uniform"`` over
            each model's states (default), or ``"occupancy"`` (each model's learned
            ``occupancy_``: the fraction of training frames spent in each state).

    Attributes:
        n_symbols: ``N``. dim: ``D``. n_states: ``S_max`` (padded state count).
    """

    def __init__(self, models: Sequence[LeftRightHMM], *, free_start_mode: str = "uniform"):
        models = list(models)
        if not models:
            raise DataFormatError("is empty, expected at least one fitted model", field="models")
        for i, m in enumerate(models):
            if not isinstance(m, LeftRightHMM):
                raise DataFormatError(
                    f"expected a LeftRightHMM, got {type(m).__name__}", field=f"models[{i}]"
                )
            if not m.is_fitted:
                raise NotFittedError(f"models[{i}] is not fitted; fit it before building a bank")
        D = models[0].n_features_in_
        for i, m in enumerate(models):
            if m.n_features_in_ != D:
                raise DataFormatError(
                    f"has {m.n_features_in_} features, expected {D} (same as models[0])",
                    field=f"models[{i}]",
                )
        if free_start_mode not in ("uniform", "occupancy"):
            raise DataFormatError(
                f"must be 'uniform' or 'occupancy', got {free_start_mode!r}",
                field="free_start_mode",
            )
        self.models = models
        self.free_start_mode = free_start_mode
        N = len(models)
        S = max(m.n_states_ for m in models)
        self.n_symbols = N
        self.dim = D
        self.n_states = S
        self.state_counts = np.array([m.n_states_ for m in models], dtype=np.int64)

        means = np.zeros((N, S, D))
        variances = np.ones((N, S, D))
        stay = np.ones((N, S))
        real = np.zeros((N, S), dtype=bool)
        start_free = np.full((N, S), -np.inf)
        start_fixed = np.full((N, S), -np.inf)
        start_fixed[:, 0] = 0.0
        for n, m in enumerate(models):
            s = m.n_states_
            means[n, :s] = m.means_
            variances[n, :s] = m.vars_
            stay[n, :s] = m.stay_
            real[n, :s] = True
            if free_start_mode == "uniform":
                start_free[n, :s] = -np.log(s)
            else:
                with np.errstate(divide="ignore"):
                    start_free[n, :s] = np.log(m.occupancy_ / m.occupancy_.sum())
        log_stay, log_next = log_transitions(stay)
        # no transition into padding: the last real state is absorbing (stay = 1 -> next -inf)
        self.offset = means[real].mean(axis=0)
        W2, W1, c = emission_params(means.reshape(N * S, D), variances.reshape(N * S, D),
                                    self.offset)
        c = c.reshape(N, S)
        c[~real] = -np.inf
        self._W2 = W2
        self._W1 = W1
        self._c = c.reshape(N * S)
        self._log_stay = log_stay
        self._log_next = log_next
        self._start = {True: start_free, False: start_fixed}
        self._p_stay = stay.copy()
        self._p_next = 1.0 - stay[:, :-1]  # a_{j,j+1}, (N, S-1)
        self._p_start = {k: np.exp(v) for k, v in self._start.items()}
        self._W21 = np.ascontiguousarray(np.concatenate([W2, W1], axis=0))  # (2D, N*S)

    # -- emissions ---------------------------------------------------------------------------
    def _window_emissions(self, frames: np.ndarray) -> np.ndarray:
        """Same as :meth:`log_emissions` with one matmul on ``[xc^2, xc]`` (hot path)."""
        F, D = frames.shape
        buf = np.empty((F, 2 * D))
        xc = buf[:, D:]
        np.subtract(frames, self.offset, out=xc)
        np.multiply(xc, xc, out=buf[:, :D])
        out = buf @ self._W21
        out += self._c
        return out

    def _forward_fixed(self, logB: np.ndarray, start: bool) -> np.ndarray:
        """Banded forward pass over ``logB (W, B, N, S)`` (no padding); total loglik ``(B, N)``.

        Fast path in the probability domain: emissions are scaled per (frame, symbol) by their
        maximum over states (each factor <= 1, so nothing overflows; factors below
        ``exp(-700)`` are clipped, which avoids the slow subnormal ``exp`` and changes no
        result that is not flagged below), and folded into the banded transition
        coefficients for all frames at once. Each frame's forward variables are one
        contiguous vector of ``B * N * (S + 1)`` entries (a zero slot before every model's
        states), so the "arrive from the previous state" term is the same vector shifted by
        one: three ufunc calls per frame. The variables are renormalised every ``_RESCALE``
        frames and the scales added back in log space. Rows whose mass underflows (a window
        hundreds of nats away from every path) are recomputed exactly in log space.
        """
        W = logB.shape[0]
        S = logB.shape[-1]
        batch = logB.shape[1:-1]  # (B, N)
        mx = logB.max(axis=-1, keepdims=True)  # (W, B, N, 1)
        eB = logB - mx
        np.maximum(eB, EXP_CLIP, out=eB)
        np.exp(eB, out=eB)
        L = batch[0] * batch[1] * (S + 1)
        if W > 1:
            SE = np.zeros((W - 1,) + batch + (S + 1,))
            NI = np.zeros((W - 1,) + batch + (S + 1,))
            np.multiply(eB[1:], self._p_stay, out=SE[..., 1:])
            np.multiply(eB[1:, ..., 1:], self._p_next, out=NI[..., 2:])
            SE = SE.reshape(W - 1, L)
            NI = NI.reshape(W - 1, L)
        cur = np.zeros(L)
        nxt_buf = np.empty(L)
        tmp = np.empty(L - 1)
        cur3 = cur.reshape(batch + (S + 1,))
        np.multiply(self._p_start[start], eB[0], out=cur3[..., 1:])
        logc = mx[..., 0].sum(axis=0)  # (B, N)
        for t in range(1, W):
            np.multiply(cur, SE[t - 1], out=nxt_buf)
            np.multiply(cur[:-1], NI[t - 1][1:], out=tmp)
            nxt_buf[1:] += tmp
            cur, nxt_buf = nxt_buf, cur
            if t % _RESCALE == 0 and t < W - 1:
                cur3 = cur.reshape(batch + (S + 1,))
                c = cur3.sum(axis=-1, keepdims=True)
                if not (c.min() >= _TINY):
                    return self._forward_log(logB, start)
                cur3 /= c
                logc += np.log(c[..., 0])
        tot = cur.reshape(batch + (S + 1,)).sum(axis=-1)
        if tot.min() >= _TINY:
            out = np.log(tot)
            out += logc
            return out
        bad = ~(tot >= _TINY)
        out = np.log(np.maximum(tot, _TINY)) + logc
        bi, ni = np.nonzero(bad)
        out[bi, ni] = self._forward_log_rows(logB[:, bi, ni], start, ni)
        return out

    def _forward_log(self, logB: np.ndarray, start: bool) -> np.ndarray:
        """Exact log-space forward pass over ``logB (W, B, N, S)`` -> ``(B, N)``."""
        L, _ = forward_block(logB, None, self._start[start], self._log_stay, self._log_next)
        return L

    def _forward_log_rows(self, logB: np.ndarray, start: bool, ni: np.ndarray) -> np.ndarray:
        """Log-space forward pass for selected rows ``logB (W, K, S)`` of symbols ``ni``."""
        L, _ = forward_block(logB, None, self._start[start][ni], self._log_stay[ni],
                             self._log_next[ni])
        return L

    def log_emissions(self, frames: np.ndarray) -> np.ndarray:
        """``(F, N, S)`` log-densities of frames ``(F, D)`` under every state of every model."""
        xc = frames - self.offset
        out = (xc * xc) @ self._W2
        out += xc @ self._W1
        out += self._c
        return out.reshape(frames.shape[0], self.n_symbols, self.n_states)

    # -- scoring -----------------------------------------------------------------------------
    def score(self, window: np.ndarray, *, free_start: bool = True) -> np.ndarray:
        """Per-frame log-likelihood of a window under every symbol [nats/frame].

        Args:
            window: ``(W, D)`` one window, or ``(B, W, D)`` a batch of windows.
            free_start: True: start distribution ``free_start_mode`` (a window cut from the
                middle of a motion); False: start in state 1 (whole motions).

        Returns:
            ``(N,)`` (or ``(B, N)``): ``log P(window | lambda_j) / W``.

        Only the shape is checked here (hot path); values must be finite.
        """
        window = np.asarray(window, dtype=np.float64)
        if window.ndim == 2:
            W, D = window.shape
            if D != self.dim or W == 0:
                raise DataFormatError(
                    f"expected shape (W>=1, {self.dim}), got {window.shape}", field="window"
                )
            logB = self._window_emissions(window).reshape(W, 1, self.n_symbols, self.n_states)
            return self._forward_fixed(logB, free_start)[0] / W
        if window.ndim == 3:
            B, W, D = window.shape
            if D != self.dim or W == 0:
                raise DataFormatError(
                    f"expected shape (B, W>=1, {self.dim}), got {window.shape}", field="window"
                )
            out = np.empty((B, self.n_symbols))
            if B == 0:
                return out
            per = max(1, BLOCK_BUDGET // (W * self.n_symbols * self.n_states))
            for b0 in range(0, B, per):
                chunk = window[b0:b0 + per]
                nb = chunk.shape[0]
                frames = np.ascontiguousarray(chunk.transpose(1, 0, 2)).reshape(W * nb, D)
                logB = self._window_emissions(frames).reshape(W, nb, self.n_symbols,
                                                              self.n_states)
                out[b0:b0 + nb] = self._forward_fixed(logB, free_start) / W
            return out
        raise DataFormatError(
            f"expected (W, {self.dim}) or (B, W, {self.dim}), got shape {window.shape}",
            field="window",
        )

    def score_sequences(
        self, sequences: Sequence[np.ndarray], *, free_start: bool = False,
        per_frame: bool = False,
    ) -> np.ndarray:
        """Log-likelihood of many sequences of any lengths under every symbol.

        Args:
            sequences: ``M`` arrays ``(T_i, D)`` (validated: finite, same ``D``).
            free_start: see :meth:`score` (default False: whole sequences start in state 1).
            per_frame: divide each row by its ``T_i``.

        Returns:
            ``(M, N)`` total (or per-frame) log-likelihoods [nats].
        """
        seqs = check_sequences(sequences, "sequences", dim=self.dim)
        lengths = np.array([s.shape[0] for s in seqs], dtype=np.int64)
        N, S, D = self.n_symbols, self.n_states, self.dim
        out = np.empty((len(seqs), N))
        start = self._start[free_start]
        for idx in padded_blocks(lengths, N * S + D):
            out[idx] = self._forward_rows([seqs[i] for i in idx], lengths[idx], start)
        if per_frame:
            out /= lengths[:, None]
        return out

    def _forward_rows(self, seqs: list[np.ndarray], lengths: np.ndarray,
                      start: np.ndarray) -> np.ndarray:
        """Total log-likelihoods ``(M, N)`` of sequences sorted by descending length.

        Scaled probability-domain pass first; the exact log-space pass if it underflows.
        """
        free = start is self._start[True]
        out = self._forward_rows_scaled(seqs, lengths, self._p_start[free])
        if out is None:
            out = self._forward_rows_log(seqs, lengths, start)
        return out

    def _emission_chunks(
        self, seqs: list[np.ndarray], lengths: np.ndarray
    ) -> Iterator[tuple[int, int, np.ndarray]]:
        """Yield ``(t0, t1, logB (t1-t0, n0, N, S))`` time chunks of bounded size."""
        N, S, D = self.n_symbols, self.n_states, self.dim
        M = len(seqs)
        T = int(lengths[0])
        active = np.searchsorted(-lengths, -np.arange(T + 1), side="left")
        tc = max(1, BLOCK_BUDGET // (M * N * S))
        for t0 in range(0, T, tc):
            t1 = min(T, t0 + tc)
            n0 = int(active[t0])
            X = np.zeros((t1 - t0, n0, D))
            for m in range(n0):
                seg = seqs[m][t0:t1]
                X[: seg.shape[0], m] = seg
            yield t0, t1, self.log_emissions(X.reshape(-1, D)).reshape(t1 - t0, n0, N, S)

    def _forward_rows_scaled(self, seqs: list[np.ndarray], lengths: np.ndarray,
                             p_start: np.ndarray) -> np.ndarray | None:
        """Probability-domain version of :meth:`_forward_rows_log`; None on underflow."""
        N = self.n_symbols
        M = len(seqs)
        T = int(lengths[0])
        active = np.searchsorted(-lengths, -np.arange(T + 1), side="left")
        total = np.empty((M, N))
        logc = np.zeros((M, N))
        stay, nxt = self._p_stay, self._p_next
        cur: np.ndarray | None = None
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            for t0, t1, logB in self._emission_chunks(seqs, lengths):
                mx = logB.max(axis=-1, keepdims=True)
                eB = logB - mx
                np.maximum(eB, EXP_CLIP, out=eB)
                np.exp(eB, out=eB)
                mx = mx[..., 0]
                for t in range(t0, t1):
                    n = int(active[t])
                    k = t - t0
                    if cur is None:
                        cur = p_start * eB[0]
                        logc[:n] += mx[0, :n]
                        continue
                    if n < cur.shape[0]:  # rows that ended at frame t-1
                        tot = cur[n:].sum(axis=-1)
                        if not (tot.min() >= _TINY):
                            return None
                        total[n:cur.shape[0]] = np.log(tot) + logc[n:cur.shape[0]]
                        cur = cur[:n]
                    new = cur * stay
                    new[..., 1:] += cur[..., :-1] * nxt
                    new *= eB[k, :n]
                    logc[:n] += mx[k, :n]
                    if t % _RESCALE == 0:
                        c = new.sum(axis=-1, keepdims=True)
                        if not (c.min() >= _TINY):
                            return None
                        new /= c
                        logc[:n] += np.log(c[..., 0])
                    cur = new
        assert cur is not None
        tot = cur.sum(axis=-1)
        if not (tot.min() >= _TINY):
            return None
        total[: cur.shape[0]] = np.log(tot) + logc[: cur.shape[0]]
        return total

    def _forward_rows_log(self, seqs: list[np.ndarray], lengths: np.ndarray,
                          start: np.ndarray) -> np.ndarray:
        """Exact log-space total log-likelihoods ``(M, N)`` (rows sorted by length).

        Emissions are computed in time chunks so memory stays bounded for long sequences.
        """
        T = int(lengths[0])
        active = np.searchsorted(-lengths, -np.arange(T + 1), side="left")
        total = np.empty((len(seqs), self.n_symbols))
        la = None
        log_stay, log_next = self._log_stay, self._log_next
        for t0, t1, logB in self._emission_chunks(seqs, lengths):
            for t in range(t0, t1):
                n = int(active[t])
                if la is None:
                    la = start + logB[0]
                    continue
                if n < la.shape[0]:  # rows that ended at frame t-1
                    total[n:la.shape[0]] = logsumexp_last(la[n:])
                    la = la[:n]
                new = la + log_stay
                np.logaddexp(new[..., 1:], la[..., :-1] + log_next, out=new[..., 1:])
                new += logB[t - t0, :n]
                la = new
        total[: la.shape[0]] = logsumexp_last(la)
        return total
