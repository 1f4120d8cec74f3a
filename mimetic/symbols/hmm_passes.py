"""Forward-backward kernels of the left-to-right Gaussian HMMs (no validation; shapes documented).

The passes behind :class:`~mimetic.symbols.hmm.LeftRightHMM` (training and scoring) and
:class:`~mimetic.symbols.hmm_bank.HMMBank` (many symbols at once). Implementation choices (see
``../shared/design/ARCHITECTURE.md``, "The symbol level (proto-symbol space), precise choices"):

- **Scaled, with an exact log-space fallback.** The Baum-Welch E-step (:func:`estep_block`)
  runs the scaled (Rabiner) forward-backward in the probability domain: emissions are
  normalised per frame by their best state (``exp`` arguments clipped at :data:`EXP_CLIP`,
  below which ``exp`` takes a slow subnormal path and the factor is negligible), and the
  forward variables are renormalised every few frames. If a scale underflows (a frame hundreds
  of nats away from every reachable state -- this happens with 46-D data and tight variances)
  the block is recomputed exactly on log-probabilities (``np.logaddexp``; impossible states
  carry ``-inf``). Scoring uses the log-space pass (:func:`forward_block`) directly.
- **Banded transitions.** Only the diagonal and the first super-diagonal are stored
  (``log_stay``, ``log_next``, :func:`log_transitions`), so a forward/backward step is O(S)
  per sequence, not O(S^2).
- **Matmul emissions** (:func:`emission_params`). ``log b_j(x) = -1/2 x^2 . p_j + x . (mu_j
  p_j) + c_j`` with the per-state precision ``p_j = 1/var_j`` and constant ``c_j``: two matrix
  products for all frames and all states. Data are centred on a fixed offset first to avoid
  cancellation.
- **Batched Baum-Welch.** Training sequences are padded into ``(T, M, S)`` blocks
  (:func:`padded_blocks`, :func:`pad_block`: grouped by length so padding at most doubles a
  block) and the E-step loops once over time for all of them, three contiguous ufunc calls per
  frame and direction. Padded frames emit with probability 1 in every state, which leaves the
  likelihood and the posteriors of the real frames unchanged; their posteriors are masked out.

Log-likelihoods are in nats.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "LOG_2PI",
    "BLOCK_BUDGET",
    "EXP_CLIP",
    "log_transitions",
    "emission_params",
    "logsumexp_last",
    "forward_block",
    "backward_block",
    "estep_block",
    "padded_blocks",
    "pad_block",
]

LOG_2PI = float(np.log(2.0 * np.pi))

#: Padded-block budget (floats per (T, M, S) array) for the batched E-step and scorer.
BLOCK_BUDGET = 4_000_000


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


#: exp() of arguments below about -708 hits the slow subnormal path (10-20x slower); factors
#: smaller than exp(EXP_CLIP) relative to a frame's best state are negligible and clipped.
EXP_CLIP = -700.0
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
    np.maximum(eB, EXP_CLIP, out=eB)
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
    # The scaled pass can overflow on long, sharply peaked sequences (inf * 0 = NaN): any
    # non-finite statistic sends the whole block to the exact log-space pass, never on.
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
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
    if not (np.isfinite(xs).all() and np.isfinite(xn).all()):
        return _estep_block_log(logB, lengths, pad, log_stay, log_next, log_start, xi=xi)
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



def padded_blocks(lengths: np.ndarray, per_cell: int) -> list[np.ndarray]:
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
            if cnt > 1 and (tmax * cnt > 2 * (real + ln) or tmax * cnt * per_cell > BLOCK_BUDGET):
                break
            real += ln
            end += 1
        blocks.append(order[start:end])
        start = end
    return blocks


def pad_block(seqs: Sequence[np.ndarray], idx: np.ndarray, offset: np.ndarray) -> tuple[
    np.ndarray, np.ndarray
]:
    """``(X (T, M, D) centred and zero-padded, lengths (M,))`` for the sequences ``idx``."""
    lengths = np.array([seqs[i].shape[0] for i in idx], dtype=np.int64)
    D = seqs[idx[0]].shape[1]
    X = np.zeros((int(lengths[0]), len(idx), D))
    for m, i in enumerate(idx):
        X[: lengths[m], m] = seqs[i] - offset
    return X, lengths

