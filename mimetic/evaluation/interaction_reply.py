"""Replies of ``mimetic eval interaction``: how a reply is compared, and the baselines.

A **reply** is the robot role's motion over a test recording, in the robot's observation
space (``[q (20) rad; relation (10)]``, :func:`mimetic.interaction.relation.observation`)
with the joint angles *relative to the start pose* (``q(t) - q(0)``). Every method produces
one per test recording, causally (frame ``t`` uses the person's frames ``0..t`` only):

- ``still``: hold the start pose (joint displacement 0, relation of the start frame held);
- ``mirror``: copy the person (its joint displacement and its relation features);
- ``nearest``: the training recording nearest by the person's motion so far (open-end DTW of
  the person's observations, :func:`nearest_replies`), its reactor's reply replayed at the
  aligned frame;
- ``class_mean``: the time-normalised mean reply of the class the route recognises from the
  frames so far, read at phase ``t / (L_c - 1)`` (``L_c``: the class's mean length), added to
  the reactor's own start pose (:class:`ClassMeanReply`).

Figures (:func:`reply_errors`): ``reply_frame`` = RMS over frames and joints of the generated
minus the real reactor's joint displacement [rad]; ``reply_dtw`` = the same along the optimal
DTW alignment of the two displacement sequences (squared Euclidean local cost; RMS over the
path's frame pairs and the joints) [rad]. ``reply_accuracy``: an independent classifier
(:class:`~mimetic.evaluation.interaction_route.HMMClassifier` on the real reactors' replies of
the training folds) gives the class of the reply; right when it is the recording's class.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mimetic.interaction.relation import TwoPartyRecording
from mimetic.symbols.generation import resample

__all__ = ["BASELINES", "real_reply", "as_reply", "dtw_rms", "reply_errors", "still_reply",
           "mirror_reply", "nearest_replies", "ClassMeanReply"]

#: The baselines, in report order.
BASELINES = ("still", "mirror", "nearest", "class_mean")


def as_reply(q: np.ndarray, relation: np.ndarray, q0: np.ndarray | None = None) -> np.ndarray:
    """``[q - q0; relation]`` ``(T, n_q + 10)`` (``q0`` default ``q[0]``)."""
    q = np.asarray(q, dtype=np.float64)
    return np.hstack([q - (q[0] if q0 is None else q0), np.asarray(relation, dtype=np.float64)])


def real_reply(rec: TwoPartyRecording) -> np.ndarray:
    """The recorded reactor's reply."""
    return as_reply(rec.q_reactor, rec.rel_reactor)


def still_reply(rec: TwoPartyRecording) -> np.ndarray:
    """Hold the start pose."""
    T = rec.n_frames
    return as_reply(np.repeat(rec.q_reactor[:1], T, axis=0),
                    np.repeat(rec.rel_reactor[:1], T, axis=0))


def mirror_reply(rec: TwoPartyRecording) -> np.ndarray:
    """Copy the person."""
    return as_reply(rec.q_actor, rec.rel_actor)


def _dtw_matrix(C: np.ndarray) -> np.ndarray:
    """Accumulated DTW cost ``(..., T1, T2)`` of local costs ``C (..., T1, T2)`` (steps
    (1,0), (0,1), (1,1)). Rows are vectorised: ``D[i, j] = cumC[j] + min_{k<=j}(a_k -
    cumC[k-1])`` with ``a_k = min(D[i-1, k], D[i-1, k-1])``."""
    D = np.empty_like(C)
    D[..., 0, :] = np.cumsum(C[..., 0, :], axis=-1)
    inf = np.full(C.shape[:-2] + (1,), np.inf)
    for i in range(1, C.shape[-2]):
        prev = D[..., i - 1, :]
        a = np.minimum(prev, np.concatenate([inf, prev[..., :-1]], axis=-1))
        cum = np.cumsum(C[..., i, :], axis=-1)
        shifted = np.concatenate([np.zeros_like(inf), cum[..., :-1]], axis=-1)
        D[..., i, :] = cum + np.minimum.accumulate(a - shifted, axis=-1)
    return D


