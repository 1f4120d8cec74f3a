"""Parameters of the imitation loop (:class:`ImitationConfig`), checked on construction.

The training fields are those of :class:`mimetic_scenarios.symbol_training.SymbolTrainingConfig`
(with 16 demonstrations per pattern instead of 8); the scenario schema's ``imitate:`` block
(:class:`mimetic_scenarios.schema.ImitateSpec`) reuses the fields defined here. Why the arm
swing and the variance floor: :mod:`mimetic_scenarios.imitation`.
"""

from __future__ import annotations

from dataclasses import dataclass

from mimetic_robot.motions import PATTERN_NAMES
from mimetic_scenarios.symbol_training import SymbolTrainingConfig

from mimetic.config import field, field_like

__all__ = ["IDLE_SYMBOLS", "ImitationConfig"]

#: Symbols that never make the robot start a pattern (it is at guard anyway).
IDLE_SYMBOLS: tuple[str, ...] = ("guard", "idle_sway")


@dataclass(frozen=True, kw_only=True)
class ImitationConfig(SymbolTrainingConfig):
    """Parameters of the imitation loop.

    Attributes:
        seed, n_train, amplitude, speed, variation, n_states, n_dims, n_iter, span: the
            training fields of :class:`SymbolTrainingConfig` (``n_train`` = 16 here; ``seed``
            also seeds the secondary motion and the performed patterns).
        dt: frame period of the demonstrations and of the person's frames [s] (= the decision
            period).
        arm_swing: secondary arm motion in single support: max shoulder-pitch offset [rad]
            (elbows half of it); 0 disables it (module doc).
        min_var: absolute variance floor of every HMM state [rad^2].
        temperature: softmax temperature of the recognition weights [nats/frame].
        hysteresis: consecutive windows with the same most likely symbol before it starts
            (7 windows = 210 ms: the symbol wins every window over 12 distinct frames;
            with 3, the Bandai punch clips start spurious kicks on 150-180 ms runs).
        idle: symbols that never start a pattern.
        perform: ``"generated"`` (the symbol's pattern generated from the space, support from
            its FK foot heights) or ``"demonstration"`` (a procedural library demonstration);
            :mod:`mimetic_scenarios.imitation`.
        perform_variation: variation level of performed demonstrations (amplitude and speed
            are nominal: 1; ``perform="demonstration"`` only).
        normalise_posture: subtract the person's neutral posture (median of the first
            ``neutral_s`` seconds of retargeted frames) and add ``STAND_POSE`` before
            recognition (off by default; see the module doc).
        neutral_s: length of the neutral-posture calibration [s].
        active_change: a window counts as *active* (it can start a pattern and it enters
            ``recognised_symbol``) when the person's posture changes by at least this [rad]
            across it: the 20-D norm of the difference between the means of its second and
            first halves (3 frames each, 90 ms apart; averaging halves the retargeting
            jitter). The robot's own guard, idle_sway and step_back never reach 0.3 rad,
            its punches and kicks do in 54 % / 26 % of their windows; the retargeted Bandai
            clips jitter and bounce at 0.1-0.3 rad between actions.
    """

    n_train: int = field_like(SymbolTrainingConfig, "n_train", default=16)
    arm_swing: float = field(1.0, lo=0.0, hi=2.0, unit="rad")
    min_var: float = field(0.03, lo=1e-8, hi=1.0, unit="rad^2")
    temperature: float = field(1.0, gt=0.0, unit="nats/frame")
    hysteresis: int = field(7, lo=1, hi=100)
    idle: tuple[str, ...] = field(IDLE_SYMBOLS, choices=PATTERN_NAMES)
    perform: str = field("generated", choices=("demonstration", "generated"))
    perform_variation: float = field_like(SymbolTrainingConfig, "variation", default=0.5)
    normalise_posture: bool = field(False)
    neutral_s: float = field(0.5, gt=0.0, unit="s")
    active_change: float = field(0.3, lo=0.0, unit="rad")
