"""Where Baum-Welch starts: the time-split initialisation of a left-to-right HMM.

Each demonstration is split evenly in time over the states; the means and variances of those
segments start EM (k-means breaks left-to-right models). Used by
:meth:`mimetic.symbols.hmm.LeftRightHMM.fit`; see its module notes on short sequences.
"""

from __future__ import annotations

import numpy as np

__all__ = ["time_split_index", "time_split_init"]


def time_split_index(T: int, S: int) -> np.ndarray:
    """State index of each frame when ``T`` frames are split evenly over ``S`` states."""
    return (np.arange(T) * S) // T


def time_split_init(
    seqs: list[np.ndarray], n_states: int, offset: np.ndarray, floor: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Means/vars from an even time split of every sequence; uniform stay probability.

    Every sequence contributes to every state: a sequence longer than ``S`` frames is cut
    into ``S`` near-equal segments; a shorter one lends frame ``floor(j * T / S)`` to
    state ``j``. ``a_jj = clip(1 - S / mean(T), 0.1, 0.98)`` (mean segment duration).

    Args:
        seqs: validated ``(T_i, D)`` training sequences [data units].
        n_states: number of states ``S``.
        offset: ``(D,)`` centring offset subtracted from the data; the means are returned
            centred on it [data units].
        floor: ``(D,)`` variance floor [data units^2].

    Returns:
        ``(means (S, D), variances (S, D), stay (S,))``; the last ``stay`` is 1 (absorbing).
    """
    S = int(n_states)
    D = seqs[0].shape[1]
    cnt = np.zeros(S)
    sx = np.zeros((S, D))
    sxx = np.zeros((S, D))
    for s in seqs:
        T = s.shape[0]
        xc = s - offset
        if T >= S:
            idx = time_split_index(T, S)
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
