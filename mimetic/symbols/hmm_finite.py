"""Baum-Welch never carries NaN or inf on: the checks of :meth:`LeftRightHMM.fit`.

The E-step itself cannot produce NaN from finite emissions: the scaled pass falls back to the
exact log-space pass whenever a scale underflows or a statistic is not finite
(:func:`mimetic.symbols.hmm_passes.estep_block`), without warnings. What remains are data so
large that the Gaussian terms overflow (``(x - mu)^2 / var`` beyond the float range): the fit
would then go on with ``inf`` emissions, NaN posteriors and NaN parameters. These checks stop
it instead, with a :class:`~mimetic.errors.DataFormatError` that names the training sequence
(``sequences[i]``, as passed to ``fit``), the frame where one is known, and the iteration.
They run under ``np.errstate`` so nothing is printed as a ``RuntimeWarning`` first.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mimetic.errors import DataFormatError

__all__ = ["centre_and_floor", "check_block", "check_params"]


def _locate(seqs: Sequence[np.ndarray], bad_rows: np.ndarray) -> tuple[int, int]:
    """``(sequence index, frame)`` of the first True entry of ``bad_rows`` (concatenated
    frames of ``seqs``)."""
    k = int(np.flatnonzero(bad_rows)[0])
    ends = np.cumsum([s.shape[0] for s in seqs])
    i = int(np.searchsorted(ends, k, side="right"))
    return i, k - (int(ends[i - 1]) if i else 0)


def centre_and_floor(
    seqs: Sequence[np.ndarray], min_var: float, rel_var_floor: float
) -> tuple[np.ndarray, np.ndarray]:
    """Centring offset ``(D,)`` (the data mean) and variance floor ``(D,)`` of a fit.

    Raises:
        DataFormatError: a value so far from the mean that its squared deviation over the
            variance floor is not a finite float (names the sequence and frame).
    """
    allX = np.concatenate(seqs, axis=0)
    with np.errstate(over="ignore", invalid="ignore"):
        offset = allX.mean(axis=0)
        sq = (allX - offset) ** 2
        var = sq.mean(axis=0)
        floor = np.maximum(min_var, rel_var_floor * var)
        z = sq / floor
    if np.isfinite(z).all() and np.isfinite(var).all():
        return offset, floor
    # the culprit is the largest value (it also drags the mean, so every frame may overflow)
    bad = np.zeros(allX.shape[0], dtype=bool)
    bad[int(np.argmax(np.abs(allX).max(axis=1)))] = True
    i, t = _locate(seqs, bad)
    big = float(np.max(np.abs(seqs[i][t])))
    raise DataFormatError(f"frame {t} holds a value of magnitude {big:.3g}: its squared "
                          "deviation from the data mean overflows the Gaussian densities; "
                          "expected data in sensible units", field=f"sequences[{i}]")


def check_block(
    what: str, arrays: Sequence[np.ndarray | float], idx: np.ndarray, iteration: int
) -> None:
    """Stop the fit if any of ``arrays`` (statistics of one padded block of the sequences
    ``idx``, batch axis 1 where there is one) is not finite.

    Raises:
        DataFormatError: naming the first sequence of the block with a non-finite entry (all
            of the block's sequences when the entry has no batch axis) and the iteration.
    """
    rows: list[int] = []
    for a in arrays:
        arr = np.asarray(a, dtype=np.float64)
        if np.isfinite(arr).all():
            continue
        if arr.ndim >= 2 and arr.shape[1] == len(idx):
            bad = ~np.isfinite(arr).reshape(arr.shape[0], len(idx), -1).all(axis=(0, 2))
            rows = [int(idx[m]) for m in np.flatnonzero(bad)]
        else:
            rows = sorted(int(i) for i in idx)
        break
    else:
        return
    names = ", ".join(f"sequences[{i}]" for i in rows[:5]) + (" ..." if len(rows) > 5 else "")
    raise DataFormatError(f"Baum-Welch iteration {iteration}: the {what} are not finite "
                          f"(NaN or inf) for {names}; the fit stops instead of carrying them on",
                          field=f"sequences[{rows[0]}]")


def check_params(means: np.ndarray, variances: np.ndarray, stay: np.ndarray,
                 iteration: int) -> None:
    """Stop the fit if the M-step gave non-finite parameters.

    Raises:
        DataFormatError: naming the parameter and the iteration.
    """
    for name, a in (("means", means), ("vars", variances), ("transmat", stay)):
        if not np.isfinite(a).all():
            raise DataFormatError(f"Baum-Welch iteration {iteration}: the M-step gave "
                                  "non-finite parameters; the fit stops", field=name)
