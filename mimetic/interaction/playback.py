"""Unfold the motion generated from a moving proto point in time (Eq. 6-7).

Generation turns a point ``x`` of a proto-symbol space into ``sum_k w_k(x) o_k`` where the
symbol patterns ``o_k`` are phase-aligned on normalised time ``u in [0, 1]``. A point that
moves (the robot's ``x_R*(t)`` of the interaction) becomes one stream of frames this way:

- the *dominant* symbol of a point is its largest Eq. 7 weight;
- when a dominant symbol other than the one being played has lasted ``hysteresis``
  consecutive updates (or at the first update), its pattern starts: the Eq. 6 mix with the
  weights of the point at that moment, played from phase 0 at the dominant symbol's natural
  speed (``u = (t - t0) / (T_k dt)``);
- when a pattern is over, the *rest* symbol's pattern follows (looping), and the symbol just
  played cannot start again before the point has left it (no accidental repeats while the
  point lingers);
- every pattern of the robot starts and ends at the same rest pose (guard), so patterns chain;
  a switch in the middle of one is smoothed downstream (the controller's jerk-limited
  smoother), not here -- except once the pattern has reached one of ``hold_labels`` (the
  robot on one foot): then the switch waits for its end and a settling time.

Labels (the robot's support schedule) come from the generated motion too: each symbol's own
generated pattern is passed once to ``annotate(pattern, dt)``, which returns one label per
frame; the label at time ``t`` is the playing pattern's dominant symbol's at its phase. Only
symbols whose patterns keep the default label everywhere (both feet down) join the mix of
another: mixing two patterns that stand on one foot (a kick into a leg guard, or a kick on
the other leg) would lift a foot the label does not free, or swing harder than either.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mimetic.errors import DataFormatError
from mimetic.symbols.generation import MotionGenerator

__all__ = ["PlayedPattern", "PatternPlayer"]

Annotate = Callable[[np.ndarray, float], np.ndarray]


@dataclass(frozen=True)
class PlayedPattern:
    """One phase clock started by the player: ``symbol`` (index) from ``start`` [s] over
    ``duration`` [s] (its natural duration)."""

    start: float
    duration: float
    symbol: int

    @property
    def end(self) -> float:
        """End time [s]."""
        return self.start + self.duration


class PatternPlayer:
    """Plays generated motion for a moving point (see module doc).

    Args:
        generator: the proto space's generator (cached, phase-aligned symbol patterns).
        hysteresis: updates a new dominant symbol must last before its clock starts (>= 1).
        annotate: ``f(pattern (F, D), dt [s]) -> labels (F,)``, called once per symbol.
        default_label: label of every frame when ``annotate`` is None.
        rest: index of the rest symbol (played when a pattern is over), or None to hold the
            last frame.
        rest_interrupts: whether a point dominated by the rest symbol stops a pattern that
            is still playing (True) or the pattern plays to its end (False: an interaction,
            once started, keeps its course until another one takes over).
        hold_labels: once a playing pattern has reached one of these labels it is no longer
            cut: a switch waits for its end (the robot: a pattern that has lifted a foot is
            played until both feet are down again).
        settle_s: a pattern that has ``hold_labels`` frames holds its last frame this long
            [s] after its end before anything else starts (the robot settles on both feet:
            the controller's landing lags the generated foot by up to ~0.4 s).
        lock_s: once a pattern other than the rest symbol's has played this long [s], it
            plays to its end: nothing else starts before (None: any other may take over).
    """

    def __init__(self, generator: MotionGenerator, *, hysteresis: int = 2,
                 annotate: Annotate | None = None, default_label: str = "double",
                 rest: int | None = None, rest_interrupts: bool = True,
                 hold_labels: tuple[str, ...] = (), settle_s: float = 0.0,
                 lock_s: float | None = None) -> None:
        if not (isinstance(hysteresis, int) and hysteresis >= 1):
            raise DataFormatError(f"must be an int >= 1, got {hysteresis!r}", field="hysteresis")
        self.generator = generator
        self.hysteresis = hysteresis
        P = generator.patterns
        F = P.shape[1]
        self.frame_dt = generator.natural_frames * generator.space.dt / (P.shape[1] - 1)
        labels = []
        for k in range(P.shape[0]):
            if annotate is None:
                lab = np.full(P.shape[1], default_label)
            else:
                lab = np.asarray(annotate(P[k], float(self.frame_dt[k]))).astype(str)
                if lab.shape != (P.shape[1],):
                    raise DataFormatError(f"annotate returned {lab.shape} for symbol {k}, "
                                          f"expected ({P.shape[1]},)", field="annotate")
            labels.append(lab)
        self.labels = np.stack(labels)  # (N, F)
        plain = np.all(self.labels == default_label, axis=1)
        #: compatible[k, j]: symbol j may enter the mix of a pattern dominated by k -- itself,
        #: or a symbol whose pattern has only the default label
        self.compatible = np.eye(len(plain), dtype=bool) | plain[None, :]
        self.current: PlayedPattern | None = None
        self.history: list[PlayedPattern] = []
        self.weights = np.zeros(P.shape[0])
        self.rest = rest
        self.rest_interrupts = rest_interrupts
        self.hold_labels = tuple(hold_labels)
        self.settle_s = float(settle_s)
        self.lock_s = None if lock_s is None else float(lock_s)
        inside = np.isin(self.labels, self.hold_labels)  # (N, F)
        self._holds = inside.any(axis=1)
        #: phase from which a pattern with hold labels is no longer cut (its first such frame)
        self._hold_from = np.where(self._holds, inside.argmax(axis=1) / max(F - 1, 1), 2.0)
        self._pending = -1
        self._count = 0
        self._blocked: int | None = None

    def reset(self) -> None:
        """Forget the clock, the weights and the history."""
        self.current = None
        self.history.clear()
        self.weights = np.zeros_like(self.weights)
        self._pending, self._count = -1, 0
        self._blocked = None

    def update(self, point: np.ndarray, t: float, *,
               allow: Callable[[int], bool] | None = None) -> bool:
        """New point ``(k,)`` at time ``t`` [s]; True when a new pattern started.
        ``allow(k)`` (optional) may refuse to start a pattern of dominant symbol ``k``."""
        w = self.generator.weights(np.asarray(point, dtype=np.float64))
        return self.update_weights(w, t, allow=allow)

    def update_weights(self, weights: np.ndarray, t: float, *,
                       allow: Callable[[int], bool] | None = None) -> bool:
        """As :meth:`update`, with the Eq. 7 weights ``(N,)`` of the point."""
        w = np.asarray(weights, dtype=np.float64)
        dom = int(np.argmax(w))
        if self._blocked is not None and dom != self._blocked:
            self._blocked = None
        cur = self.current
        settle = self.settle_s if cur is not None and self._holds[cur.symbol] else 0.0
        if cur is not None and t >= cur.end + settle - 1e-9:  # over: the rest pattern follows
            if cur.symbol != self.rest:
                self._blocked = cur.symbol if dom == cur.symbol else None
            if self.rest is not None:
                self._start(np.eye(w.size)[self.rest], t)
                cur = self.current
        hold = cur is not None and (
            (cur.end <= t < cur.end + settle)  # settling on its last frame
            or (t < cur.end and (
                (not self.rest_interrupts and dom == self.rest)
                or self.phase(t) >= self._hold_from[cur.symbol]
                or (self.lock_s is not None and cur.symbol != self.rest
                    and t >= cur.start + self.lock_s))))
        if hold or dom == self._blocked or (cur is not None and dom == cur.symbol):
            self._pending, self._count = -1, 0
            return False
        if dom != self._pending:
            self._pending, self._count = dom, 0
        self._count += 1
        if cur is not None and self._count < self.hysteresis:
            return False
        if allow is not None and dom != self.rest and not allow(dom):
            if cur is None and self.rest is not None:  # nothing playing yet: rest
                self._start(np.eye(w.size)[self.rest], t)
                return True
            return False
        self._start(w, t)
        return True

    def _start(self, w: np.ndarray, t: float) -> None:
        k = int(np.argmax(w))
        w = np.where(self.compatible[k], w, 0.0)
        w = w / w.sum()
        duration = float(self.frame_dt[k] * (self.labels.shape[1] - 1))
        pat = PlayedPattern(float(t), duration, k)
        self.current = pat
        self.weights = w
        self.history.append(pat)
        self._pending, self._count = -1, 0

    def point(self) -> np.ndarray:
        """The point the current pattern is generated from: its weights times the symbol
        coordinates (the rest symbol's before any pattern)."""
        if self.current is None:
            k = 0 if self.rest is None else self.rest
            return self.generator.space.coords[k].copy()
        return self.weights @ self.generator.space.coords

    def phase(self, t: float) -> float:
        """Clock phase ``u`` in [0, 1] at time ``t`` [s]."""
        pat = self.current
        if pat is None:
            raise DataFormatError("no pattern started yet (call update first)", field="t")
        return min(max((t - pat.start) / pat.duration, 0.0), 1.0)

    def sample(self, t: float) -> tuple[np.ndarray, str]:
        """Frame ``(D,)`` (Eq. 6 with the pattern's weights at its phase) and label at ``t``
        [s]."""
        u = self.phase(t) * (self.labels.shape[1] - 1)
        P = self.generator.patterns
        i = min(int(u), P.shape[1] - 2)
        a = u - i
        row = (1.0 - a) * P[:, i] + a * P[:, i + 1]  # (N, D)
        return self.weights @ row, str(self.labels[self.current.symbol, i])  # type: ignore[union-attr]
