"""The step planner's answers (:mod:`mimetic_control.step_planner`): a planned step, a plan, and
the error a refused input or a failed QP raises. Units: metres, seconds, radians, world frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mimetic.errors import DataFormatError


class StepPlanError(DataFormatError):
    """The step planner refused its input (non-finite state, unknown side, a step already
    past its latest touchdown time) or its QP failed; ``field`` names the input."""


@dataclass(frozen=True)
class Footstep:
    """One planned step (world frame): ``side`` lands at ``position`` (2,) [m] with ``yaw``
    [rad], ``touchdown_s`` [s] after the planning instant (``duration_s`` after this step's
    own start); ``capture_point`` (2,) [m] is the predicted capture point at touchdown and
    ``margin_m`` its signed margin in the double-support polygon after touchdown (> 0 inside);
    ``cost`` the QP's objective value."""

    side: str
    stance: str
    position: np.ndarray
    yaw: float
    duration_s: float
    touchdown_s: float
    capture_point: np.ndarray
    margin_m: float
    cost: float = 0.0


@dataclass(frozen=True)
class StepPlan:
    """The planner's answer: ``steps`` (at least one), ``captured`` (the last step's capture
    point at least ``capture_margin_m`` inside), ``needs_more_steps`` (not captured within
    ``max_steps``), ``residual`` (2,) [m] = capture point minus the last landing position at
    the last touchdown, ``residual_m`` [m] = how far that capture point misses the required
    region (0 when captured), ``solve_s`` [s] wall time of the planning."""

    steps: tuple[Footstep, ...]
    captured: bool
    needs_more_steps: bool
    residual: np.ndarray
    residual_m: float
    solve_s: float

    @property
    def first(self) -> Footstep:
        """The step to take now."""
        return self.steps[0]