def dtw_rms(a: np.ndarray, b: np.ndarray) -> float:
    """RMS difference of ``a (T1, n)`` and ``b (T2, n)`` along their optimal DTW alignment
    (squared Euclidean local cost; mean over the path's frame pairs and the ``n`` columns)."""
    C = ((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=-1)
    D = _dtw_matrix(C)
    i, j = C.shape[0] - 1, C.shape[1] - 1
    total, steps = C[i, j], 1
    while i > 0 or j > 0:
        cands = [(D[i - 1, j - 1], i - 1, j - 1)] if i > 0 and j > 0 else []
        if i > 0:
            cands.append((D[i - 1, j], i - 1, j))
        if j > 0:
            cands.append((D[i, j - 1], i, j - 1))
        _, i, j = min(cands)
        total += C[i, j]
        steps += 1
    return float(np.sqrt(total / (steps * a.shape[1])))


def reply_errors(reply: np.ndarray, real: np.ndarray, n_q: int) -> tuple[float, float]:
    """``(reply_dtw, reply_frame)`` [rad] of a reply against the real one (joint part)."""
    a, b = reply[:, :n_q], real[:, :n_q]
    return dtw_rms(a, b), float(np.sqrt(np.mean((a - b) ** 2)))


def nearest_replies(test: TwoPartyRecording, train: Sequence[TwoPartyRecording]
                    ) -> tuple[np.ndarray, list[str]]:
    """The ``nearest`` baseline's reply ``(T, n_q + 10)`` and the class of the nearest training
    recording at each frame (module doc).

    At frame ``t`` the person's observations ``0..t`` are matched against every training
    person's with open-end DTW (Euclidean local cost, normalised by ``t + j + 2``); the best
    training recording ``k`` and its aligned frame ``j`` give the reply frame: ``k``'s reactor
    reply at ``j``.
    """
    x = test.actor_obs()
    lens = np.array([r.n_frames for r in train])
    Tm = int(lens.max())
    K = len(train)
    Y = np.zeros((K, Tm, x.shape[1]))
    for k, r in enumerate(train):
        Y[k, : r.n_frames] = r.actor_obs()
    sq = ((x * x).sum(axis=1)[None, :, None] + (Y * Y).sum(axis=2)[:, None, :]
          - 2.0 * np.einsum("td,kjd->ktj", x, Y))
    C = np.sqrt(np.maximum(sq, 0.0))  # (K, T, Tm) Euclidean local costs
    # frames past a training recording's end: a huge finite cost (inf - inf would be NaN)
    C[np.broadcast_to(np.arange(Tm)[None, None, :] >= lens[:, None, None], C.shape)] = 1e30
    D = _dtw_matrix(C)
    norm = D / (np.arange(x.shape[0])[None, :, None] + np.arange(Tm)[None, None, :] + 2.0)
    out = np.empty((x.shape[0], test.q_reactor.shape[1] + test.rel_reactor.shape[1]))
    replies = [real_reply(r) for r in train]
    labels = []
    for t in range(x.shape[0]):
        k, j = np.unravel_index(int(np.argmin(norm[:, t, :])), norm[:, t, :].shape)
        out[t] = replies[k][j]
        labels.append(train[k].label)
    return out, labels


class ClassMeanReply:
    """The ``class_mean`` baseline: per class the time-normalised mean of the training
    replies (``n_frames`` frames) and the class's mean length [frames]."""

    def __init__(self, train: Sequence[TwoPartyRecording], n_frames: int = 60) -> None:
        self.means: dict[str, np.ndarray] = {}
        self.lengths: dict[str, float] = {}
        for c in sorted({r.label for r in train}):
            rs = [r for r in train if r.label == c]
            self.means[c] = np.mean([resample(real_reply(r), n_frames) for r in rs], axis=0)
            self.lengths[c] = float(np.mean([r.n_frames for r in rs]))

    def reply(self, rec: TwoPartyRecording, predicted: Sequence[str]) -> np.ndarray:
        """Reply to ``rec`` given the class recognised at each frame."""
        out = np.empty((rec.n_frames, self.means[predicted[0]].shape[1]))
        for t, c in enumerate(predicted):
            m = self.means[c]
            u = min(1.0, t / max(self.lengths[c] - 1.0, 1.0)) * (m.shape[0] - 1)
            i = min(int(u), m.shape[0] - 2)
            out[t] = m[i] * (1.0 - (u - i)) + m[i + 1] * (u - i)
        return out
