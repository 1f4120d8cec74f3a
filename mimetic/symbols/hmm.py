"""Left-to-right Gaussian HMMs: the proto-symbols of the mimesis model (paper Appendix A).

A proto-symbol is a continuous HMM whose states are visited left to right: from state ``j`` the
model either stays (``a_jj``) or moves to ``j+1`` (``a_j,j+1 = 1 - a_jj``); the last state is
absorbing; a sequence starts in state 1 (index 0 here). Every other transition and start
probability is a *structural zero* and stays exactly zero through training. The outputs are
Gaussian with diagonal covariance (paper Eq. 8 with the diagonal approximation).

Implementation choices (see ``ARCHITECTURE.md``, "The symbol level"):

- **Scaled, with an exact log-space fallback.** The Baum-Welch E-step runs the scaled
  (Rabiner) forward-backward in the probability domain: emissions are normalised per frame by
  their best state (``exp`` arguments clipped at -700, below which ``exp`` takes a slow
  subnormal path and the factor is negligible), and the forward variables are renormalised
  every few frames. If a scale underflows (a frame hundreds of nats away from every reachable
  state -- this happens with 46-D data and tight variances) the block is recomputed exactly
  on log-probabilities (``np.logaddexp``; impossible states carry ``-inf``). ``score`` uses
  the log-space pass directly.
- **Banded transitions.** Only the diagonal and the first super-diagonal are stored
  (``log_stay``, ``log_next``), so a forward/backward step is O(S) per sequence, not O(S^2).
- **Matmul emissions.** ``log b_j(x) = -1/2 x^2 . p_j + x . (mu_j p_j) + c_j`` with the
  per-state precision ``p_j = 1/var_j`` and constant ``c_j``: two matrix products for all
  frames and all states. Data are centred on a fixed offset first to avoid cancellation.
- **Batched Baum-Welch.** Training sequences are padded into ``(T, M, S)`` blocks (grouped
  by length so padding at most doubles a block) and the E-step loops once over time for all
  of them, three contiguous ufunc calls per frame and direction. Padded frames emit with
  probability 1 in every state, which leaves the likelihood and the posteriors of the real
  frames unchanged; their posteriors are masked out.
- **Time-split initialisation.** Each demonstration is split evenly in time over the states;
  the means and variances of those segments start EM (k-means breaks left-to-right models).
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

__all__ = [
    "LeftRightHMM",
    "check_sequence",
    "check_sequences",
    "LOG_2PI",
]

LOG_2PI = float(np.log(2.0 * np.pi))

# Padded-block budget (floats per (T, M, S) array) for the batched E-step and scorer.
_BLOCK_BUDGET = 4_000_000


# --------------------------------------------------------------------------------------------
# input validation (boundary only)
# --------------------------------------------------------------------------------------------


def check_sequence(
    X: Any, field: str = "X", *, dim: int | None = None, min_len: int = 1
) -> np.ndarray:
    """Validate one sequence of feature vectors and return it as C-contiguous float64.

    Args:
        X: array-like ``(T, D)``: ``T`` frames of ``D`` features (units of the data: rad for
            joint angles, or proto-space coordinates).
        field: name used in error messages, e.g. ``"sequences[3]"``.
        dim: required ``D``, or None for any.
        min_len: minimum number of frames ``T``.

    Raises:
        DataFormatError: ragged rows, not 2-D, wrong ``D``, too short, NaN or inf (the message
            names ``field`` and the first bad frame).
    """
    try:
        arr = np.asarray(X, dtype=np.float64)
    except (ValueError, TypeError) as exc:
        raise DataFormatError(
            f"not a numeric (T, D) array (ragged rows or non-numbers: {exc})", field=field
        ) from None
    if arr.ndim != 2:
        raise DataFormatError(
            f"expected a 2-D array (T frames, D features), got shape {arr.shape}", field=field
        )
    T, D = arr.shape
    if dim is not None and D != dim:
        raise DataFormatError(f"has {D} features per frame, expected {dim}", field=field)
    if D == 0:
        raise DataFormatError("has 0 features per frame, expected at least 1", field=field)
    if T < min_len:
        what = "is empty" if T == 0 else f"has {T} frames"
        raise DataFormatError(f"{what}, expected at least {min_len} frames", field=field)
    finite = np.isfinite(arr)
    if not finite.all():
        bad = np.argwhere(~finite)[0]
        kind = "NaN" if np.isnan(arr[bad[0], bad[1]]) else "inf"
        raise DataFormatError(
            f"contains {kind} at frame {int(bad[0])} (feature {int(bad[1])}); "
            "expected finite values",
            field=field,
        )
    return np.ascontiguousarray(arr)


def check_sequences(
    sequences: Any, field: str = "sequences", *, dim: int | None = None, min_len: int = 1
) -> list[np.ndarray]:
    """Validate a non-empty list of ``(T_i, D)`` sequences sharing one ``D``.

    Raises:
        DataFormatError: empty list, a bad sequence (see :func:`check_sequence`), or
            sequences with different ``D`` (the message names ``field[i]``).
    """
    if isinstance(sequences, np.ndarray) and sequences.ndim == 2:
        raise DataFormatError(
            "expected a list of (T, D) sequences, got one 2-D array (wrap it in a list)",
            field=field,
        )
    try:
        items = list(sequences)
    except TypeError:
        raise DataFormatError(
            f"expected a list of (T, D) sequences, got {type(sequences).__name__}", field=field
        ) from None
    if not items:
        raise DataFormatError("is empty, expected at least one sequence", field=field)
    out: list[np.ndarray] = []
    for i, s in enumerate(items):
        arr = check_sequence(s, f"{field}[{i}]", dim=dim, min_len=min_len)
        if dim is None:
            dim = arr.shape[1]
        out.append(arr)
    return out


# --------------------------------------------------------------------------------------------
# kernels (no validation; shapes documented)
# --------------------------------------------------------------------------------------------


def log_transitions(stay: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(log a_jj, log a_j,j+1)`` from self-transition probabilities ``stay (..., S)``.

    The last state's ``stay`` must be 1 (absorbing). ``log 0 = -inf`` is exact.
    """
    with np.errstate(divide="ignore"):
        log_stay = np.log(stay)
        log_next = np.log(1.0 - stay[..., :-1])
    return log_stay, log_next


