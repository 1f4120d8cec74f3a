"""The library of the robot's procedural motion patterns: named keyframe lists.

A pattern is a list of :class:`Keyframe` relative to the guard pose
(:data:`mimetic_robot.model.STAND_POSE`); :mod:`mimetic_robot.motions` turns it into joint
trajectories. Arms are keyed in joint space (deltas from the guard [rad]). Legs are keyed by the
pose of the trunk relative to the planted feet and, in single support, by the pose of the swing
foot. Stance parameters (deviations from the guard stance):

- ``drop`` [m]: pelvis lowered (bent knees).
- ``lean`` [rad]: trunk pitched forward (> 0) about the pelvis.
- ``side`` [m]: pelvis moved to the left (+y, > 0) or right (< 0): lateral weight shift.
- ``back`` [m]: pelvis moved backward (-x, > 0) or forward (< 0).

Swing foot offset from its planted place: ``(dx [m] forward, dy [m] outward, dz [m] up,
pitch [rad] > 0 toes down)``. Kicks and the leg guard first shift the pelvis over the stance foot
in double support and hold; the support label switches to the stance side in the middle of
that hold (before the foot lifts), the foot lifts, lands, holds again, the label switches back
to ``"double"`` in the middle of that hold, then the pelvis shifts back. Right-side patterns
are the mirror images (left <-> right) of the left-side ones.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from mimetic.errors import ConfigError

__all__ = [
    "PATTERN_NAMES", "SUPPORT_VALUES", "Offset", "Keyframe", "pattern_keys", "pattern_duration",
    "support_phases",
]  # fmt: skip

PATTERN_NAMES: tuple[str, ...] = (
    "guard", "punch_left", "punch_right", "duck", "leg_guard", "kick_left", "kick_right",
    "step_back", "idle_sway",
)  # fmt: skip
SUPPORT_VALUES: tuple[str, ...] = ("double", "left", "right")

Offset = tuple[float, float, float, float]
"""Swing foot offset ``(dx, dy outward, dz, pitch)`` [m, m, m, rad] (module docstring)."""


@dataclass(frozen=True)
class Keyframe:
    """A keyframe reached at the end of a segment of ``duration`` [s] (at speed 1).

    ``support`` is the support during that segment; in single support the other foot is the
    swing foot. ``hold=True`` repeats the previous keyframe (used to split a hold so that the
    support can switch in its middle)."""

    duration: float
    support: str = "double"
    stance: Mapping[str, float] = field(default_factory=dict)  # scaled stance deltas
    shift: float = 0.0  # unscaled lateral pelvis shift [m] (+y)
    arms: Mapping[str, float] = field(default_factory=dict)  # scaled joint deltas [rad]
    lift: Offset = (0.0, 0.0, 0.0, 0.0)  # unscaled swing foot offset
    swing: Offset = (0.0, 0.0, 0.0, 0.0)  # scaled swing foot offset
    hold: bool = False


_MIRROR_SIGN = ("hip_yaw", "hip_roll", "ankle_roll", "shoulder_roll", "shoulder_yaw")


def _mirror_deltas(d: Mapping[str, float]) -> dict[str, float]:
    return {
        ("r" if k[0] == "l" else "l") + k[1:]: (-v if k[2:] in _MIRROR_SIGN else v)
        for k, v in d.items()
    }


def _mirror_key(k: Keyframe) -> Keyframe:
    """The mirror image (left <-> right) of a keyframe; swing ``dy`` is outward, unchanged."""
    return Keyframe(
        duration=k.duration,
        support={"double": "double", "left": "right", "right": "left"}[k.support],
        stance={n: (-v if n == "side" else v) for n, v in k.stance.items()}, shift=-k.shift,
        arms=_mirror_deltas(k.arms), lift=k.lift, swing=k.swing, hold=k.hold,
    )  # fmt: skip


# ----------------------------------------------------------------------------- pattern library
# arm deltas relative to the guard (shoulder pitch -1.2, roll +-0.15, yaw -+0.4, elbow -1.9)
_PUNCH_L = {"l_shoulder_pitch": -0.38, "l_shoulder_roll": -0.2, "l_shoulder_yaw": 0.4,
            "l_elbow": 1.78, "r_shoulder_pitch": 0.1, "r_elbow": -0.15}  # fmt: skip
_WINDUP_L = {"l_elbow": -0.2, "l_shoulder_pitch": 0.1}
_COVER = {
    "l_shoulder_pitch": -0.3,
    "r_shoulder_pitch": -0.3,
    "l_elbow": -0.2,
    "r_elbow": -0.2,
}  # fists up to the face
_TIGHT = {"l_elbow": -0.2, "r_elbow": -0.2, "l_shoulder_pitch": -0.1, "r_shoulder_pitch": -0.1}
_SHIFT = 0.06  # [m] pelvis shift over the stance foot before single support
_PREP_DROP = 0.008  # [m] pelvis lowered with the shift: keeps the stance knee bent
_LIFT: Offset = (0.015, -0.045, 0.045, 0.0)  # minimum swing foot lift (not scaled)
_KNEE_UP: Offset = (0.05, 0.0, 0.045, 0.0)  # leg guard: knee up, foot below the knee
_CHAMBER: Offset = (0.02, 0.0, 0.035, 0.25)  # kick chamber: foot up under the knee, toes down
_EXTEND: Offset = (0.13, 0.0, 0.05, -0.45)  # kick: foot forward and up, sole first


def _single_support(side_up: str, middle: list[Keyframe]) -> list[Keyframe]:
    """Weight shift over the stance foot, hold (support switch), ``middle`` (swing phase, whose
    keys carry the single-support label), land, hold (switch back), shift back. Written for
    the left foot up; mirrored for the right."""
    keys = [
        Keyframe(0.70, "double", stance={"drop": _PREP_DROP}, shift=-_SHIFT, arms=_TIGHT),
        Keyframe(0.12, "double", hold=True),
        Keyframe(0.12, "right", hold=True),
        *middle,
        Keyframe(0.12, "right", hold=True),
        Keyframe(0.12, "double", hold=True),
        Keyframe(0.70, "double"),
    ]
    return keys if side_up == "left" else [_mirror_key(k) for k in keys]


def _ss(duration: float, arms: Mapping[str, float], lift: Offset, swing: Offset) -> Keyframe:
    """A single-support key (left foot up, weight on the right foot)."""
    return Keyframe(duration, "right", stance={"drop": _PREP_DROP}, shift=-_SHIFT, arms=arms,
                lift=lift, swing=swing)  # fmt: skip


_ZERO: Offset = (0.0, 0.0, 0.0, 0.0)


def _leg_guard() -> list[Keyframe]:
    return _single_support("left", [
        _ss(0.38, _COVER, _LIFT, _KNEE_UP),
        Keyframe(0.50, "right", hold=True),
        _ss(0.38, _TIGHT, _ZERO, _ZERO),  # foot down, weight still on the right foot
    ])  # fmt: skip


def _kick(side: str) -> list[Keyframe]:
    return _single_support(side, [
        _ss(0.32, _TIGHT, _LIFT, _CHAMBER),
        _ss(0.22, _TIGHT, _LIFT, _EXTEND),
        Keyframe(0.10, "right", hold=True),
        _ss(0.24, _TIGHT, _LIFT, _CHAMBER),
        _ss(0.38, _TIGHT, _ZERO, _ZERO),
    ])  # fmt: skip


def _punch(side: str) -> list[Keyframe]:
    keys = [
        Keyframe(0.15, stance={"lean": 0.04}, arms=_WINDUP_L),
        Keyframe(0.32, stance={"lean": 0.10, "back": -0.008}, arms=_PUNCH_L),
        Keyframe(0.12, hold=True),
        Keyframe(0.40),
    ]
    return keys if side == "left" else [_mirror_key(k) for k in keys]


_PATTERNS: dict[str, list[Keyframe]] = {
    "guard": [
        Keyframe(0.5, stance={"drop": 0.015},
             arms={"l_shoulder_pitch": -0.2, "r_shoulder_pitch": -0.2, "l_elbow": -0.15,
                   "r_elbow": -0.15}),
        Keyframe(0.5, stance={"drop": -0.005},
             arms={"l_shoulder_pitch": 0.1, "r_shoulder_pitch": 0.1}),
        Keyframe(0.4),
    ],
    "punch_left": _punch("left"),
    "punch_right": _punch("right"),
    "duck": [
        Keyframe(0.30, stance={"drop": 0.065, "lean": 0.25}, arms=_COVER),
        Keyframe(0.30, hold=True),
        Keyframe(0.45),
    ],
    "leg_guard": _leg_guard(),
    "kick_left": _kick("left"),
    "kick_right": _kick("right"),
    "step_back": [
        Keyframe(0.5, stance={"back": 0.022, "lean": -0.05, "drop": 0.005}, arms=_TIGHT),
        Keyframe(0.3, hold=True),
        Keyframe(0.5, stance={"back": -0.007}),
        Keyframe(0.4),
    ],
    "idle_sway": [
        Keyframe(0.7, stance={"side": 0.015, "drop": 0.003},
             arms={"l_shoulder_pitch": 0.15, "r_shoulder_pitch": 0.15, "l_elbow": 0.15,
                   "r_elbow": 0.15}),
        Keyframe(1.1, stance={"side": -0.015, "drop": 0.003},
             arms={"l_shoulder_pitch": 0.15, "r_shoulder_pitch": 0.15, "l_elbow": 0.1,
                   "r_elbow": 0.1}),
        Keyframe(0.7),
    ],
}  # fmt: skip


def pattern_keys(name: str) -> list[Keyframe]:
    """The keyframes of the pattern ``name`` (one of :data:`PATTERN_NAMES`).

    Raises:
        ConfigError: unknown pattern name.
    """
    if name not in _PATTERNS:
        raise ConfigError(f"unknown motion pattern {name!r}; valid names: {list(PATTERN_NAMES)}")
    return _PATTERNS[name]


def pattern_duration(name: str, speed: float = 1.0) -> float:
    """Nominal duration [s] of a pattern at ``speed`` (no timing variation): base / speed."""
    if speed <= 0:
        raise ConfigError(f"speed must be > 0, got {speed}", field="speed")
    return sum(k.duration for k in pattern_keys(name)) / speed


def support_phases(name: str, speed: float = 1.0) -> list[tuple[float, float, str]]:
    """Nominal single-support intervals ``(t_start [s], t_end [s], stance side)`` of a pattern
    (empty for double-support patterns), at ``speed`` without timing variation."""
    out: list[tuple[float, float, str]] = []
    t = 0.0
    for k in pattern_keys(name):
        t1 = t + k.duration / speed
        if k.support != "double":
            if out and out[-1][2] == k.support and abs(out[-1][1] - t) < 1e-12:
                out[-1] = (out[-1][0], t1, k.support)
            else:
                out.append((t, t1, k.support))
        t = t1
    return out
