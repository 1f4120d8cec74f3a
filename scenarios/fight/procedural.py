"""Procedural fights: the embedded training data of the interaction level (no external data).

A fight is two joint streams sampled every ``dt`` (30 ms) -- the *person* and the robot's
*demonstrated reply* -- and the list of attacks. Both parties have the humanoid's kinematics
(20 joints, :mod:`mimetic_robot.motions` patterns), but they are not the same mover:

- **The person** has a style of their own (:class:`PersonStyle`, drawn once per fight):
  tempo (``speed``), ``amplitude``, a posture bias of the arms, and punches aimed at the
  robot's head, not straight ahead like the robot's own (an extra shoulder elevation
  ``aim`` and adduction ``inward``, both proportional to the arm's extension). Every attack
  is drawn anew (the motion library's random variation, amplitude and speed around the
  style). Between attacks the person idles
  (guard or idle sway) for a random time.
- **The robot's demonstrated replies** are the paper's (Fig. 6): a punch is answered by a duck
  then a counter-punch with the other hand, a kick by a leg guard then a counter-kick with the
  other leg, idling by the guard; each reply starts after a human-like reaction delay
  (uniform in ``reaction_s``). The robot is never a copy of the person: its reply is a
  different motion, at the robot's own nominal tempo.

:func:`procedural_fight` samples one fight; :data:`REPLIES` is the demonstrated rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from mimetic_robot import motions
from mimetic_robot.model import JOINT_NAMES, STAND_POSE, joint_limits

from mimetic.errors import ConfigError

__all__ = [
    "ATTACKS", "REPLIES", "DEFENCES", "PERSON_PATTERNS", "ROBOT_PATTERNS", "PersonStyle",
    "Attack", "Fight", "sample_style", "person_pattern", "robot_demo", "procedural_fight",
]  # fmt: skip

ATTACKS: tuple[str, ...] = ("punch_left", "punch_right", "kick_left", "kick_right")
#: the demonstrated reply to each attack: (defence, counter)
REPLIES: dict[str, tuple[str, str]] = {
    "punch_left": ("duck", "punch_right"),
    "punch_right": ("duck", "punch_left"),
    "kick_left": ("leg_guard", "kick_right"),
    "kick_right": ("leg_guard", "kick_left"),
}
DEFENCES: frozenset[str] = frozenset(d for d, _ in REPLIES.values())
#: the person's repertoire: the attacks and two ways to idle
PERSON_PATTERNS: tuple[str, ...] = ("guard", "idle_sway", *ATTACKS)
#: the robot's repertoire in the fight
ROBOT_PATTERNS: tuple[str, ...] = ("guard", "duck", "leg_guard", *ATTACKS)

_J = {n: i for i, n in enumerate(JOINT_NAMES)}
_ARMS = np.array([_J[n] for n in JOINT_NAMES if n[2:].startswith(("shoulder", "elbow"))])


@dataclass(frozen=True)
class PersonStyle:
    """How one person moves.

    Attributes:
        speed: tempo factor of every pattern (durations divided by it).
        amplitude: amplitude factor of every pattern.
        aim: extra shoulder elevation of a punching arm at full extension [rad] (< 0 raises).
        inward: extra shoulder adduction of a punching arm at full extension [rad] (toward
            the midline: the fist goes to the opponent's head, not past it).
        arm_bias: (20,) constant posture bias on the arm joints [rad] (0 elsewhere).
    """

    speed: float
    amplitude: float
    aim: float
    inward: float
    arm_bias: np.ndarray


def sample_style(rng: np.random.Generator, *, speed: tuple[float, float] = (0.7, 0.9),
                 amplitude: tuple[float, float] = (0.95, 1.2),
                 aim: tuple[float, float] = (-0.6, -0.45),
                 inward: tuple[float, float] = (0.25, 0.35),
                 bias_sd: float = 0.05) -> PersonStyle:
    """Draw a person's style (ranges uniform; ``bias_sd`` [rad] per arm joint)."""
    bias = np.zeros(len(JOINT_NAMES))
    bias[_ARMS] = rng.normal(0.0, bias_sd, _ARMS.size)
    return PersonStyle(float(rng.uniform(*speed)), float(rng.uniform(*amplitude)),
                       float(rng.uniform(*aim)), float(rng.uniform(*inward)), bias)


def person_pattern(name: str, style: PersonStyle, rng: np.random.Generator, *,
                   dt: float = 0.03, jitter: float = 0.1, variation: float = 1.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """One pattern performed by a person of ``style``: ``(q (T, 20) [rad], support (T,))``
    (the support says which foot carries the person: it places the person's body).

    Amplitude and speed are the style's, each jittered by ``jitter`` (relative, uniform);
    punches get the style's ``aim``; the arm bias is added everywhere.
    """
    if name not in PERSON_PATTERNS:
        raise ConfigError(f"unknown person pattern {name!r}; expected one of "
                          f"{', '.join(PERSON_PATTERNS)}", field="pattern")
    amp = style.amplitude * float(rng.uniform(1.0 - jitter, 1.0 + jitter))
    spd = style.speed * float(rng.uniform(1.0 - jitter, 1.0 + jitter))
    demo = motions.sample_demonstration(name, rng, amplitude=amp, speed=spd,
                                        variation=variation, dt=dt)
    q = np.array(demo.q)
    if name.startswith("punch"):
        side = name.split("_")[1][0]  # "l" or "r"
        elbow = q[:, _J[f"{side}_elbow"]] - STAND_POSE[_J[f"{side}_elbow"]]
        ext = np.abs(elbow) / max(float(np.abs(elbow).max()), 1e-9)
        q[:, _J[f"{side}_shoulder_pitch"]] += style.aim * ext
        sign = -1.0 if side == "l" else 1.0  # adduction: left roll < 0, right roll > 0
        q[:, _J[f"{side}_shoulder_roll"]] += sign * style.inward * ext
    lo, hi = joint_limits()
    return np.clip(q + style.arm_bias, lo + 0.01, hi - 0.01), np.asarray(demo.support).astype(str)


@dataclass(frozen=True)
class Attack:
    """One attack of a fight (frames of the fight's streams).

    Attributes:
        name: the attack pattern. onset: first frame of the attack. end: frame after its
        last. reply_start: first frame of the demonstrated defence (-1 without replies).
        counter_start: first frame of the counter. reply_end: frame after the counter.
    """

    name: str
    onset: int
    end: int
    reply_start: int = -1
    counter_start: int = -1
    reply_end: int = -1


@dataclass(frozen=True)
class Fight:
    """A procedural fight: ``person (T, 20)`` and ``robot (T, 20)`` [rad] every ``dt`` [s],
    the ``attacks``, the person's ``style``, per frame the pattern each party performs
    (``person_labels``, ``robot_labels``) and the person's support (``person_support``).
    ``style`` is None for a fight whose person is a recording (:mod:`.real`)."""

    person: np.ndarray
    robot: np.ndarray
    dt: float
    attacks: tuple[Attack, ...]
    style: PersonStyle | None
    person_labels: np.ndarray
    robot_labels: np.ndarray
    person_support: np.ndarray

    @property
    def duration(self) -> float:
        """Length [s]."""
        return self.person.shape[0] * self.dt


def robot_demo(name: str, rng: np.random.Generator, dt: float) -> np.ndarray:
    """The robot's own performance of one pattern ``(T, 20)`` [rad] (nominal tempo, small
    variation), frames ``dt`` [s] apart: its demonstrated replies and guard."""
    return np.array(motions.sample_demonstration(
        name, rng, amplitude=float(rng.uniform(0.95, 1.05)), speed=float(rng.uniform(0.95, 1.05)),
        variation=0.5, dt=dt).q)


def procedural_fight(
    rng: np.random.Generator,
    duration: float,
    *,
    dt: float = 0.03,
    style: PersonStyle | None = None,
    attacks: tuple[str, ...] = ATTACKS,
    idle_s: tuple[float, float] = (0.8, 2.0),
    reaction_s: tuple[float, float] = (0.3, 0.4),
    lead_s: float = 1.0,
) -> Fight:
    """Sample a fight of about ``duration`` [s] (see module doc).

    The person idles ``lead_s`` [s] first, then alternates an attack (uniform over
    ``attacks``) and an idle stretch: until the robot's demonstrated reply is over, then
    uniform ``idle_s`` [s] more (turn taking). The robot guards whenever it is not
    replying.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise ConfigError(f"must be > 0 [s], got {duration!r}", field="duration")
    style = sample_style(rng) if style is None else style
    person: list[np.ndarray] = []
    labels: list[str] = []
    support: list[np.ndarray] = []
    robot = []
    made: list[Attack] = []
    n_total = int(round(duration / dt))

    def idle(n_frames: int) -> None:
        while n_frames > 0:
            name = "idle_sway" if rng.random() < 0.3 else "guard"
            q, sup = person_pattern(name, style, rng, dt=dt)
            person.append(q[:n_frames])
            support.append(sup[:n_frames])
            labels.extend([name] * len(q[:n_frames]))
            n_frames -= len(q)

    idle(int(round(lead_s / dt)))
    n = sum(len(p) for p in person)
    while n < n_total:
        name = attacks[int(rng.integers(len(attacks)))]
        q, sup = person_pattern(name, style, rng, dt=dt)
        onset = n
        person.append(q)
        support.append(sup)
        labels.extend([name] * len(q))
        n += len(q)
        defence, counter = REPLIES[name]
        start = onset + int(round(rng.uniform(*reaction_s) / dt))
        d = robot_demo(defence, rng, dt)
        c = robot_demo(counter, rng, dt)
        robot.append((start, np.vstack([d, c])))
        made.append(Attack(name, onset, n, start, start + len(d), start + len(d) + len(c)))
        gap = int(round(rng.uniform(*idle_s) / dt))
        idle(max(gap, start + len(d) + len(c) - n + gap))
        n = sum(len(p) for p in person)
    P = np.vstack(person)
    R = np.tile(np.asarray(STAND_POSE, dtype=np.float64), (P.shape[0], 1))
    rl = np.full(P.shape[0], "guard", dtype=object)
    for (start, q), a in zip(robot, made, strict=True):
        stop = min(start + len(q), P.shape[0])
        R[start:stop] = q[: stop - start]
        defence, counter = REPLIES[a.name]
        rl[start:min(a.counter_start, stop)] = defence
        rl[a.counter_start:stop] = counter
    # the robot guards when idle: its own guard pattern, looped, in the gaps
    guard = robot_demo("guard", rng, dt)
    busy = np.zeros(P.shape[0], dtype=bool)
    for start, q in robot:
        busy[start:start + len(q)] = True
    k = 0
    for i in range(P.shape[0]):
        if busy[i]:
            k = 0
            continue
        R[i] = guard[k % len(guard)]
        k += 1
    return Fight(P, R, dt, tuple(made), style, np.asarray(labels), rl.astype(str),
                 np.concatenate(support))
