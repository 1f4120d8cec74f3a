"""``mimetic bench control``: WBC solve, MuJoCo step, the closed loop against bare physics.

- ``wbc_solve_ms`` / ``wbc_solve_noself_ms`` {median, p99}: one placo QP solve (+ kinematics
  update) of the whole-body problem built by :func:`mimetic_control.wbc.build_wbc`, with and
  without the self-collision constraint, while the posture target follows a sequence of random
  motion demonstrations (arms and legs moving, both feet in support);
- ``mj_step_us``: one MuJoCo physics step (1 ms) of the humanoid standing on the servos;
- ``loop_to_physics``: wall time of the headless closed loop (physics 1 kHz, WBC 100 Hz,
  decisions 30 ms with the motion library generating the kicks, self-contact check and metrics
  on) over 20 s of the ``kick_left`` scenario, divided by the wall time of the bare physics of
  the same 20 s: the same model stepped with ``mj_step`` only, replaying the loop's own servo
  commands (``ctrl`` set, then ``mj_step(m, d, substeps)``, per WBC tick). Both run in the same
  process, alternately, ``reps`` times; the figure is the median of the per-repetition ratios
  (``loop_to_physics_cpu``: the same in thread CPU time, less sensitive to other load);
- ``rtf``: simulated / wall time of that loop; ``controller_tick_ms`` {median, p99}: wall time
  of one controller tick inside it (smoothing, support logic, balance feedback, QP,
  fail-safe), ``controller_tick_cpu_ms`` the same in thread CPU time (preemption excluded);
- ``loop_kick_left``: the loop's min CoM margin [m] and max tilt [deg] (behaviour check).

Targets: WBC with self-collision <= 0.3 ms median and <= 1 ms p99; loop >= 10x real time and
<= 2x the bare physics; controller tick p99 <= 1 ms. Timings on a shared 2-core machine are
noisy: medians over many repetitions, ratios measured in the same run.
"""

from __future__ import annotations

import argparse
import platform
import time

import mujoco
import numpy as np
from mimetic_benchmarks.step_planner import planner_times
from mimetic_benchmarks.targets import Target, attach, format_assessment
from mimetic_control.config import ControllerConfig, load_config
from mimetic_control.loop import run_closed_loop
from mimetic_control.wbc import build_wbc, set_posture, solve_wbc
from mimetic_robot import model as robot_model
from mimetic_robot import motions
from mimetic_scenarios.build import make_pushes, make_reference
from mimetic_scenarios.schema import load_scenario, resolve_scenario_path

from mimetic.outputs import write_json

TARGETS = (
    Target("wbc_solve_ms.median", "<=", 0.3, "ms", "QP well inside the 10 ms WBC period"),
    Target("wbc_solve_ms.p99", "<=", 1.0, "ms", "QP tail well inside the 10 ms WBC period"),
    Target("rtf", ">=", 10.0, "x", "closed loop 10x faster than real time"),
    Target("loop_to_physics", "<=", 2.0, "x", "the loop costs at most twice the bare physics "
           "(issue 8)"),
    Target("controller_tick_ms.p99", "<=", 1.0, "ms", "controller tick tail (issue 8)"),
)
LOOP_SCENARIO = "kick_left"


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


def _replay_physics(cfg: ControllerConfig, commands: list[np.ndarray]) -> tuple[float, float]:
    """Wall and CPU time [s] of the bare physics replaying ``commands`` (one per WBC tick)."""
    m, d = robot_model.load_mujoco()
    m.opt.timestep = cfg.physics_dt
    sub = cfg.substeps
    act = robot_model.actuator_indices(m)
    step = mujoco.mj_step
    w0, c0 = time.perf_counter(), time.thread_time()
    for q in commands:
        d.ctrl[act] = q
        step(m, d, sub)
    return time.perf_counter() - w0, time.thread_time() - c0


