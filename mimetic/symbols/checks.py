"""Boundary validation of feature sequences for the symbol level.

:func:`check_sequence` and :func:`check_sequences` turn user input (a ``(T, D)`` array, or a
list of them) into C-contiguous float64 arrays, or raise a
:class:`~mimetic.errors.DataFormatError` naming the field and the first bad frame. They run
once, where data enter the symbol level (:class:`~mimetic.symbols.hmm.LeftRightHMM`,
:class:`~mimetic.symbols.hmm_bank.HMMBank`, the proto-symbol space and the recognisers); the
kernels of :mod:`mimetic.symbols.hmm_passes` assume validated input.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mimetic.errors import DataFormatError

__all__ = ["check_sequence", "check_sequences"]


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
