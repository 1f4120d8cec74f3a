"""The configuration every proto-symbol training run on the robot's own patterns shares.

``mimetic demo`` (:class:`mimetic_scenarios.demo.DemoConfig`) and the imitation loop
(:class:`mimetic_scenarios.imitation.ImitationConfig`) both train a proto-symbol space on
random varied demonstrations of the robot's procedural patterns
(:func:`mimetic_robot.motions.sample_demonstration`) and recognise windows of ``span``
seconds; the fields they share are defined here once (checked by :mod:`mimetic.config`), and
the scenario schema (:mod:`mimetic_scenarios.schema`) reuses the demonstration ranges.
"""

from __future__ import annotations

from dataclasses import dataclass

from mimetic.config import Config, field

__all__ = ["SymbolTrainingConfig", "empty_range"]


@dataclass(frozen=True, kw_only=True)
class SymbolTrainingConfig(Config):
    """Training demonstrations and proto-symbol space (shared by the demo and imitation).

    Attributes:
        seed: master seed.
        n_train: training demonstrations per pattern (8 here and in the demo, 16 for
            imitation).
        amplitude: (min, max) of the uniform random amplitude factor of each demonstration.
        speed: (min, max) of the uniform random speed factor of each demonstration.
        variation: the motion library's variation level.
        n_states: HMM states per proto-symbol.
        n_dims: dimension of the proto-symbol space.
        n_iter: Baum-Welch iterations.
        dt: frame period of the demonstrations [s].
        span: recognition window ``W_span`` [s].
    """

    seed: int = field(0, lo=0, hi=2**32 - 1)
    n_train: int = field(8, lo=2, hi=200)
    amplitude: tuple[float, float] = field((0.8, 1.2), lo=0.0, hi=2.0, length=2)
    speed: tuple[float, float] = field((0.8, 1.25), lo=0.2, hi=3.0, length=2)
    variation: float = field(1.0, lo=0.0, hi=3.0)
    n_states: int = field(20, lo=1, hi=500)
    n_dims: int = field(3, lo=1)
    n_iter: int = field(20, lo=1, hi=10_000)
    dt: float = field(0.03, gt=0.0, unit="s")
    span: float = field(0.18, gt=0.0, unit="s")

    def validate(self) -> tuple[str, str] | None:
        return empty_range(self, ("amplitude", "speed"))


def empty_range(obj: object, keys: tuple[str, ...]) -> tuple[str, str] | None:
    """``validate()`` helper: the first ``(min, max)`` field of ``obj`` with min > max."""
    for key in keys:
        lo, hi = getattr(obj, key)
        if lo > hi:
            return (key, f"range [{lo}, {hi}] is empty: expected [min, max] with min <= max")
    return None
