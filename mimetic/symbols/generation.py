"""Motion generation from proto-symbols (paper Sec. III-D, Eq. 6-7, Appendix B).

Triple averaging (Appendix B), with 0-based states here (the paper's state 1 is index 0):

1. sample a state sequence from the transition matrix ``A``, starting in the first state; it
   ends when it reaches the last state ``n`` (the paper: if ``s_k = n`` then
   ``s_{k+1} = null``), so the last state emits one frame;
2. repeat ``n_q`` times and average into the mean state sequence
   ``s_k = int(mean of the non-null s_ki)`` (Eq. 9); by default the samples are averaged at
   equal *phase* over their mean length (``align="phase"``), ``align="time"`` is Eq. 9 frame
   by frame (its length is the longest sample's; see :func:`mean_state_sequence`);
3. sample outputs from ``B`` (the Gaussians) along the mean state sequence;
4. repeat step 3 ``n_o`` times and average;
5. repeat steps 1-4 ``n_t`` times and average. The ``n_t`` results have different lengths:
   each is resampled on normalised time ``[0, 1]`` (linear interpolation) to a common length
   (``n_frames`` if given, else the rounded mean length) before averaging.

``MotionGenerator`` generates every symbol's pattern once (cached), resamples them all to
``n_frames`` on normalised time (phase alignment: frame ``i`` of every pattern is the same
phase ``i / (n_frames - 1)``), and mixes them with the Eq. 7 weights of the sparseness
compensation: ``o(x) = sum_k w_k(x) o_k`` (Eq. 6).
"""

from __future__ import annotations

import numpy as np

from mimetic.errors import DataFormatError
from mimetic.symbols.hmm import LeftRightHMM
from mimetic.symbols.recognition import SparsenessCompensation
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = ["mean_state_sequence", "triple_average", "resample", "MotionGenerator"]

_MAX_STATE_FRAMES = 10_000  # cap on a sampled stay in one state [frames]


def resample(X: np.ndarray, n_frames: int) -> np.ndarray:
    """Linear resampling of ``X (T, D)`` to ``n_frames`` frames on normalised time."""
    X = np.asarray(X, dtype=np.float64)
    T = X.shape[0]
    if T == n_frames:
        return X.copy()
    if T == 1:
        return np.repeat(X, n_frames, axis=0)
    src = np.linspace(0.0, 1.0, T)
    dst = np.linspace(0.0, 1.0, n_frames) if n_frames > 1 else np.zeros(1)
    i = np.clip(np.searchsorted(src, dst, side="right") - 1, 0, T - 2)
    f = ((dst - src[i]) / (src[i + 1] - src[i]))[:, None]
    return X[i] * (1.0 - f) + X[i + 1] * f


def mean_state_sequence(model: LeftRightHMM, rng: np.random.Generator, n_q: int, *,
                        monotone: bool = False, align: str = "phase") -> np.ndarray:
    """Steps 1-2: average ``n_q`` sampled state sequences (Eq. 9) -> ``(L,)`` int states.

    ``align="time"`` is Eq. 9 as written: frame ``k`` of every sampled sequence is averaged,
    over the *non-null* entries; the mean is as long as the *longest* sample, and near its end
    only the slowest samples remain, so the last states are stretched (the pattern comes out
    1.3-1.5x longer than the demonstrations) and the mean can step back by one state.
    ``align="phase"`` (default; our choice, the paper leaves alignment open) first maps every
    sampled sequence onto normalised time and averages at equal phase over the *mean* length,
    which keeps the demonstrations' timing. ``monotone=True`` applies a running maximum.
    """
    if align not in ("time", "phase"):
        raise DataFormatError(f"must be 'time' or 'phase', got {align!r}", field="align")
    S = model.n_states_
    if S == 1:
        return np.zeros(1, dtype=np.int64)
    p_leave = np.maximum(1.0 - model.stay_[:-1], 1.0 / _MAX_STATE_FRAMES)
    dur = np.minimum(rng.geometric(p_leave, size=(n_q, S - 1)), _MAX_STATE_FRAMES)
    ends = np.cumsum(dur, axis=1)  # frame index where each state's stay ends
    lengths = ends[:, -1] + 1  # + one frame in the last state
    if align == "phase":
        L = max(int(round(float(lengths.mean()))), 1)
        u = np.linspace(0.0, 1.0, L)
        k = np.rint(u[None, :] * (lengths[:, None] - 1))  # (n_q, L) frame of each sample
        states = (k[:, :, None] >= ends[:, None, :]).sum(axis=2).astype(np.float64)
        q = np.floor(states.mean(axis=0) + 1e-9).astype(np.int64)
        return np.maximum.accumulate(q) if monotone else q
    L = int(lengths.max())
    k = np.arange(L)
    # state of sequence i at frame k = number of stays ended by k
    states = (k[None, :, None] >= ends[:, None, :]).sum(axis=2).astype(np.float64)  # (n_q, L)
    valid = k[None, :] < lengths[:, None]
    cnt = valid.sum(axis=0)
    mean = np.where(valid, states, 0.0).sum(axis=0) / cnt
    q = np.floor(mean + 1e-9).astype(np.int64)
    return np.maximum.accumulate(q) if monotone else q


