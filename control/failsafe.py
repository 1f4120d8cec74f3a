"""Fail-safe: nothing non-finite or unsafe ever reaches the actuators.

:class:`FailSafe` is the last gate before ``ctrl``. It keeps the last command that passed
(joint targets [rad]), counts NaNs (reference, measurement, solution) and failed solves, tracks
consecutive failures and whether a failure is still active, and decides when the controller
must re-synchronise the QP to the measured state.

A failure is *recovered* when a later tick produces a valid command again; it is
*unrecovered* when the run ends while failing or when more than
``failsafe.max_consecutive_failures`` ticks fail in a row (each such streak counts once in
``qp_failures_unrecovered``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class FailSafeStats:
    """Counters reported in metrics.json."""

    nan_count: int = 0             # ticks with a NaN/inf in reference, measurement or solution
    qp_failures: int = 0           # ticks whose solve raised, was non-finite or jumped
    qp_failures_unrecovered: int = 0
    resyncs: int = 0
    held_ticks: int = 0            # ticks the last safe command was held


class FailSafe:
    """Gate between the QP output and the actuators.

    Args:
        q_safe: initial safe command (20,) [rad].
        lower, upper: joint limits (20,) [rad]; commands are clipped into them.
        max_step: largest accepted change of any joint per tick [rad].
        max_consecutive: failures in a row tolerated before a streak counts as unrecovered.
    """

    def __init__(self, q_safe: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 max_step: float, max_consecutive: int) -> None:
        self.q_safe = np.array(q_safe, dtype=float)
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.max_step = float(max_step)
        self.max_consecutive = int(max_consecutive)
        self.stats = FailSafeStats()
        self.consecutive = 0
        self._streak_counted = False

    def nan(self) -> None:
        """Record a non-finite input (the tick is then handled as a failure by the caller)."""
        self.stats.nan_count += 1

    def accept(self, q: np.ndarray | None) -> tuple[np.ndarray, bool]:
        """Check a candidate command; return ``(command to send, ok)``.

        ``q=None`` means the solve failed. A non-finite ``q`` counts as a NaN *and* a failure.
        The command returned on success is :attr:`q_safe` itself (a new array each tick):
        read it, do not modify it.
        """
        if q is not None:
            # one pass: a NaN makes the step NaN (not <=), an inf makes it inf
            step = float(np.abs(q - self.q_safe).max())
            if step <= self.max_step:
                self.q_safe = np.minimum(np.maximum(q, self.lower), self.upper)
                self.consecutive = 0
                self._streak_counted = False
                return self.q_safe, True
            if not np.isfinite(q).all():
                self.stats.nan_count += 1
        self.stats.qp_failures += 1
        self.stats.held_ticks += 1
        self.consecutive += 1
        if self.consecutive > self.max_consecutive and not self._streak_counted:
            self.stats.qp_failures_unrecovered += 1
            self._streak_counted = True
        return self.q_safe.copy(), False

    def hold(self) -> np.ndarray:
        """The last safe command (20,) [rad], counted as a held tick."""
        self.stats.held_ticks += 1
        return self.q_safe.copy()

    def finish(self) -> FailSafeStats:
        """Close the run: a failure still active at the end is unrecovered."""
        if self.consecutive > 0 and not self._streak_counted:
            self.stats.qp_failures_unrecovered += 1
            self._streak_counted = True
        return self.stats
