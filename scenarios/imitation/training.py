"""The robot's proto-symbol space for imitation: its own patterns, with secondary arm motion.

The symbols are trained on the robot's procedural patterns only (never on a person's clips),
as in ``mimetic demo``, plus the secondary arm swing in single support of
:func:`add_secondary_motion`, with the variance floor ``ImitationConfig.min_var``; why both:
:mod:`mimetic_scenarios.imitation`.

Randomness: the demonstrations use ``default_rng([seed, 0])``, the secondary motion
``default_rng([seed, 4])``, the space fit ``default_rng([seed, 2])``.
"""

from __future__ import annotations

import numpy as np
from mimetic_robot.model import JOINT_NAMES, joint_limits
from mimetic_robot.motions import PATTERN_NAMES
from mimetic_scenarios.demo import sample_varied
from mimetic_scenarios.imitation.config import ImitationConfig

from mimetic.symbols.space import ProtoSymbolSpace

__all__ = ["add_secondary_motion", "imitation_demonstrations", "train_imitation_space"]

_ARM_SWING_JOINTS = ("l_shoulder_pitch", "l_elbow", "r_shoulder_pitch", "r_elbow")
_ARM_SWING_GAIN = np.array([1.0, 0.5, 1.0, 0.5])
_SWING_PAD = 8  # [frames] the arm swing starts this long before lift-off, ends after landing


def add_secondary_motion(q: np.ndarray, support: np.ndarray, rng: np.random.Generator,
                         arm_swing: float) -> np.ndarray:
    """Add a smooth random arm swing over the single-support phase of a demonstration.

    Args:
        q: (T, 20) joint angles [rad].
        support: (T,) support labels; patterns without single support are returned unchanged
            (a copy).
        rng: draws the four amplitudes (uniform in ``+-arm_swing * [1, .5, 1, .5]`` for left
            shoulder pitch, left elbow, right shoulder pitch, right elbow).
        arm_swing: maximum shoulder-pitch offset [rad].

    Returns:
        (T, 20) joint angles [rad], clipped 0.01 rad inside the joint limits.
    """
    out = np.array(q, dtype=float)
    single = np.flatnonzero(np.asarray(support) != "double")
    if single.size == 0 or arm_swing <= 0:
        return out
    T = out.shape[0]
    a = max(int(single[0]) - _SWING_PAD, 0)
    b = min(int(single[-1]) + 1 + _SWING_PAD, T - 1)
    u = np.clip((np.arange(T) - a) / max(b - a, 1), 0.0, 1.0)
    bump = np.sin(np.pi * u) ** 2
    amp = rng.uniform(-arm_swing, arm_swing, 4) * _ARM_SWING_GAIN
    idx = [JOINT_NAMES.index(n) for n in _ARM_SWING_JOINTS]
    out[:, idx] += bump[:, None] * amp
    lo, hi = joint_limits()
    return np.clip(out, lo + 0.01, hi - 0.01)


def imitation_demonstrations(cfg: ImitationConfig) -> dict[str, list[np.ndarray]]:
    """The robot's training demonstrations: ``cfg.n_train`` varied ones per pattern [rad].

    Random amplitude and speed as in ``mimetic demo``
    (:func:`mimetic_scenarios.demo.sample_varied`),
    plus the secondary arm motion of :func:`add_secondary_motion`.
    """
    rng = np.random.default_rng([cfg.seed, 0])
    srng = np.random.default_rng([cfg.seed, 4])
    out: dict[str, list[np.ndarray]] = {}
    for name in PATTERN_NAMES:
        seqs = []
        for _ in range(cfg.n_train):
            demo = sample_varied(name, rng, cfg)
            seqs.append(add_secondary_motion(demo.q, demo.support, srng, cfg.arm_swing))
        out[name] = seqs
    return out


def train_imitation_space(cfg: ImitationConfig) -> ProtoSymbolSpace:
    """Train the robot's proto-symbol space for imitation (robot patterns only)."""
    demos = imitation_demonstrations(cfg)
    return ProtoSymbolSpace.fit(demos, dt=cfg.dt, n_states=cfg.n_states, n_dims=cfg.n_dims,
                                n_iter=cfg.n_iter, min_var=cfg.min_var,
                                rng=np.random.default_rng([cfg.seed, 2]))

