"""The fight's score: for every attack, what the robot replied, how fast, and what landed.

- **Reply**: the first robot pattern (other than the guard) that starts after the attack's
  onset and before the next attack's, and is played for at least ``min_play_s`` (a pattern
  replaced sooner never became a motion: the controller's smoother absorbs it). Its start is
  the reply onset; ``reaction_latency_s`` = reply onset - attack onset.
- **Right reply**: the reply is the demonstrated defence of that attack
  (:data:`~mimetic_scenarios.fight.procedural.REPLIES`: duck for a punch, leg guard for a
  kick). The next such pattern is the counter; ``counter_rate`` counts demonstrated counters.
- **Hits taken / counters landed**: from the virtual hit test (:mod:`.hits`).
- **Pushes** (:func:`push_rows`): every trunk push of the run, with the person's attack and
  the robot's pattern under way when it began, the measured CoM velocity change along it and
  the recovery steps that followed.

Attack onsets are the procedural person's ground truth (an attack that starts in the run's
last second is not scored: there is no time to answer it). For a recorded or live person the
attacks are the runs of the person's recognised symbol (an attack symbol for at least
``min_attack_s``), so the score then also contains the recognition's own errors.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from mimetic_control.loop import NAMED_DIRECTIONS, Push
from mimetic_control.metrics import MetricsRecorder
from mimetic_scenarios.fight.hits import HitTest
from mimetic_scenarios.fight.procedural import ATTACKS, REPLIES

from mimetic.interaction.playback import PlayedPattern

__all__ = ["AttackScore", "score_fight", "attacks_from_labels", "push_rows"]

#: the CoM velocity is measured over this long before and after a push [s]
VELOCITY_WINDOW_S = 0.05
#: recovery steps this long after a push start (or until the next push) are its own [s]
RESPONSE_S = 1.5


@dataclass(frozen=True)
class AttackScore:
    """One attack's row of ``metrics.json`` (times [s])."""

    attack: str
    onset_s: float
    reply: str | None
    reply_onset_s: float | None
    latency_s: float | None
    right_reply: bool
    counter: str | None
    right_counter: bool
    hit: str  # "hit", "blocked", "missed"
    counter_landed: bool


def _played(history: Sequence[PlayedPattern], names: Sequence[str], t_end: float
            ) -> list[tuple[float, float, str, int]]:
    """(start, played time, name, history index) of every pattern (cut by the next one or
    the run's end)."""
    out = []
    for k, p in enumerate(history):
        stop = min(p.end, history[k + 1].start if k + 1 < len(history) else t_end)
        out.append((p.start, max(stop - p.start, 0.0), names[p.symbol], k))
    return out


def attacks_from_labels(t: np.ndarray, labels: Sequence[str], *, min_attack_s: float = 0.15,
                        attacks: Collection[str] = ATTACKS) -> list[tuple[str, float]]:
    """(attack, onset [s]) from per-decision person labels: runs of a label in ``attacks``
    (default the procedural person's)."""
    out: list[tuple[str, float]] = []
    i = 0
    n = len(labels)
    while i < n:
        j = i
        while j < n and labels[j] == labels[i]:
            j += 1
        if labels[i] in attacks and t[j - 1] - t[i] >= min_attack_s:
            out.append((str(labels[i]), float(t[i])))
        i = j
    return out


def score_fight(attacks: Sequence[tuple[str, float]], history: Sequence[PlayedPattern],
                names: Sequence[str], hits: HitTest, t_end: float, *,
                min_play_s: float = 0.2,
                replies: Mapping[str, tuple[str, str]] = REPLIES,
                ) -> tuple[dict[str, object], list[AttackScore]]:
    """Aggregate figures and per-attack rows (see module doc).

    Args:
        attacks: ``(attack pattern, onset [s])`` in time order.
        history: the robot player's patterns. names: robot symbol names.
        hits: the hit test of the run (attack keys = indices into ``attacks``; counter keys
            = indices into ``history``).
        t_end: end of the run [s]. min_play_s: shortest played pattern that counts [s].
        replies: the demonstrated ``(defence, counter)`` of every attack (a recorded
            person's attack classes, :data:`.real.REAL_REPLIES`, have their own).
    """
    played = _played(history, names, t_end)
    rows = []
    for i, (name, onset) in enumerate(attacks):
        nxt = attacks[i + 1][1] if i + 1 < len(attacks) else t_end
        mine = [p for p in played if onset <= p[0] < nxt and p[2] != "guard"
                and p[1] >= min_play_s]
        reply = mine[0] if mine else None
        counter = mine[1] if len(mine) > 1 else None
        defence, want = replies.get(name, (None, None))
        verdict = hits.attacks.get(i)
        landed = False
        if counter is not None:
            c = hits.counters.get(counter[3])
            landed = c is not None and c.verdict == "landed"
        rows.append(AttackScore(
            name, round(onset, 3), reply[2] if reply else None,
            round(reply[0], 3) if reply else None,
            round(reply[0] - onset, 3) if reply else None,
            bool(reply and reply[2] == defence), counter[2] if counter else None,
            bool(counter and counter[2] == want),
            verdict.verdict if verdict else "missed", landed))
    n = len(rows)
    lat = np.array([r.latency_s for r in rows if r.latency_s is not None])
    agg: dict[str, object] = {
        "attacks": n,
        "right_reply_rate": sum(r.right_reply for r in rows) / n if n else None,
        "counter_rate": sum(r.right_counter for r in rows) / n if n else None,
        "reaction_latency_s": {"median": float(np.median(lat)) if lat.size else None,
                               "p90": float(np.percentile(lat, 90)) if lat.size else None},
        "hits_taken": hits.hits_taken,
        "counters_landed": hits.counters_landed,
        "per_attack": [asdict(r) for r in rows],
    }
    return agg, rows


