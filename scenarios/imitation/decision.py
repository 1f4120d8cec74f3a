"""The imitation decision loop: recognition of the person's windows -> the pattern to perform.

:class:`ImitationReference` is a :class:`mimetic_control.reference.ReferenceSource`: every
decision tick it takes the person's newest frame from a person feed
(:mod:`mimetic_scenarios.imitation.feeds`), recognises the last ``span`` window in the robot's
proto-symbol space and starts a symbol's pattern after ``hysteresis`` consecutive active
windows (the rules and what the robot performs: :mod:`mimetic_scenarios.imitation`). It
records the recognised windows (:class:`TimelineEntry`) and the performed patterns
(:class:`PerformedPattern`); :meth:`ImitationReference.write` saves them (JSON, and the figure
of :func:`mimetic_scenarios.imitation.plots.plot_timeline`).

Randomness: the performed patterns use ``default_rng([seed, 5])`` (demonstrations: a fresh one
each time; generated: the generator's patterns, drawn once when the loop is built, so a symbol
is performed the same way every time).
"""

from __future__ import annotations

import json
import threading
from collections import Counter, deque
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mimetic_control.reference import sample_frames
from mimetic_robot.model import STAND_POSE
from mimetic_robot.motions import PATTERN_NAMES, sample_demonstration
from mimetic_scenarios.generated import GeneratedPattern
from mimetic_scenarios.imitation.config import ImitationConfig
from mimetic_scenarios.imitation.feeds import PersonFeed, PersonFrame
from mimetic_scenarios.imitation.plots import plot_timeline
from mimetic_scenarios.imitation.repertoire import imitation_generator, performed_pattern

from mimetic.errors import ConfigError
from mimetic.symbols.recognition import StepwiseRecogniser
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = ["TimelineEntry", "PerformedPattern", "ImitationReference", "counts_by_label"]


@dataclass
class _Playing:
    name: str
    start: float
    q: np.ndarray
    support: np.ndarray
    dt: float

    @property
    def end(self) -> float:
        return self.start + (len(self.q) - 1) * self.dt


@dataclass
class TimelineEntry:
    """One recognised window: loop time [s], most likely symbol, its weight, the point."""

    t: float
    best: str
    weight: float
    point: list[float]
    active: bool
    playing: str


@dataclass
class PerformedPattern:
    """A pattern the robot performed: name, start and end [s] (loop time)."""

    name: str
    start: float
    end: float
    trigger_window_t: float


