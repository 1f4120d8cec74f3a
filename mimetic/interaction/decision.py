"""One decision step of the interaction (paper Fig. 2(3)): two recognitions, the meta
recognition, the strategy, meta generation -> the robot's next proto point ``x_R*``.

Every decision period (30 ms by default) :meth:`InteractionDecider.step` takes

the person's last window of frames (``(W, D_H)``, their features in the person's space) and
computes:

1. ``x_H(t)``: stepwise moving recognition of the person's window in the person's space
   (Eq. 1-2, softmax of per-frame log-likelihoods);
2. ``x_R(t)``: the robot's own point. Its recognition is approximated by what it generates
   (Fig. 2(3)): the caller passes the point of the pattern the robot is performing (for a
   :class:`~mimetic.interaction.playback.PatternPlayer`, its weights times the symbol
   coordinates); without one, the point it was asked to generate from at the previous step,
   ``x_R*(t - 1)`` (the rest symbol's coordinates at the first step);
3. ``y(t)``: stepwise moving recognition of the last ``span_frames`` joint points
   ``[x_R; x_H]`` in the meta space;
4. the meta generation input ``y*`` from the strategy (:mod:`.strategy`; short-circuit:
   ``y* = y(t)``);
5. meta generation, unfolded in time exactly like the robot's own patterns
   (:class:`~mimetic.interaction.playback.PatternPlayer` on the meta space): when the
   dominant meta symbol of ``y*`` changes, its generated meta pattern (Eq. 6 with the Eq. 7
   weights of ``y*``) starts -- if the window is at the beginning of that interaction, not
   at its end (``max_start_phase``) -- and runs forward at its natural speed, to its end unless
   another interaction takes over (a point back at the idle interaction does not cut it
   short). The meta pattern drives the interaction forward: the robot does not wait for
   its own half to be recognised before it moves. (The meta patterns are learned from the
   moment an interaction becomes recognisable, so they start at phase 0 when recognised.)
6. ``x_R*``: the robot's half of the playing meta pattern ``lookahead_s`` ahead (the
   partner's half is not generated).

The decider is pure computation (no threads, no clock); the caller decides when to run it and
what to do with a late answer.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from mimetic.errors import DataFormatError
from mimetic.interaction.meta import MetaSpace
from mimetic.interaction.playback import PatternPlayer
from mimetic.interaction.strategy import Strategy
from mimetic.symbols.recognition import StepwiseRecogniser
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = ["Decision", "InteractionDecider"]


@dataclass(frozen=True)
class Decision:
    """What one decision step found and chose.

    Attributes:
        x_person, x_robot: the two parties' points in their spaces (see module doc).
        person_best: most likely proto symbol of the person's window.
        y: recognised point of the interaction in the meta space. meta_weights: its
            recognition weights. meta_best: most likely meta symbol.
        meta_input: the strategy's generation input. gen_weights: its Eq. 7 weights.
        phase: phase of the playing meta pattern [0, 1].
        x_robot_next: ``x_R*``, the robot's next proto point.
    """

    x_person: np.ndarray
    x_robot: np.ndarray
    person_best: int
    y: np.ndarray
    meta_weights: np.ndarray
    meta_best: int
    meta_input: np.ndarray
    gen_weights: np.ndarray
    phase: float
    x_robot_next: np.ndarray


class InteractionDecider:
    """Runs the decision steps of one interaction.

    Args:
        robot_space, person_space: the two proto-symbol spaces.
        meta: the meta space over ``[x_R; x_H]`` (``meta.robot_dims == robot_space.n_dims``).
        strategy: see :mod:`.strategy`.
        span: proto recognition window ``W_span`` [s] (paper 0.18 s).
        lookahead_s: how far ahead of the recognised phase ``x_R*`` is read [s].
        temperature: softmax temperature of the recognitions [nats/frame].
        rest_symbol: the robot's symbol before the interaction starts.
        meta_rest: the meta symbol played when a meta pattern is over (None: hold).
        hysteresis: decisions a new dominant meta symbol must last before it starts.
        max_start_phase: a meta pattern starts only where the recognised window is at most
            this far into it (its filtered phase, :meth:`MetaSpace.phase`): a window that
            looks like the end of an interaction -- the robot finishing its counter, the
            partner idle -- does not start that interaction over again.
        lock_s: once a meta pattern has played this long [s] no other interaction takes
            over before its end (:class:`PatternPlayer` ``lock_s``; None: any may).
    """

    def __init__(
        self,
        robot_space: ProtoSymbolSpace,
        person_space: ProtoSymbolSpace,
        meta: MetaSpace,
        strategy: Strategy,
        *,
        span: float = 0.18,
        lookahead_s: float = 0.1,
        temperature: float = 1.0,
        rest_symbol: str = "guard",
        meta_rest: str | None = "idle",
        hysteresis: int = 2,
        max_start_phase: float = 0.4,
        lock_s: float | None = None,
    ) -> None:
        if meta.robot_dims != robot_space.n_dims or (
            meta.space.dim != robot_space.n_dims + person_space.n_dims
        ):
            raise DataFormatError(
                f"meta space features {meta.space.dim} (robot {meta.robot_dims}) do not match "
                f"the proto spaces ({robot_space.n_dims} + {person_space.n_dims})", field="meta")
        if not (np.isfinite(lookahead_s) and lookahead_s >= 0):
            raise DataFormatError(f"must be >= 0 [s], got {lookahead_s!r}", field="lookahead_s")
        self.rest = robot_space.coords[robot_space.index(rest_symbol)].copy()
        self.person = StepwiseRecogniser(person_space, span=span, temperature=temperature)
        self.meta = meta
        self.strategy = strategy
        self.lookahead_s = float(lookahead_s)
        rest = None if meta_rest is None else meta.space.index(meta_rest)
        self.max_start_phase = float(max_start_phase)
        self.player = PatternPlayer(meta.generator, hysteresis=hysteresis, rest=rest,
                                    rest_interrupts=False, lock_s=lock_s)
        self._points: deque[np.ndarray] = deque(maxlen=meta.span_frames)
        self._x_robot = self.rest

    @property
    def span_frames(self) -> int:
        """Proto recognition window [frames]."""
        return self.person.span_frames

    @property
    def meta_window(self) -> np.ndarray:
        """The joint points ``(W, k_R + k_H)`` of the last meta recognition window."""
        return np.stack(self._points)

    def reset(self) -> None:
        """Forget the joint trajectory and the phase (the robot is back at rest)."""
        self._points.clear()
        self.player.reset()
        self._x_robot = self.rest

    def step(self, person_window: np.ndarray, t: float,
             x_robot: np.ndarray | None = None) -> Decision:
        """One decision at time ``t`` [s] (see module doc); ``x_robot (k_R,)`` is the robot's
        own point."""
        rh = self.person.recognise_window(person_window)
        x_robot = self._x_robot if x_robot is None else np.asarray(x_robot, dtype=np.float64)
        joint = self.meta.joint(x_robot, rh.point)
        self._points.append(joint)
        window = np.stack(self._points)
        ry = self.meta.recogniser.recognise_window(window)
        y_in = np.asarray(self.strategy.meta_input(ry, self.meta.space), dtype=np.float64)
        w = self.meta.compensation.weights(y_in)
        self.player.update_weights(
            w, t, allow=lambda k: self.meta.phase(window, k) <= self.max_start_phase)
        phase = self.player.phase(t)
        x_next = self.meta.robot_half(self.player.sample(t + self.lookahead_s)[0])
        self._x_robot = x_next
        return Decision(x_person=rh.point, x_robot=x_robot, person_best=rh.best, y=ry.point,
                        meta_weights=ry.weights, meta_best=ry.best, meta_input=y_in,
                        gen_weights=w, phase=phase, x_robot_next=x_next)
