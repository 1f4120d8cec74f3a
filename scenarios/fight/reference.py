"""The fight's decision loop as the controller's reference source.

:class:`FightReference` is what :func:`mimetic_control.loop.run_closed_loop` asks for a joint
reference every decision period (30 ms). Each call

1. takes the person's newest frame (their joint angles: the procedural person, or a retargeted
   motion-capture clip or live stream through the imitation feeds) into a window of the
   recognition span;
2. runs one interaction decision (:class:`~mimetic.interaction.decision.InteractionDecider`:
   person recognition, the robot's own point, meta recognition, the strategy -- short-circuit
   by default -- and meta generation unfolded in time) giving the robot's next proto point
   ``x_R*``;
3. unfolds the robot's generation from ``x_R*`` in time
   (:class:`~mimetic.interaction.playback.PatternPlayer` over the robot's triple-averaged
   symbol patterns, Eq. 6-7) and returns its frame and support label; a pattern is never cut
   while it stands on one foot, and after one the robot settles on both feet (``settle_s``)
   before the next starts. The support schedule
   comes from the generated patterns themselves (forward kinematics of their foot heights,
   :func:`mimetic_robot.support_schedule.support_from_motion`); nothing is replayed from the
   motion library.

Decisions run ``inline`` (default: deterministic, the call computes the decision; one slower
than the period is counted in ``decisions_late``) or ``threaded``: a worker thread computes
the decision while the control loop goes on; a call that finds the worker still busy is
counted late and keeps playing the last decision's pattern -- the control loop never waits
for a decision.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from mimetic_scenarios.fight.person import PersonObserver

from mimetic.errors import ConfigError
from mimetic.interaction.decision import Decision, InteractionDecider
from mimetic.interaction.model import InteractionModel
from mimetic.interaction.playback import PatternPlayer
from mimetic.interaction.strategy import Strategy

__all__ = ["PersonSource", "FightLog", "FightReference", "DECISION_MODES"]

DECISION_MODES = ("inline", "threaded")
#: ``f(t [s]) -> (q (20,) [rad], label)`` of the person at time t, or None when no frame
PersonSource = Callable[[float], "tuple[np.ndarray, str] | None"]


@dataclass
class FightLog:
    """What the decision loop did, one row per decision (arrays via :meth:`arrays`)."""

    t: list[float] = field(default_factory=list)
    person_label: list[str] = field(default_factory=list)
    person_best: list[int] = field(default_factory=list)
    meta_best: list[int] = field(default_factory=list)
    meta_weight: list[float] = field(default_factory=list)
    meta_playing: list[int] = field(default_factory=list)
    phase: list[float] = field(default_factory=list)
    robot_symbol: list[int] = field(default_factory=list)
    x_person: list[np.ndarray] = field(default_factory=list)
    x_robot: list[np.ndarray] = field(default_factory=list)
    y: list[np.ndarray] = field(default_factory=list)
    person_q: list[np.ndarray] = field(default_factory=list)
    step_s: list[float] = field(default_factory=list)

    def add(self, t: float, label: str, q: np.ndarray, d: Decision, meta_playing: int,
            robot_symbol: int, step_s: float) -> None:
        """Append one decision."""
        self.t.append(t)
        self.person_label.append(label)
        self.person_best.append(d.person_best)
        self.meta_best.append(d.meta_best)
        self.meta_weight.append(float(d.meta_weights[d.meta_best]))
        self.meta_playing.append(meta_playing)
        self.phase.append(d.phase)
        self.robot_symbol.append(robot_symbol)
        self.x_person.append(d.x_person)
        self.x_robot.append(d.x_robot)
        self.y.append(d.y)
        self.person_q.append(q)
        self.step_s.append(step_s)

    def arrays(self) -> dict[str, np.ndarray]:
        """Every column as an array (``t``: ``(M,)``, points ``(M, k)``...)."""
        return {k: np.asarray(v) for k, v in self.__dict__.items()}


class FightReference:
    """The fight's reference source (see module doc).

    Args:
        model: the trained interaction model.
        person: the person's frames (see :data:`PersonSource`).
        strategy: the interaction strategy (:mod:`mimetic.interaction.strategy`).
        annotate: support schedule of a generated pattern, ``f(q (F, 20), dt) -> (F,)``.
        decision_period: [s]. decisions: ``"inline"`` or ``"threaded"``.
        lookahead_s, meta_hysteresis, robot_hysteresis: see :class:`InteractionDecider` and
            :class:`PatternPlayer`.
        temperature: softmax temperature of the recognitions.
        settle_s: after a pattern that stood on one foot, its last frame is held this long
            [s] before the next pattern starts (:class:`PatternPlayer`).
        person_velocity_s: > 0: the person's observation is their joint angles and their
            velocities [rad/s] times this [s] (backward difference from the previous
            decision's frame; a model trained on recorded people,
            :func:`~.real.person_observation`); 0: the joint angles alone.
        meta_lock_s: once an interaction's meta pattern has played this long [s], no other
            interaction takes over before its end (None: any may; see
            :class:`InteractionDecider`).
    """

    def __init__(
        self,
        model: InteractionModel,
        person: PersonSource,
        strategy: Strategy,
        *,
        annotate: Callable[[np.ndarray, float], np.ndarray],
        decision_period: float = 0.03,
        decisions: str = "inline",
        lookahead_s: float = 0.1,
        meta_hysteresis: int = 2,
        robot_hysteresis: int = 1,
        temperature: float = 1.0,
        settle_s: float = 0.6,
        person_velocity_s: float = 0.0,
        meta_lock_s: float | None = None,
    ) -> None:
        if decisions not in DECISION_MODES:
            raise ConfigError(f"unknown decision mode {decisions!r}: expected one of "
                              f"{', '.join(DECISION_MODES)}", field="decisions")
        self.model = model
        self.person = person
        self.period = float(decision_period)
        self.decisions = decisions
        self.decider = InteractionDecider(
            model.robot_space, model.person_space, model.meta, strategy,
            lookahead_s=lookahead_s, hysteresis=meta_hysteresis, temperature=temperature,
            lock_s=meta_lock_s)
        rest = model.robot_space.index("guard")
        self.player = PatternPlayer(model.robot_generator, hysteresis=robot_hysteresis,
                                    annotate=annotate, rest=rest, hold_labels=("left", "right"),
                                    settle_s=settle_s)
        self.player.update(model.robot_space.coords[rest], 0.0)
        self.window: deque[np.ndarray] = deque(maxlen=self.decider.span_frames)
        self.person_velocity_s = float(person_velocity_s)
        self.observer = PersonObserver.from_info(model.info, self.period,
                                                 velocity_s=self.person_velocity_s)
        #: ``f() -> bool``: the person's input has ended (a live stream that stopped)
        self.person_ended: Callable[[], bool] | None = None
        self._rest, self._t = rest, 0.0
        self.log = FightLog()
        self.decisions_late = 0
        self.pattern = "guard"
        self._lock = threading.Lock()
        self._worker: threading.Thread | None = None
        self._result: tuple[float, Decision, float] | None = None

    # -- one decision ---------------------------------------------------------------------
    def _decide(self, t: float, window: np.ndarray, x_robot: np.ndarray) -> None:
        t0 = time.perf_counter()
        d = self.decider.step(window, t, x_robot)
        with self._lock:
            self._result = (t, d, time.perf_counter() - t0)

    def _apply(self, t_now: float, label: str, q: np.ndarray) -> None:
        with self._lock:
            res, self._result = self._result, None
        if res is None:
            return
        t_dec, d, step_s = res
        self.player.update(d.x_robot_next, t_now)
        if self.decisions == "inline" and step_s > self.period:
            self.decisions_late += 1  # (threaded: counted by the calls that found it busy)
        self.log.add(t_dec, label, q, d, self.decider.player.current.symbol,  # type: ignore[union-attr]
                     self.player.current.symbol, step_s)  # type: ignore[union-attr]

    def _observe(self, q: np.ndarray) -> np.ndarray:
        """The person's observation of frame ``q`` (see ``person_velocity_s``; relative to
        the person's rest posture if the model says so: :class:`~.person.PersonObserver`)."""
        return self.observer.step(q)

    @property
    def finished(self) -> bool:
        """The person's input has ended (:attr:`person_ended`) and the robot's reply has
        played out (back at rest, or its pattern and settling over): the closed loop ends
        the run here (:func:`~mimetic_control.loop.run_closed_loop`)."""
        if self.person_ended is None or not self.person_ended():
            return False
        cur = self.player.current
        return (cur is None or cur.symbol == self._rest
                or self._t >= cur.end + self.player.settle_s)

    def reference(self, t: float) -> tuple[np.ndarray, str]:
        """Joint reference ``(q_ref (20,) [rad], support label)`` at time ``t`` [s]."""
        self._t = t
        frame = self.person(t)
        if frame is not None:
            q, label = frame
            self.window.append(self._observe(np.asarray(q, dtype=np.float64)))
            if len(self.window) == self.window.maxlen:
                window = np.stack(self.window)
                x_robot = self.player.point()
                if self.decisions == "inline":
                    self._decide(t, window, x_robot)
                    self._apply(t, label, q)
                elif self._worker is not None and self._worker.is_alive():
                    self.decisions_late += 1  # still deciding: keep playing the last one
                else:
                    self._apply(t, label, q)
                    self._worker = threading.Thread(target=self._decide,
                                                    args=(t, window, x_robot), daemon=True)
                    self._worker.start()
        q_ref, support = self.player.sample(t)
        self.pattern = self.model.robot_space.names[self.player.current.symbol]  # type: ignore[union-attr]
        return q_ref, support

    def close(self) -> None:
        """Wait for a running decision (threaded mode)."""
        if self._worker is not None:
            self._worker.join(timeout=5.0)
