"""Run one virtual fight in the MuJoCo closed loop and score it.

:func:`run_fight` wires the parts: the interaction model (loaded from ``spec.model`` or
trained on the fly), the person (procedural by default; a motion-capture clip or the live
stream with ``source``), the decision loop (:class:`~.reference.FightReference`), the
whole-body controller and MuJoCo (:func:`mimetic_control.loop.run_closed_loop`), the virtual
hit test (:mod:`.hits`, fed every control tick from the simulated robot and the person's
kinematics) and the score (:mod:`.scoring`). Its metrics are every stability key of a
scenario run plus the fight's (``attacks``, ``right_reply_rate``, ``reaction_latency_s``,
``hits_taken``, ``counters_landed``, ``decisions_late``, ``per_attack``...) and, with trunk
``pushes`` (those of the scenario YAML, :func:`mimetic_scenarios.build.make_pushes`), one row
per push (``pushes``: what the person and the robot were doing when it landed, the CoM
velocity it gave, the recovery steps it caused; :func:`~.scoring.push_rows`).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from mimetic_control.config import ControllerConfig
from mimetic_control.loop import Push, RunResult, run_closed_loop
from mimetic_robot.body_points import PARTS, BodyPoints
from mimetic_robot.support_schedule import support_from_motion
from mimetic_scenarios.fight.config import FightSpec
from mimetic_scenarios.fight.hits import STRIKERS, HitTest
from mimetic_scenarios.fight.person import FightPerson, ReactivePerson
from mimetic_scenarios.fight.procedural import REPLIES, sample_style
from mimetic_scenarios.fight.real import RealFightConfig, load_strikes, train_real_model
from mimetic_scenarios.fight.reference import FightReference
from mimetic_scenarios.fight.scoring import attacks_from_labels, push_rows, score_fight
from mimetic_scenarios.fight.training import FightTrainingConfig, train_fight_model
from mimetic_scenarios.imitation.feeds import FileFeed, PersonFeed, StreamFeed, load_person_motion

from mimetic.interaction.model import InteractionModel
from mimetic.interaction.strategy import Strategy, make_strategy
from mimetic.paths import data_root
from mimetic.stream.source import DEFAULT_CONNECT_S, open_receiver, parse_udp_source

__all__ = ["FightRun", "fight_model", "fight_reference", "procedural_person", "run_fight"]

Callback = Callable[[Any, Any], None]


@dataclass
class FightRun:
    """A finished fight: the loop's result, the decision loop, the person (None for a clip or
    the live stream), the hit test."""

    result: RunResult
    reference: FightReference
    fight: FightPerson | None
    hits: HitTest
    person_points: list[np.ndarray]

    @property
    def metrics(self) -> dict[str, Any]:
        """``metrics.json`` content."""
        return self.result.metrics


@functools.lru_cache(maxsize=4)
def _trained(cfg: FightTrainingConfig) -> InteractionModel:
    return train_fight_model(cfg)


@functools.lru_cache(maxsize=2)
def _trained_on_strikes(strikes: str, cfg: FightTrainingConfig) -> InteractionModel:
    p = Path(strikes).expanduser()
    found, idles, _ = load_strikes(p if p.is_absolute() else data_root() / p, dt=cfg.dt)
    return train_real_model(found, idles, RealFightConfig(training=cfg))


def fight_model(spec: FightSpec, *, progress: Callable[[str, float], None] | None = None
                ) -> InteractionModel:
    """The spec's saved model, or one trained on the fly with ``spec.training`` -- on
    procedural fights, or on the recorded strikes of ``spec.strikes`` (every subject) --
    trained once per process and settings: training is deterministic for its seed, and a
    batch of runs or a test suite need not retrain it; with ``progress``, always trained
    afresh."""
    if spec.model:
        return InteractionModel.load(spec.model)
    if spec.strikes:
        return _trained_on_strikes(spec.strikes, spec.training)
    if progress is not None:
        return train_fight_model(spec.training, progress=progress)
    return _trained(spec.training)


def procedural_person(spec: FightSpec, seed: int, dt: float) -> ReactivePerson:
    """The procedural person of a run (its own random stream: ``[seed, 10]``), taking turns
    with the robot (:class:`~.person.ReactivePerson`; attach ``robot_busy``)."""
    rng = np.random.default_rng([seed, 10])
    p = spec.person
    style = sample_style(rng, speed=p.speed, amplitude=p.amplitude, aim=p.aim,
                         inward=p.inward)
    return ReactivePerson(style, rng, dt=dt, attacks=p.attacks, idle_s=p.idle_s)


def _feed_person(source: str, dt: float, connect_s: float = DEFAULT_CONNECT_S
                 ) -> tuple[PersonFeed, float | None]:
    """A recorded clip (retargeted offline, replayed at real time) or ``udp:[HOST:]PORT`` (the
    live stream, 127.0.0.1 by default, retargeted online; the environment's stream key is
    required of it), as the imitate scenario reads them. A stream must send within
    ``connect_s`` [s] (else :class:`~mimetic.stream.source.StreamConnectError`)."""
    udp = parse_udp_source(source)
    if udp is not None:
        rx = open_receiver(*udp)
        try:
            feed = StreamFeed(rx, dt=dt, connect_s=connect_s, owns_receiver=True)
            feed.connect()
            return feed, None
        except BaseException:
            rx.close()
            raise
    feed = FileFeed.from_motion(load_person_motion(source), dt)
    return feed, feed.duration


#: attacks starting less than this before the end of a run are not scored [s]
UNSCORED_TAIL_S = 1.0
#: single support is kept this long after a generated pattern's foot is down [s]: the
#: controller's smoothed reference lags the generated kicks by up to ~0.35 s, so with the
#: library's 0.2 s the label returned to "double" while the real foot was still 6-7 cm up
#: (2 falls in 10 fights, both at the end of a kick)
LAG_S = 0.45


def annotate(q: np.ndarray, dt: float) -> np.ndarray:
    """Support schedule of a generated robot pattern (FK foot heights, :data:`LAG_S`)."""
    return support_from_motion(q, dt, lag_s=LAG_S)


def fight_reference(model: InteractionModel,
                    person_frame: Callable[[float], tuple[np.ndarray, str] | None],
                    strategy: Strategy, spec: FightSpec, *, dt: float = 0.03
                    ) -> FightReference:
    """The fight's decision loop for ``model`` with the settings of ``spec`` and of the model
    (its softmax temperature, person velocity window and meta lock); ``dt`` [s]: the decision
    period. :func:`run_fight` uses it; tests run it alone (no physics)."""
    return FightReference(model, person_frame, strategy, annotate=annotate, decision_period=dt,
                          decisions=spec.decisions, lookahead_s=spec.lookahead_s,
                          meta_hysteresis=spec.meta_hysteresis,
                          robot_hysteresis=spec.robot_hysteresis,
                          temperature=float(model.info.get("config", {}).get(
                              "temperature", spec.training.temperature)),
                          person_velocity_s=float(model.info.get("person_velocity_s", 0.0)),
                          meta_lock_s=(spec.meta_lock_s
                                       or float(model.info.get("meta_lock_s", 0.0)) or None))


def run_fight(
    spec: FightSpec,
    seed: int,
    duration: float,
    cfg: ControllerConfig,
    *,
    model: InteractionModel | None = None,
    strategy: Strategy | None = None,
    frame_callback: Callback | None = None,
    frame_rate: float = 30.0,
    source: str | None = None,
    on_start: Callable[[FightReference, list[np.ndarray]], None] | None = None,
    progress: Callable[[float], None] | None = None,
    person: FightPerson | None = None,
    pushes: Sequence[Push] = (),
    connect_s: float | None = None,
) -> FightRun:
    """One fight of ``duration`` [s] (see module doc).

    Args:
        spec: the fight block. seed: the procedural person's seed. cfg: controller config.
        model: a trained model (default :func:`fight_model`).
        strategy: overrides ``spec.strategy`` (tests inject one).
        frame_callback, frame_rate: video or viewer, called at ``frame_rate`` [Hz].
        source: overrides ``spec.source``: a motion file (absolute or under
            ``$MIMETIC_DATA``) or ``udp:PORT`` (the live stream).
        progress: ``f(fraction of the fight done)``, called once per simulated second.
        person: the attacker with known attacks (default: the procedural person of
            ``seed``; e.g. a recorded strike, :class:`~.real.RecordedAttacker`); ignored
            when a ``source`` is given.
        on_start: called once before the loop with the decision loop and the list that
            receives the person's body points at every frame (a video recorder reads both).
        pushes: trunk pushes during the fight (times from the fight's start [s]); a push at
            or after the run's end is listed as not applied.
        connect_s: a ``udp:`` source must send within this long [s] (default
            :data:`~mimetic.stream.source.DEFAULT_CONNECT_S`).
    """
    model = fight_model(spec) if model is None else model
    strategy = make_strategy(spec.strategy) if strategy is None else strategy
    dt = cfg.rates.decision_period_s
    src = spec.source if source is None else source
    fight: FightPerson | None = None
    feed: PersonFeed | None = None
    if src:
        feed, length = _feed_person(src, dt, DEFAULT_CONNECT_S if connect_s is None
                                    else connect_s)
        duration = duration if length is None else min(duration, length)

        def person_at(t: float) -> tuple[np.ndarray, str, str] | None:
            f = feed.frame_at(t)  # type: ignore[union-attr]
            return None if f is None else (f.q, "", "double")
    else:
        fight = procedural_person(spec, seed, dt) if person is None else person
        person_at = fight.frame

    body = BodyPoints()
    current: dict[str, Any] = {"points": None}

    def person_frame(t: float) -> tuple[np.ndarray, str] | None:
        f = person_at(t)
        if f is None:
            return None
        # the person moves once a decision period: place its body then, not every tick
        current["points"] = BodyPoints.place(body.points(f[0], f[2]), spec.distance_m)
        return f[0], f[1]

    ref = fight_reference(model, person_frame, strategy, spec, dt=dt)
    if isinstance(feed, StreamFeed):  # a stream that has ended ends the run (once replied)
        ref.person_ended = lambda: feed.ended  # type: ignore[union-attr]
    if fight is not None:
        rest = model.robot_space.index("guard")
        fight.robot_busy = lambda: (ref.player.current is not None
                                    and ref.player.current.symbol != rest)
    hits = HitTest(strikers={**STRIKERS, **(fight.strikers if fight is not None else {})})
    person_points: list[np.ndarray] = []
    ids: list[np.ndarray] = []
    next_frame = [0.0]
    next_tell = [1.0]
    pushed = sorted(pushes, key=lambda p: p.time)
    landed: list[dict[str, str | None]] = []  # what was under way when each push began

    def robot_pattern(t: float) -> str:
        cur = ref.player.current
        return "guard" if cur is None or t >= cur.end else model.robot_space.names[cur.symbol]

    def tick(m: Any, d: Any) -> None:
        if not ids:
            ids.append(np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, p)
                                 for p in PARTS]))
        t = float(d.time)
        while len(landed) < len(pushed) and t + 1e-9 >= pushed[len(landed)].time:
            attack = None if fight is None else fight.attack_at(t)
            landed.append({"attack": None if attack is None else attack[1],
                           "robot": robot_pattern(t)})
        if progress is not None and t >= next_tell[0]:
            next_tell[0] += 1.0
            progress(min(t / duration, 1.0))
        pp = current["points"]
        if pp is not None:
            attack = None if fight is None else fight.attack_at(t)
            cur = ref.player.current
            counter = None
            if cur is not None and t < cur.end:
                name = model.robot_space.names[cur.symbol]
                if name in STRIKERS:
                    counter = (len(ref.player.history) - 1, name)
            hits.step(t, d.geom_xpos[ids[0]], pp, attack=attack, counter=counter)
            if frame_callback is not None and t + 1e-9 >= next_frame[0]:
                next_frame[0] += 1.0 / frame_rate
                person_points.append(pp)
                frame_callback(m, d)

    if on_start is not None:
        on_start(ref, person_points)
    t0 = time.perf_counter()
    try:
        res = run_closed_loop(cfg, ref, duration, pushes=pushed, frame_callback=tick,
                              frame_rate=cfg.rates.wbc_hz)
    finally:
        ref.close()
        if feed is not None:
            feed.close()
    log = ref.log.arrays()
    t_end = float(res.metrics.get("sim_time_s", duration))
    # the demonstrated replies: the person's, or those the model was trained with
    replies = fight.replies if fight is not None else model.info.get("replies", REPLIES)
    if fight is not None:  # an attack in the run's last second cannot be answered: not scored
        attacks = [(a.name, a.onset * dt) for a in fight.attacks
                   if a.onset * dt < t_end - UNSCORED_TAIL_S]
    else:
        labels = [model.person_space.names[k] for k in log["person_best"]]
        attacks = [a for a in attacks_from_labels(log["t"], labels, attacks=tuple(replies))
                   if a[1] < t_end - UNSCORED_TAIL_S]
    agg, _ = score_fight(attacks, ref.player.history, model.robot_space.names, hits, t_end,
                         replies=replies)
    steps = np.asarray(log["step_s"]) * 1e6
    res.metrics.update(agg)
    res.metrics.update({
        "decisions": int(len(steps)),
        "decisions_late": int(ref.decisions_late),
        "decision_step_us": {"median": float(np.median(steps)) if steps.size else None,
                             "p99": float(np.percentile(steps, 99)) if steps.size else None},
        "strategy": strategy.name,
        # what the score counts as an attack: the person's own (ground truth), or -- for a
        # recorded or live person -- the runs of the recognised symbol (no ground truth)
        "attacks_from": "person" if fight is not None else "recognised",
        "fight_wall_s": round(time.perf_counter() - t0, 2),
    })
    if pushed:
        res.metrics["pushes"] = push_rows(pushed, landed, res.recorder,
                                          res.controller.recovery.log, t_end)
    if isinstance(feed, StreamFeed):  # the live person: timeouts, end, receiver counters
        res.metrics["stream"] = feed.stats()
    return FightRun(res, ref, fight, hits, person_points)
