"""Stability metrics of a closed-loop run: preallocated per-tick traces + a JSON summary.

Recorded at every WBC tick (100 Hz by default); the margins and counts are computed from the
traces at the end, vectorised (:meth:`MetricsRecorder.finalize`). metrics.json keys (units in
the name or below):

- ``fell`` (bool), ``fall_time_s``;
- ``self_contacts``: robot-robot contacts between any two bodies that are not parent and child
  (all pairs, not only those the physics or the QP know: :mod:`mimetic_control.self_contact`),
  a pair counting when closer than ``metrics.self_contact_tolerance_m``; sampled once per WBC
  tick (``self_contact_sample_hz``), summed over samples and pairs; ``self_contact_steps``:
  samples (WBC ticks) with at least one; ``self_contact_pairs``: samples per pair
  ``"geomA|geomB"`` (geom names sorted);
- ``joint_limit_violations``: (tick, joint) samples of the measured joints beyond their limits
  by more than ``metrics.joint_limit_tolerance_rad``;
- ``nan_count``, ``qp_failures``, ``qp_failures_unrecovered``, ``resyncs`` (fail-safe);
- ``min_com_margin_m``: signed distance of the measured CoM ground projection to the edges of
  the support polygon (the soles of the feet the controller treats as support, at their
  measured poses), positive inside; ``min_cop_margin_m``: the same for the measured CoP against
  the soles actually in contact (normal force > 1 N); ``cop_edge_s``: time [s] the measured
  CoP is less than ``metrics.cop_edge_m`` inside those soles (or outside them): the feet roll
  onto a sole edge (a heel, a toe, a side), which the minimum alone cannot show -- it is about
  0 in every run that rolls a foot at all, for a moment or for seconds;
- ``max_tilt_deg``: trunk tilt; ``max_swing_foot_height_m``: highest sole of the non-support
  foot during single support; ``min_swing_foot_height_m_single``: lowest one, after the first
  0.1 s of each single-support phase; ``single_support_s``;
- ``torque_saturation_frac``: fraction of (tick, joint) samples with |torque| >=
  ``metrics.torque_saturation_frac`` x the limit;
- ``tracking_rmse_rad``: measured joints vs the smoothed reference (all 20 joints);
- ``max_jerk`` [rad/s^3]: of the command sent to the servos; ``max_ref_jerk``: of the smoothed
  reference;
- ``wbc_solve_ms`` {median, p99, cpu_median, cpu_p99}: wall time of one controller tick
  (smoothing + support logic + balance + QP + checks), and its thread CPU time (preemption by
  other processes excluded); ``rtf``: simulated time / wall time of the whole loop (metrics
  summary included).

The loop adds ``decision_errors``, ``first_decision_error``, ``late_decisions``,
``aborted_lifts``, ``emergency_landings``, ``smoother_errors``, ``self_contact_sample_hz``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

N_J = 20


def support_margins(point: np.ndarray, feet: np.ndarray, mask: np.ndarray,
                    foot_half: tuple[float, float], chunk: int = 128) -> np.ndarray:
    """Signed margins (K,) [m] of ground points ``point`` (K, 2) in the convex hull of the
    soles selected per row by ``mask`` (K, 2) bool (left, right), the soles at ``feet``
    (K, 2, 3): x, y [m], yaw [rad] per foot. Positive inside: the distance to the nearest edge
    line; negative outside: minus the distance to the polygon (as
    :func:`mimetic_control.geometry.signed_margin` of the hull).

    Vectorised with support functions: for a convex polygon P and any unit n,
    ``h(n) - n.x`` (``h(n) = max_p n.p``) bounds the signed margin from above, with equality
    for the nearest edge's normal (inside) or the direction from the nearest point (outside).
    The hull's edge normals are among the normals of all corner pairs, the nearest point is on
    an edge or a corner: the minimum over those candidates is exact. Rows are processed
    ``chunk`` at a time (each row on its own: the result does not depend on it); 128 rows keep
    the (chunk, 64, 8) temporaries in cache (about 1.7x faster than 2048 rows at once).
    """
    k_all = len(point)
    out = np.empty(k_all)
    hl, hw = foot_half
    local = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])  # CCW as foot_corners
    ii, jj = np.triu_indices(8, 1)
    for a in range(0, k_all, chunk):
        sl = slice(a, min(a + chunk, k_all))
        f = feet[sl]
        c, s_ = np.cos(f[..., 2]), np.sin(f[..., 2])                       # (K, 2)
        cx = f[..., 0, None] + c[..., None] * local[:, 0] - s_[..., None] * local[:, 1]
        cy = f[..., 1, None] + s_[..., None] * local[:, 0] + c[..., None] * local[:, 1]
        pts = np.stack([cx, cy], axis=-1).reshape(-1, 8, 2)                # (K, 8, 2)
        used = np.repeat(mask[sl], 4, axis=1)                               # (K, 8)
        x = point[sl]
        e = pts[:, jj] - pts[:, ii]                                        # (K, 28, 2)
        ln = np.hypot(e[..., 0], e[..., 1])
        ok = ln > 1e-12
        nrm = np.stack([-e[..., 1], e[..., 0]], axis=-1) / np.where(ok, ln, 1.0)[..., None]
        v = x[:, None, :] - pts                                            # (K, 8, 2)
        lv = np.hypot(v[..., 0], v[..., 1])
        okv = used & (lv > 1e-12)
        nv = v / np.where(lv > 1e-12, lv, 1.0)[..., None]
        cand = np.concatenate([nrm, -nrm, nv], axis=1)                      # (K, 64, 2)
        valid = np.concatenate([ok, ok, okv], axis=1)
        proj = cand @ pts.transpose(0, 2, 1)                               # (K, 64, 8)
        h = np.where(used[:, None, :], proj, -np.inf).max(axis=2)
        val = h - (cand @ x[:, :, None])[..., 0]
        val = np.where(valid, val, np.inf).min(axis=1)
        inside_pt = ~okv.any(axis=1) & used.any(axis=1)  # the point is on a corner
        out[sl] = np.where(inside_pt, 0.0, val)
    return out


class MetricsRecorder:
    """Preallocated traces for ``n_ticks`` WBC ticks.

    :meth:`record` only copies the tick's numbers into the traces; the support-polygon margins,
    the joint-limit and torque counts are computed vectorised at the end
    (:meth:`finalize`, called by :meth:`summary` and :meth:`plot`)."""

    def __init__(self, n_ticks: int, dt: float, lower: np.ndarray, upper: np.ndarray,
                 torque_limit: np.ndarray, *, joint_tol: float, sat_frac: float,
                 foot_half: tuple[float, float], cop_edge_m: float = 0.002) -> None:
        self.n = 0
        self.cop_edge_m = float(cop_edge_m)
        self.dt = dt
        self.lower = lower - joint_tol
        self.upper = upper + joint_tol
        self.sat = sat_frac * torque_limit
        self.foot_half = foot_half
        z = np.zeros
        self.t = z(n_ticks)
        self.com_xy = z((n_ticks, 2))
        self.cop_xy = z((n_ticks, 2))
        self.feet = z((n_ticks, 2, 3))           # x, y, yaw of the left and right foot
        self.support = z((n_ticks, 2), dtype=bool)  # feet the controller treats as support
        self.force = z((n_ticks, 2))             # normal force of each foot [N]
        self.com_margin = z(n_ticks)
        self.cop_margin = np.full(n_ticks, np.nan)
        self.tilt = z(n_ticks)
        self.phase = z(n_ticks, dtype=np.int8)
        self.track_err = z(n_ticks)
        self.swing_h = np.full(n_ticks, np.nan)
        self.q_meas = z((n_ticks, N_J))
        self.torque = z((n_ticks, N_J))
        self.q_cmd = z((n_ticks, N_J))
        self.q_ref = z((n_ticks, N_J))
        self.solve_s = z(n_ticks)
        self.solve_cpu_s = z(n_ticks)
        self.limit_viol = 0
        self.sat_count = 0
        self.self_contacts = 0
        self.self_contact_steps = 0
        self.self_contact_pairs: dict[str, int] = {}
        self.fell = False
        self.fall_time: float | None = None
        self.wall_s = 0.0  # wall time [s] of the loop and this summary (set by the loop)
        self.cpu_s = 0.0   # the same in thread CPU time [s]
        self.extra: dict[str, Any] = {}
        self._final = -1

    def record(self, t: float, meas: Any, sides: tuple[str, ...], phase_code: int,
               swing_side: str | None, q_smooth: np.ndarray, q_cmd: np.ndarray,
               torque: np.ndarray, solve_s: float, solve_cpu_s: float = 0.0) -> None:
        """Record one tick (``meas``: a :class:`~mimetic_control.measurement.Measurement`;
        ``solve_s`` / ``solve_cpu_s``: wall / thread CPU time [s] of the controller tick)."""
        k = self.n
        if k >= len(self.t):
            return
        self.t[k] = t
        self.com_xy[k] = meas.com[:2]
        self.cop_xy[k] = meas.cop
        fp, fr = meas.foot_pos, meas.foot_rot
        pl, pr, rl, rr = fp["left"], fp["right"], fr["left"], fr["right"]
        self.feet[k] = ((pl[0], pl[1], math.atan2(rl[1, 0], rl[0, 0])),
                        (pr[0], pr[1], math.atan2(rr[1, 0], rr[0, 0])))
        self.support[k] = ("left" in sides, "right" in sides)
        ff = meas.foot_force
        self.force[k] = (ff.get("left", 0.0), ff.get("right", 0.0))
        self.tilt[k] = meas.tilt
        self.phase[k] = phase_code
        if swing_side is not None:
            self.swing_h[k] = fp[swing_side][2]
        self.q_meas[k] = meas.q
        self.torque[k] = torque
        self.q_cmd[k] = q_cmd
        self.q_ref[k] = q_smooth
        self.solve_s[k] = solve_s
        self.solve_cpu_s[k] = solve_cpu_s
        self.n = k + 1

    def set_self_contacts(self, contacts: int, samples: int, pairs: dict[str, int]) -> None:
        """The run's self-contacts (:class:`~mimetic_control.self_contact.SelfContactMonitor`):
        pair-samples in contact, samples with any, and samples per pair ``"geomA|geomB"``."""
        self.self_contacts = int(contacts)
        self.self_contact_steps = int(samples)
        self.self_contact_pairs = dict(pairs)

    def finalize(self) -> None:
        """Margins, tracking errors and counts of the recorded ticks (vectorised)."""
        if self._final == self.n:
            return
        self._final = n = self.n
        if n == 0:
            return
        sl = slice(0, n)
        sup = self.support[sl]
        self.com_margin[sl] = support_margins(self.com_xy[sl], self.feet[sl], sup,
                                              self.foot_half)
        # the CoP against the soles actually touching the floor (normal force > 1 N; a swing
        # foot touching down during the landing phase is then part of the polygon)
        cop = self.cop_xy[sl]
        fin = np.isfinite(cop).all(axis=1)
        touch = self.force[sl] > 1.0
        use = np.where((touch.any(axis=1) & (touch != sup).any(axis=1))[:, None], touch, sup)
        cm = np.full(n, np.nan)
        if fin.any():
            cm[fin] = support_margins(cop[fin], self.feet[sl][fin], use[fin], self.foot_half)
        self.cop_margin[sl] = cm
        e = self.q_meas[sl] - self.q_ref[sl]
        self.track_err[sl] = np.sqrt(np.mean(e * e, axis=1))  # RMS over the joints
        q = self.q_meas[sl]
        self.limit_viol = int(np.count_nonzero((q < self.lower) | (q > self.upper)))
        self.sat_count = int(np.count_nonzero(np.abs(self.torque[sl]) >= self.sat))

    def summary(self, stats: Any, sim_time: float) -> dict[str, Any]:
        """The metrics.json dictionary (finite numbers; NaN-free by construction)."""
        self.finalize()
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
        cpu_ms = self.solve_cpu_s[sl] * 1e3
        out = {
            "fell": bool(self.fell),
            "fall_time_s": None if self.fall_time is None else float(self.fall_time),
            "sim_time_s": float(sim_time),
            "self_contacts": int(self.self_contacts),
            "self_contact_steps": int(self.self_contact_steps),
            "self_contact_pairs": dict(sorted(self.self_contact_pairs.items())),
            "joint_limit_violations": int(self.limit_viol),
            "nan_count": int(stats.nan_count),
            "qp_failures": int(stats.qp_failures),
            "qp_failures_unrecovered": int(stats.qp_failures_unrecovered),
            "resyncs": int(stats.resyncs),
            "min_com_margin_m": float(self.com_margin[sl].min()) if self.n else 0.0,
            "min_cop_margin_m": float(cop.min()) if cop.size else 0.0,
            "cop_edge_s": float(np.count_nonzero(cop < self.cop_edge_m) * self.dt),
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
                "cpu_median": float(np.median(cpu_ms)) if self.n else 0.0,
                "cpu_p99": float(np.percentile(cpu_ms, 99)) if self.n else 0.0,
            },
            "rtf": float(sim_time / self.wall_s) if self.wall_s > 0 else 0.0,
        }
        out.update(self.extra)
        return out

    def plot(self, path: str | Path, *, title: str | None = None) -> None:
        """PNG of CoM/CoP margin, tilt, support phase and tracking error over time; ``title``
        names what was run (scenario, seed)."""
        import matplotlib

        self.finalize()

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
        fig.suptitle(f"stability traces: {title}" if title else "stability traces")
        fig.text(0.01, 0.005, "margin: signed distance of the CoM ground projection (CoP: of "
                 "the centre of pressure) to the edge of the support polygon, > 0 inside; tilt: "
                 "trunk from vertical;\nphase: the support state machine; tracking: RMS of "
                 "the measured joints against the smoothed reference.", fontsize=7,
                 color="0.3", va="bottom")
        fig.tight_layout(rect=(0, 0.04, 1, 1))
        fig.savefig(path, dpi=90)
        plt.close(fig)


