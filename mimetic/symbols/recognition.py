"""Stepwise moving recognition and sparseness compensation (paper Sec. III-B/C, Eq. 1-5, 7).

Recognition of one window ``O(t)`` (the last ``W_span`` of motion):

- per-frame log-likelihoods ``l_j = log P(O(t)|lambda_j) / W`` of every symbol (free start, one
  batched :class:`~mimetic.symbols.hmm_bank.HMMBank` call);
- weights ``w = softmax(l / temperature)`` -- the paper's Eq. 1-2 weight the symbol coordinates
  by raw likelihoods divided by ``N``; normalised weights make ``mu`` a convex combination;
- ``mu = sum_j w_j x_j`` and ``Sigma = sum_j w_j (x_j - mu)(x_j - mu)^T``; the recognised point
  is ``mu``; ``best = argmax_j l_j``.

The window moves by ``W_step`` over a stream (paper: 180 ms span, 30 ms step). A span or step
given as a float is in seconds and converted with the space's frame period ``dt``
(``round(span / dt)`` frames, at least 1); an int is in frames.

Sparseness compensation (Eq. 3-5): the recognised points whose best symbol is ``j`` form a
Gaussian ``N(m_j, C_j)`` (``C_j`` with the paper's ``1/n_j`` normalisation plus ``reg * I``).
A symbol with fewer than 2 points falls back to its own coordinate with an isotropic covariance
``s^2 I``, ``s`` = half the distance to the nearest other symbol (1 if there is none), plus
``reg``. ``weights(x)`` is Eq. 7: ``P(x|j) / sum_k P(x|k)``, computed in log space.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mimetic.errors import DataFormatError
from mimetic.symbols.checks import check_sequence
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = [
    "Recognition",
    "RecognitionTrace",
    "StepwiseRecogniser",
    "SparsenessCompensation",
    "softmax",
    "to_frames",
]


def softmax(z: np.ndarray, axis: int = -1) -> np.ndarray:
    """Numerically stable softmax along ``axis``."""
    m = np.max(z, axis=axis, keepdims=True)
    e = np.exp(z - m)
    return e / e.sum(axis=axis, keepdims=True)


def to_frames(value: float | int, dt: float, field: str) -> int:
    """Convert a span/step (float seconds, or int frames) to frames (>= 1)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise DataFormatError(f"expected seconds (float) or frames (int), got {value!r}",
                              field=field)
    if isinstance(value, (int, np.integer)):
        frames = int(value)
    else:
        if not np.isfinite(value):
            raise DataFormatError(f"must be finite, got {value!r}", field=field)
        frames = int(round(float(value) / dt))
    if frames < 1:
        raise DataFormatError(
            f"{value!r} is less than one frame (dt = {dt} s); expected >= 1 frame", field=field
        )
    return frames


@dataclass(frozen=True)
class Recognition:
    """Result of recognising one window.

    Attributes:
        point: ``(k,)`` recognised coordinates ``mu``. cov: ``(k, k)`` ``Sigma``.
        weights: ``(N,)`` softmax weights. loglik: ``(N,)`` per-frame log-likelihoods
        [nats/frame]. best: index of the most likely symbol.
    """

    point: np.ndarray
    cov: np.ndarray
    weights: np.ndarray
    loglik: np.ndarray
    best: int


@dataclass(frozen=True)
class RecognitionTrace:
    """Results of stepwise moving recognition over a stream.

    Attributes:
        times: ``(M,)`` time of each window's last frame [s] (frame ``i`` is at ``i * dt``).
        points: ``(M, k)``. covs: ``(M, k, k)``. best: ``(M,)`` int. weights: ``(M, N)``.
        loglik: ``(M, N)`` [nats/frame]. starts: ``(M,)`` first frame index of each window.
        (``covs`` and ``starts`` are optional so a trace can be built from stored points.)
    """

    times: np.ndarray
    points: np.ndarray
    best: np.ndarray
    weights: np.ndarray
    loglik: np.ndarray
    covs: np.ndarray | None = None
    starts: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.times.shape[0])


