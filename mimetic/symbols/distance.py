"""Kullback-Leibler pseudo-distance between proto-symbols (paper Sec. III-A, Appendix A).

``D(i||j)`` is the Monte-Carlo estimate of the KL divergence rate between HMMs ``i`` and ``j``:
the mean over sequences ``O`` of symbol ``i`` (its training data, optionally plus sequences
sampled from model ``i``) of ``[log P(O|lambda_i) - log P(O|lambda_j)] / T`` [nats/frame].
Sequences start in state 1 (whole motions). The space uses the symmetric version
``D_ij = (D(i||j) + D(j||i)) / 2`` with a zero diagonal, clipped at 0 (a finite-sample estimate
can come out slightly negative), and MDS works on ``sqrt(D_ij)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mimetic.errors import DataFormatError
from mimetic.symbols.hmm import LeftRightHMM
from mimetic.symbols.hmm_bank import HMMBank

__all__ = ["kl_divergence_matrix", "pseudo_distance", "mds_distance"]


def kl_divergence_matrix(
    models: Sequence[LeftRightHMM],
    sequences_by_symbol: Sequence[Sequence[np.ndarray]],
    *,
    n_samples: int = 0,
    sample_frames: int | None = None,
    rng: np.random.Generator | None = None,
    bank: HMMBank | None = None,
) -> np.ndarray:
    """Asymmetric ``D(i||j)`` [nats/frame] for all pairs, scored with one :class:`HMMBank`.

    Args:
        models: ``N`` fitted symbols.
        sequences_by_symbol: for each symbol ``i``, its sequences ``(T, D)`` (may be empty if
            ``n_samples > 0``).
        n_samples: extra sequences sampled from each model ``i`` and added to its set.
        sample_frames: length of the sampled sequences [frames] (default: the mean length of
            symbol ``i``'s sequences, or ``4 * n_states`` if it has none).
        rng: random generator (required when ``n_samples > 0``).
        bank: a prebuilt bank of ``models`` (optional).

    Returns:
        ``(N, N)`` matrix; the diagonal is 0 by construction.
    """
    models = list(models)
    N = len(models)
    if len(sequences_by_symbol) != N:
        raise DataFormatError(
            f"has {len(sequences_by_symbol)} entries, expected one per model ({N})",
            field="sequences_by_symbol",
        )
    if n_samples > 0 and rng is None:
        raise DataFormatError("an rng is required when n_samples > 0", field="rng")
    bank = bank if bank is not None else HMMBank(models)
    all_seqs: list[np.ndarray] = []
    labels: list[int] = []
    for i, seqs in enumerate(sequences_by_symbol):
        seqs = list(seqs)
        all_seqs.extend(seqs)
        labels.extend([i] * len(seqs))
        if n_samples > 0:
            assert rng is not None
            if sample_frames is not None:
                n_fr = int(sample_frames)
            elif seqs:
                n_fr = int(round(np.mean([len(s) for s in seqs])))
            else:
                n_fr = 4 * models[i].n_states_
            for _ in range(n_samples):
                all_seqs.append(models[i].sample(max(n_fr, 1), rng)[0])
                labels.append(i)
        if labels.count(i) == 0:
            raise DataFormatError(
                "has no sequences (and n_samples == 0)", field=f"sequences_by_symbol[{i}]"
            )
    scores = bank.score_sequences(all_seqs, free_start=False, per_frame=True)  # (M, N)
    lab = np.asarray(labels)
    Dm = np.zeros((N, N))
    for i in range(N):
        rows = scores[lab == i]
        Dm[i] = (rows[:, i:i + 1] - rows).mean(axis=0)
    np.fill_diagonal(Dm, 0.0)
    return Dm


def pseudo_distance(
    models: Sequence[LeftRightHMM],
    sequences_by_symbol: Sequence[Sequence[np.ndarray]],
    **kwargs: object,
) -> np.ndarray:
    """Symmetric KL pseudo-distance ``(D(i||j) + D(j||i)) / 2`` [nats/frame], ``>= 0``.

    Same arguments as :func:`kl_divergence_matrix`. Returns ``(N, N)``, zero diagonal.
    """
    Dm = kl_divergence_matrix(models, sequences_by_symbol, **kwargs)  # type: ignore[arg-type]
    Ds = 0.5 * (Dm + Dm.T)
    np.fill_diagonal(Ds, 0.0)
    return np.maximum(Ds, 0.0)


def mds_distance(pseudo: np.ndarray) -> np.ndarray:
    """Distance used by MDS: ``sqrt(D_ij)`` (units sqrt(nats/frame))."""
    return np.sqrt(np.maximum(np.asarray(pseudo, dtype=np.float64), 0.0))
