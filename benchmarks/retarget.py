"""``mimetic bench retarget``: retargeting throughput (offline) and per-frame latency (online).

Measured in one process with :func:`time.perf_counter` after a warm-up:

* **offline_fps** — frames per second over a whole clip: Kalman forward filter + RTS smoother
  + placo IK of every frame (what ``mimetic retarget`` does, file loading excluded). The clip
  is synthetic and deterministic: a person-sized skeleton (trunk 0.6 m) made from the robot's
  own forward kinematics along a smooth joint trajectory, 30 fps, 2 cm noise, with dropouts.
  Target: >= 300 frames/s.
* **online_ms** — latency of one new frame in a live stream (forward filter step + warm-started
  IK, :class:`~mimetic_robot.retarget.OnlineRetargeter`): median and 99th percentile [ms].
  Target: <= 3 ms.
* **kalman** — the batched Kalman filter + smoother against filterpy's ``KalmanFilter`` /
  ``rts_smoother`` run per coordinate on the same clip (the reference it is tested against):
  time of each and the speed-up ratio.
* **datasets** — when the external data is present, one clip of each dataset: frames/s and the
  quality distribution (median / p95 of the per-frame ``1 - cos`` limb error).

``--json OUT`` writes these keys; ``--quick`` uses a shorter clip and fewer repetitions.
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
from mimetic_benchmarks.targets import Target, attach, format_assessment
from mimetic_robot import model as M
from mimetic_robot.filtering import KalmanConfig, body_scale, design_filterpy, filter_positions
from mimetic_robot.retarget import OnlineRetargeter, Retargeter

from mimetic.errors import MimeticError
from mimetic.mocap.registry import load_motion
from mimetic.outputs import write_json
from mimetic.paths import dataset_dir

__all__ = ["main", "synthetic_clip"]

TARGET_FPS = 300.0
TARGET_MS = 3.0
TARGETS = (
    Target("offline_fps", ">=", TARGET_FPS, "frames/s", "a 30 s Kinect clip in < 3 s"),
    Target("online_ms.p99", "<=", TARGET_MS, "ms", "one 30 Hz frame in < 1/10 of its period"),
)


def synthetic_clip(n_frames: int, *, seed: int = 0, noise: float = 0.02,
                   scale: float = 3.5) -> tuple[np.ndarray, np.ndarray, float]:  # fmt: skip
    """A person-sized noisy skeleton clip: (positions (T, 12, 3) [m], valid (T, 12), dt [s])."""

    rng = np.random.default_rng(seed)
    lo, hi = M.joint_limits()
    t = np.arange(n_frames)[:, None] / 30.0
    q = M.STAND_POSE + 0.5 * np.sin(t * np.linspace(0.8, 2.6, 20) + np.arange(20))
    q = np.clip(q, lo + 0.05, hi - 0.05)
    rt = Retargeter()
    pts = []
    for qt in q:
        rt._set_q(qt)
        pts.append(rt.robot_points())
    P = np.array(pts) * scale + np.array([0.0, 0.0, 1.0])
    P += rng.normal(0.0, noise, P.shape)
    valid = rng.random(P.shape[:2]) > 0.02
    return P, valid, 1.0 / 30.0


def _kalman_compare(P: np.ndarray, valid: np.ndarray, dt: float) -> dict[str, float]:
    from filterpy.kalman import rts_smoother

    cfg = KalmanConfig(gate=0.0, bone_tolerance=0.0, scale_to_body=False)
    t0 = time.perf_counter()
    ours = filter_positions(P, valid, dt, config=cfg)
    t_ours = time.perf_counter() - t0
    T, J, _ = P.shape
    t0 = time.perf_counter()
    err = 0.0
    for j in range(J):
        k0 = int(np.flatnonzero(valid[:, j])[0])
        for a in range(3):
            kf = design_filterpy(cfg, dt)
            kf.x[0, 0] = P[k0, j, a]
            xs, Ps = [kf.x.copy()], [kf.P.copy()]
            for k in range(k0 + 1, T):
                kf.predict()
                kf.update(P[k, j, a] if valid[k, j] else None)
                xs.append(kf.x.copy())
                Ps.append(kf.P.copy())
            n = len(xs)
            xs_s, _, _, _ = rts_smoother(np.array(xs), np.array(Ps), [kf.F] * n, [kf.Q] * n)
            err = max(err, float(np.abs(xs_s[:, 0, 0] - ours.positions[k0:, j, a]).max()))
    t_ref = time.perf_counter() - t0
    return {"batched_s": t_ours, "filterpy_s": t_ref, "speedup": t_ref / t_ours,
            "max_abs_diff_m": err}  # fmt: skip


def _datasets(quick: bool) -> dict[str, dict[str, object]]:


    picks = {
        "bandai_namco_motion_1": ("data", "*.bvh"),
        "sbu_kinect_interaction": ("Skeletons_Check", "*/*/*/skeleton_A.mat"),
        "precog": ("Dataset/CSV", "*.csv"),
    }
    out: dict[str, dict[str, object]] = {}
    rt = Retargeter()
    for name, (sub, pattern) in picks.items():
        try:
            root = dataset_dir(name) / sub
        except MimeticError:
            out[name] = {"skipped": "data not found"}
            continue
        files = sorted(root.glob(pattern))[: 1 if quick else 3]
        if not files:
            out[name] = {"skipped": "no files"}
            continue

        frames, secs, quals = 0, 0.0, []
        for f in files:
            m = load_motion(f)
            t0 = time.perf_counter()
            r = rt.retarget(m)
            secs += time.perf_counter() - t0
            frames += r.n_frames
            quals.append(r.quality)
        q = np.concatenate(quals)
        out[name] = {
            "clips": [f.name for f in files], "frames": frames, "offline_fps": frames / secs,
            "quality_median": float(np.median(q)), "quality_p95": float(np.percentile(q, 95)),
        }  # fmt: skip
    return out


def main(args: argparse.Namespace) -> int:
    """Run the benchmark, print a summary, optionally write JSON (``args.json_out``)."""

    quick = bool(getattr(args, "quick", False))
    n = 300 if quick else 1500
    reps = 1 if quick else 3
    P, valid, dt = synthetic_clip(n)
    rt = Retargeter()
    rt.retarget_arrays(P[:60], valid[:60], dt)  # warm-up
    best = float("inf")
    for _ in range(reps):
        t0 = time.perf_counter()
        out = rt.retarget_arrays(P, valid, dt)
        best = min(best, time.perf_counter() - t0)
    offline_fps = n / best
    # online: one frame at a time
    scale = body_scale(P[:10], valid[:10], ((6, 9), (0, 3)))
    online = OnlineRetargeter(dt, retargeter=rt, scale=scale)
    lat = []
    for t in range(n):
        t0 = time.perf_counter()
        online.step(P[t], valid[t])
        lat.append(time.perf_counter() - t0)
    lat_ms = np.array(lat[20:]) * 1e3
    result: dict[str, object] = {
        "offline_fps": offline_fps,
        "online_ms": {
            "median": float(np.median(lat_ms)),
            "p99": float(np.percentile(lat_ms, 99)),
            "max": float(lat_ms.max()),
        },  # fmt: skip
        "clip": {
            "frames": n,
            "dt": dt,
            "noise_m": 0.02,
            "quality_median": float(np.median(out["quality"])),
            "quality_p95": float(np.percentile(out["quality"], 95)),
        },  # fmt: skip
        "kalman": _kalman_compare(P[: min(n, 300)], valid[: min(n, 300)], dt),
        "datasets": _datasets(quick),
        "machine": {"python": platform.python_version(), "processor": platform.processor()},
        "quick": quick,
    }
    rows = attach(result, TARGETS)
    om = result["online_ms"]
    kal = result["kalman"]
    print(f"offline: {offline_fps:.0f} frames/s (filter + RTS + IK, {n} frames; target >= "
          f"{TARGET_FPS:.0f})")  # fmt: skip
    print(f"online:  median {om['median']:.3f} ms, p99 {om['p99']:.3f} ms per frame (target <= "
          f"{TARGET_MS} ms)")  # fmt: skip
    print(f"kalman:  batched {kal['batched_s'] * 1e3:.1f} ms vs filterpy "
          f"{kal['filterpy_s'] * 1e3:.0f} ms ({kal['speedup']:.0f}x), max diff "
          f"{kal['max_abs_diff_m']:.1e} m")  # fmt: skip
    for name, info in result["datasets"].items():
        if "skipped" in info:
            print(f"{name}: skipped ({info['skipped']})")
        else:
            print(f"{name}: {info['frames']} frames, {info['offline_fps']:.0f} frames/s, quality "
                  f"median {info['quality_median']:.2e} p95 {info['quality_p95']:.2e}")  # fmt: skip
    print(format_assessment(rows))
    if getattr(args, "json_out", None):
        Path(args.json_out).parent.mkdir(parents=True, exist_ok=True)
        write_json(args.json_out, result)
    return 0