def _direction(v: Sequence[float]) -> str | list[float]:
    """A push direction's name (:data:`~mimetic_control.loop.NAMED_DIRECTIONS`) or its unit
    vector."""
    u = np.asarray(v, dtype=float) / np.linalg.norm(v)
    for name, d in NAMED_DIRECTIONS.items():
        if np.allclose(u, d, atol=1e-9):
            return name
    return [round(float(x), 4) for x in u]


def _com_dv(p: Push, rec: MetricsRecorder) -> float | None:
    """Measured CoM velocity change [m/s] along the push (horizontal): the mean velocity over
    :data:`VELOCITY_WINDOW_S` after the push minus that before it; None if the run ended
    before."""
    t = rec.t[:rec.n]
    nw = max(int(round(VELOCITY_WINDOW_S / rec.dt)), 1)
    i0 = int(np.searchsorted(t, p.time - 1e-9))
    i1 = int(np.searchsorted(t, p.time + p.duration - 1e-9))
    if i0 - nw < 0 or i1 + nw >= rec.n:
        return None
    com = rec.com_xy
    u = np.asarray(p.direction[:2], dtype=float)
    u = u / np.linalg.norm(u) if np.linalg.norm(u) > 0 else u
    dv = (com[i1 + nw] - com[i1] - (com[i0] - com[i0 - nw])) / (nw * rec.dt)
    return float(dv @ u)


def push_rows(pushes: Sequence[Push], landed: Sequence[Mapping[str, str | None]],
              rec: MetricsRecorder, steps: Sequence[tuple[float, Any]], t_end: float
              ) -> list[dict[str, Any]]:
    """One ``metrics.json`` row per push (in time order).

    Args:
        pushes: the run's pushes, sorted by time. landed: for each push that began, the
            person's attack (``attack``, None between attacks) and the robot's pattern
            (``robot``) under way at its first tick. rec: the run's traces.
        steps: ``(time [s], step)`` of every recovery step taken
            (:attr:`mimetic_control.stepping.StepRecovery.log`). t_end: end of the run [s].

    Row keys: ``time_s``, ``direction`` (name or unit vector), ``impulse_Ns``,
    ``duration_s``, ``applied`` (began before the run's end), ``attack``, ``robot``,
    ``com_dv_mps`` (the measured CoM velocity change along the push), ``recovery_steps``
    (steps started within :data:`RESPONSE_S` after it, before the next push) and
    ``first_step_s`` (the first one's delay after the push start, or None).
    """
    rows = []
    for i, p in enumerate(pushes):
        nxt = pushes[i + 1].time if i + 1 < len(pushes) else np.inf
        mine = [ts for ts, _ in steps if p.time - 1e-9 <= ts < min(nxt, p.time + RESPONSE_S)]
        ctx = landed[i] if i < len(landed) else {}
        rows.append({
            "time_s": round(float(p.time), 4), "direction": _direction(p.direction),
            "impulse_Ns": float(p.impulse), "duration_s": float(p.duration),
            "applied": bool(p.time < t_end and i < len(landed)),
            "attack": ctx.get("attack"), "robot": ctx.get("robot"),
            "com_dv_mps": _com_dv(p, rec),
            "recovery_steps": len(mine),
            "first_step_s": round(mine[0] - p.time, 3) if mine else None,
        })
    return rows
