"""The procedural person of an online fight, taking turns with the robot.

In the training fights (:func:`~.procedural.procedural_fight`) the person waits for the
robot's *demonstrated* reply. Online the robot's reply is its own generated motion, which
may take longer (the whole-body controller lags fast motions; after standing on one foot the
robot settles). :class:`ReactivePerson` therefore takes turns with the robot it faces: it
idles (guard or idle sway) for at least ``lead_s`` at the start, and after every attack until
the robot has been back at rest for a random ``idle_s`` [s] (uniform), then attacks (uniform
over ``attacks``, drawn anew with the person's style). Frames are produced on demand, one
decision period at a time; :attr:`ReactivePerson.attacks` lists the attacks so far
(:class:`~.procedural.Attack`, frame indices), the ground truth of the score.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Protocol

import numpy as np
from mimetic_scenarios.fight.hits import STRIKERS
from mimetic_scenarios.fight.procedural import (
    ATTACKS,
    REPLIES,
    Attack,
    PersonStyle,
    person_pattern,
)

__all__ = ["FightPerson", "ReactivePerson", "PersonObserver"]


class FightPerson(Protocol):
    """A person of the fight whose attacks are known (the ground truth of the score): the
    procedural :class:`ReactivePerson` or a recording (:class:`~.real.RecordedAttacker`).

    Attributes:
        attacks: the attacks so far (frame indices, ``dt`` apart).
        replies: the demonstrated ``(defence, counter)`` of each attack pattern.
        strikers: striking body part and radius [m] of each attack pattern (hit test).
        robot_busy: ``f() -> bool``, True while the robot replies (set by the fight).
    """

    attacks: list[Attack]
    replies: Mapping[str, tuple[str, str]]
    strikers: Mapping[str, tuple[str, float]]
    robot_busy: Callable[[], bool]

    def frame(self, t: float) -> tuple[np.ndarray, str, str]:
        """``(q (20,) [rad], pattern name, support)`` at time ``t`` [s]."""
        ...

    def attack_at(self, t: float) -> tuple[int, str] | None:
        """``(index, pattern)`` of the attack under way at ``t`` [s], if any."""
        ...

_BLEND = 4  # frames from the idle pose into an attack's first frame


class PersonObserver:
    """The person's observation, frame by frame: one definition for the training, the fight,
    a recorded clip and the live stream (the same code runs offline over a sequence,
    :meth:`run`, and online, :meth:`step`).

    The observation of a joint frame ``q (20,)`` [rad] is ``q - rest`` (``rest_s`` > 0; else
    ``q``), then, with ``velocity_s`` > 0, the backward-difference velocities [rad/s] times
    ``velocity_s`` [s] (0 on the first frame). ``rest`` is the person's own rest (guard)
    posture, estimated online from their *still* frames (joint speed, the norm of the 20
    velocities, below ``still_speed`` [rad/s]): the first frame, then the plain mean of the
    still frames of the first ``rest_s`` [s], then a running mean with time constant
    ``rest_tau_s`` [s] (0: frozen). People stand differently (a boxer's crouch bends hips and
    knees 0.5-0.8 rad more than a Kinect subject's upright stance): relative to their own
    rest, the same strike looks the same.

    Args:
        dt: frame period [s]. velocity_s, rest_s, still_speed, rest_tau_s: see above.
    """

    def __init__(self, dt: float, *, velocity_s: float = 0.0, rest_s: float = 0.0,
                 still_speed: float = 6.0, rest_tau_s: float = 10.0) -> None:
        self.dt = float(dt)
        self.velocity_s = float(velocity_s)
        self.rest_s = float(rest_s)
        self.still_speed = float(still_speed)
        self.rest_tau_s = float(rest_tau_s)
        self.reset()

    @classmethod
    def from_info(cls, info: Mapping[str, object], dt: float, *,
                  velocity_s: float | None = None) -> PersonObserver:
        """The observer of a trained model (``info["person_velocity_s"]`` and
        ``info["person_rest"]``, :meth:`settings`; a model without them: joint angles and
        velocities only, as it was trained); ``velocity_s`` overrides the model's."""
        rest = info.get("person_rest") or {}
        v = info.get("person_velocity_s", 0.0) if velocity_s is None else velocity_s
        return cls(dt, velocity_s=float(v),  # type: ignore[arg-type]
                   **{k: float(x) for k, x in dict(rest).items()})  # type: ignore[call-overload]

    def settings(self) -> dict[str, float]:
        """The rest estimate's settings (saved in a model's ``info["person_rest"]``)."""
        return {"rest_s": self.rest_s, "still_speed": self.still_speed,
                "rest_tau_s": self.rest_tau_s}

    def reset(self) -> None:
        """Forget the person (a new stream)."""
        self.rest: np.ndarray | None = None
        self._last: np.ndarray | None = None
        self._still = 0

    def step(self, q: np.ndarray) -> np.ndarray:
        """The observation of the next frame ``q (D,)`` [rad]."""
        q = np.asarray(q, dtype=np.float64)
        v = np.zeros_like(q) if self._last is None else (q - self._last) / self.dt
        self._last = q
        x = q
        if self.rest_s > 0.0:
            if self.rest is None:
                self.rest, self._still = q.copy(), 1
            elif float(np.linalg.norm(v)) < self.still_speed:
                self._still += 1
                if self._still * self.dt <= self.rest_s:
                    self.rest += (q - self.rest) / self._still
                elif self.rest_tau_s > 0.0:
                    self.rest += (q - self.rest) * min(1.0, self.dt / self.rest_tau_s)
            x = q - self.rest
        return np.concatenate([x, self.velocity_s * v]) if self.velocity_s > 0.0 else x

    def run(self, q: np.ndarray) -> np.ndarray:
        """The observations ``(T, D')`` of a whole sequence ``q (T, D)`` seen from its first
        frame (a fresh observer: :meth:`reset` first)."""
        self.reset()
        q = np.asarray(q, dtype=np.float64)
        return np.stack([self.step(x) for x in q]) if len(q) else q


class ReactivePerson:
    """A procedural person whose attacks wait for the robot (see module doc); a
    :class:`FightPerson`.

    Args:
        style: the person's style. rng: its random stream. dt: frame period [s].
        attacks: the attack patterns drawn from. idle_s: (min, max) rest of the robot
            before the next attack [s]. lead_s: idle time at the start [s].
        robot_busy: ``f() -> bool``, True while the robot is replying (set it after
            construction if the robot is built later).
    """

    replies: Mapping[str, tuple[str, str]] = REPLIES
    strikers: Mapping[str, tuple[str, float]] = STRIKERS

    def __init__(self, style: PersonStyle, rng: np.random.Generator, *, dt: float = 0.03,
                 attacks: Sequence[str] = ATTACKS, idle_s: tuple[float, float] = (0.8, 2.0),
                 lead_s: float = 1.0, robot_busy: Callable[[], bool] | None = None) -> None:
        self.style = style
        self.rng = rng
        self.dt = float(dt)
        self.choices = tuple(attacks)
        self.idle_s = idle_s
        self.lead = int(round(lead_s / dt))
        self.robot_busy = robot_busy or (lambda: False)
        self.q: list[np.ndarray] = []
        self.labels: list[str] = []
        self.support: list[str] = []
        self.attacks: list[Attack] = []
        self._queue: list[tuple[np.ndarray, str, str]] = []
        self._free_since: int | None = None
        self._gap = self._draw_gap()
        self._attacking = False

    def _draw_gap(self) -> int:
        return int(round(self.rng.uniform(*self.idle_s) / self.dt))

    def _push(self, name: str, *, blend: int = 0) -> None:
        q, sup = person_pattern(name, self.style, self.rng, dt=self.dt)
        if blend and self.q:  # smoothstep from the current pose into the pattern's first
            a = np.linspace(0.0, 1.0, blend + 2)[1:-1]
            a = a * a * (3.0 - 2.0 * a)
            lead = (1.0 - a)[:, None] * self.q[-1] + a[:, None] * q[0]
            self._queue.extend((x, name, str(sup[0])) for x in lead)
        self._queue.extend((q[i], name, str(sup[i])) for i in range(len(q)))

    def _next(self) -> None:
        """Produce the next frame."""
        k = len(self.q)
        if self._attacking and not self._queue:  # the attack is over
            a = self.attacks[-1]
            self.attacks[-1] = Attack(a.name, a.onset, k)
            self._attacking = False
            self._free_since, self._gap = None, self._draw_gap()
        if not self._attacking:
            if self.robot_busy():
                self._free_since = None
            elif self._free_since is None:
                self._free_since = k
            if (k >= self.lead and self._free_since is not None
                    and k - self._free_since >= self._gap):
                name = self.choices[int(self.rng.integers(len(self.choices)))]
                self._queue.clear()  # the idle motion is cut: blend into the attack
                self._push(name, blend=_BLEND)
                start = k + (_BLEND if self.q else 0)  # the attack's own first frame
                self.attacks.append(Attack(name, start, start))
                self._attacking = True
            elif not self._queue:
                self._push("idle_sway" if self.rng.random() < 0.3 else "guard", blend=2)
        q, label, sup = self._queue.pop(0)
        self.q.append(q)
        self.labels.append(label)
        self.support.append(sup)

    def attack_at(self, t: float) -> tuple[int, str] | None:
        """``(index, pattern)`` of the attack under way at time ``t`` [s], if any."""
        k = int(round(t / self.dt))
        for i in range(len(self.attacks) - 1, -1, -1):
            a = self.attacks[i]
            if a.onset <= k and (k < a.end or (a.end == a.onset and self._attacking)):
                return i, a.name
            if a.onset <= k:
                return None
        return None

    def frame(self, t: float) -> tuple[np.ndarray, str, str]:
        """``(q (20,) [rad], pattern name, support)`` of the person at time ``t`` [s]."""
        k = int(round(t / self.dt))
        while len(self.q) <= k:
            self._next()
        return self.q[k], self.labels[k], self.support[k]
