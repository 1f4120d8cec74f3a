"""Kalman filtering of skeleton joint positions: smoothing, gap bridging, outlier rejection.

Each joint is tracked by the batched per-coordinate Kalman filter of :mod:`mimetic_robot.kalman`
(constant-velocity or constant-acceleration model, measured position only). This module adds
what a skeleton needs on top of it. Two uses:

* **offline** (:func:`filter_positions`): forward filter + Rauch-Tung-Striebel smoother over a
  whole file;
* **online** (:class:`OnlineSkeletonFilter`): forward filter only, one frame at a time (causal).

Missing data (``valid`` False or a NaN coordinate) is bridged by prediction and flagged. A
measurement is an *outlier*, treated as missing and flagged, when

* its Mahalanobis distance to the prediction (3 degrees of freedom, all coordinates of a joint)
  exceeds ``KalmanConfig.gate`` (after ``max_gated`` consecutive gated frames the track is
  re-acquired at the measurement, so a lost track cannot lock out forever), or
* the length of a bone to its parent deviates from the running median of that bone's measured
  length (last ``median_window`` frames) by more than ``bone_tolerance`` (relative); the
  endpoint with the larger innovation is blamed.

Noise levels are stated for a nominal body (trunk length ``nominal_trunk`` m, mid-hip to
mid-shoulder) and scaled with the measured body size, so the filter behaves identically on a
skeleton given in any unit or of any size (``scale_to_body``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from mimetic_robot.kalman import BatchKalman, KalmanConfig, design_filterpy, rts_smooth

from mimetic.errors import DataFormatError

__all__ = [
    # defined in mimetic_robot.kalman, imported from here
    "KalmanConfig",
    "BatchKalman",
    "design_filterpy",
    # defined here
    "FilterResult",
    "OnlineSkeletonFilter",
    "filter_positions",
    "body_scale",
]


@dataclass
class FilterResult:
    """Output of :func:`filter_positions`.

    Attributes:
        positions: filtered (smoothed offline) joint positions (T, J, 3) [m].
        bridged: (T, J) bool, no accepted measurement at that frame (missing or outlier):
            the position is a prediction / smoothed interpolation.
        outlier: (T, J) bool, a measurement was present but rejected (gate or bone length).
        scale: body-size factor used for the noise levels.
    """

    positions: np.ndarray
    bridged: np.ndarray
    outlier: np.ndarray
    scale: float


def body_scale(
    positions: np.ndarray,
    valid: np.ndarray,
    trunk_pairs: tuple[Sequence[int], Sequence[int]] | None,
    nominal_trunk: float = 0.5,
) -> float:
    """Body-size factor: median trunk length (mid-hips to mid-shoulders) / ``nominal_trunk``.

    Args:
        positions: (T, J, 3) joint positions [any length unit].
        valid: (T, J) bool.
        trunk_pairs: (hip joint indices, shoulder joint indices), each averaged; ``None`` ->
            1.0.
        nominal_trunk: trunk length [m] of the nominal body.

    Returns:
        the factor (1.0 when it cannot be measured).
    """
    if trunk_pairs is None:
        return 1.0
    hips, shoulders = (list(trunk_pairs[0]), list(trunk_pairs[1]))
    ok = valid[:, hips + shoulders].all(axis=1)
    if not ok.any():
        return 1.0
    d = np.linalg.norm(
        positions[ok][:, shoulders].mean(axis=1) - positions[ok][:, hips].mean(axis=1), axis=-1
    )
    d = d[np.isfinite(d)]
    if d.size == 0 or not np.median(d) > 0:
        return 1.0
    return float(np.median(d) / nominal_trunk)


def _nanmedian_rows(a: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Median of the finite values of each row (``count`` of them, >= 1); NaN sort last."""
    srt = np.sort(a, axis=1)
    rows = np.arange(a.shape[0])
    return 0.5 * (srt[rows, (count - 1) // 2] + srt[rows, count // 2])


class _Screen:
    """Outlier screening state (bone-length medians, gate counters); shared by both modes."""

    def __init__(self, parents: Sequence[int] | None, n_joints: int, config: KalmanConfig):
        self.config = config
        par = [] if parents is None else list(parents)
        if par and len(par) != n_joints:
            raise DataFormatError(
                f"parents has {len(par)} entries, expected {n_joints}", field="parents"
            )
        self.child = np.array([j for j, p in enumerate(par) if p >= 0], dtype=int)
        self.parent = np.array([par[j] for j in self.child], dtype=int)
        self.hist = np.full((self.child.size, config.median_window), np.nan)
        self.hist_i = 0
        self.gated_run = np.zeros(n_joints, dtype=int)

    def screen(
        self, z: np.ndarray, present: np.ndarray, y: np.ndarray, S: np.ndarray, live: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Decide which present measurements are accepted.

        Args:
            z: (J, 3) measurements; present: (J,) bool; y, S: innovation and its variance;
            live: (J,) bool tracks already initialised.

        Returns:
            (accept (J,), reacquire (J,)) bool: accepted as a normal update, or accepted by
            restarting the track (after too many gated frames).
        """
        cfg = self.config
        d2 = np.where(live & present, (y * y).sum(axis=1) / S, 0.0)
        reject = np.zeros_like(present)
        if cfg.gate > 0:
            gated = live & present & (d2 > cfg.gate)
            reject |= gated
        else:
            gated = reject.copy()
        if self.child.size and cfg.bone_tolerance > 0:
            both = present[self.child] & present[self.parent]
            length = np.linalg.norm(z[self.child] - z[self.parent], axis=1)
            length = np.where(both, length, np.nan)
            count = np.isfinite(self.hist).sum(axis=1)
            ready = both & (count >= cfg.median_min)
            bad = np.zeros_like(ready)
            if ready.any():
                med = _nanmedian_rows(self.hist[ready], count[ready])
                bad[ready] = np.abs(length[ready] - med) > cfg.bone_tolerance * med
            if bad.any():
                c, p = self.child[bad], self.parent[bad]
                blame = np.where(d2[c] >= d2[p], c, p)
                reject[blame] = True
            self.hist[:, self.hist_i] = length
            self.hist_i = (self.hist_i + 1) % cfg.median_window
        accept = present & ~reject
        # gate-only rejections for too long -> re-acquire the track at the measurement
        self.gated_run = np.where(gated & reject, self.gated_run + 1, 0)
        reacq = gated & (self.gated_run > cfg.max_gated)
        self.gated_run[reacq] = 0
        return accept & ~reacq, reacq


def _measurements(positions: np.ndarray, valid: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    pos = np.asarray(positions, dtype=float)
    present = np.isfinite(pos).all(axis=-1)
    if valid is not None:
        present &= np.asarray(valid, dtype=bool)
    return np.where(present[..., None], pos, 0.0), present


def filter_positions(
    positions: np.ndarray,
    valid: np.ndarray | None,
    dt: float,
    *,
    parents: Sequence[int] | None = None,
    config: KalmanConfig | None = None,
    smooth: bool = True,
    trunk_pairs: tuple[Sequence[int], Sequence[int]] | None = None,
    joint_names: Sequence[str] | None = None,
) -> FilterResult:
    """Filter (and by default RTS-smooth) a whole clip of joint positions.

    Args:
        positions: (T, J, 3) joint positions [m]; NaN marks missing coordinates.
        valid: (T, J) bool or ``None`` (all valid unless NaN).
        dt: frame period [s].
        parents: parent index of every joint (-1 for roots) for the bone-length test, or
            ``None`` (no bone test).
        config: filter parameters (default :class:`KalmanConfig`).
        smooth: run the RTS smoother after the forward pass (offline); False = forward only.
        trunk_pairs: (hip indices, shoulder indices) for the body-size factor.
        joint_names: names for error messages.

    Returns:
        :class:`FilterResult`.

    Raises:
        DataFormatError: wrong shapes, or a joint never measured in the whole clip.
    """
    cfg = config or KalmanConfig()
    pos = np.asarray(positions, dtype=float)
    if pos.ndim != 3 or pos.shape[2] != 3 or pos.shape[0] < 1:
        raise DataFormatError(f"expected positions (T, J, 3), got {pos.shape}", field="positions")
    T, J, _ = pos.shape
    if valid is not None and np.shape(valid) != (T, J):
        raise DataFormatError(f"expected valid {(T, J)}, got {np.shape(valid)}", field="valid")
    z_all, present = _measurements(pos, valid)
    never = ~present.any(axis=0)
    if never.any():
        names = [joint_names[j] if joint_names else str(j) for j in np.flatnonzero(never)]
        raise DataFormatError(f"joint(s) {names} never measured in the clip", field="valid")
    scale = body_scale(z_all, present, trunk_pairs, cfg.nominal_trunk) if cfg.scale_to_body else 1.0
    kf = BatchKalman(J, cfg, dt, scale)
    screen = _Screen(parents, J, cfg)
    n = kf.n
    xs = np.zeros((T, J, n, 3))
    Ps = np.zeros((T, J, n, n))
    accepted = np.zeros((T, J), dtype=bool)
    for t in range(T):
        z, pr = z_all[t], present[t]
        if t > 0:
            kf.predict()
        y, S = kf.innovation(z)
        live = kf.initialised.copy()
        acc, reacq = screen.screen(z, pr, y, S, live)
        new = acc & ~live
        upd = acc & live
        kf.update(z, upd)
        start = new | reacq
        if start.any():
            kf.init_tracks(np.flatnonzero(start), z[start])
        accepted[t] = upd | start
        xs[t], Ps[t] = kf.x, kf.P
    first = accepted.argmax(axis=0)
    if (~accepted.any(axis=0)).any():  # all measurements of a joint rejected (cannot happen)
        raise DataFormatError("a joint had no accepted measurement", field="valid")
    if smooth:
        xs = rts_smooth(xs, Ps, kf.F, kf.Q, first)
    out = xs[:, :, 0, :].copy()
    for j in range(J):  # before a track starts: hold its first estimate
        if first[j] > 0:
            out[: first[j], j] = out[first[j], j]
    return FilterResult(out, ~accepted, present & ~accepted, scale)


class OnlineSkeletonFilter:
    """Causal (forward-only) filter for a live stream, one frame per :meth:`step`.

    Args:
        n_joints: number of joints ``J``.
        dt: frame period [s].
        parents: parent index per joint (-1 root) for the bone-length test, or ``None``.
        config: filter parameters.
        scale: body-size factor of the noise levels (e.g. from :func:`body_scale` on a first
            frame; 1 = nominal body).
    """

    def __init__(
        self,
        n_joints: int,
        dt: float,
        *,
        parents: Sequence[int] | None = None,
        config: KalmanConfig | None = None,
        scale: float = 1.0,
    ) -> None:
        self.config = config or KalmanConfig()
        self.kf = BatchKalman(n_joints, self.config, dt, scale)
        self.screen = _Screen(parents, n_joints, self.config)
        self.missing_run = np.zeros(n_joints, dtype=int)
        self.max_missing = int(np.ceil(self.config.max_extrapolation / dt))
        self.started = False

    def step(
        self, positions: np.ndarray, valid: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Filter one frame.

        Args:
            positions: (J, 3) measured joint positions [m] (NaN = missing).
            valid: (J,) bool or ``None``.

        Returns:
            (estimate (J, 3) [m], bridged (J,) bool, outlier (J,) bool). Joints never seen yet
            are NaN in the estimate and bridged.
        """
        z, pr = _measurements(positions, valid)
        kf = self.kf
        if self.started:
            kf.predict()
        self.started = True
        y, S = kf.innovation(z)
        live = kf.initialised.copy()
        acc, reacq = self.screen.screen(z, pr, y, S, live)
        kf.update(z, acc & live)
        start = (acc & ~live) | reacq
        if start.any():
            kf.init_tracks(np.flatnonzero(start), z[start])
        accepted = (acc & live) | start
        self.missing_run = np.where(accepted, 0, self.missing_run + 1)
        hold = self.missing_run >= self.max_missing
        if hold.any():
            kf.x[hold, 1:, :] = 0.0
        est = kf.x[:, 0, :].copy()
        est[~kf.initialised] = np.nan
        return est, ~accepted, pr & ~accepted
