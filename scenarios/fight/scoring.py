"""The fight's score: for every attack, what the robot replied, how fast, and what landed.

- **Reply**: the first robot pattern (other than the guard) that starts after the attack's
  onset and before the next attack's, and is played for at least ``min_play_s`` (a pattern
  replaced sooner never became a motion: the controller's smoother absorbs it). Its start is
  the reply onset; ``reaction_latency_s`` = reply onset - attack onset.
- **Right reply**: the reply is the demonstrated defence of that attack
  (:data:`~mimetic_scenarios.fight.procedural.REPLIES`: duck for a punch, leg guard for a
  kick). The next such pattern is the counter; ``counter_rate`` counts demonstrated counters.
- **Hits taken / counters landed**: from the virtual hit test (:mod:`.hits`).

Attack onsets are the procedural person's ground truth (an attack that starts in the run's
last second is not scored: there is no time to answer it). For a recorded or live person the
attacks are the runs of the person's recognised symbol (an attack symbol for at least
``min_attack_s``), so the score then also contains the recognition's own errors.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from mimetic_scenarios.fight.hits import HitTest
from mimetic_scenarios.fight.procedural import ATTACKS, REPLIES

from mimetic.interaction.playback import PlayedPattern

__all__ = ["AttackScore", "score_fight", "attacks_from_labels"]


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
