"""The virtual hit test of the fight: fists and feet against bodies, at the ghost's distance.

The fight is virtual (as at EXPO 2005: no physical contact). The person -- a second copy of
the humanoid's kinematics -- stands ``distance`` [m] in front of the robot, facing it
(:meth:`~mimetic_robot.body_points.BodyPoints.place`). Body parts are spheres around the
centres of the MJCF collision geoms, with the radii of :data:`TARGETS` and :data:`STRIKERS`
(close to the geoms' own sizes).

- **Hits taken.** While the person performs an attack, its striking part (the fist of a
  punch, the sole of a kick) touching any of the robot's :data:`TARGETS` is a hit, unless it
  touched the robot's guarding leg first: a robot sole or shank of a foot lifted more than
  ``lift_m`` (the leg guard) blocks a kick. One verdict per attack: the first contact
  decides (``"hit"`` or ``"blocked"``; none = ``"missed"``, e.g. ducked).
- **Counters landed.** While the robot performs an attack pattern (its counter), its
  striking part touching any of the person's :data:`TARGETS` lands the counter (one per
  robot pattern).

:class:`HitTest` is fed body points every control tick by the closed loop's frame callback
(robot: from MuJoCo's simulated geoms; person: forward kinematics of its joint angles).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from mimetic_robot.body_points import PARTS

__all__ = ["TARGETS", "STRIKERS", "HitTest", "AttackVerdict"]

_P = {n: i for i, n in enumerate(PARTS)}
#: target parts and their radii [m]
TARGETS: dict[str, float] = {
    "head": 0.045, "torso": 0.075, "pelvis": 0.04, "l_upper_arm": 0.035, "r_upper_arm": 0.035,
    "l_thigh": 0.03, "r_thigh": 0.03, "l_shank": 0.03, "r_shank": 0.03,
}
#: striking part and its radius [m] for every attack pattern
STRIKERS: dict[str, tuple[str, float]] = {
    "punch_left": ("l_fist", 0.02), "punch_right": ("r_fist", 0.02),
    "kick_left": ("l_sole", 0.04), "kick_right": ("r_sole", 0.04),
}
_GUARD = {"l_sole": 0.04, "l_shank": 0.03, "r_sole": 0.04, "r_shank": 0.03}
_T_IDX = np.array([_P[n] for n in TARGETS])
_T_RAD = np.array(list(TARGETS.values()))


@dataclass
class AttackVerdict:
    """Outcome of one attack (``key``: the caller's id) or one robot counter."""

    key: int
    name: str
    verdict: str = "missed"  # "hit", "blocked", "landed", "missed"
    time: float | None = None
    part: str | None = None
    closest_m: float = float("inf")  # smallest gap between striker and a target [m]


@dataclass
class HitTest:
    """Accumulates hits taken and counters landed (see module doc).

    Args:
        lift_m: a robot foot lifted more than this [m] above the floor guards with its leg.
        strikers: striking part and radius [m] of every attack and counter pattern
            (default :data:`STRIKERS`; a recorded person's classes add their own).
    """

    lift_m: float = 0.02
    strikers: dict[str, tuple[str, float]] = field(default_factory=lambda: dict(STRIKERS))
    attacks: dict[int, AttackVerdict] = field(default_factory=dict)
    counters: dict[int, AttackVerdict] = field(default_factory=dict)

    @staticmethod
    def _touch(strike: np.ndarray, r: float, body: np.ndarray, v: AttackVerdict) -> int | None:
        d = np.linalg.norm(body[_T_IDX] - strike, axis=1) - _T_RAD - r
        k = int(np.argmin(d))
        v.closest_m = min(v.closest_m, float(d[k]))
        return k if d[k] < 0.0 else None

    def step(self, t: float, robot: np.ndarray, person: np.ndarray, *,
             attack: tuple[int, str] | None, counter: tuple[int, str] | None) -> None:
        """One tick at ``t`` [s]: ``robot``, ``person`` ``(len(PARTS), 3)`` world positions
        [m]; ``attack`` / ``counter``: ``(id, pattern)`` the person / robot performs now."""
        if attack is not None and attack[1] in self.strikers:
            v = self.attacks.setdefault(attack[0], AttackVerdict(attack[0], attack[1]))
            if v.verdict == "missed":
                part, r = self.strikers[attack[1]]
                s = person[_P[part]]
                for g, rg in _GUARD.items():
                    foot = "l_sole" if g.startswith("l") else "r_sole"
                    if robot[_P[foot], 2] > self.lift_m and (
                        np.linalg.norm(robot[_P[g]] - s) < rg + r
                    ):
                        v.verdict, v.time, v.part = "blocked", t, g
                        break
                else:
                    k = self._touch(s, r, robot, v)
                    if k is not None:
                        v.verdict, v.time, v.part = "hit", t, list(TARGETS)[k]
        if counter is not None and counter[1] in self.strikers:
            c = self.counters.setdefault(counter[0], AttackVerdict(counter[0], counter[1]))
            if c.verdict == "missed":
                part, r = self.strikers[counter[1]]
                k = self._touch(robot[_P[part]], r, person, c)
                if k is not None:
                    c.verdict, c.time, c.part = "landed", t, list(TARGETS)[k]

    @property
    def hits_taken(self) -> int:
        """Attacks that hit the robot."""
        return sum(v.verdict == "hit" for v in self.attacks.values())

    @property
    def counters_landed(self) -> int:
        """Robot counters that touched the person."""
        return sum(v.verdict == "landed" for v in self.counters.values())
