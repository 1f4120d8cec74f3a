"""The parameters of retargeting (:class:`RetargetConfig`): IK iterations, task weights, filter.

One frozen dataclass read by the IK of :mod:`mimetic_robot.retarget_ik` (iterations, weights,
re-seeding, limit flags) and by the whole-motion and online retargeting of
:mod:`mimetic_robot.retarget` (Kalman filter, smoothing). Its field values are also part of the
retargeting cache key (:func:`mimetic_robot.retarget_cache.retarget_config_hash`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from mimetic_robot.kalman import KalmanConfig

__all__ = ["RetargetConfig"]


@dataclass(frozen=True)
class RetargetConfig:
    """Retargeting parameters.

    Attributes:
        iterations: QP steps per frame (warm-started).
        first_iterations: QP steps on the first frame.
        reseed_iterations: QP steps after a closed-form re-seed.
        tolerance: stop iterating a frame once the largest position-task error is below this
            [m] (robot scale).
        reseed_error: a limb whose ``1 - cos`` error stays above this after the iterations
            triggers a closed-form re-seed of its chain (kept if its error sum is lower by at
            least this much, and still lower after the re-seed iterations).
        foot_weight: weight of the (soft) flat-foot axis-alignment tasks relative to the
            position tasks (1.0).
        regularization: weight of placo's ``dq`` regularisation (damping; it does not bias a
            converged solution).
        yaw_weight: constant weight of the prior pulling hip and shoulder yaw to 0 [rad].
        yaw_straight_weight: extra prior weight for a straight limb (bend 0).
        yaw_bend: bend [rad] (angle between the person's upper and lower limb) over which the
            extra weight fades (Gaussian width).
        limit_margin: a joint within this distance [rad] of a limit counts as "at the limit".
        clamp_error: limb ``1 - cos`` error above which a joint at its limit sets
            :data:`~mimetic_robot.retarget_result.FLAG_CLAMPED`.
        filter: Kalman filter parameters, or ``None`` to retarget the raw positions.
        smooth: offline: RTS-smooth after the forward filter (False = causal filter only).
    """

    iterations: int = 6
    first_iterations: int = 40
    reseed_iterations: int = 12
    tolerance: float = 2e-5
    reseed_error: float = 0.01
    foot_weight: float = 1e-7
    regularization: float = 1e-10
    yaw_weight: float = 1e-6
    yaw_straight_weight: float = 1e-4
    yaw_bend: float = 0.15
    limit_margin: float = 1e-3
    clamp_error: float = 0.015
    filter: KalmanConfig | None = field(default_factory=KalmanConfig)
    smooth: bool = True
