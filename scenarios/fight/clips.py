"""Strikes of motion-capture clips without frame labels (Bandai-Namco: one BVH clip per
content, e.g. five left punches in ``dataset-1_punch_normal_001.bvh``), as the fight's
recorded attackers (:mod:`.real`).

- **Annotation** (:func:`annotate_strikes`): the strikes are found in the retargeted clip's
  own kinematics (:class:`~mimetic_robot.body_points.BodyPoints`, the robot's body, so the
  thresholds are in the robot's metres): a kick is a sole more than :data:`KICK_LIFT_M` above
  the floor (the other foot planted); a punch is a fist more than :data:`PUNCH_REACH_M` further
  forward of the torso than its median over the clip, not within :data:`KICK_GUARD_S` of a
  kick (the arms swing as a kick winds up). A strike's frames run from where its signal first
  exceeds :data:`EDGE` of its peak to where it falls below it again. The kicks are named
  ``front_<side>_kick`` (front and side kicks of a leg have the same demonstrated reply).
  The rules were fixed looking at the fist-reach and sole-height curves of the Bandai punch
  and kick clips (5 left punches, 5 right punches, 3 right kicks, each one seen in the
  curves), before any fight was run on them.
- **Segments** (:func:`load_clip_strikes`): every annotated strike as a
  :class:`~.real.StrikeSegment` (``subject`` = the clip's name, so that a clip is held out
  whole), and the stretches between strikes as the person's ``none``; retargeted as the
  fight's ``--source`` is (:class:`~mimetic_robot.retarget.Retargeter` at ``1 / dt``).
- **A whole clip as the attacker** (:class:`ClipAttacker`): the clip as ``--source`` plays
  it, with the annotated strikes as the ground truth of the score.
- **People of another dataset** (:data:`CROSS_DATASET`, settings of
  :class:`~.real.RealFightConfig`): a Bandai-Namco boxer fights from a crouch (hips and knees
  0.5-0.8 rad further bent than PRECOG's subjects): in absolute angles every frame of their
  guard was a strike. Relative to their own rest posture and with a variance floor of 0.03
  rad^2 (with PRECOG's 1e-4, PRECOG's still legs in punches made a boxer's hip-turning punch
  a kick), a model trained on PRECOG only answers all 13 strikes of the punch and kick clips
  right. Not the default: on held-out PRECOG subjects s01 and s02 it gave 55/60 right replies
  at a median latency of 0.36 s against 56/60 at 0.27 s (README).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np
from mimetic_robot.body_points import PARTS, BodyPoints
from mimetic_robot.retarget import Retargeter
from mimetic_robot.support_schedule import support_from_motion
from mimetic_scenarios.fight.procedural import Attack
from mimetic_scenarios.fight.real import IDLE_LABEL, REAL_REPLIES, REAL_STRIKERS, StrikeSegment
from mimetic_scenarios.imitation.feeds import load_person_motion

from mimetic.errors import DataFormatError

__all__ = ["KICK_LIFT_M", "PUNCH_REACH_M", "KICK_GUARD_S", "EDGE", "CROSS_DATASET",
           "annotate_strikes", "clip_q", "load_clip_strikes", "ClipAttacker"]

#: a sole this high above the floor is a kick [m]
KICK_LIFT_M = 0.08
#: a fist this much further forward of the torso than usual is a punch [m]
PUNCH_REACH_M = 0.05
#: fist peaks this close to a kick belong to the kick [s]
KICK_GUARD_S = 0.6
#: a strike's frames: where its signal exceeds this fraction of its peak
EDGE = 0.1
#: :class:`~.real.RealFightConfig` settings for people of another dataset (module doc)
CROSS_DATASET: dict[str, float] = {"rest_s": 1.0, "person_min_var": 0.03}


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    m = np.diff(np.concatenate([[0], np.asarray(mask, dtype=int), [0]]))
    return list(zip(np.flatnonzero(m == 1).tolist(), np.flatnonzero(m == -1).tolist(),
                    strict=True))


def _extent(sig: np.ndarray, a: int, b: int) -> tuple[int, int]:
    """The frames around the peak of ``sig[a:b]`` above :data:`EDGE` of it."""
    pk = a + int(np.argmax(sig[a:b]))
    edge = EDGE * sig[pk]
    lo, hi = pk, pk + 1
    while lo > 0 and sig[lo - 1] > edge:
        lo -= 1
    while hi < len(sig) and sig[hi] > edge:
        hi += 1
    return lo, hi


def _merge(found: Iterable[tuple[str, int, int]]) -> list[tuple[str, int, int]]:
    out: list[tuple[str, int, int]] = []
    for name, lo, hi in sorted(found, key=lambda x: (x[1], x[2])):
        if out and out[-1][0] == name and lo < out[-1][2]:
            out[-1] = (name, out[-1][1], max(hi, out[-1][2]))
        else:
            out.append((name, lo, hi))
    return out


def annotate_strikes(q: np.ndarray, dt: float, body: BodyPoints | None = None
                     ) -> list[tuple[str, int, int]]:
    """The strikes of a retargeted clip ``q (T, 20)`` [rad], frames ``dt`` [s] apart: ``[(class,
    first frame, end frame (exclusive))]`` in time order (module doc)."""
    body = BodyPoints() if body is None else body
    q = np.asarray(q, dtype=np.float64)
    kicks: list[tuple[str, int, int]] = []
    for side, sole, planted in (("right", "r_sole", "left"), ("left", "l_sole", "right")):
        z = body.trajectory(q, np.full(len(q), planted))[:, PARTS.index(sole), 2]
        z = z - np.median(z)
        kicks += [(f"front_{side}_kick", *_extent(z, a, b)) for a, b in _runs(z > KICK_LIFT_M)]
    P = body.trajectory(q)
    torso = P[:, PARTS.index("torso"), 0]
    near = int(round(KICK_GUARD_S / dt))
    punches: list[tuple[str, int, int]] = []
    for side, fist in (("left", "l_fist"), ("right", "r_fist")):
        reach = P[:, PARTS.index(fist), 0] - torso
        reach = reach - np.median(reach)
        for a, b in _runs(reach > PUNCH_REACH_M):
            lo, hi = _extent(reach, a, b)
            if not any(lo < kb + near and hi > ka - near for _, ka, kb in kicks):
                punches.append((f"{side}_punch", lo, hi))
    return sorted(_merge(kicks) + _merge(punches), key=lambda x: x[1])


def clip_q(path: str | Path, dt: float = 0.03) -> np.ndarray:
    """A clip (absolute or under ``$MIMETIC_DATA``) retargeted at ``1 / dt`` [Hz] as the
    fight's ``--source`` retargets it: ``q (T, 20)`` [rad]."""
    return np.asarray(Retargeter().retarget(load_person_motion(path), rate=1.0 / dt).q)


