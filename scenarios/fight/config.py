"""The ``fight:`` block of a scenario YAML (:class:`FightSpec`), checked on construction.

Example (``scenarios/virtual_fight.yaml``)::

    reference: {kind: fight}
    fight:
      strategy: short_circuit      # or counter (designed), hold (guard only: the baseline)
      distance_m: 0.18             # the person stands this far in front, facing the robot
      decisions: inline            # or threaded (the control loop never waits)
      model: ""                    # a folder from `mimetic train`; empty: train on the fly
      strikes: ""                  # e.g. precog: train on recorded strikes (not procedural)
      training: {n_fights: 6}      # FightTrainingConfig fields
      person: {speed: [0.7, 0.9]}  # the procedural person's style ranges
"""

from __future__ import annotations

from dataclasses import dataclass

from mimetic_scenarios.fight.procedural import ATTACKS
from mimetic_scenarios.fight.reference import DECISION_MODES
from mimetic_scenarios.fight.training import FightTrainingConfig

from mimetic.config import Config, field
from mimetic.interaction.strategy import STRATEGIES

__all__ = ["PersonSpec", "FightSpec"]


@dataclass(frozen=True, kw_only=True)
class PersonSpec(Config):
    """The procedural person (:mod:`mimetic_scenarios.fight.procedural`): ranges of the
    style drawn once per run, the attacks and the idle time between them."""

    speed: tuple[float, float] = field((0.7, 0.9), lo=0.2, hi=3.0)
    amplitude: tuple[float, float] = field((0.95, 1.2), lo=0.0, hi=2.0)
    aim: tuple[float, float] = field((-0.6, -0.45), lo=-1.5, hi=1.5, unit="rad")
    inward: tuple[float, float] = field((0.25, 0.35), lo=-1.0, hi=1.0, unit="rad")
    idle_s: tuple[float, float] = field((0.8, 2.0), lo=0.0, hi=60.0, unit="s")
    attacks: tuple[str, ...] = field(ATTACKS, choices=ATTACKS)

    def validate(self) -> tuple[str, str] | None:
        for name in ("speed", "amplitude", "aim", "inward", "idle_s"):
            lo, hi = getattr(self, name)
            if lo > hi:
                return (name, f"empty range [{lo}, {hi}]: the first value is the minimum")
        if not self.attacks:
            return ("attacks", f"give at least one of {', '.join(ATTACKS)}")
        return None


@dataclass(frozen=True, kw_only=True)
class FightSpec(Config):
    """How the robot fights (see the module doc for the YAML).

    Attributes:
        strategy: interaction strategy (:mod:`mimetic.interaction.strategy`).
        distance_m: the person's distance in front of the robot [m] (virtual hit test).
        decisions: ``inline`` (deterministic) or ``threaded``.
        lookahead_s: ``x_R*`` is read this far ahead in the meta pattern [s].
        meta_hysteresis, robot_hysteresis: decisions a new dominant meta / robot symbol
            must last before its pattern starts.
        meta_lock_s: once an interaction's meta pattern has played this long [s], no other
            interaction takes over before its end (0: off, any may take over -- unless the
            model carries its own: one trained on recorded strikes does,
            :class:`~.real.RealFightConfig`).
        model: a saved interaction model folder (``mimetic train``); empty: train on the fly
            with ``training``.
        source: the person from a motion file (absolute or under ``$MIMETIC_DATA``) or
            ``udp:PORT`` (the live stream); empty: the procedural person.
        strikes: train on recorded strikes instead of procedural fights: a PRECOG folder
            (absolute or under ``$MIMETIC_DATA``), every subject's strikes
            (:func:`~.real.train_real_model` with ``training``); empty: procedural fights.
    """

    strategy: str = field("short_circuit", choices=STRATEGIES)
    distance_m: float = field(0.18, lo=0.1, hi=2.0, unit="m")
    decisions: str = field("inline", choices=DECISION_MODES)
    lookahead_s: float = field(0.3, lo=0.0, hi=2.0, unit="s")
    meta_hysteresis: int = field(1, lo=1, hi=50)
    robot_hysteresis: int = field(2, lo=1, hi=50)
    meta_lock_s: float = field(0.0, lo=0.0, hi=30.0, unit="s")
    model: str = field("")
    source: str = field("")
    strikes: str = field("")
    training: FightTrainingConfig = field(FightTrainingConfig())
    person: PersonSpec = field(PersonSpec())
