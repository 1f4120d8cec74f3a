"""The Kalman filter core: one batched filter per joint, its filterpy design, the RTS smoother.

Every joint coordinate (x, y, z of every joint) is an independent linear Kalman filter with a
constant-velocity (``"cv"``: state ``[p, v]``) or constant-acceleration (``"ca"``: state
``[p, v, a]``) model, measured position only. The filter *design* (transition ``F``, process
noise ``Q`` from :func:`filterpy.common.Q_discrete_white_noise`, measurement ``H``, ``R``) is
built with filterpy (:func:`design_filterpy`); the three coordinates of one joint share the same
model and the same missing-data pattern, so they share one covariance matrix, and all joints are
propagated together as one batched numpy computation (:class:`BatchKalman`; smoothing:
:func:`rts_smooth`). The batched filter is tested against filterpy's
:class:`~filterpy.kalman.KalmanFilter` and its RTS smoother on the same data
(``tests/test_retarget_filtering.py``). Skeleton-level filtering (outliers, gaps, body size) is
:mod:`mimetic_robot.filtering`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from mimetic.errors import ConfigError

__all__ = ["KalmanConfig", "BatchKalman", "design_filterpy", "rts_smooth"]


@dataclass(frozen=True)
class KalmanConfig:
    """Parameters of the per-coordinate Kalman filters.

    Attributes:
        model: ``"cv"`` (constant velocity, process noise = white acceleration) or ``"ca"``
            (constant acceleration, process noise = white jerk).
        meas_std: measurement noise standard deviation [m] (nominal body).
        process_std: process noise standard deviation: acceleration [m/s^2] for ``"cv"``,
            jerk [m/s^3] for ``"ca"`` (nominal body); the variance goes to
            ``Q_discrete_white_noise``.
        init_vel_std: initial velocity standard deviation [m/s] of a new track.
        init_acc_std: initial acceleration standard deviation [m/s^2] of a new track (``"ca"``).
        gate: Mahalanobis gate on the squared innovation distance of a joint (chi-square with
            3 degrees of freedom; 0 disables the gate). Default 100 (about 10 sigma): fast
            strikes in Kinect data (PRECOG kicks at 30 fps) reach 30-60 under the
            constant-velocity model, so a tighter gate rejects real motion.
        max_gated: consecutive gated frames after which a track is re-acquired.
        bone_tolerance: relative bone-length deviation from the running median that marks an
            outlier (0 disables the test). Default 0.5: Kinect bones legitimately change by
            20-35 % during strikes (foreshortening), gross tracking errors by more.
        median_window: number of past frames in the running median of each bone length.
        median_min: bone-length samples needed before the bone test is active.
        max_extrapolation: online only: after this many seconds without an accepted
            measurement the predicted velocity/acceleration of a joint is zeroed (hold).
        scale_to_body: scale the noise levels with the measured trunk length.
        nominal_trunk: trunk length [m] (mid-hip to mid-shoulder) the noise levels refer to.
    """

    model: str = "cv"
    meas_std: float = 0.02
    process_std: float = 40.0
    init_vel_std: float = 1.0
    init_acc_std: float = 10.0
    gate: float = 100.0
    max_gated: int = 4
    bone_tolerance: float = 0.5
    median_window: int = 31
    median_min: int = 5
    max_extrapolation: float = 0.5
    scale_to_body: bool = True
    nominal_trunk: float = 0.5

    def __post_init__(self) -> None:
        if self.model not in ("cv", "ca"):
            raise ConfigError(f"expected 'cv' or 'ca', got {self.model!r}", field="model")
        for name in ("meas_std", "process_std", "init_vel_std", "init_acc_std", "nominal_trunk"):
            if not float(getattr(self, name)) > 0.0:
                raise ConfigError("must be > 0", field=name)
        for name in ("gate", "bone_tolerance", "max_extrapolation"):
            if float(getattr(self, name)) < 0.0:
                raise ConfigError("must be >= 0", field=name)
        if self.max_gated < 0 or self.median_window < 1 or self.median_min < 1:
            raise ConfigError("max_gated >= 0, median_window >= 1, median_min >= 1 expected")

    @property
    def dim_x(self) -> int:
        """State dimension of one coordinate's filter (2 for cv, 3 for ca)."""
        return 2 if self.model == "cv" else 3


def design_filterpy(config: KalmanConfig, dt: float, scale: float = 1.0) -> KalmanFilter:
    """Return filterpy's 1-D filter for one coordinate (the design shared by every coordinate).

    Args:
        config: filter parameters.
        dt: frame period [s].
        scale: body-size factor applied to every noise standard deviation (1 = nominal).

    Returns:
        a :class:`filterpy.kalman.KalmanFilter` with ``F``, ``H``, ``Q``, ``R`` set and ``x``,
        ``P`` at the values a new track starts from (position 0 with variance ``R``).
    """
    if not dt > 0.0:
        raise ConfigError(f"frame period must be > 0 s, got {dt}", field="dt")
    n = config.dim_x
    kf = KalmanFilter(dim_x=n, dim_z=1)
    if n == 2:
        kf.F = np.array([[1.0, dt], [0.0, 1.0]])
    else:
        kf.F = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    kf.H = np.zeros((1, n))
    kf.H[0, 0] = 1.0
    kf.Q = Q_discrete_white_noise(dim=n, dt=dt, var=(config.process_std * scale) ** 2)
    kf.R = np.array([[(config.meas_std * scale) ** 2]])
    p0 = [(config.meas_std * scale) ** 2, (config.init_vel_std * scale) ** 2]
    if n == 3:
        p0.append((config.init_acc_std * scale) ** 2)
    kf.P = np.diag(p0)
    kf.x = np.zeros((n, 1))
    return kf


