"""``mimetic bench control``: WBC solve time, MuJoCo step time, closed-loop real-time factor.

- ``wbc_solve_ms`` / ``wbc_solve_noself_ms`` {median, p99}: one placo QP solve (+ kinematics
  update) of the whole-body problem built by :func:`mimetic_control.wbc.build_wbc`, with and
  without the self-collision constraint, while the posture target follows a sequence of random
  motion demonstrations (arms and legs moving, both feet in support);
- ``mj_step_us``: one MuJoCo physics step (1 ms) of the humanoid standing on the servos;
- ``rtf``: simulated / wall time of the whole headless closed loop (physics 1 kHz, WBC 100 Hz,
  decisions 30 ms, metrics on) on the ``kick_left`` scenario (single support included);
- ``controller_tick_ms`` {median, p99}: one full controller tick inside that loop (smoothing,
  support logic, balance feedback, QP, fail-safe).

Targets: WBC with self-collision <= 0.3 ms median and <= 1 ms p99; loop >= 10x real time.
Timings on a shared 2-core machine are noisy: medians over many repetitions.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
from mimetic_control.config import load_config
from mimetic_control.wbc import build_wbc, set_posture, solve_wbc
from mimetic_robot import model as robot_model
from mimetic_robot import motions
from mimetic_scenarios.runner import run_scenario
from mimetic_scenarios.schema import load_scenario, resolve_scenario_path

TARGETS = {"wbc_solve_ms.median": 0.3, "wbc_solve_ms.p99": 1.0, "rtf": 10.0}


def _wbc_times(self_collision: bool, n: int, seed: int = 0) -> np.ndarray:

    cfg = load_config()
    prob = build_wbc(cfg, self_collision=self_collision)
    rng = np.random.default_rng(seed)
    frames: list[np.ndarray] = []
    while len(frames) < n:
        name = str(rng.choice(["punch_left", "punch_right", "guard", "duck", "idle_sway"]))
        frames.extend(motions.sample_demonstration(name, rng).q)
    out = np.empty(n)
    for k in range(n):
        set_posture(prob, frames[k])
        t0 = time.perf_counter()
        solve_wbc(prob)
        out[k] = time.perf_counter() - t0
    return out * 1e3


def _mj_step_us(n: int) -> float:
    import mujoco

    m, d = robot_model.load_mujoco()
    for _ in range(200):
        mujoco.mj_step(m, d)
    reps = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(m, d)
        reps.append((time.perf_counter() - t0) / n)
    return float(np.median(reps) * 1e6)


def _loop(duration: float) -> dict:

    path = resolve_scenario_path("kick_left")
    res = run_scenario(load_scenario(path), 0, duration=duration)
    return res.metrics


def run(quick: bool = False) -> dict:
    """Run every measurement; return the JSON dictionary."""
    n = 300 if quick else 3000
    self_t = _wbc_times(True, n)
    free_t = _wbc_times(False, n)
    m = _loop(3.0 if quick else 20.0)
    out = {
        "wbc_solve_ms": {"median": float(np.median(self_t)),
                         "p99": float(np.percentile(self_t, 99))},
        "wbc_solve_noself_ms": {"median": float(np.median(free_t)),
                                "p99": float(np.percentile(free_t, 99))},
        "mj_step_us": _mj_step_us(200 if quick else 2000),
        "rtf": float(m["rtf"]),
        "controller_tick_ms": m["wbc_solve_ms"],
        "loop_scenario": "kick_left",
        "loop_sim_s": float(m["sim_time_s"]),
        "loop_fell": bool(m["fell"]),
        "quick": bool(quick),
        "machine": {"python": platform.python_version(), "cpu_count": _cpus()},
    }
    return out


def _cpus() -> int:
    import os

    return os.cpu_count() or 0


def main(args: argparse.Namespace) -> int:
    """Entry point of ``mimetic bench control``."""
    res = run(quick=bool(getattr(args, "quick", False)))
    w, f = res["wbc_solve_ms"], res["wbc_solve_noself_ms"]
    print(f"WBC solve with self-collision : median {w['median']:.3f} ms (target <= 0.3, "
          f"ratio {w['median'] / 0.3:.2f}), p99 {w['p99']:.3f} ms (target <= 1.0, "
          f"ratio {w['p99'] / 1.0:.2f})")
    print(f"WBC solve without self-coll.  : median {f['median']:.3f} ms, p99 {f['p99']:.3f} ms "
          f"(self-collision costs x{w['median'] / max(f['median'], 1e-9):.1f})")
    print(f"MuJoCo step                   : {res['mj_step_us']:.1f} us")
    c = res["controller_tick_ms"]
    print(f"controller tick in the loop   : median {c['median']:.3f} ms, p99 {c['p99']:.3f} ms")
    print(f"closed loop real-time factor  : {res['rtf']:.1f}x (target >= 10x, ratio "
          f"{res['rtf'] / 10.0:.2f}) over {res['loop_sim_s']:.0f} s of {res['loop_scenario']}")
    if args.json_out:
        Path(args.json_out).write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    return 0
