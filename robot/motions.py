"""Procedural motion patterns of the robot, designed like the paper's robot motions.

Every pattern of :mod:`mimetic_robot.motion_patterns` (keyframes relative to the guard pose
:data:`GUARD_POSE`, which is :data:`mimetic_robot.model.STAND_POSE`; stance parameters and
swing-foot offsets are defined there) is interpolated here with minimum-jerk segments (zero
velocity and acceleration at every keyframe). Patterns start and end exactly at the guard pose,
so they chain. :func:`sample_demonstration` draws one demonstration with random variation.

Arm keys are joint deltas. Both legs are solved for every frame from the trunk pose and the
swing foot pose with the analytic leg IK (:func:`mimetic_robot.leg_ik.leg_ik`'s closed form,
vectorised over the frames; bitwise the per-frame result), so in double support both soles stay
exactly at their guard-pose places, flat, and the swing foot follows a smooth Cartesian path.

Parameters of :func:`sample_demonstration`:

- ``amplitude`` scales the expressive deviations from the guard pose (arm deltas, stance
  parameters, the expressive part of the swing foot path: knee-up height, kick reach). The
  preparatory weight shift and the minimum swing-foot lift (4.5 cm, so the foot clears the floor
  by >= 3 cm) are balance/contact requirements and are NOT scaled.
- ``speed`` divides every duration (duration ∝ 1/speed).
- ``variation`` scales the random perturbations: keyframe arm angles (2.5 degrees standard
  deviation on the moving joints), stance parameters (2-3 mm, 1 degree), the swing foot keys
  (3 mm, 2 degrees) and segment durations (10 % standard deviation, clipped to +-30 %).

Every keyframe and every frame is kept 0.01 rad inside the joint limits (saturation).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from mimetic_robot.description import (
    FOOT_FRAMES,
    JOINT_NAMES,
    LEG_JOINTS,
    N_JOINTS,
    STAND_POSE,
    joint_limits,
)
from mimetic_robot.leg_ik import leg_geometry, leg_ik
from mimetic_robot.model import load_mujoco, stand_height
from mimetic_robot.motion_patterns import (
    PATTERN_NAMES,
    SUPPORT_VALUES,
    Keyframe,
    pattern_duration,
    pattern_keys,
    support_phases,
)
from mimetic_robot.rotations import rot_y

from mimetic.errors import ConfigError

__all__ = [
    # defined in mimetic_robot.motion_patterns, imported from here
    "PATTERN_NAMES", "SUPPORT_VALUES", "pattern_duration", "support_phases",
    # defined here
    "GUARD_POSE", "Demonstration", "legs_from_stance", "sample_demonstration",
]  # fmt: skip

GUARD_POSE: np.ndarray = STAND_POSE
"""The guard pose (20,) [rad] every pattern starts and ends at (= ``STAND_POSE``)."""

_J = {name: i for i, name in enumerate(JOINT_NAMES)}
_STANCE = ("drop", "lean", "side", "back")
_LIMIT_MARGIN = 0.01  # [rad] references stay this far inside the joint limits
_ANGLE_SD = np.radians(2.5)  # [rad] keyframe arm-angle noise per unit of variation
_STANCE_SD = np.array([0.003, np.radians(1.0), 0.002, 0.003])  # drop, lean, side, back
_SWING_SD = np.array([0.003, 0.002, 0.003, np.radians(2.0)])  # dx, dy, dz, pitch
_TIME_SD = 0.10  # relative duration noise per unit of variation


@dataclass(frozen=True)
class Demonstration:
    """One sampled motion pattern.

    Attributes:
        name: pattern name (one of :data:`PATTERN_NAMES`).
        q: (T, 20) joint angles [rad] in ``JOINT_NAMES`` order; ``q[0]`` and ``q[-1]`` are the
            guard pose.
        dt: frame period [s].
        support: (T,) ``"double"``, ``"left"`` or ``"right"``: the foot (feet) carrying the
            robot at each frame.
    """

    name: str
    q: np.ndarray
    dt: float
    support: np.ndarray

    @property
    def times(self) -> np.ndarray:
        """(T,) frame times [s] from 0."""
        return np.arange(self.q.shape[0]) * self.dt

    @property
    def duration(self) -> float:
        """Duration [s] (time of the last frame)."""
        return (self.q.shape[0] - 1) * self.dt


# ----------------------------------------------------------------------------- pose synthesis
@lru_cache(maxsize=1)
def _guard_feet() -> dict[str, np.ndarray]:
    """Sole-centre positions [m] of both feet at the guard pose standing on the floor."""
    import mujoco

    m, d = load_mujoco(scene=False)
    return {
        s: np.array(d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f)])
        for s, f in FOOT_FRAMES.items()
    }


def legs_from_stance(
    stance: np.ndarray, swing: Mapping[str, np.ndarray] | None = None
) -> np.ndarray:
    """Leg joint angles (12,) [rad] (``JOINT_NAMES[:12]`` order) for a trunk displacement from
    the guard stance and optional swing-foot offsets.

    Args:
        stance: (4,) ``drop`` [m], ``lean`` [rad], ``side`` [m], ``back`` [m]
            (:mod:`mimetic_robot.motion_patterns`).
        swing: side -> (4,) foot offset ``(dx, dy outward, dz, pitch)`` [m, m, m, rad] from the
            planted place; absent sides stay planted.
    """
    drop, lean, side, back = (float(v) for v in stance)
    geo = leg_geometry()
    feet = _guard_feet()
    pos = np.array([-back, side, stand_height() - drop])
    rot = rot_y(lean)
    out = np.empty(12)
    for k, (name, leg) in enumerate(LEG_JOINTS.items()):
        foot, frot = feet[name], np.eye(3)
        off = None if swing is None else swing.get(name)
        if off is not None and np.any(off):
            out_y = 1.0 if name == "left" else -1.0
            foot = foot + np.array([off[0], out_y * off[1], off[2]])
            frot = rot_y(float(off[3]))
        out[6 * k : 6 * k + 6] = leg_ik(pos + rot @ geo.hip[name], rot, foot, frot)
        assert tuple(JOINT_NAMES[6 * k : 6 * k + 6]) == leg
    return out


@dataclass(frozen=True)
class _KeyParams:
    """Per-keyframe parameters (K+1 rows, row 0 = guard) the frames are interpolated from."""

    stance: np.ndarray  # (K+1, 4)
    arms: np.ndarray  # (K+1, 20) joint deltas [rad]
    swing: np.ndarray  # (K+1, 2, 4) left, right foot offsets


def _key_params(
    keys: list[Keyframe], rng: np.random.Generator | None, amplitude: float, variation: float
) -> _KeyParams:
    n = len(keys) + 1
    stance, arms, swing = np.zeros((n, 4)), np.zeros((n, N_JOINTS)), np.zeros((n, 2, 4))
    sd = variation if rng is not None else 0.0
    for i, k in enumerate(keys, start=1):
        if k.hold:
            stance[i], arms[i], swing[i] = stance[i - 1], arms[i - 1], swing[i - 1]
            continue
        last = i == len(keys)
        noisy = sd > 0 and not last
        stance[i] = [amplitude * k.stance.get(s, 0.0) for s in _STANCE]
        stance[i, 2] += k.shift
        for name, v in k.arms.items():
            arms[i, _J[name]] = amplitude * v
        if k.support != "double":
            foot = 0 if k.support == "right" else 1  # the swing foot
            swing[i, foot] = np.asarray(k.lift) + amplitude * np.asarray(k.swing)
        if noisy:
            stance[i] += rng.normal(0.0, 1.0, 4) * _STANCE_SD * sd
            for name in sorted(k.arms):
                arms[i, _J[name]] += rng.normal(0.0, _ANGLE_SD * sd)
            for f in range(2):
                if np.any(swing[i, f]):
                    swing[i, f] += rng.normal(0.0, 1.0, 4) * _SWING_SD * sd
    return _KeyParams(stance, arms, swing)


def _rot_y_batch(a: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations about +y by ``a`` (T,) [rad] (as :func:`rot_y`, row by row)."""
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[:, 0, 0] = out[:, 2, 2] = c
    out[:, 0, 2] = s
    out[:, 2, 0] = -s
    out[:, 1, 1] = 1.0
    return out