class BatchKalman:
    """Many independent 3-D position filters (one per joint) propagated together.

    State ``x`` has shape ``(J, n, 3)`` (``n`` = 2 or 3 state components per coordinate, last
    axis x/y/z); covariance ``P`` has shape ``(J, n, n)``, shared by the three coordinates of a
    joint (same model, same missing-data pattern). Mathematically this is exactly ``3 J``
    filterpy filters with the design of :func:`design_filterpy`.

    Args:
        n_joints: number of joints ``J``.
        config: filter parameters.
        dt: frame period [s].
        scale: body-size factor of the noise levels.
    """

    def __init__(self, n_joints: int, config: KalmanConfig, dt: float, scale: float = 1.0):
        ref = design_filterpy(config, dt, scale)
        self.config = config
        self.dt = float(dt)
        self.F = np.array(ref.F, dtype=float)
        self.Q = np.array(ref.Q, dtype=float)
        self.R = float(ref.R[0, 0])
        self.P0 = np.array(ref.P, dtype=float)
        self.n = config.dim_x
        self.J = int(n_joints)
        self.x = np.zeros((self.J, self.n, 3))
        self.P = np.broadcast_to(self.P0, (self.J, self.n, self.n)).copy()
        self.initialised = np.zeros(self.J, dtype=bool)

    def init_tracks(self, idx: np.ndarray, z: np.ndarray) -> None:
        """Start (or restart) the tracks ``idx`` at positions ``z`` (len(idx), 3) [m]."""
        self.x[idx] = 0.0
        self.x[idx, 0, :] = z
        self.P[idx] = self.P0
        self.initialised[idx] = True

    def predict(self) -> None:
        """Propagate every track one frame (x <- F x, P <- F P F^T + Q)."""
        self.x = np.einsum("ab,jbc->jac", self.F, self.x)
        self.P = np.einsum("ab,jbc,dc->jad", self.F, self.P, self.F) + self.Q

    def innovation(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Innovation ``y = z - H x`` (J, 3) [m] and its variance ``S`` (J,) [m^2]."""
        return z - self.x[:, 0, :], self.P[:, 0, 0] + self.R

    def update(self, z: np.ndarray, accept: np.ndarray) -> None:
        """Measurement update of the accepted tracks (Joseph form, as filterpy).

        Args:
            z: measured positions (J, 3) [m] (rows not accepted are ignored).
            accept: (J,) bool, which tracks take their measurement.
        """
        if not accept.any():
            return
        idx = np.flatnonzero(accept)
        P = self.P[idx]
        S = P[:, 0, 0] + self.R
        K = P[:, :, 0] / S[:, None]  # (m, n)
        y = z[idx] - self.x[idx, 0, :]
        self.x[idx] += K[:, :, None] * y[:, None, :]
        IKH = np.broadcast_to(np.eye(self.n), P.shape).copy()
        IKH[:, :, 0] -= K
        self.P[idx] = np.einsum("mab,mbc,mdc->mad", IKH, P, IKH) + self.R * (
            K[:, :, None] * K[:, None, :]
        )


def rts_smooth(
    xs: np.ndarray, Ps: np.ndarray, F: np.ndarray, Q: np.ndarray, first: np.ndarray | None = None
) -> np.ndarray:
    """Batched Rauch-Tung-Striebel smoother.

    Args:
        xs: forward-filtered states (T, J, n, 3).
        Ps: forward-filtered covariances (T, J, n, n).
        F, Q: transition and process noise (n, n).
        first: (J,) frame where each track starts; earlier frames are left untouched.

    Returns:
        smoothed states (T, J, n, 3) (a copy).
    """
    T = xs.shape[0]
    x = xs.copy()
    P = Ps.copy()
    J = xs.shape[1]
    first = np.zeros(J, dtype=int) if first is None else np.asarray(first)
    for k in range(T - 2, -1, -1):
        act = first <= k
        if not act.any():
            continue
        Pk = P[k, act]
        Pp = np.einsum("ab,jbc,dc->jad", F, Pk, F) + Q
        # K = Pk F^T Pp^-1  (solve on the transpose: Pp^T K^T = F Pk^T)
        PkFt = np.einsum("jab,cb->jac", Pk, F)
        K = np.linalg.solve(np.transpose(Pp, (0, 2, 1)), np.transpose(PkFt, (0, 2, 1)))
        K = np.transpose(K, (0, 2, 1))
        xk = x[k, act]
        x[k, act] = xk + np.einsum(
            "jab,jbc->jac", K, x[k + 1, act] - np.einsum("ab,jbc->jac", F, xk)
        )
        P[k, act] = Pk + np.einsum("jab,jbc,jdc->jad", K, P[k + 1, act] - Pp, K)
    return x
