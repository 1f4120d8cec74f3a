"""Jerk-limited smoothing of the joint reference with Ruckig (community edition).

The reference from the decision loop is piecewise constant at 30 ms and jumps whenever the
generated pattern switches (a new demonstration, a new symbol mixture). :class:`RuckigSmoother`
runs Ruckig's online trajectory generation at the WBC rate: every tick the target state is the
latest reference position with its finite-difference velocity (clipped to the limits) and
Ruckig moves the smoothed state toward it time-optimally under per-joint velocity,
acceleration and jerk limits. On a smooth reference it tracks with a small lag; at a switch it
produces a jerk-limited transition. Position limits are Pro-only in Ruckig: the QP enforces
joint limits.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from ruckig import InputParameter, OutputParameter, Result, Ruckig, RuckigError, Synchronization


class RuckigSmoother:
    """Online jerk-limited filter of an n-DOF reference.

    Args:
        dt: update period [s] (the WBC period).
        max_velocity: per-DOF limit [rad/s].
        max_acceleration: per-DOF limit [rad/s^2].
        max_jerk: per-DOF limit [rad/s^3].
    """

    def __init__(self, dt: float, max_velocity: Sequence[float],
                 max_acceleration: Sequence[float], max_jerk: Sequence[float]) -> None:
        self.n = len(max_velocity)
        self.dt = float(dt)
        self.max_velocity = np.asarray(max_velocity, dtype=float)
        self.max_acceleration = np.asarray(max_acceleration, dtype=float)
        self.max_jerk = np.asarray(max_jerk, dtype=float)
        self._v90 = 0.9 * self.max_velocity
        self._a90 = 0.9 * self.max_acceleration
        self._otg = Ruckig(self.n, self.dt)
        self._inp = InputParameter(self.n)
        self._out = OutputParameter(self.n)
        self._inp.max_velocity = self.max_velocity.tolist()
        self._inp.max_acceleration = self.max_acceleration.tolist()
        self._inp.max_jerk = self.max_jerk.tolist()
        # joints are smoothed independently (no time synchronisation): more robust, faster
        self._inp.synchronization = Synchronization.No
        self.position = np.zeros(self.n)
        self._velocity = np.zeros(self.n)
        self._acceleration = np.zeros(self.n)
        self._state_in_input = False  # inp.current_* already hold the state (pass_to_input)
        self._vl = float(self.max_velocity[0])
        self._al = float(self.max_acceleration[0])
        self._uniform = bool((self.max_velocity == self._vl).all()
                             and (self.max_acceleration == self._al).all())
        self._targets: tuple[object, object, object] | None = None  # objects set in inp
        self._last_target: np.ndarray | None = None
        self.errors = 0  # Ruckig calls that returned an error (the state is then held)

    @property
    def velocity(self) -> np.ndarray:
        """Smoothed velocity (n,) [rad/s]."""
        if self._velocity is None:
            self._velocity = np.asarray(self._out.new_velocity, dtype=float)
        return self._velocity

    @velocity.setter
    def velocity(self, value: np.ndarray) -> None:
        self._velocity = np.asarray(value, dtype=float)
        self._state_in_input = False

    @property
    def acceleration(self) -> np.ndarray:
        """Smoothed acceleration (n,) [rad/s^2]."""
        if self._acceleration is None:
            self._acceleration = np.asarray(self._out.new_acceleration, dtype=float)
        return self._acceleration

    @acceleration.setter
    def acceleration(self, value: np.ndarray) -> None:
        self._acceleration = np.asarray(value, dtype=float)
        self._state_in_input = False

    def _within(self, v: list[float], a: list[float]) -> bool:
        """True if the velocity and acceleration lists are within the limits."""
        if self._uniform:
            vl, al = self._vl, self._al
            return max(v) <= vl and min(v) >= -vl and max(a) <= al and min(a) >= -al
        return bool((np.abs(v) <= self.max_velocity).all()
                    and (np.abs(a) <= self.max_acceleration).all())

    def reset(self, q: np.ndarray, dq: np.ndarray | None = None) -> None:
        """Restart at position ``q`` [rad] (velocity ``dq`` [rad/s], default 0), at rest."""
        self.position = np.array(q, dtype=float)
        self.velocity = np.zeros(self.n) if dq is None else np.array(dq, dtype=float)
        self.acceleration = np.zeros(self.n)
        self._targets = None
        self._last_target = self.position.copy()

    def update(self, q_target: np.ndarray, dq_target: np.ndarray | None = None,
               ddq_target: np.ndarray | None = None) -> np.ndarray:
        """Advance one period toward ``q_target`` [rad]; return the smoothed position [rad].

        ``dq_target`` [rad/s] and ``ddq_target`` [rad/s^2] are the reference's velocity and
        acceleration (default 0; the caller estimates them from successive decisions); they are
        clipped to 90 % of the limits. If Ruckig rejects the target state, the update is
        retried with zero target acceleration, then with the target at rest; only if that also
        fails is the state held (counted in ``errors``).

        Between two decisions the caller passes the same three arrays again (not modified in
        place): Ruckig's input then keeps its targets and, with its state passed on by
        ``pass_to_input``, is unchanged, so Ruckig samples its trajectory instead of
        recalculating it (the state it continues from is exactly its last output).
        """
        q_target = np.asarray(q_target, dtype=float)
        inp = self._inp
        if not self._state_in_input:
            inp.current_position = self.position.tolist()
            inp.current_velocity = np.minimum(np.maximum(self.velocity, -self.max_velocity),
                                              self.max_velocity).tolist()
            inp.current_acceleration = np.minimum(np.maximum(
                self.acceleration, -self.max_acceleration), self.max_acceleration).tolist()
        key = (q_target, dq_target, ddq_target)
        fresh = self._targets is None or any(a is not b for a, b in zip(key, self._targets,
                                                                         strict=True))
        if fresh:
            inp.target_position = q_target.tolist()
            self._v_t = np.zeros(self.n) if dq_target is None else np.minimum(
                np.maximum(dq_target, -self._v90), self._v90)
            self._a_t = np.zeros(self.n) if ddq_target is None else np.minimum(
                np.maximum(ddq_target, -self._a90), self._a90)
        zeros = [0.0] * self.n
        for attempt, (vel, acc) in enumerate(((self._v_t, self._a_t), (self._v_t, None),
                                              (None, None))):
            if attempt or fresh:
                inp.target_velocity = zeros if vel is None else vel.tolist()
                inp.target_acceleration = zeros if acc is None else acc.tolist()
            try:
                res = self._otg.update(inp, self._out)
            except (RuntimeError, RuckigError):
                res = Result.Error
            if res in (Result.Working, Result.Finished):
                # the primary targets are in the input again only if they worked
                self._targets = key if attempt == 0 else None
                break
        else:
            self.errors += 1
            self._targets = None
            self.velocity = np.zeros(self.n)
            self.acceleration = np.zeros(self.n)
            return self.position.copy()
        out = self._out
        self.position = np.asarray(out.new_position, dtype=float)
        v, a = out.new_velocity, out.new_acceleration
        if self._within(v, a):
            out.pass_to_input(inp)  # Ruckig continues from exactly its output
            self._state_in_input = True
            self._velocity = None  # read from Ruckig's output when asked for
            self._acceleration = None
        else:  # beyond a limit by rounding: the next update starts from the clipped state
            self.velocity = v
            self.acceleration = a
        self._last_target = q_target
        return self.position.copy()
