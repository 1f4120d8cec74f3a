"""Real attackers in the virtual fight: recorded people's strikes, retargeted onto the humanoid.

The procedural fights (:mod:`.procedural`) are the embedded default. Here the person is a
recording: every labelled strike of a motion-capture dataset (PRECOG: right / left punches,
back fists, elbow strikes, front and side kicks of either leg; Kinect v1, 30 fps) retargeted
onto the robot's 20 joints (:mod:`mimetic_robot.datasets`, cached in ``$MIMETIC_CACHE``) and
resampled to the decision period.

- **A strike episode** (:func:`strike_episode`) is one labelled strike segment: the person
  stands ``lead_s`` in the segment's first pose, performs the strike as recorded, then holds
  its last pose until ``answer_s`` after the strike's onset (time for the robot's whole reply:
  a leg guard and a counter-kick take about 7 s with the settling). Episodes are short and
  independent: one strike, one reply, one closed-loop run each.
- **The attacker** (:class:`RecordedAttacker`) replays an episode at real time as the
  person's ghost (the strike is the score's ground truth; support from its FK foot heights).
- **The demonstrated replies** (:data:`REAL_REPLIES`) are the paper's: a duck then a
  counter-punch with the other hand for punches, back fists and elbow strikes (PRECOG's back
  fists and elbow strikes are mostly right-handed), a leg guard then a counter-kick with the
  other leg for kicks.
- **Training** (:func:`train_real_model`, on the training subjects only): the robot's space as
  in the procedural fights (its own motion library); the person's space, one proto-symbol per
  strike class plus ``none`` (the recordings' label-0 stretches between strikes and the
  standing poses that open and close the episodes), on the retargeted strikes as the fight
  observes them (:class:`~.person.PersonObserver`: relative to the person's rest posture); the
  meta space from one demonstrated interaction per training strike (the episode, then the
  demonstrated reply after a uniform ``reaction_s`` delay; :func:`~.training.fight_segments`).

Randomness: ``default_rng([seed, 5])`` for the demonstrated replies (``seed`` of the training
block); the robot's space and the meta generation use the procedural training's streams.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mimetic_robot.body_points import BodyPoints
from mimetic_robot.datasets import find_precog_csvs, segments_dataset
from mimetic_robot.model import STAND_POSE
from mimetic_robot.retarget_cache import RetargetCache, retarget_motions
from mimetic_robot.support_schedule import support_from_motion
from mimetic_scenarios.fight.person import PersonObserver
from mimetic_scenarios.fight.procedural import Attack, Fight, robot_demo
from mimetic_scenarios.fight.training import (
    IDLE_CLASS,
    FightTrainingConfig,
    assemble_model,
    fight_segments,
    fit_space,
    recognised_points,
    robot_demonstrations,
)

from mimetic.config import Config, field, to_dict
from mimetic.errors import DataFormatError
from mimetic.interaction.meta import joint_trajectory
from mimetic.interaction.model import InteractionModel
from mimetic.mocap.precog import load_precog
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = [
    "REAL_REPLIES", "EXCHANGES", "REAL_STRIKERS", "IDLE_LABEL", "StrikeSegment", "StrikeEpisode",
    "RealFightConfig", "resample", "person_observation", "load_strikes", "strike_episode",
    "RecordedAttacker", "robot_demo_pool", "demonstrated_fight", "train_real_model",
]  # fmt: skip

#: the demonstrated reply (defence, counter) to every strike class
REAL_REPLIES: dict[str, tuple[str, str]] = {
    "right_punch": ("duck", "punch_left"),
    "left_punch": ("duck", "punch_right"),
    "back_fist": ("duck", "punch_left"),
    "elbow_strike": ("duck", "punch_left"),
    "front_right_kick": ("leg_guard", "kick_left"),
    "side_right_kick": ("leg_guard", "kick_left"),
    "front_left_kick": ("leg_guard", "kick_right"),
    "side_left_kick": ("leg_guard", "kick_right"),
}
#: the interaction (meta class) of every strike class: strikes with the same demonstrated reply
#: -- those of the same limb -- are one interaction, as the procedural fights have one per
#: attacking limb (8 classes, one per strike, split the meta space between look-alike
#: interactions whose robot halves are identical)
EXCHANGES: dict[str, str] = {
    "right_punch": "right_arm_strike", "back_fist": "right_arm_strike",
    "elbow_strike": "right_arm_strike", "left_punch": "left_arm_strike",
    "front_right_kick": "right_leg_kick", "side_right_kick": "right_leg_kick",
    "front_left_kick": "left_leg_kick", "side_left_kick": "left_leg_kick",
}  # fmt: skip
#: striking body part and its radius [m] of every strike class (virtual hit test)
REAL_STRIKERS: dict[str, tuple[str, float]] = {
    "right_punch": ("r_fist", 0.02), "left_punch": ("l_fist", 0.02),
    "back_fist": ("r_fist", 0.02), "elbow_strike": ("r_forearm", 0.025),
    "front_right_kick": ("r_sole", 0.04), "side_right_kick": ("r_sole", 0.04),
    "front_left_kick": ("l_sole", 0.04), "side_left_kick": ("l_sole", 0.04),
}  # fmt: skip
#: the label of a recording's frames between strikes (PRECOG label 0)
IDLE_LABEL = "none"


@dataclass(frozen=True, kw_only=True)
class RealFightConfig(Config):
    """Settings of the fight against recorded attackers (fixed before any test subject was
    run; see ``mimetic eval fight``).

    Attributes:
        training: the robot's space and the meta space (:class:`FightTrainingConfig`, the
            procedural fight's defaults).
        lead_s: the person stands in the strike's first pose this long first [s].
        answer_s: an episode lasts this long after the strike's onset [s].
        reaction_s: range of the demonstrated replies' reaction delay [s] (as procedural).
        person_states: HMM states of the person's symbols (0: ``min(20, median strike
            length // 3)``, the rule of ``mimetic eval symbols``, on the training strikes).
        hold_s: the standing poses of the training episodes (first and last frame of every
            strike, held this long [s]) join the person's ``none`` symbol (0: not).
        velocity_s: the person's observation is ``[q; velocity_s * dq/dt]``
            (:func:`person_observation`): joint angles alone cannot tell a person standing in
            the pose a strike starts from from the strike's first frames (two development
            subjects: the first poses of their 60 strikes, held still for 6 frames, were
            recognised as a strike 51 times with the angles alone, twice with velocities
            times 0.1 s).
        rest_s, still_speed, rest_tau_s: > 0: relative to the person's own rest posture
            (:class:`~.person.PersonObserver`); 0: absolute angles. person_min_var: variance
            floor of the person's HMMs [rad^2]. People of another dataset need both
            (:data:`~.clips.CROSS_DATASET`), but on PRECOG they slow the replies.
        meta_lock_s: the fight's ``meta_lock_s`` with this model (saved in its ``info``): an
            interaction that has played this long [s] keeps its course. Left and right kicks
            are answered by the same leg guard, and while the robot guards and the person
            stands again the two exchanges look alike: without the lock the recognition
            wavers between them there and restarts the other exchange (its counter is the
            other leg's, or the leg guard is cut and started again).
    """

    training: FightTrainingConfig = field(FightTrainingConfig())
    lead_s: float = field(1.0, lo=0.2, hi=10.0, unit="s")
    answer_s: float = field(8.0, lo=1.0, hi=30.0, unit="s")
    reaction_s: tuple[float, float] = field((0.3, 0.4), lo=0.0, hi=2.0, unit="s")
    person_states: int = field(0, lo=0, hi=100)
    hold_s: float = field(0.5, lo=0.0, hi=5.0, unit="s")
    velocity_s: float = field(0.1, lo=0.0, hi=2.0, unit="s")
    meta_lock_s: float = field(0.5, lo=0.0, hi=30.0, unit="s")
    rest_s: float = field(0.0, lo=0.0, hi=30.0, unit="s")
    still_speed: float = field(6.0, gt=0.0, hi=100.0, unit="rad/s")
    rest_tau_s: float = field(10.0, lo=0.0, hi=3600.0, unit="s")
    person_min_var: float = field(1e-4, gt=0.0, hi=1.0, unit="rad^2")

    def observer(self) -> PersonObserver:
        """The person's observer of this model (:class:`~.person.PersonObserver`)."""
        return PersonObserver(self.training.dt, velocity_s=self.velocity_s, rest_s=self.rest_s,
                              still_speed=self.still_speed, rest_tau_s=self.rest_tau_s)

    def validate(self) -> tuple[str, str] | None:
        lo, hi = self.reaction_s
        if lo > hi:
            return ("reaction_s", f"empty range [{lo}, {hi}]: the first value is the minimum")
        return None


@dataclass(frozen=True)
class StrikeSegment:
    """One labelled stretch of a recording: ``q (T, 20)`` [rad], frames ``dt`` [s] apart;
    ``name`` the class (a strike or :data:`IDLE_LABEL`); ``subject``; ``source``
    (``file:start-stop`` in the recording's frames)."""

    q: np.ndarray
    dt: float
    name: str
    subject: str
    source: str


def resample(q: np.ndarray, dt_src: float, dt: float) -> np.ndarray:
    """Linear resampling of ``q (T, D)`` from period ``dt_src`` to ``dt`` [s] (first frame
    kept, last sample at or before the last frame)."""
    q = np.asarray(q, dtype=np.float64)
    t_src = np.arange(q.shape[0]) * dt_src
    t_new = np.arange(0.0, t_src[-1] + 1e-9, dt)
    return np.stack([np.interp(t_new, t_src, q[:, j]) for j in range(q.shape[1])], axis=1)


def person_observation(q: np.ndarray, dt: float, velocity_s: float, *, rest_s: float = 0.0,
                       still_speed: float = 6.0, rest_tau_s: float = 10.0) -> np.ndarray:
    """The person's observation ``(T, 40)`` of ``q (T, 20)`` [rad] seen from its first frame:
    the joint angles (relative to the rest posture if ``rest_s`` > 0) and their velocities
    [rad/s] times ``velocity_s`` [s] (:class:`~.person.PersonObserver`; the fight computes
    the same online, :class:`~.reference.FightReference`)."""
    return PersonObserver(dt, velocity_s=velocity_s, rest_s=rest_s, still_speed=still_speed,
                          rest_tau_s=rest_tau_s).run(q)


def load_strikes(path: str | Path, *, dt: float = 0.03, cache: bool = True
                 ) -> tuple[list[StrikeSegment], list[StrikeSegment], dict[str, int]]:
    """The strikes and the idle stretches of a PRECOG folder (or one ``Seq<K>_<N>.csv``),
    retargeted (through the cache unless ``cache`` is False) and resampled to ``dt`` [s].

    Returns:
        ``(strikes, idles, skipped)``: segments of the :data:`REAL_REPLIES` classes, label-0
        segments, and the count of segments of other classes (none in PRECOG).

    Raises:
        DataFormatError: no PRECOG file, or no strike of a known class.
    """
    p = Path(path)
    files = find_precog_csvs(p)
    if not files:
        raise DataFormatError("no PRECOG Seq<K>_<N>.csv file found (give the precog folder "
                              "or one CSV)", path=p)
    results, quirks = retarget_motions(((load_precog(f), str(f), "") for f in files),
                                       cache=RetargetCache(enabled=cache))
    ds = segments_dataset(results, skip_names=(), quirks=quirks, source=p)
    strikes: list[StrikeSegment] = []
    idles: list[StrikeSegment] = []
    skipped: dict[str, int] = {}
    for q, label, subject, name in zip(ds.sequences, ds.labels, ds.subjects, ds.names,
                                       strict=True):
        seg = StrikeSegment(resample(q, ds.dt, dt), dt, str(label), str(subject), str(name))
        if label == IDLE_LABEL:
            idles.append(seg)
        elif label in REAL_REPLIES:
            strikes.append(seg)
        else:
            skipped[str(label)] = skipped.get(str(label), 0) + 1
    if not strikes:
        raise DataFormatError(f"no strike of a known class ({', '.join(REAL_REPLIES)})",
                              path=p, field="labels")
    return strikes, idles, skipped


@dataclass(frozen=True)
class StrikeEpisode:
    """A strike as the fight's person (module doc): ``q (T, 20)`` [rad] and ``support (T,)``
    every ``dt`` [s]; the strike occupies frames ``onset`` to ``end`` (exclusive)."""

    segment: StrikeSegment
    q: np.ndarray
    support: np.ndarray
    onset: int
    end: int
    dt: float

    @property
    def duration(self) -> float:
        """Length [s]."""
        return self.q.shape[0] * self.dt


def strike_episode(seg: StrikeSegment, *, lead_s: float = 1.0, answer_s: float = 8.0,
                   body: BodyPoints | None = None) -> StrikeEpisode:
    """The episode of one strike segment (module doc); ``body`` reuses a kinematics model."""
    lead = int(round(lead_s / seg.dt))
    total = lead + max(int(round(answer_s / seg.dt)), seg.q.shape[0] + 1)
    tail = total - lead - seg.q.shape[0]
    q = np.vstack([np.repeat(seg.q[:1], lead, axis=0), seg.q,
                   np.repeat(seg.q[-1:], tail, axis=0)])
    # the holds stand as the strike's first and last frames do
    sup = np.asarray(support_from_motion(seg.q, seg.dt, lead_s=0.0, lag_s=0.0, body=body))
    support = np.concatenate([np.repeat(sup[:1], lead), sup, np.repeat(sup[-1:], tail)])
    return StrikeEpisode(seg, q, support.astype(str), lead, lead + seg.q.shape[0], seg.dt)


class RecordedAttacker:
    """A recorded strike replayed at real time as the fight's person (a
    :class:`~.person.FightPerson`); the episode does not wait for the robot."""

    replies = REAL_REPLIES
    strikers = REAL_STRIKERS

    def __init__(self, episode: StrikeEpisode) -> None:
        self.episode = episode
        self.dt = episode.dt
        self.attacks = [Attack(episode.segment.name, episode.onset, episode.end)]
        self.robot_busy: Callable[[], bool] = lambda: False

    def _k(self, t: float) -> int:
        return min(max(int(round(t / self.dt)), 0), self.episode.q.shape[0] - 1)

    def frame(self, t: float) -> tuple[np.ndarray, str, str]:
        """``(q (20,) [rad], class or "none", support)`` at ``t`` [s] (the last frame after
        the episode's end)."""
        k = self._k(t)
        e = self.episode
        label = e.segment.name if e.onset <= k < e.end else IDLE_LABEL
        return e.q[k], label, str(e.support[k])

    def attack_at(self, t: float) -> tuple[int, str] | None:
        """``(0, class)`` while the strike is under way."""
        k = int(round(t / self.dt))
        e = self.episode
        return (0, e.segment.name) if e.onset <= k < e.end else None


def robot_demo_pool(rng: np.random.Generator, dt: float, n: int = 8
                    ) -> dict[str, list[np.ndarray]]:
    """``n`` of the robot's own performances (:func:`~.procedural.robot_demo`) of the guard
    and of every defence and counter, from which the demonstrated replies are drawn."""
    names = sorted({"guard", *(x for r in REAL_REPLIES.values() for x in r)})
    return {k: [robot_demo(k, rng, dt) for _ in range(n)] for k in names}


def demonstrated_fight(episode: StrikeEpisode, rng: np.random.Generator,
                       demos: dict[str, list[np.ndarray]], *,
                       reaction_s: tuple[float, float] = (0.3, 0.4), tail_s: float = 1.0,
                       observe: Callable[[np.ndarray], np.ndarray] | None = None) -> Fight:
    """One demonstrated interaction: the episode as the person's part, the robot guarding,
    then after a reaction delay (uniform ``reaction_s`` [s] after the onset) its demonstrated
    reply (:data:`REAL_REPLIES`; performances drawn from ``demos``,
    :func:`robot_demo_pool`), then guarding again; cut ``tail_s`` [s] after the reply. Its
    attack is named after the interaction (:data:`EXCHANGES`), the meta class it trains.
    The fight's ``person`` is ``observe(q)`` (default: the joint angles)."""
    dt = episode.dt
    name = episode.segment.name
    defence, counter = REAL_REPLIES[name]

    def pick(k: str) -> np.ndarray:
        return demos[k][int(rng.integers(len(demos[k])))]

    start = episode.onset + int(round(rng.uniform(*reaction_s) / dt))
    d, c, guard = pick(defence), pick(counter), pick("guard")
    n = min(episode.q.shape[0], start + len(d) + len(c) + int(round(tail_s / dt)))
    R = np.tile(np.asarray(STAND_POSE, dtype=np.float64), (n, 1))
    labels = np.full(n, "guard", dtype=object)
    reply = np.vstack([d, c])
    stop = min(start + len(reply), n)
    R[start:stop] = reply[: stop - start]
    labels[start:min(start + len(d), stop)] = defence
    labels[start + len(d):stop] = counter
    idle = np.flatnonzero(labels == "guard")
    R[idle] = guard[np.concatenate([np.arange(start), np.arange(n - stop)]) % len(guard)]
    attack = Attack(EXCHANGES[name], episode.onset, episode.end, start, start + len(d), stop)
    k = np.arange(n)
    person_labels = np.where((k >= episode.onset) & (k < episode.end), name, IDLE_LABEL)
    person = episode.q[:n] if observe is None else observe(episode.q[:n])
    return Fight(person, R, dt, (attack,), None, person_labels, labels.astype(str),
                 episode.support[:n])


def _person_demos(episodes: Sequence[StrikeEpisode], idles: Sequence[StrikeSegment],
                  hold: int, observe: Callable[[np.ndarray], np.ndarray]
                  ) -> dict[str, list[np.ndarray]]:
    """The person's demonstrations: every strike as observed in its episode (seen from the
    episode's start, as the fight sees it), the idle stretches, and (``hold`` frames) the
    strikes' first and last poses held still."""
    demos: dict[str, list[np.ndarray]] = {}
    for e in episodes:
        demos.setdefault(e.segment.name, []).append(observe(e.q)[e.onset:e.end])
    none = [observe(s.q) for s in idles]
    if hold:
        none += [observe(np.repeat(e.segment.q[[i]], hold, axis=0))
                 for e in episodes for i in (0, -1)]
    demos[IDLE_LABEL] = none
    return dict(sorted(demos.items()))


@functools.lru_cache(maxsize=2)
def _robot_space(tc: FightTrainingConfig) -> ProtoSymbolSpace:
    return fit_space(robot_demonstrations(tc), tc)[0]  # deterministic: once per process


def train_real_model(strikes: Sequence[StrikeSegment], idles: Sequence[StrikeSegment],
                     cfg: RealFightConfig | None = None, *,
                     progress: Callable[[str, float], None] | None = None
                     ) -> InteractionModel:
    """The interaction model of the fight against recorded attackers (module doc), trained on
    ``strikes`` and ``idles`` (the training subjects' only)."""
    cfg = RealFightConfig() if cfg is None else cfg
    tc = cfg.training
    tell = progress or (lambda stage, frac: None)
    if not strikes:
        raise DataFormatError("no training strike", field="strikes")
    if any(abs(s.dt - tc.dt) > 1e-9 for s in (*strikes, *idles)):
        raise DataFormatError(f"segments must be resampled to the decision period {tc.dt} s",
                              field="dt")
    t0 = time.perf_counter()
    tell("robot proto-symbols", 0.0)
    robot_space = _robot_space(tc)
    tell("person proto-symbols", 0.2)
    states = cfg.person_states or int(min(20, max(2, int(np.median(
        [s.q.shape[0] for s in strikes])) // 3)))
    hold = int(round(cfg.hold_s / tc.dt))
    obs = cfg.observer().run
    body = BodyPoints()
    episodes = [strike_episode(s, lead_s=cfg.lead_s, answer_s=cfg.answer_s, body=body)
                for s in strikes]
    person_space, person_comp = fit_space(_person_demos(episodes, idles, hold, obs), tc,
                                          n_states=states, min_var=cfg.person_min_var)
    tell("demonstrated interactions", 0.5)
    rng = np.random.default_rng([tc.seed, 5])
    pool = robot_demo_pool(rng, tc.dt)
    segments: dict[str, list[np.ndarray]] = {}
    own: list[str] = []
    for ep in episodes:
        fight = demonstrated_fight(ep, rng, pool, reaction_s=cfg.reaction_s, observe=obs)
        own.extend(fight.robot_labels)
        for name, segs in fight_segments(fight, robot_space, person_space, tc,
                                         idle_person=(IDLE_LABEL,)).items():
            segments.setdefault(name, []).extend(segs)
    guard = robot_space.coords[robot_space.index("guard")]
    for s in idles:  # the recordings' own idle stretches: the robot guards
        if s.q.shape[0] > tc.meta_span_frames:
            x_h, _ = recognised_points(person_space, obs(s.q), tc.span,
                                       temperature=tc.temperature)
            x_r = np.repeat(guard[None], s.q.shape[0], axis=0)
            segments.setdefault(IDLE_CLASS, []).append(
                joint_trajectory(x_r, x_h, tc.meta_robot_scale))
    tell("meta proto-symbols", 0.8)
    model = assemble_model(robot_space, person_space, person_comp, own, segments, tc)
    model.info.update({
        "config": to_dict(tc), "real": to_dict(cfg), "person_states": states,
        "replies": dict(REAL_REPLIES), "person_velocity_s": cfg.velocity_s,
        "person_rest": cfg.observer().settings(),
        "meta_lock_s": cfg.meta_lock_s,
        "n_strikes": len(strikes), "n_idles": len(idles),
        "subjects": sorted({s.subject for s in strikes}),
        "train_s": round(time.perf_counter() - t0, 2),
    })
    tell("done", 1.0)
    return model