def _loop_vs_physics(duration: float, reps: int) -> dict:
    """The closed loop on LOOP_SCENARIO (seed 0) and its bare physics, alternately."""
    spec = load_scenario(resolve_scenario_path(LOOP_SCENARIO))
    cfg = load_config()
    ratios, cpu_ratios, loops, phys = [], [], [], []
    metrics: dict = {}
    for _ in range(reps):
        res = run_closed_loop(cfg, make_reference(spec.reference, 0), duration,
                              pushes=make_pushes(spec), log_commands=True)
        metrics = res.metrics
        loop_cpu = res.recorder.cpu_s
        pw, pc = _replay_physics(cfg, res.q_cmd_log)
        loop_wall = res.recorder.wall_s  # the loop and its metrics summary (no setup)
        loops.append(loop_wall)
        phys.append(pw)
        ratios.append(loop_wall / pw)
        cpu_ratios.append(loop_cpu / pc)
    return {
        "loop_to_physics": float(np.median(ratios)),
        "loop_to_physics_reps": [float(r) for r in ratios],
        "loop_to_physics_cpu": float(np.median(cpu_ratios)),
        "loop_wall_s": float(np.median(loops)),
        "physics_wall_s": float(np.median(phys)),
        "rtf": float(metrics["sim_time_s"] / np.median(loops)),
        "controller_tick_ms": {k: metrics["wbc_solve_ms"][k] for k in ("median", "p99")},
        "controller_tick_cpu_ms": {"median": metrics["wbc_solve_ms"]["cpu_median"],
                                   "p99": metrics["wbc_solve_ms"]["cpu_p99"]},
        "loop_scenario": LOOP_SCENARIO,
        "loop_sim_s": float(metrics["sim_time_s"]),
        "loop_fell": bool(metrics["fell"]),
        "loop_kick_left": {"min_com_margin_m": float(metrics["min_com_margin_m"]),
                           "max_tilt_deg": float(metrics["max_tilt_deg"]),
                           "self_contacts": int(metrics["self_contacts"])},
    }


def run(quick: bool = False) -> dict:
    """Run every measurement; return the JSON dictionary (with ``targets``, ``meets_targets``)."""
    n = 300 if quick else 3000
    self_t = _wbc_times(True, n)
    free_t = _wbc_times(False, n)
    out = {
        "wbc_solve_ms": {"median": float(np.median(self_t)),
                         "p99": float(np.percentile(self_t, 99))},
        "wbc_solve_noself_ms": {"median": float(np.median(free_t)),
                                "p99": float(np.percentile(free_t, 99))},
        "mj_step_us": _mj_step_us(200 if quick else 2000),
    }
    out.update(_loop_vs_physics(3.0 if quick else 20.0, 1 if quick else 3))
    out["step_planner"] = planner_times(load_config(), n=50 if quick else 500)  # issue 11
    out["quick"] = bool(quick)
    out["machine"] = {"python": platform.python_version(), "cpu_count": _cpus(),
                      "load_avg_1min": _load()}
    attach(out, TARGETS)
    return out


def _cpus() -> int:
    import os

    return os.cpu_count() or 0


def _load() -> float | None:
    import os

    try:
        return float(os.getloadavg()[0])
    except OSError:  # pragma: no cover - not on every platform
        return None


def main(args: argparse.Namespace) -> int:
    """Entry point of ``mimetic bench control``."""
    res = run(quick=bool(getattr(args, "quick", False)))
    w, f = res["wbc_solve_ms"], res["wbc_solve_noself_ms"]
    print(f"WBC solve with self-collision : median {w['median']:.3f} ms, p99 {w['p99']:.3f} ms")
    print(f"WBC solve without self-coll.  : median {f['median']:.3f} ms, p99 {f['p99']:.3f} ms "
          f"(self-collision costs x{w['median'] / max(f['median'], 1e-9):.1f})")
    print(f"MuJoCo step                   : {res['mj_step_us']:.1f} us")
    c, cc = res["controller_tick_ms"], res["controller_tick_cpu_ms"]
    print(f"controller tick in the loop   : median {c['median']:.3f} ms, p99 {c['p99']:.3f} ms "
          f"(CPU time: median {cc['median']:.3f} ms, p99 {cc['p99']:.3f} ms)")
    sp = res["step_planner"]
    print(f"step planner (capture step QP): from double support median "
          f"{sp['plan_from_double_ms']['median']:.3f} ms, p99 "
          f"{sp['plan_from_double_ms']['p99']:.3f} ms; one step "
          f"{sp['one_step_workspace_ms']['median']:.3f} ms (via qpsolvers "
          f"{sp['one_step_qpsolvers_ms']['median']:.3f} ms)")
    reps = ", ".join(f"{r:.2f}" for r in res["loop_to_physics_reps"])
    print(f"closed loop / bare physics    : {res['loop_to_physics']:.2f}x (reps {reps}; CPU "
          f"time {res['loop_to_physics_cpu']:.2f}x), loop {res['loop_wall_s']:.2f} s vs "
          f"physics {res['physics_wall_s']:.2f} s")
    k = res["loop_kick_left"]
    print(f"closed loop real-time factor  : {res['rtf']:.1f}x over {res['loop_sim_s']:.0f} s of "
          f"{res['loop_scenario']} (min CoM margin {k['min_com_margin_m'] * 100:.2f} cm, max "
          f"tilt {k['max_tilt_deg']:.2f} deg, self-contacts {k['self_contacts']})")
    load = res["machine"]["load_avg_1min"]
    if load is not None:
        print(f"(1-min load average {load:.1f} on {res['machine']['cpu_count']} CPUs: timings "
              f"are noisy when it exceeds the CPU count)")
    print(format_assessment(res["targets"]))
    if args.json_out:
        write_json(args.json_out, res)
    return 0