def triple_average(
    model: LeftRightHMM,
    rng: np.random.Generator,
    *,
    n_q: int = 10,
    n_o: int = 10,
    n_t: int = 3,
    n_frames: int | None = None,
    monotone: bool = False,
    align: str = "phase",
) -> np.ndarray:
    """Generate a symbol's motion pattern by triple averaging (Appendix B).

    Args:
        model: a fitted :class:`LeftRightHMM`.
        rng: random generator (the only randomness).
        n_q: state sequences averaged per repetition. n_o: output samples averaged.
        n_t: outer repetitions averaged.
        n_frames: output length [frames] (default: the rounded mean natural length).
        monotone, align: see :func:`mean_state_sequence` (``align="time"`` is Eq. 9 as
            written; the default ``"phase"`` averages the samples at equal phase).

    Returns:
        ``(T, D)`` pattern (units of the training data).
    """
    model._check_fitted()
    for name, v in (("n_q", n_q), ("n_o", n_o), ("n_t", n_t)):
        if not isinstance(v, (int, np.integer)) or v < 1:
            raise DataFormatError(f"must be an int >= 1, got {v!r}", field=name)
    if n_frames is not None and (not isinstance(n_frames, (int, np.integer)) or n_frames < 1):
        raise DataFormatError(f"must be an int >= 1 or None, got {n_frames!r}",
                              field="n_frames")
    outs = []
    for _ in range(int(n_t)):
        q = mean_state_sequence(model, rng, int(n_q), monotone=monotone, align=align)
        mu = model.means_[q]
        sd = np.sqrt(model.vars_[q])
        noise = rng.standard_normal((int(n_o),) + mu.shape).mean(axis=0)
        outs.append(mu + sd * noise)
    T = int(n_frames) if n_frames is not None else int(round(np.mean([o.shape[0] for o in outs])))
    return np.mean([resample(o, T) for o in outs], axis=0)


class MotionGenerator:
    """Generate motion for a point of the proto-symbol space (Eq. 6-7).

    Args:
        space: the proto-symbol space.
        compensation: its :class:`SparsenessCompensation` (gives the weights ``w_k(x)``).
        rng: random generator for the triple averaging.
        n_frames: common length of all patterns [frames] (phase-aligned on normalised time).
        n_q, n_o, n_t: triple-averaging counts (see :func:`triple_average`).
        patterns, natural_frames: previously generated ``(N, n_frames, D)`` patterns and
            their natural lengths ``(N,)`` [frames] (a saved model); given, nothing is
            sampled.

    Attributes:
        patterns: ``(N, n_frames, D)`` cached symbol patterns.
        natural_frames: ``(N,)`` each pattern's mean natural length [frames] before resampling.
    """

    def __init__(
        self,
        space: ProtoSymbolSpace,
        compensation: SparsenessCompensation,
        *,
        rng: np.random.Generator,
        n_frames: int = 60,
        n_q: int = 10,
        n_o: int = 10,
        n_t: int = 3,
        patterns: np.ndarray | None = None,
        natural_frames: np.ndarray | None = None,
    ) -> None:
        if compensation.n_symbols != space.n_symbols:
            raise DataFormatError(
                f"has {compensation.n_symbols} symbols, the space has {space.n_symbols}",
                field="compensation",
            )
        if not isinstance(n_frames, (int, np.integer)) or n_frames < 2:
            raise DataFormatError(f"must be an int >= 2, got {n_frames!r}", field="n_frames")
        self.space = space
        self.compensation = compensation
        self.rng = rng
        self.n_frames = int(n_frames)
        self.n_q, self.n_o, self.n_t = n_q, n_o, n_t
        if patterns is None:
            pats = []
            natural = []
            for m in space.models:
                p = triple_average(m, rng, n_q=n_q, n_o=n_o, n_t=n_t)
                natural.append(p.shape[0])
                pats.append(resample(p, self.n_frames))
            patterns, natural_frames = np.stack(pats), np.asarray(natural)
        self.patterns = np.asarray(patterns, dtype=np.float64)
        self.natural_frames = np.asarray(natural_frames, dtype=np.int64)
        want = (space.n_symbols, self.n_frames, space.dim)
        if self.patterns.shape != want or self.natural_frames.shape != (space.n_symbols,) or (
            not np.isfinite(self.patterns).all() or (self.natural_frames < 1).any()
        ):
            raise DataFormatError(f"patterns must be finite {want} with natural_frames "
                                  f"({space.n_symbols},) >= 1, got {self.patterns.shape} and "
                                  f"{self.natural_frames.shape}", field="patterns")

    def weights(self, point: np.ndarray) -> np.ndarray:
        """Eq. 7 weights ``(N,)`` of a point ``(k,)``."""
        return self.compensation.weights(point)

    def generate_from_weights(self, weights: np.ndarray) -> np.ndarray:
        """Eq. 6 for given weights ``(N,)`` -> ``(n_frames, D)``."""
        return np.tensordot(np.asarray(weights, dtype=np.float64), self.patterns, axes=1)

    def generate(self, point: np.ndarray) -> np.ndarray:
        """Motion pattern ``(n_frames, D)`` for a point ``(k,)`` of the space (Eq. 6-7)."""
        x = np.asarray(point, dtype=np.float64)
        if x.shape != (self.space.n_dims,) or not np.isfinite(x).all():
            raise DataFormatError(
                f"expected a finite point of shape ({self.space.n_dims},), got {x.shape}",
                field="point",
            )
        return self.generate_from_weights(self.weights(x))

    def duration(self, point: np.ndarray) -> float:
        """Weighted natural duration of the mixed pattern [s] (``sum_k w_k T_k * dt``)."""
        w = self.weights(np.asarray(point, dtype=np.float64))
        return float(w @ self.natural_frames * self.space.dt)