class StepwiseRecogniser:
    """Moving-window recognition in a :class:`~mimetic.symbols.space.ProtoSymbolSpace`.

    Args:
        space: the proto-symbol space (its ``dt`` converts seconds to frames).
        span: window length ``W_span``: float [s] or int [frames] (paper: 0.18 s = 6 frames).
        step: window step ``W_step``: float [s] or int [frames] (paper: 0.03 s).
        temperature: softmax temperature on per-frame log-likelihoods (> 0) [nats/frame].
        free_start: score windows with a free start state (default True; see HMMBank).
    """

    def __init__(
        self,
        space: ProtoSymbolSpace,
        *,
        span: float | int = 0.18,
        step: float | int = 0.03,
        temperature: float = 1.0,
        free_start: bool = True,
    ) -> None:
        self.space = space
        self.span = span
        self.step = step
        self.temperature = temperature
        self.free_start = free_start
        self.span_frames = to_frames(span, space.dt, "span")
        self.step_frames = to_frames(step, space.dt, "step")
        if not (np.isfinite(temperature) and temperature > 0):
            raise DataFormatError(f"must be > 0, got {temperature!r}", field="temperature")
        self._coords = np.ascontiguousarray(space.coords)
        self._buffer: list[np.ndarray] = []
        self._since = 0

    # -- one window --------------------------------------------------------------------------
    def _combine(self, loglik: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(weights, mu, Sigma)`` for per-frame logliks ``(..., N)``."""
        w = softmax(loglik / self.temperature)
        mu = w @ self._coords
        diff = self._coords - mu[..., None, :]  # (..., N, k)
        cov = np.einsum("...n,...ni,...nj->...ij", w, diff, diff)
        return w, mu, cov

    def recognise_window(self, window: np.ndarray) -> Recognition:
        """Recognise one window ``(W, D)`` (any ``W >= 1``; normally ``span_frames``)."""
        loglik = self.space.bank.score(window, free_start=self.free_start)
        w = softmax(loglik / self.temperature)
        mu = w @ self._coords
        diff = self._coords - mu
        cov = (diff * w[:, None]).T @ diff
        return Recognition(point=mu, cov=cov, weights=w, loglik=loglik,
                           best=int(np.argmax(loglik)))

    # -- a stream ----------------------------------------------------------------------------
    def window_starts(self, n_frames: int) -> np.ndarray:
        """First frame of each window over a stream of ``n_frames`` frames."""
        W = self.span_frames
        if n_frames < W:
            return np.zeros(0, dtype=np.int64)
        return np.arange(0, n_frames - W + 1, self.step_frames, dtype=np.int64)

    def run(self, stream: np.ndarray) -> RecognitionTrace:
        """Stepwise moving recognition over a whole stream ``(T, D)``.

        Windows start at frames ``0, step, 2 step, ...`` while they fit; all windows are
        scored in one batched call.

        Raises:
            DataFormatError: bad stream (NaN/inf, wrong ``D``) or fewer than ``span_frames``
                frames.
        """
        X = check_sequence(stream, "stream", dim=self.space.dim, min_len=self.span_frames)
        W = self.span_frames
        starts = self.window_starts(X.shape[0])
        idx = starts[:, None] + np.arange(W)[None, :]
        windows = X[idx]  # (M, W, D)
        loglik = self.space.bank.score(windows, free_start=self.free_start)
        w, mu, cov = self._combine(loglik)
        times = (starts + W - 1) * self.space.dt
        return RecognitionTrace(times=times.astype(np.float64), points=mu,
                                best=np.argmax(loglik, axis=1).astype(np.int64), weights=w,
                                loglik=loglik, covs=cov, starts=starts)

    # -- online use -------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the frames buffered by :meth:`push`."""
        self._buffer.clear()
        self._since = 0

    def push(self, frame: np.ndarray) -> Recognition | None:
        """Feed one frame ``(D,)``; returns a :class:`Recognition` every ``step_frames``
        frames once ``span_frames`` frames have arrived (else None)."""
        f = np.asarray(frame, dtype=np.float64)
        if f.shape != (self.space.dim,):
            raise DataFormatError(f"expected shape ({self.space.dim},), got {f.shape}",
                                  field="frame")
        self._buffer.append(f)
        if len(self._buffer) > self.span_frames:
            del self._buffer[0]
        self._since += 1
        if len(self._buffer) < self.span_frames or self._since < self.step_frames:
            return None
        self._since = 0
        return self.recognise_window(np.stack(self._buffer))


class SparsenessCompensation:
    """Per-symbol Gaussians in the space from a recognition history (Eq. 3-5, 7).

    Args:
        means: ``(N, k)``. covs: ``(N, k, k)`` symmetric positive definite.
        counts: ``(N,)`` number of history points behind each Gaussian (informative).
    """

    def __init__(self, means: np.ndarray, covs: np.ndarray,
                 counts: np.ndarray | None = None) -> None:
        means = np.asarray(means, dtype=np.float64)
        covs = np.asarray(covs, dtype=np.float64)
        if means.ndim != 2 or covs.shape != (means.shape[0], means.shape[1], means.shape[1]):
            raise DataFormatError(f"means (N, k) and covs (N, k, k) expected, got "
                                  f"{means.shape} and {covs.shape}", field="covs")
        if not (np.isfinite(means).all() and np.isfinite(covs).all()):
            raise DataFormatError("contains NaN or inf", field="means/covs")
        self.means = means
        self.covs = 0.5 * (covs + np.swapaxes(covs, 1, 2))
        self.counts = (np.zeros(means.shape[0], dtype=np.int64) if counts is None
                       else np.asarray(counts, dtype=np.int64))
        try:
            L = np.linalg.cholesky(self.covs)
        except np.linalg.LinAlgError:
            raise DataFormatError("a covariance is not positive definite (increase reg)",
                                  field="covs") from None
        self._Linv = np.linalg.inv(L)  # (N, k, k)
        self._logdet = 2.0 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(axis=1)
        self._const = -0.5 * (self._logdet + means.shape[1] * np.log(2.0 * np.pi))

    @classmethod
    def from_points(cls, space: ProtoSymbolSpace, points: np.ndarray, best: np.ndarray, *,
                    reg: float = 1e-3) -> SparsenessCompensation:
        """Build from recognised points ``(M, k)`` and their best symbols ``(M,)``."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, space.n_dims)
        best = np.asarray(best, dtype=np.int64).reshape(-1)
        if best.shape[0] != points.shape[0]:
            raise DataFormatError(f"{best.shape[0]} labels for {points.shape[0]} points",
                                  field="best")
        if not (np.isfinite(reg) and reg > 0):
            raise DataFormatError(f"must be > 0, got {reg!r}", field="reg")
        N, k = space.n_symbols, space.n_dims
        coords = space.coords
        means = np.empty((N, k))
        covs = np.empty((N, k, k))
        counts = np.zeros(N, dtype=np.int64)
        eye = np.eye(k)
        if N > 1:
            dd = np.linalg.norm(coords[:, None, :] - coords[None, :, :], axis=-1)
            np.fill_diagonal(dd, np.inf)
            nearest = dd.min(axis=1)
        else:
            nearest = np.full(1, 2.0)
        for j in range(N):
            P = points[best == j]
            counts[j] = P.shape[0]
            if P.shape[0] >= 2:
                m = P.mean(axis=0)
                d = P - m
                means[j] = m
                covs[j] = d.T @ d / P.shape[0] + reg * eye
            else:
                s = 0.5 * nearest[j] if np.isfinite(nearest[j]) and nearest[j] > 0 else 1.0
                means[j] = coords[j]
                covs[j] = (s * s + reg) * eye
        return cls(means, covs, counts)

    @classmethod
    def from_trace(cls, space: ProtoSymbolSpace, trace: RecognitionTrace | Sequence[
            RecognitionTrace], *, reg: float = 1e-3) -> SparsenessCompensation:
        """Build from one (or several) recognition traces (Eq. 3-5)."""
        traces = [trace] if isinstance(trace, RecognitionTrace) else list(trace)
        if not traces:
            raise DataFormatError("no recognition traces given", field="trace")
        points = np.concatenate([t.points for t in traces], axis=0)
        best = np.concatenate([t.best for t in traces], axis=0)
        return cls.from_points(space, points, best, reg=reg)

    @property
    def n_symbols(self) -> int:
        """Number of symbols ``N``."""
        return int(self.means.shape[0])

    def log_likelihood(self, x: np.ndarray) -> np.ndarray:
        """``log P(x | j)`` for points ``x (k,)`` or ``(M, k)`` -> ``(N,)`` or ``(M, N)``."""
        x = np.asarray(x, dtype=np.float64)
        if x.ndim == 1:  # hot path: one point
            d = (x - self.means)[:, :, None]  # (N, k, 1)
            z = np.matmul(self._Linv, d)[:, :, 0]
            return self._const - 0.5 * (z * z).sum(axis=-1)
        d = x[..., None, :] - self.means  # (..., N, k)
        z = np.einsum("nij,...nj->...ni", self._Linv, d)
        return self._const - 0.5 * (z * z).sum(axis=-1)

    def weights(self, x: np.ndarray) -> np.ndarray:
        """Eq. 7: normalised likelihoods of point(s) ``x`` under each symbol's Gaussian."""
        return softmax(self.log_likelihood(x))
