"""Scenario YAML schema (validated like the controller config: mimetic.config).

The demonstration ranges of ``reference`` are those of
:class:`mimetic_scenarios.symbol_training.SymbolTrainingConfig`, the ``imitate`` fields those
of :class:`mimetic_scenarios.imitation.ImitationConfig` (defined once, there).

Example::

    name: kick_left
    description: repeated left kicks with random varied demonstrations
    duration_s: 10.0
    controller: default          # a packaged name (stepping_off) or a YAML path
    reference:
      kind: repeat               # stand | repeat | switch_storm
      patterns: [kick_left]
      amplitude: [0.8, 1.2]      # uniform range per demonstration
      speed: [0.85, 1.15]
      variation: 1.0
      gap_s: [0.0, 0.3]          # guard-pose hold between repetitions
    pushes:                      # inside the scenario: time + duration <= duration_s
      - {time: 2.0, direction: forward, impulse: 1.0, duration: 0.1}
    expect:                      # checked by `mimetic run` (mimetic_scenarios.expect)
      max_swing_foot_height_m: {min: 0.05}

A ``push_sweep:`` block (:class:`PushSweepSpec`) makes ``mimetic run`` bisect on the push
impulse instead, ``during: [stand, kick_left]`` standing and in mid single support.

``direction`` is ``forward``/``backward``/``left``/``right``, a diagonal (``forward_left``,
``forward_right``, ``backward_left``, ``backward_right``) or a 2- or 3-vector (world frame).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mimetic_control.loop import NAMED_DIRECTIONS
from mimetic_scenarios.expect import ExpectSpec
from mimetic_scenarios.fight.config import FightSpec
from mimetic_scenarios.imitation.config import ImitationConfig
from mimetic_scenarios.symbol_training import SymbolTrainingConfig, empty_range

from mimetic.config import Config, field, field_like, load

DIRECTION_NAMES = tuple(NAMED_DIRECTIONS)  # the four axes and the four diagonals
AXIS_NAMES = ("forward", "backward", "left", "right")
PATTERN_NAMES = ("guard", "punch_left", "punch_right", "duck", "leg_guard", "kick_left",
                 "kick_right", "step_back", "idle_sway")
STANDING = "stand"  # push_sweep.during: the standing robot (else a pattern name)


@dataclass(frozen=True)
class PushSpec(Config):
    """A trunk push: impulse [N s] over duration [s] starting at time [s]."""

    time: float = field(lo=0.0, hi=3600.0, unit="s")
    direction: Any = field(doc="forward/backward/left/right or a 2/3-vector")
    impulse: float = field(lo=0.0, hi=100.0, unit="N*s")
    duration: float = field(0.1, lo=0.01, hi=5.0, unit="s")

    def validate(self) -> tuple[str, str] | None:
        d = self.direction
        if isinstance(d, str):
            if d not in DIRECTION_NAMES:
                return ("direction", f"unknown direction {d!r}: expected one of "
                                     f"{', '.join(DIRECTION_NAMES)} or a 2/3-vector")
            return None
        if isinstance(d, list | tuple) and len(d) in (2, 3) and all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in d
        ) and any(abs(float(x)) > 0 for x in d):
            return None
        return ("direction", f"expected a named direction ({', '.join(DIRECTION_NAMES)}) or "
                             f"a non-zero 2/3-vector of numbers, got {d!r}")

    def vector(self) -> tuple[float, float, float]:
        """Direction as a 3-vector (world frame, not normalised)."""
        if isinstance(self.direction, str):
            return NAMED_DIRECTIONS[self.direction]
        v = [float(x) for x in self.direction]
        return (v[0], v[1], v[2] if len(v) == 3 else 0.0)


@dataclass(frozen=True)
class ReferenceSpec(Config):
    """What the decision loop plays."""

    kind: str = field(choices=("stand", "repeat", "switch_storm", "imitate", "fight", "probe"))
    patterns: tuple[str, ...] = field((), choices=PATTERN_NAMES)
    amplitude: tuple[float, float] = field_like(SymbolTrainingConfig, "amplitude",
                                                default=(1.0, 1.0))
    speed: tuple[float, float] = field_like(SymbolTrainingConfig, "speed", default=(1.0, 1.0))
    variation: float = field_like(SymbolTrainingConfig, "variation")
    gap_s: tuple[float, ...] = field((0.0, 0.0), lo=0.0, hi=10.0, length=2, unit="s")
    switch_interval_s: tuple[float, ...] = field((0.2, 1.0), lo=0.03, hi=30.0, length=2,
                                                 unit="s")

    def validate(self) -> tuple[str, str] | None:
        problem = empty_range(self, ("amplitude", "speed", "gap_s", "switch_interval_s"))
        if problem:
            return problem
        if self.kind not in ("stand", "imitate", "fight", "probe") and not self.patterns:
            return ("patterns", f"kind {self.kind!r} needs at least one pattern "
                                f"({', '.join(PATTERN_NAMES)})")
        return None


@dataclass(frozen=True)
class PushSweepSpec(Config):
    """Bisection on the push impulse [N s] per direction (largest survived push)."""

    directions: tuple[str, ...] = field(AXIS_NAMES, choices=DIRECTION_NAMES)
    max_impulse: float = field(4.0, lo=0.01, hi=100.0, unit="N*s")
    tolerance: float = field(0.05, lo=0.001, hi=1.0, unit="N*s")
    push_time: float = field(1.0, lo=0.0, hi=60.0, unit="s")
    duration: float = field(0.1, lo=0.01, hi=5.0, unit="s")
    settle_s: float = field(2.0, lo=0.1, hi=60.0, unit="s")
    during: tuple[str, ...] = field((STANDING,), choices=(STANDING, *PATTERN_NAMES),
                                    doc="stand, or a pattern pushed mid single support")
    method: str = field("bisect", choices=("bisect", "first_fall"),
                        doc="bisect: bisection in [0, max_impulse] (assumes a larger push "
                            "never survives where a smaller one fell); first_fall: every "
                            "tolerance step from the smallest up, the limit the last one "
                            "survived before the first failure (a fall or, with clean, an "
                            "unclean run; several times the runs)")
    seeds: tuple[int, ...] = field((0,), lo=0, hi=2**31 - 1,
                                   doc="one bisection per seed: 0 the nominal run, any other "
                                       "a varied one (mimetic_scenarios.runner.push_sweep)")
    jitter_s: float = field(0.05, lo=0.0, hi=1.0, unit="s",
                            doc="a varied run's push starts up to this much earlier or later")
    mass_scale: float = field(0.05, lo=0.0, hi=0.5, doc="a varied run scales each body's "
                              "mass and inertia by up to this fraction either way")
    friction_scale: float = field(0.2, lo=0.0, hi=0.9, doc="a varied run scales the sliding "
                                  "friction of every geom (one factor) by up to this fraction")
    servo_scale: float = field(0.1, lo=0.0, hi=0.9, doc="a varied run scales each position "
                               "servo's stiffness and damping by up to this fraction")
    clean: bool = field(True, doc="a push counts as survived only without a fall, a "
                        "self-contact, a joint-limit violation or a NaN (false: no fall)")

    def validate(self) -> tuple[str, str] | None:
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            return ("seeds", f"expected at least one seed, each once, got {list(self.seeds)}")
        return None


@dataclass(frozen=True)
class ImitateStreamSpec(Config):
    """The person from the live MMSK stream on 127.0.0.1:port (``mimetic stream serve``)."""

    port: int = field(47800, lo=0, hi=65535)
    connect_s: float = field(10.0, lo=0.1, hi=3600.0, unit="s")
    person: int = field(0, lo=0, hi=254)


@dataclass(frozen=True)
class ImitateSpec(Config):
    """The ``imitate`` reference (:mod:`mimetic_scenarios.imitation`): whom to imitate and how.

    ``source`` is a motion file, absolute or relative to ``$MIMETIC_DATA``; ``stream`` the
    live stream instead (exactly one of the two). A file run lasts the clip plus ``tail_s``
    (at most ``duration_s``).
    """

    source: str = field("", doc="motion file: absolute or relative to $MIMETIC_DATA")
    stream: ImitateStreamSpec | None = field(None)
    tail_s: float = field(3.5, lo=0.0, hi=60.0, unit="s")
    hysteresis: int = field_like(ImitationConfig, "hysteresis")
    perform: str = field_like(ImitationConfig, "perform")
    arm_swing: float = field_like(ImitationConfig, "arm_swing")
    min_var: float = field_like(ImitationConfig, "min_var")
    n_train: int = field_like(ImitationConfig, "n_train")

    def validate(self) -> tuple[str, str] | None:
        if bool(self.source) == (self.stream is not None):
            return ("source", "give exactly one person: 'source: FILE' or 'stream: {port: N}'")
        return None


@dataclass(frozen=True)
class ScenarioSpec(Config):
    """Root of a scenario YAML."""

    name: str = field()
    duration_s: float = field(lo=0.01, hi=36000.0, unit="s")
    reference: ReferenceSpec = field()
    description: str = field("")
    controller: str = field("default")
    pushes: tuple[PushSpec, ...] = field(())
    push_sweep: PushSweepSpec | None = field(None)
    imitate: ImitateSpec | None = field(None)
    fight: FightSpec | None = field(None)
    expect: ExpectSpec = field(ExpectSpec(), doc="expectations checked by mimetic run")

    def validate(self) -> tuple[str, str] | None:
        for i, p in enumerate(self.pushes):
            if p.time >= self.duration_s:
                return (f"pushes[{i}].time", f"push at {p.time:g} s starts at or after the end "
                                            f"of the scenario (duration_s {self.duration_s:g} s)")
            if p.time + p.duration > self.duration_s + 1e-9:
                return (f"pushes[{i}].duration",
                        f"push from {p.time:g} s for {p.duration:g} s ends at "
                        f"{p.time + p.duration:g} s, after the end of the scenario "
                        f"(duration_s {self.duration_s:g} s)")
        if (self.reference.kind == "imitate") != (self.imitate is not None):
            return ("imitate", "reference kind 'imitate' and an 'imitate:' block go together")
        if (self.reference.kind == "fight") != (self.fight is not None):
            return ("fight", "reference kind 'fight' and a 'fight:' block go together")
        return None


SCENARIO_DIR = Path(__file__).parent


def load_scenario(path: str | Path) -> ScenarioSpec:
    """Load and validate a scenario YAML (raises ConfigError with file/key/line)."""
    return load(ScenarioSpec, path)


def resolve_scenario_path(name_or_path: str) -> Path:
    """A path as given, or ``scenarios/<name>.yaml`` of the package for a bare name."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    return SCENARIO_DIR / f"{name_or_path}.yaml"
