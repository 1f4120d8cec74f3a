"""The meta proto-symbol space: proto-symbols of the joint trajectory of two parties.

A meta proto-symbol is a left-to-right HMM over the joint trajectory ``[x_R(t); x_H(t)]`` --
the robot's and the person's recognised points in their own proto-symbol spaces, one point per
decision period -- learned from demonstrations of one interaction class (paper section II,
Fig. 2). The meta space is built by exactly the code of the proto level
(:meth:`ProtoSymbolSpace.fit`: the same HMM, pseudo-distance and MDS), its sparseness
compensation by :meth:`SparsenessCompensation.from_trace` over the stepwise recognition of the
training trajectories (Eq. 3-5), its generation by :class:`MotionGenerator` (Eq. 6-7,
triple averaging). What this module adds is the split of a generated meta pattern into the
two parties, read at a phase of the interaction (:mod:`mimetic.interaction.phase`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from mimetic.errors import DataFormatError
from mimetic.symbols.generation import MotionGenerator
from mimetic.symbols.hmm import LeftRightHMM
from mimetic.symbols.hmm_passes import forward_block, log_transitions
from mimetic.symbols.recognition import SparsenessCompensation, StepwiseRecogniser
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = ["META_VAR_FLOOR", "MetaSpace", "joint_trajectory", "meta_variance_floor"]

#: Default variance floor of the meta HMM states, as a fraction of the mean variance of the
#: pooled training points of all classes (:meth:`MetaSpace.fit`).
META_VAR_FLOOR = 0.05


def meta_variance_floor(trajectories: Mapping[str, Sequence[np.ndarray]],
                        var_floor: float = META_VAR_FLOOR) -> float:
    """The one variance floor [space units^2] of every meta HMM state: ``var_floor`` x the
    mean variance of the pooled points of ``trajectories`` (see :meth:`MetaSpace.fit`)."""
    pooled = np.concatenate([np.asarray(x, dtype=np.float64)
                             for seqs in trajectories.values() for x in seqs])
    return max(float(var_floor) * float(pooled.var(axis=0).mean()), 1e-9)


def joint_trajectory(x_robot: np.ndarray, x_person: np.ndarray, robot_scale: float = 1.0
                     ) -> np.ndarray:
    """``[s x_R(t); x_H(t)]`` as a ``(T, k_R + k_H)`` array from ``(T, k_R)`` and
    ``(T, k_H)`` (``s = robot_scale``, see :class:`MetaSpace`)."""
    a = robot_scale * np.asarray(x_robot, dtype=np.float64)
    b = np.asarray(x_person, dtype=np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[0] != b.shape[0]:
        raise DataFormatError(f"expected (T, k_R) and (T, k_H) with the same T, got {a.shape} "
                              f"and {b.shape}", field="x_robot/x_person")
    return np.hstack([a, b])


@dataclass
class MetaSpace:
    """A fitted meta proto-symbol space.

    Attributes:
        space: the meta proto-symbols and their MDS coordinates (a :class:`ProtoSymbolSpace`
            whose features are joint points ``[x_R; x_H]``, frame period = decision period).
        robot_dims: ``k_R``, the first ``k_R`` features are the robot's point.
        compensation: Gaussians of the meta symbols in the meta space (Eq. 3-5).
        generator: meta generation (Eq. 6-7): point -> joint pattern ``(n_frames, k_R+k_H)``.
        span_frames: meta recognition window [decision periods].
        robot_scale: the robot's half enters the joint trajectory multiplied by this (< 1
            gives it less weight than the person's half in the meta likelihoods: the robot's
            own point says what the robot is doing, which it knows; the person's says what
            the partner does, which the interaction state must follow). Use
            :meth:`joint` and :meth:`robot_half` rather than scaling by hand.
    """

    space: ProtoSymbolSpace
    robot_dims: int
    compensation: SparsenessCompensation
    generator: MotionGenerator
    span_frames: int
    robot_scale: float = 1.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.robot_scale) and self.robot_scale > 0):
            raise DataFormatError(f"must be > 0, got {self.robot_scale!r}", field="robot_scale")
        if not 0 < self.robot_dims < self.space.dim:
            raise DataFormatError(f"must be in 1..{self.space.dim - 1}, got {self.robot_dims}",
                                  field="robot_dims")
        self.recogniser = StepwiseRecogniser(self.space, span=int(self.span_frames), step=1)

    def joint(self, x_robot: np.ndarray, x_person: np.ndarray) -> np.ndarray:
        """One joint point ``[s x_R; x_H]`` (see ``robot_scale``)."""
        return np.concatenate([self.robot_scale * np.asarray(x_robot, dtype=np.float64),
                               np.asarray(x_person, dtype=np.float64)])

    def robot_half(self, joint: np.ndarray) -> np.ndarray:
        """The robot's point ``x_R`` of joint point(s) ``(..., k_R + k_H)``."""
        return np.asarray(joint)[..., : self.robot_dims] / self.robot_scale

    @property
    def names(self) -> tuple[str, ...]:
        """Meta symbol names (interaction classes)."""
        return self.space.names

    @classmethod
    def fit(
        cls,
        trajectories: Mapping[str, Sequence[np.ndarray]],
        *,
        robot_dims: int,
        dt: float,
        rng: np.random.Generator,
        n_states: int = 10,
        n_dims: int = 3,
        n_iter: int = 20,
        var_floor: float = META_VAR_FLOOR,
        span_frames: int = 8,
        n_frames: int = 100,
        reg: float = 1e-3,
        robot_scale: float = 1.0,
    ) -> MetaSpace:
        """Learn one meta proto-symbol per interaction class.

        Args:
            trajectories: ``{class: [(T_i, k_R + k_H) joint trajectories]}``, the robot's
                half already multiplied by ``robot_scale`` (:func:`joint_trajectory`).
            robot_dims: ``k_R``.
            dt: their frame period (the decision period) [s].
            rng: randomness of the triple averaging.
            n_states, n_dims, n_iter: HMM states, space dimension, Baum-Welch iterations
                (every training segment ends in the last state, ``end_in_last``: a generated
                meta pattern then lasts as long as the demonstrated interactions).
            var_floor: variance floor of every meta HMM state, as a fraction of the mean
                variance of the pooled training points of all classes. One floor for all
                classes: a class whose robot half never moves (idle) would otherwise get a
                near-zero variance there and win every window in which the robot rests,
                whatever the person does.
            span_frames: meta recognition window [frames] (also used for the compensation).
            n_frames: length of generated meta patterns [frames] (normalised time).
            reg: covariance regularisation of the compensation [space units^2].
            robot_scale: see the class doc.
        """
        floor = meta_variance_floor(trajectories, var_floor)
        space = ProtoSymbolSpace.fit(trajectories, dt=dt, n_states=n_states, n_dims=n_dims,
                                     n_iter=n_iter, min_var=floor, end_in_last=True)
        rec = StepwiseRecogniser(space, span=int(span_frames), step=1)
        traces = [rec.run(x) for seqs in trajectories.values() for x in seqs
                  if len(x) >= span_frames]
        comp = SparsenessCompensation.from_trace(space, traces, reg=reg)
        gen = MotionGenerator(space, comp, rng=rng, n_frames=n_frames)
        return cls(space, int(robot_dims), comp, gen, int(span_frames), float(robot_scale))

    def phase(self, window: np.ndarray, k: int) -> float:
        """Where in meta symbol ``k``'s pattern the last frame of ``window (W, D)`` is:
        normalised time in [0, 1] of its filtered state (the symbol level's forward pass with
        a free start at the state occupancy; state ``s`` stands at the middle of its
        occupancy, ``sum_{i<s} occ(i) + occ(s) / 2``)."""
        m = self.space.models[k]
        occ = m.occupancy_ / m.occupancy_.sum()
        with np.errstate(divide="ignore"):
            return _filtered_phase(m, window, np.log(occ))

    def phase_from_start(self, joint: np.ndarray, k: int) -> float:
        """As :meth:`phase` for a trajectory ``joint (T, D)`` that begins where the interaction
        begins (a segmented recording): the forward pass starts in state 1."""
        log_start = np.full(self.space.models[k].n_states_, -np.inf)
        log_start[0] = 0.0
        return _filtered_phase(self.space.models[k], joint, log_start)


def _filtered_phase(m: LeftRightHMM, window: np.ndarray, log_start: np.ndarray) -> float:
    """Normalised time of the filtered state at the last frame of ``window`` under ``m``."""
    occ = m.occupancy_ / m.occupancy_.sum()
    log_stay, log_next = log_transitions(m.stay_)
    logB = m.log_emissions(np.asarray(window, dtype=np.float64))[:, None, :]
    _, alpha = forward_block(logB, None, log_start, log_stay, log_next, keep=True)
    a = alpha[-1, 0]  # type: ignore[index]
    p = np.exp(a - a.max())
    return float(p @ (np.cumsum(occ) - 0.5 * occ) / p.sum())
