"""Stability metrics of a closed-loop run: preallocated per-tick traces + a JSON summary.

Recorded at every WBC tick (100 Hz by default) except the self-contact counter, which the loop
feeds after every physics step. metrics.json keys (units in the name or below):

- ``fell`` (bool), ``fall_time_s``;
- ``self_contacts``: robot-robot contacts (penetrating, parent-child excluded) summed over
  physics steps; ``self_contact_steps``: physics steps with at least one;
- ``joint_limit_violations``: (tick, joint) samples of the measured joints beyond their limits
  by more than ``metrics.joint_limit_tolerance_rad``;
- ``nan_count``, ``qp_failures``, ``qp_failures_unrecovered``, ``resyncs`` (fail-safe);
- ``min_com_margin_m``: signed distance of the measured CoM ground projection to the edges of
  the support polygon (the soles of the feet the controller treats as support, at their
  measured poses), positive inside; ``min_cop_margin_m``: the same for the measured CoP against
  the soles actually in contact (normal force > 1 N);
- ``max_tilt_deg``: trunk tilt; ``max_swing_foot_height_m``: highest sole of the non-support
  foot during single support; ``min_swing_foot_height_m_single``: lowest one, after the first
  0.1 s of each single-support phase; ``single_support_s``;
- ``torque_saturation_frac``: fraction of (tick, joint) samples with |torque| >=
  ``metrics.torque_saturation_frac`` x the limit;
- ``tracking_rmse_rad``: measured joints vs the smoothed reference (all 20 joints);
- ``max_jerk`` [rad/s^3]: of the command sent to the servos; ``max_ref_jerk``: of the smoothed
  reference;
- ``wbc_solve_ms`` {median, p99}: wall time of one controller tick (smoothing + QP + checks);
  ``rtf``: simulated time / wall time of the whole loop.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from mimetic_control.geometry import convex_hull, foot_corners, signed_margin

N_J = 20


class MetricsRecorder:
    """Preallocated traces for ``n_ticks`` WBC ticks."""

    def __init__(self, n_ticks: int, dt: float, lower: np.ndarray, upper: np.ndarray,
                 torque_limit: np.ndarray, *, joint_tol: float, sat_frac: float,
                 foot_half: tuple[float, float]) -> None:
        self.n = 0
        self.dt = dt
        self.lower = lower - joint_tol
        self.upper = upper + joint_tol
        self.sat = sat_frac * torque_limit
        self.foot_half = foot_half
        z = np.zeros
        self.t = z(n_ticks)
        self.com_margin = z(n_ticks)
        self.cop_margin = np.full(n_ticks, np.nan)
        self.tilt = z(n_ticks)
        self.phase = z(n_ticks, dtype=np.int8)
        self.track_err = z(n_ticks)
        self.swing_h = np.full(n_ticks, np.nan)
        self.q_cmd = z((n_ticks, N_J))
        self.q_ref = z((n_ticks, N_J))
        self.solve_s = z(n_ticks)
        self.limit_viol = 0
        self.sat_count = 0
        self.self_contacts = 0
        self.self_contact_steps = 0
        self.fell = False
        self.fall_time: float | None = None
        self.wall_s = 0.0
        self.extra: dict[str, Any] = {}

    def polygon(self, sides: tuple[str, ...], foot_pos: dict, foot_rot: dict) -> np.ndarray:
        """Support polygon (CCW) of the given feet at their measured poses."""
        pts = []
        for s in sides:
            R = foot_rot[s]
            yaw = float(np.arctan2(R[1, 0], R[0, 0]))
            pts.append(foot_corners(foot_pos[s][:2], yaw, *self.foot_half))
        if len(pts) == 1:
            return pts[0]  # one sole: its corners are already its CCW hull
        return convex_hull(np.vstack(pts))

    def record(self, t: float, meas: Any, sides: tuple[str, ...], phase_code: int,
               swing_side: str | None, q_smooth: np.ndarray, q_cmd: np.ndarray,
               torque: np.ndarray, solve_s: float) -> None:
        """Record one tick (``meas``: a :class:`~mimetic_control.measurement.Measurement`)."""
        k = self.n
        if k >= len(self.t):
            return
        self.t[k] = t
        poly = self.polygon(sides, meas.foot_pos, meas.foot_rot)
        self.com_margin[k] = signed_margin(meas.com[:2], poly)
        cop = meas.cop
        if math.isfinite(cop[0]) and math.isfinite(cop[1]):
            # the CoP against the soles actually touching the floor (a swing foot touching
            # down during the landing phase is then part of the polygon)
            ff = meas.foot_force
            touching = tuple(s for s in ("left", "right") if ff.get(s, 0.0) > 1.0)
            cpoly = poly if not touching or touching == sides else self.polygon(
                touching, meas.foot_pos, meas.foot_rot)
            self.cop_margin[k] = signed_margin(meas.cop, cpoly)
        self.tilt[k] = meas.tilt
        self.phase[k] = phase_code
        e = meas.q - q_smooth
        self.track_err[k] = math.sqrt(float(np.add.reduce(e * e)) / e.size)  # RMS
        if swing_side is not None:
            self.swing_h[k] = float(meas.foot_pos[swing_side][2])
        self.q_cmd[k] = q_cmd
        self.q_ref[k] = q_smooth
        self.solve_s[k] = solve_s
        q = meas.q
        self.limit_viol += int(np.count_nonzero((q < self.lower) | (q > self.upper)))
        self.sat_count += int(np.count_nonzero(np.abs(torque) >= self.sat))
        self.n = k + 1

    def add_self_contacts(self, count: int) -> None:
        """Add the robot-robot contacts of one physics step."""
        if count:
            self.self_contacts += count
            self.self_contact_steps += 1

    def summary(self, stats: Any, sim_time: float) -> dict[str, Any]:
        """The metrics.json dictionary (finite numbers; NaN-free by construction)."""
        n = max(self.n, 1)
        sl = slice(0, self.n)
        single = self.phase[sl] == 2
        sw = self.swing_h[sl]
        sw_single = sw[single & np.isfinite(sw)]
        # lowest swing height after the first 0.1 s of each single-support phase
        lows = []
        start = None
        for i, s in enumerate(list(single) + [False]):
            if s and start is None:
                start = i
            elif not s and start is not None:
                seg = sw[start:i][int(round(0.1 / self.dt)):]
                seg = seg[np.isfinite(seg)]
                if seg.size:
                    lows.append(float(seg.min()))
                start = None

        def jerk(x: np.ndarray) -> float:
            if len(x) < 4:
                return 0.0
            return float(np.max(np.abs(np.diff(x, n=3, axis=0))) / self.dt**3)

        cop = self.cop_margin[sl]
        cop = cop[np.isfinite(cop)]
        solve_ms = self.solve_s[sl] * 1e3
        out = {
            "fell": bool(self.fell),
            "fall_time_s": None if self.fall_time is None else float(self.fall_time),
            "sim_time_s": float(sim_time),
            "self_contacts": int(self.self_contacts),
            "self_contact_steps": int(self.self_contact_steps),
            "joint_limit_violations": int(self.limit_viol),
            "nan_count": int(stats.nan_count),
            "qp_failures": int(stats.qp_failures),
            "qp_failures_unrecovered": int(stats.qp_failures_unrecovered),
            "resyncs": int(stats.resyncs),
            "min_com_margin_m": float(self.com_margin[sl].min()) if self.n else 0.0,
            "min_cop_margin_m": float(cop.min()) if cop.size else 0.0,
            "max_tilt_deg": float(np.degrees(self.tilt[sl].max())) if self.n else 0.0,
            "max_swing_foot_height_m": float(sw_single.max()) if sw_single.size else 0.0,
            "min_swing_foot_height_m_single": float(min(lows)) if lows else 0.0,
            "single_support_s": float(np.count_nonzero(single) * self.dt),
            "torque_saturation_frac": float(self.sat_count / (n * N_J)),
            "tracking_rmse_rad": float(np.sqrt(np.mean(self.track_err[sl] ** 2)))
            if self.n else 0.0,
            "max_jerk": jerk(self.q_cmd[sl]),
            "max_ref_jerk": jerk(self.q_ref[sl]),
            "wbc_solve_ms": {
                "median": float(np.median(solve_ms)) if self.n else 0.0,
                "p99": float(np.percentile(solve_ms, 99)) if self.n else 0.0,
            },
            "rtf": float(sim_time / self.wall_s) if self.wall_s > 0 else 0.0,
        }
        out.update(self.extra)
        return out

    def plot(self, path: str | Path) -> None:
        """PNG of CoM/CoP margin, tilt, support phase and tracking error over time."""
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        sl = slice(0, self.n)
        t = self.t[sl]
        fig, ax = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
        ax[0].plot(t, self.com_margin[sl] * 100, label="CoM")
        ax[0].plot(t, self.cop_margin[sl] * 100, label="CoP", alpha=0.6)
        ax[0].axhline(0, color="k", lw=0.5)
        ax[0].set_ylabel("margin [cm]")
        ax[0].legend(loc="lower right")
        ax[1].plot(t, np.degrees(self.tilt[sl]))
        ax[1].set_ylabel("tilt [deg]")
        ax[2].step(t, self.phase[sl], where="post")
        ax[2].set_yticks(range(5), ["double", "shift", "single", "land", "settle"])
        ax[2].set_ylabel("phase")
        ax[3].plot(t, self.track_err[sl])
        ax[3].set_ylabel("tracking RMS [rad]")
        ax[3].set_xlabel("time [s]")
        fig.tight_layout()
        fig.savefig(path, dpi=90)
        plt.close(fig)