def _rot_x_batch(a: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations about +x by ``a`` (T,) [rad]."""
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[:, 1, 1] = out[:, 2, 2] = c
    out[:, 1, 2] = -s
    out[:, 2, 1] = s
    out[:, 0, 0] = 1.0
    return out


def _mv(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Stacked matrix (T, 3, 3) times vectors (T, 3) or one vector (3,): numpy's matmul, which
    rounds each product exactly as the single-frame ``m[i] @ v[i]`` does (einsum does not)."""
    if v.ndim == 1:
        return m @ v
    return (m @ v[..., None])[..., 0]


def _legs_batch(stance: np.ndarray, swing: np.ndarray) -> np.ndarray:
    """:func:`legs_from_stance` for T frames at once: stance (T, 4), swing offsets (T, 2, 4)
    (left, right) -> leg joints (T, 12) [rad]; the same closed form as
    :func:`mimetic_robot.leg_ik.leg_ik`, vectorised over the frames with the same operations
    in the same order (numpy's ufuncs and matmul round per element as on single frames), so
    the result is bitwise that of the per-frame functions (a closed loop amplifies even 1e-15
    rad differences into different runs)."""
    geo = leg_geometry()
    feet = _guard_feet()
    a, b = geo.thigh, geo.shank
    off_a = geo.ankle_to_foot["left"]
    drop, lean, side, back = stance.T
    pos = np.stack([-back, side, stand_height() - drop], axis=1)
    rot = _rot_y_batch(lean)
    out = np.empty((len(stance), 12))
    for k, name in enumerate(LEG_JOINTS):
        off = swing[:, k]
        out_y = 1.0 if name == "left" else -1.0
        moved = off.any(axis=1)  # a planted foot: its guard place, flat (exactly)
        foot = np.where(moved[:, None], feet[name] + np.stack(
            [off[:, 0], out_y * off[:, 1], off[:, 2]], axis=1), feet[name])
        frot = np.where(moved[:, None, None], _rot_y_batch(off[:, 3]), np.eye(3))
        hip = pos + _mv(rot, geo.hip[name])
        ankle = foot - _mv(frot, off_a)
        frot_t = np.swapaxes(frot, 1, 2)
        r = _mv(frot_t, hip - ankle)
        c = np.linalg.norm(r, axis=1)
        knee = np.arccos(np.clip((c * c - a * a - b * b) / (2.0 * a * b), -1.0, 1.0))
        alpha = np.arcsin(np.clip(a / np.maximum(c, 1e-9) * np.sin(np.pi - knee), -1.0, 1.0))
        ankle_roll = np.arctan2(r[:, 1], r[:, 2])
        ankle_pitch = -np.arctan2(r[:, 0], np.sign(r[:, 2]) * np.hypot(r[:, 1], r[:, 2])) - alpha
        m = np.swapaxes(rot, 1, 2) @ frot  # trunk_rot.T @ foot_rot, then left to right
        m = m @ _rot_x_batch(-ankle_roll) @ _rot_y_batch(-ankle_pitch - knee)
        hip_yaw = np.arctan2(-m[:, 0, 1], m[:, 1, 1])
        cz, sz = np.cos(hip_yaw), np.sin(hip_yaw)
        hip_roll = np.arctan2(m[:, 2, 1], -m[:, 0, 1] * sz + m[:, 1, 1] * cz)
        hip_pitch = np.arctan2(-m[:, 2, 0], m[:, 2, 2])
        out[:, 6 * k:6 * k + 6] = np.stack(
            [hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll], axis=1)
    return out


def _poses(stance: np.ndarray, arms: np.ndarray, swing: np.ndarray) -> np.ndarray:
    """Joint frames (T, 20) [rad] from per-frame stance (T, 4), arm deltas (T, 20) and swing
    offsets (T, 2, 4)."""
    q = np.asarray(STAND_POSE, dtype=float) + arms
    q[:, :12] = _legs_batch(stance, swing)
    return q


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def sample_demonstration(
    name: str,
    rng: np.random.Generator,
    *,
    amplitude: float = 1.0,
    speed: float = 1.0,
    variation: float = 1.0,
    dt: float = 0.03,
) -> Demonstration:
    """Sample one demonstration of the pattern ``name``.

    Args:
        name: one of :data:`PATTERN_NAMES`.
        rng: source of the random variation (timing, keyframe angles and offsets).
        amplitude: scale of the deviation from the guard pose (1 = nominal; meant for 0.5-1.5,
            joints saturate 0.01 rad inside their limits).
        speed: time scale, durations are divided by it (> 0).
        variation: scale of the random perturbations (0 = the nominal pattern, no rng use).
        dt: frame period [s].

    Returns:
        A :class:`Demonstration` whose ``q`` starts and ends exactly at the guard pose; its
        duration is the (jittered) pattern duration rounded to a whole number of frames.
    """
    keys = pattern_keys(name)
    if speed <= 0 or dt <= 0 or amplitude < 0 or variation < 0:
        raise ConfigError(
            f"need speed > 0, dt > 0, amplitude >= 0, variation >= 0; got speed={speed}, "
            f"dt={dt}, amplitude={amplitude}, variation={variation}"
        )
    dur = np.array([k.duration for k in keys]) / speed
    if variation > 0:
        dur = dur * (1.0 + np.clip(rng.normal(0.0, _TIME_SD * variation, dur.size), -0.3, 0.3))
    params = _key_params(keys, rng if variation > 0 else None, amplitude, variation)
    n_steps = max(2, int(round(dur.sum() / dt)))
    dur *= n_steps * dt / dur.sum()  # total duration is a whole number of frames
    bounds = np.concatenate([[0.0], np.cumsum(dur)])
    t = np.arange(n_steps + 1) * dt
    seg = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, len(keys) - 1)
    w = _min_jerk(np.clip((t - bounds[seg]) / dur[seg], 0.0, 1.0))

    def lerp(a: np.ndarray) -> np.ndarray:
        shape = (-1,) + (1,) * (a.ndim - 1)
        return a[seg] + w.reshape(shape) * (a[seg + 1] - a[seg])

    st, ar, sw = lerp(params.stance), lerp(params.arms), lerp(params.swing)
    lo, hi = joint_limits()
    q = _poses(st, ar, sw)
    q = np.clip(q, lo + _LIMIT_MARGIN, hi - _LIMIT_MARGIN)
    q[0] = q[-1] = GUARD_POSE
    support = np.array([keys[i].support for i in seg], dtype="<U6")
    support[-1] = "double"
    return Demonstration(name=name, q=q, dt=float(dt), support=support)