def load_clip_strikes(paths: Iterable[str | Path], *, dt: float = 0.03,
                      min_idle_s: float = 0.3
                      ) -> tuple[list[StrikeSegment], list[StrikeSegment]]:
    """``(strikes, idles)`` of unlabelled clips (module doc); idle stretches shorter than
    ``min_idle_s`` [s] are left out.

    Raises:
        DataFormatError: a clip without any strike (naming it).
    """
    body = BodyPoints()
    strikes: list[StrikeSegment] = []
    idles: list[StrikeSegment] = []
    for path in paths:
        q = clip_q(path, dt)
        name = Path(path).stem
        found = annotate_strikes(q, dt, body)
        if not found:
            raise DataFormatError("no strike found (no fist reaching "
                                  f"{PUNCH_REACH_M} m forward, no sole {KICK_LIFT_M} m up)",
                                  path=path)
        busy = np.zeros(len(q), dtype=bool)
        for label, lo, hi in found:
            strikes.append(StrikeSegment(q[lo:hi], dt, label, name, f"{name}:{lo}-{hi}"))
            busy[lo:hi] = True
        for lo, hi in _runs(~busy):
            if (hi - lo) * dt >= min_idle_s:
                idles.append(StrikeSegment(q[lo:hi], dt, IDLE_LABEL, name, f"{name}:{lo}-{hi}"))
    return strikes, idles


class ClipAttacker:
    """A whole clip replayed at real time as the fight's person (a
    :class:`~.person.FightPerson`), its annotated strikes (:func:`annotate_strikes`) the
    attacks of the score; the clip does not wait for the robot (a boxer's punches 1.4 s
    apart come faster than the robot's replies). After the clip: its last pose."""

    replies = REAL_REPLIES
    strikers = REAL_STRIKERS

    def __init__(self, q: np.ndarray, dt: float, strikes: Sequence[tuple[str, int, int]],
                 body: BodyPoints | None = None) -> None:
        self.q = np.asarray(q, dtype=np.float64)
        self.dt = float(dt)
        self.support = np.asarray(support_from_motion(self.q, self.dt, lead_s=0.0, lag_s=0.0,
                                                      body=body)).astype(str)
        self.attacks = [Attack(name, lo, hi) for name, lo, hi in strikes]
        self.robot_busy: Callable[[], bool] = lambda: False

    @property
    def duration(self) -> float:
        """Length of the clip [s]."""
        return self.q.shape[0] * self.dt

    def frame(self, t: float) -> tuple[np.ndarray, str, str]:
        """``(q (20,) [rad], class or "none", support)`` at ``t`` [s]."""
        k = min(max(int(round(t / self.dt)), 0), self.q.shape[0] - 1)
        hit = self.attack_at(t)
        return self.q[k], IDLE_LABEL if hit is None else hit[1], str(self.support[k])

    def attack_at(self, t: float) -> tuple[int, str] | None:
        """``(index, class)`` of the strike under way at ``t`` [s], if any."""
        k = int(round(t / self.dt))
        for i, a in enumerate(self.attacks):
            if a.onset <= k < a.end:
                return i, a.name
        return None