class ImitationReference:
    """The imitation decision loop as a :class:`~mimetic_control.reference.ReferenceSource`.

    Args:
        space: the robot's proto-symbol space (:func:`train_imitation_space`).
        feed: the person (:class:`FileFeed`, :class:`StreamFeed`).
        cfg: parameters (:class:`ImitationConfig`).

    Attributes:
        timeline: recognised windows (:class:`TimelineEntry`).
        performed: started patterns (:class:`PerformedPattern`).
        pattern: name of what the robot is doing now ("guard" between patterns).
        latest: the person's last frame (for the ghost), or None.
        repertoire: ``perform="generated"``: the generated pattern of every non-idle symbol
            (:func:`~mimetic_scenarios.imitation.repertoire.performed_pattern`), by name.
    """

    def __init__(self, space: ProtoSymbolSpace, feed: PersonFeed,
                 cfg: ImitationConfig | None = None) -> None:
        self.cfg = cfg or ImitationConfig()
        self.space = space
        self.feed = feed
        unknown = [n for n in space.names if n not in PATTERN_NAMES]
        if unknown:
            raise ConfigError(f"symbols {unknown} are not robot motion patterns "
                              f"({', '.join(PATTERN_NAMES)}): the robot cannot perform them",
                              field="space")
        self.recogniser = StepwiseRecogniser(space, span=self.cfg.span, step=1,
                                             temperature=self.cfg.temperature)
        self.W = self.recogniser.span_frames
        self._buf: deque[np.ndarray] = deque(maxlen=self.W)
        self._neutral_buf: list[np.ndarray] = []
        self._neutral: np.ndarray | None = None
        self._stand = np.asarray(STAND_POSE, dtype=float)
        self._rng = np.random.default_rng([self.cfg.seed, 5])
        self.repertoire: dict[str, GeneratedPattern] = {}
        if self.cfg.perform == "generated":  # generated once, off the decision ticks
            gen = imitation_generator(space, self._rng)
            self.repertoire = {n: performed_pattern(gen, k) for k, n in enumerate(space.names)
                               if n not in self.cfg.idle}
        self._cand: str | None = None
        self._count = 0
        self._playing: _Playing | None = None
        self._last_q: np.ndarray | None = None
        self.timeline: list[TimelineEntry] = []
        self.performed: list[PerformedPattern] = []
        self.pattern = "guard"
        self.switches = 0
        self.latest: PersonFrame | None = None
        self.person_frames = 0
        self._lock = threading.Lock()

    # -- what the robot performs ---------------------------------------------------------------
    def _pattern(self, name: str, start: float) -> _Playing:
        if self.cfg.perform == "generated":  # the symbol's generated pattern, FK support
            g = self.repertoire[name]
            return _Playing(name=name, start=start, q=g.q, support=g.support, dt=g.dt)
        demo = sample_demonstration(name, self._rng, variation=self.cfg.perform_variation,
                                    dt=self.cfg.dt)
        return _Playing(name=name, start=start, q=np.asarray(demo.q, dtype=float),
                        support=np.asarray(demo.support).astype(str), dt=self.cfg.dt)

    # -- ReferenceSource ---------------------------------------------------------------------
    def _features(self, q: np.ndarray) -> np.ndarray:
        if not self.cfg.normalise_posture:
            return q
        if self._neutral is None:
            self._neutral_buf.append(q)
            if len(self._neutral_buf) * self.cfg.dt >= self.cfg.neutral_s:
                self._neutral = np.median(np.stack(self._neutral_buf), axis=0)
            else:
                return self._stand + q - np.median(np.stack(self._neutral_buf), axis=0)
        return self._stand + q - self._neutral

    def _recognise(self, t: float) -> None:
        window = np.stack(self._buf)
        rec = self.recogniser.recognise_window(window)
        best = self.space.names[rec.best]
        h = len(window) // 2
        change = float(np.linalg.norm(window[-h:].mean(axis=0) - window[:h].mean(axis=0)))
        active = change >= self.cfg.active_change
        if not active:  # a still person starts nothing (every pattern begins at guard)
            self._cand, self._count = None, 0
        elif best == self._cand:
            self._count += 1
        else:
            self._cand, self._count = best, 1
        self.timeline.append(TimelineEntry(t=float(t), best=best, weight=float(rec.weights.max()),
                                           point=[float(x) for x in rec.point], active=active,
                                           playing=self.pattern))
        if (self._playing is None and self._count >= self.cfg.hysteresis
                and best not in self.cfg.idle):
            self._playing = self._pattern(best, t)
            self.pattern = best
            self.switches += 1
            self.performed.append(PerformedPattern(best, float(t), float(self._playing.end),
                                                   float(t)))
            self._count = 0

    def reference(self, t: float) -> tuple[np.ndarray, str]:
        """Reference at loop time ``t`` [s]: ``(q_ref (20,) [rad], support label)``."""
        with self._lock:
            frame = self.feed.frame_at(t)
            if frame is not None:
                self.latest = frame
                if frame.is_new:
                    self.person_frames += 1
                    self._buf.append(self._features(np.asarray(frame.q, dtype=float)))
                    if len(self._buf) == self.W:
                        self._recognise(t)
            p = self._playing
            if p is not None and t > p.end + 1e-9:
                self._playing = p = None
                self.pattern = "guard"
                self._count = 0
            if p is None:
                return self._stand, "double"
            q, i = sample_frames(p.q, p.dt, t - p.start)
            return q, str(p.support[i])

    # -- results -------------------------------------------------------------------------------
    def recognised_symbol(self) -> str | None:
        """Majority most-likely symbol over the active windows, idle symbols excluded."""
        c = Counter(e.best for e in self.timeline if e.active and e.best not in self.cfg.idle)
        return c.most_common(1)[0][0] if c else None

    def summary(self) -> dict[str, Any]:
        """Recognition and performance metrics (JSON-ready)."""
        active = [e for e in self.timeline if e.active and e.best not in self.cfg.idle]
        counts = Counter(e.best for e in active)
        all_counts = Counter(e.best for e in self.timeline)
        return {
            "recognised_symbol": self.recognised_symbol(),
            "performed": [p.name for p in self.performed],
            "performed_times_s": [[round(p.start, 3), round(p.end, 3)] for p in self.performed],
            "n_windows": len(self.timeline),
            "n_active_windows": len(active),
            "active_counts": dict(counts.most_common()),
            "window_counts": dict(all_counts.most_common()),
            "person_frames": self.person_frames,
        }

    def write(self, folder: str | Path, *, title: str = "") -> dict[str, Any]:
        """Write ``imitation_timeline.json`` and ``imitation_timeline.png`` into ``folder``."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        summary = self.summary()
        doc = {
            "format_version": 1,
            "kind": "mimetic.imitation_timeline",
            "symbols": list(self.space.names),
            "config": asdict(self.cfg),
            "summary": summary,
            "windows": [asdict(e) for e in self.timeline],
            "performed": [asdict(p) for p in self.performed],
        }
        (folder / "imitation_timeline.json").write_text(json.dumps(doc, indent=1) + "\n")
        plot_timeline(self.timeline, self.performed, list(self.space.names),
                      folder / "imitation_timeline.png", title=title)
        return summary


def counts_by_label(summary: Mapping[str, Any], label: str) -> int:
    """Active windows whose symbol's name contains ``label`` (e.g. ``"kick"``)."""
    return int(sum(v for k, v in summary.get("active_counts", {}).items() if label in k))