def emission_params(
    means: np.ndarray, variances: np.ndarray, offset: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Matmul form of diagonal-Gaussian log-densities.

    Args:
        means, variances: ``(K, D)`` per state (variances > 0).
        offset: ``(D,)`` subtracted from the data before the products.

    Returns:
        ``(W2 (D, K), W1 (D, K), c (K,))`` such that for centred data ``Xc = X - offset``
        ``log b(X) = (Xc * Xc) @ W2 + Xc @ W1 + c``.
    """
    prec = 1.0 / variances
    mu = means - offset
    W2 = np.ascontiguousarray((-0.5 * prec).T)
    W1 = np.ascontiguousarray((mu * prec).T)
    c = -0.5 * ((mu * mu * prec).sum(axis=1) + np.log(variances).sum(axis=1)
                + means.shape[1] * LOG_2PI)
    return W2, W1, c


def logsumexp_last(a: np.ndarray) -> np.ndarray:
    """``log(sum(exp(a), axis=-1))`` for arrays whose rows have at least one finite entry."""
    m = a.max(axis=-1)
    return np.log(np.exp(a - m[..., None]).sum(axis=-1)) + m


def forward_block(
    logB: np.ndarray,
    lengths: np.ndarray | None,
    log_start: np.ndarray,
    log_stay: np.ndarray,
    log_next: np.ndarray,
    *,
    keep: bool = False,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Banded log-space forward pass over a padded block.

    Args:
        logB: ``(T, M, ..., S)`` emission log-densities, time first; batch axes ``M, ...``.
        lengths: ``(M,)`` frames per batch row, sorted in *descending* order, or None when all
            rows have ``T`` frames.
        log_start, log_stay: broadcastable to ``(M, ..., S)``; ``log_next`` to ``(M, ..., S-1)``.
        keep: also return all forward variables ``(T, M, ..., S)`` (``-inf`` where padded).

    Returns:
        ``(loglik (M, ...), alpha or None)``: total log-likelihood of each row.
    """
    T = logB.shape[0]
    if lengths is not None and int(lengths[-1]) == T:
        lengths = None  # all rows full length: no active-set bookkeeping needed
    if lengths is None:
        if keep:
            alpha = np.empty_like(logB)
            np.add(log_start, logB[0], out=alpha[0])
            for t in range(1, T):
                prev, cur = alpha[t - 1], alpha[t]
                np.add(prev, log_stay, out=cur)
                np.logaddexp(cur[..., 1:], prev[..., :-1] + log_next, out=cur[..., 1:])
                cur += logB[t]
            return logsumexp_last(alpha[T - 1]), alpha
        la = log_start + logB[0]
        for t in range(1, T):
            new = la + log_stay
            np.logaddexp(new[..., 1:], la[..., :-1] + log_next, out=new[..., 1:])
            new += logB[t]
            la = new
        return logsumexp_last(la), None
    alpha = np.full(logB.shape, -np.inf)
    alpha[0] = log_start + logB[0]
    # active[t] = number of rows with length > t (rows sorted by descending length)
    active = np.searchsorted(-lengths, -np.arange(T), side="left")
    ls_full = np.broadcast_to(log_stay, logB.shape[1:])
    ln_full = np.broadcast_to(log_next, logB.shape[1:-1] + (logB.shape[-1] - 1,))
    for t in range(1, T):
        n = active[t]
        prev = alpha[t - 1, :n]
        new = prev + ls_full[:n]
        np.logaddexp(new[..., 1:], prev[..., :-1] + ln_full[:n], out=new[..., 1:])
        new += logB[t, :n]
        alpha[t, :n] = new
    M = logB.shape[1]
    last = alpha[lengths - 1, np.arange(M)]
    return logsumexp_last(last), (alpha if keep else None)


def backward_block(
    logB: np.ndarray,
    lengths: np.ndarray,
    log_stay: np.ndarray,
    log_next: np.ndarray,
) -> np.ndarray:
    """Banded log-space backward pass; rows sorted by descending ``lengths``.

    Returns ``beta (T, M, S)`` with ``beta[T_m - 1, m] = 0`` (and 0 in padding).
    """
    T = logB.shape[0]
    beta = np.zeros(logB.shape)
    if int(lengths[-1]) == T:
        e = np.empty(logB.shape[1:])
        for t in range(T - 2, -1, -1):
            cur = beta[t]
            np.add(logB[t + 1], beta[t + 1], out=e)
            np.add(e, log_stay, out=cur)
            np.logaddexp(cur[..., :-1], e[..., 1:] + log_next, out=cur[..., :-1])
        return beta
    active = np.searchsorted(-lengths, -np.arange(T + 1), side="left")
    for t in range(T - 2, -1, -1):
        n = active[t + 1]  # rows where frame t+1 exists
        if n == 0:
            continue
        e = logB[t + 1, :n] + beta[t + 1, :n]
        new = e + log_stay
        np.logaddexp(new[..., :-1], e[..., 1:] + log_next, out=new[..., :-1])
        beta[t, :n] = new
    return beta


# exp() of arguments below about -708 hits the slow subnormal path (10-20x slower); factors
# smaller than exp(_EXP_CLIP) relative to a frame's best state are negligible and clipped.
_EXP_CLIP = -700.0
# a per-frame scale below this means clipping may have mattered: redo the block in log space
_SCALE_TINY = 1e-280


def estep_block(
    logB: np.ndarray,
    lengths: np.ndarray,
    pad: np.ndarray,
    stay: np.ndarray,
    log_stay: np.ndarray,
    log_next: np.ndarray,
    log_start: np.ndarray,
    *,
    xi: bool,
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """E-step statistics of one padded block (rows sorted by descending length).

    Fast path: the scaled (Rabiner) forward-backward in the probability domain with emissions
    normalised per frame by their best state; exact log-space fallback when a frame's scale
    underflows.

    Args:
        logB: ``(T, M, S)`` emission log-densities (padding values are ignored).
        lengths: ``(M,)`` descending. pad: ``(T, M)`` True on padded frames.
        stay: ``(S,)`` self-transition probabilities (last = 1); log_stay, log_next: logs.
        log_start: ``(S,)``. xi: also return expected transition counts.

    Returns:
        ``(total loglik, gamma (T, M, S) zero on padding, xi_stay (S,), xi_next (S-1,))``.
    """
    T, M, S = logB.shape
    mx = logB.max(axis=-1, keepdims=True)
    eB = logB - mx
    np.maximum(eB, _EXP_CLIP, out=eB)
    np.exp(eB, out=eB)
    # Padded frames emit with probability 1 in every state: the rows of A sum to 1, so the
    # likelihood and the posteriors of the real frames are unchanged (beta = 1 after the
    # end) and every block runs the fast full-length pass; padded posteriors are masked out.
    eB[pad] = 1.0
    nxt = 1.0 - stay[:-1]
    start = np.exp(log_start)
    alpha, beta, c = _scaled_fb_full(eB, start, stay, nxt)
    if alpha is None:
        return _estep_block_log(logB, lengths, pad, log_stay, log_next, log_start, xi=xi)
    total = float(np.log(c).sum() + mx[~pad].sum())
    gamma = alpha * beta
    gamma[pad] = 0.0
    if not np.isfinite(gamma).all():
        return _estep_block_log(logB, lengths, pad, log_stay, log_next, log_start, xi=xi)
    xs = np.zeros(S)
    xn = np.zeros(S - 1)
    if xi and T > 1 and S > 1:
        w = eB[1:] * beta[1:] / c[1:, :, None]  # (T-1, M, S)
        w[pad[1:]] = 0.0
        xs = np.einsum("tms,tms->s", alpha[:-1], w) * stay
        xn = np.einsum("tms,tms->s", alpha[:-1, :, :-1], w[:, :, 1:]) * nxt
    return total, gamma, xs, xn


_RESCALE_EVERY = 8  # lazy renormalisation period of the scaled forward pass [frames]


def _scaled_fb_full(
    eB: np.ndarray, start: np.ndarray, stay: np.ndarray, nxt: np.ndarray
) -> tuple[np.ndarray | None, np.ndarray, np.ndarray]:
    """Scaled forward-backward for a block without padding: ``(alpha, beta, c)``.

    The emission factors are folded into the banded transition coefficients for all frames
    at once (``stay * eB[t]`` and ``a_{j-1,j} * eB[t][j]``). Each frame's variables are one
    contiguous vector of ``M * (S + 1)`` entries (every sequence's ``S`` states plus one zero
    slot, before the states in the forward pass and after them in the backward pass), so
    the banded neighbour term is the same vector shifted by one: a step is three ufunc calls
    on contiguous memory. The forward variables are renormalised every ``_RESCALE_EVERY``
    frames and at the last frame (``c`` is 1 elsewhere); ``gamma = alpha * beta`` and
    ``log P = sum log c + sum max`` hold for any positive scales. ``alpha`` is None when a
    scale underflows or is not finite (the caller then uses the exact log-space path).
    """
    T, M, S = eB.shape
    L = M * (S + 1)
    # forward layout: [0, s_0 .. s_{S-1}] per sequence
    SEf = np.zeros((T, M, S + 1))
    NIf = np.zeros((T, M, S + 1))
    np.multiply(eB, stay, out=SEf[:, :, 1:])
    NIf[:, :, 2:] = eB[:, :, 1:] * nxt
    SEf = SEf.reshape(T, L)
    NIf = NIf.reshape(T, L)
    A = np.zeros((T, L))
    c = np.ones((T, M))
    tmp = np.empty(L - 1)
    rescale = (np.arange(T) % _RESCALE_EVERY == 0)
    rescale[T - 1] = True
    A3 = A.reshape(T, M, S + 1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        np.multiply(start, eB[0], out=A3[0, :, 1:])
        c[0] = A3[0].sum(axis=1)
        A3[0] /= c[0][:, None]
        for t in range(1, T):
            prev = A[t - 1]
            cur = A[t]
            np.multiply(prev, SEf[t], out=cur)
            np.multiply(prev[:-1], NIf[t][1:], out=tmp)
            cur[1:] += tmp
            if rescale[t]:
                ct = A3[t].sum(axis=1)
                c[t] = ct
                A3[t] /= ct[:, None]
        if not (c.min() >= _SCALE_TINY):
            return None, A, c
        # backward layout: [s_0 .. s_{S-1}, 0] per sequence
        SEb = np.zeros((T, M, S + 1))
        NOb = np.zeros((T, M, S + 1))
        np.multiply(eB, stay, out=SEb[:, :, :-1])
        NOb[:, :, :-2] = eB[:, :, 1:] * nxt
        SEb = SEb.reshape(T, L)
        NOb = NOb.reshape(T, L)
        Bm = np.zeros((T, L))
        B3 = Bm.reshape(T, M, S + 1)
        B3[T - 1, :, :-1] = 1.0
        inv_c = 1.0 / c
        for t in range(T - 2, -1, -1):
            nb = Bm[t + 1]
            cur = Bm[t]
            np.multiply(nb, SEb[t + 1], out=cur)
            np.multiply(nb[1:], NOb[t + 1][:-1], out=tmp)
            cur[:-1] += tmp
            if rescale[t + 1]:
                B3[t] *= inv_c[t + 1][:, None]
    return A3[:, :, 1:], B3[:, :, :-1], c


def _estep_block_log(
    logB: np.ndarray,
    lengths: np.ndarray,
    pad: np.ndarray,
    log_stay: np.ndarray,
    log_next: np.ndarray,
    log_start: np.ndarray,
    *,
    xi: bool,
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Exact log-space version of :func:`estep_block` (underflow fallback)."""
    T, M, S = logB.shape
    logB = logB.copy()
    logB[pad] = -np.inf
    L, alpha = forward_block(logB, lengths, log_start, log_stay, log_next, keep=True)
    assert alpha is not None
    beta = backward_block(logB, lengths, log_stay, log_next)
    gamma = np.exp(alpha + beta - L[:, None])
    xs = np.zeros(S)
    xn = np.zeros(S - 1)
    if xi and T > 1 and S > 1:
        e = logB[1:] + beta[1:] - L[:, None]
        xs = np.exp(alpha[:-1] + log_stay + e).sum(axis=(0, 1))
        xn = np.exp(alpha[:-1, :, :-1] + log_next + e[:, :, 1:]).sum(axis=(0, 1))
    return float(L.sum()), gamma, xs, xn


def _time_split_index(T: int, S: int) -> np.ndarray:
    """State index of each frame when ``T`` frames are split evenly over ``S`` states."""
    return (np.arange(T) * S) // T


def _blocks(lengths: np.ndarray, per_cell: int) -> list[np.ndarray]:
    """Group sequence indices (sorted by descending length) into padded blocks.

    A block is closed when padding would more than double its size or exceed the memory
    budget. Returns index arrays into the original order, each sorted by descending length.
    """
    order = np.argsort(-lengths, kind="stable")
    blocks: list[np.ndarray] = []
    start = 0
    while start < len(order):
        tmax = int(lengths[order[start]])
        real = 0
        end = start
        while end < len(order):
            ln = int(lengths[order[end]])
            cnt = end - start + 1
            if cnt > 1 and (tmax * cnt > 2 * (real + ln) or tmax * cnt * per_cell > _BLOCK_BUDGET):
                break
            real += ln
            end += 1
        blocks.append(order[start:end])
        start = end
    return blocks


def _pad_block(seqs: Sequence[np.ndarray], idx: np.ndarray, offset: np.ndarray) -> tuple[
    np.ndarray, np.ndarray
]:
    """``(X (T, M, D) centred and zero-padded, lengths (M,))`` for the sequences ``idx``."""
    lengths = np.array([seqs[i].shape[0] for i in idx], dtype=np.int64)
    D = seqs[idx[0]].shape[1]
    X = np.zeros((int(lengths[0]), len(idx), D))
    for m, i in enumerate(idx):
        X[: lengths[m], m] = seqs[i] - offset
    return X, lengths


# --------------------------------------------------------------------------------------------
# the model
# --------------------------------------------------------------------------------------------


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

        means, variances, stay = self._time_split_init(seqs, offset, floor)

        lengths_all = np.array([s.shape[0] for s in seqs], dtype=np.int64)
        blocks = []
        for idx in _blocks(lengths_all, S + D):
            X, lengths = _pad_block(seqs, idx, offset)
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

    def _time_split_init(
        self, seqs: list[np.ndarray], offset: np.ndarray, floor: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Means/vars from an even time split of every sequence; uniform stay probability.

        Every sequence contributes to every state: a sequence longer than ``S`` frames is cut
        into ``S`` near-equal segments; a shorter one lends frame ``floor(j * T / S)`` to
        state ``j``. ``a_jj = clip(1 - S / mean(T), 0.1, 0.98)`` (mean segment duration).
        """
        S = int(self.n_states)
        D = seqs[0].shape[1]
        cnt = np.zeros(S)
        sx = np.zeros((S, D))
        sxx = np.zeros((S, D))
        for s in seqs:
            T = s.shape[0]
            xc = s - offset
            if T >= S:
                idx = _time_split_index(T, S)
                np.add.at(cnt, idx, 1.0)
                np.add.at(sx, idx, xc)
                np.add.at(sxx, idx, xc * xc)
            else:
                rows = (np.arange(S) * T) // S
                cnt += 1.0
                sx += xc[rows]
                sxx += xc[rows] ** 2
        means = sx / cnt[:, None]
        variances = np.maximum(sxx / cnt[:, None] - means**2, floor)
        mean_len = float(np.mean([s.shape[0] for s in seqs]))
        a = float(np.clip(1.0 - S / mean_len, 0.1, 0.98))
        stay = np.full(S, a)
        stay[-1] = 1.0
        return means, variances, stay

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
