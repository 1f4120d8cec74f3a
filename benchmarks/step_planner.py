"""Solve time of the capture-point step planner (:mod:`mimetic_control.step_planner`).

:func:`planner_times` plans from many random pushed states -- standing in double support (both
swing feet tried, :meth:`~mimetic_control.step_planner.StepPlanner.plan_from_double`) and in
single support (:meth:`~mimetic_control.step_planner.StepPlanner.plan`, re-planning during a
swing) -- with capture points from inside the feet to far outside (plans of 1 to
``max_steps`` steps), and reports the wall time per call {median, p99} [ms], the mean number of
planned steps, one QP solve through the persistent OSQP workspace against one through
``qpsolvers.solve_problem`` (which sets OSQP up again on every call), in the same run, and the
re-planning of a landing during a swing (``replan_landing_ms``: the closed form,
:meth:`~mimetic_control.step_planner.StepPlanner.landing`).
Timings on a shared machine are noisy: medians and p99 over many calls.

``python -m mimetic_benchmarks.step_planner [--n N]`` prints the JSON.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from collections.abc import Callable

import numpy as np
from mimetic_control.config import ControllerConfig, load_config
from mimetic_control.step_planner import StepPlanner
from mimetic_robot import model as robot_model


def _stats(ts: list[tuple[float, float]]) -> dict[str, float]:
    """{median, p99} of the wall times and of the thread CPU times [ms]."""
    a = np.asarray(ts) * 1e3
    return {"median": float(np.median(a[:, 0])), "p99": float(np.percentile(a[:, 0], 99)),
            "cpu_median": float(np.median(a[:, 1])), "cpu_p99": float(np.percentile(a[:, 1], 99))}


def _timed(fn: Callable[[], object], acc: list[tuple[float, float]]) -> object:
    w0, c0 = time.perf_counter(), time.thread_time()
    out = fn()
    acc.append((time.perf_counter() - w0, time.thread_time() - c0))
    return out


def planner_times(cfg: ControllerConfig, n: int = 500, seed: int = 0) -> dict[str, object]:
    """Plan from ``n`` random states of each kind; times in ms (see the module docstring)."""
    sc = cfg.stepping
    omega = math.sqrt(9.81 / cfg.support.com_height_m)
    half = (robot_model.FOOT_SOLE_SIZE[0] / 2, robot_model.FOOT_SOLE_SIZE[1] / 2)
    planner = StepPlanner(sc, omega, half)
    rng = np.random.default_rng(seed)
    w = sc.nominal_width_m / 2
    left, right = np.array([0.0, w, 0.0]), np.array([0.0, -w, 0.0])
    t_double: list[tuple[float, float]] = []
    t_single: list[tuple[float, float]] = []
    steps: list[int] = []
    for _ in range(n):
        xi = rng.uniform(-0.15, 0.15, 2)
        plan = _timed(lambda xi=xi: planner.plan_from_double(xi, left, right), t_double)
        steps.append(len(plan.steps))
        stance = ("left", "right")[int(rng.integers(2))]
        st, sw = (left, right) if stance == "left" else (right, left)
        elapsed = float(rng.uniform(0.0, 0.5 * sc.step_time_min_s))
        xs = st[:2] + rng.uniform(-0.12, 0.12, 2)
        plan = _timed(lambda xs=xs, stance=stance, st=st, sw=sw, e=elapsed: planner.plan(
            xs, stance, st, sw[:2], elapsed_s=e), t_single)
        steps.append(len(plan.steps))
    # one QP: workspace vs qpsolvers, alternately, same states
    one = dataclasses.replace(sc, max_steps=1)
    ws, qs = StepPlanner(one, omega, half), StepPlanner(one, omega, half, backend="qpsolvers")
    t_ws: list[tuple[float, float]] = []
    t_qs: list[tuple[float, float]] = []
    for _ in range(min(n, 200)):
        xi = left[:2] + rng.uniform(-0.1, 0.1, 2)
        for pl, acc in ((ws, t_ws), (qs, t_qs)):
            _timed(lambda pl=pl, xi=xi: pl.plan(xi, "left", left, right[:2]), acc)
    # the re-planning during a swing (every tick): the landing with the timing kept
    t_land: list[tuple[float, float]] = []
    for _ in range(n):
        xi = left[:2] + rng.uniform(-0.12, 0.12, 2)
        rest = float(rng.uniform(0.0, sc.step_time_nominal_s))
        _timed(lambda xi=xi, r=rest: planner.landing(xi, "left", left, r), t_land)
    return {"plan_from_double_ms": _stats(t_double), "plan_single_ms": _stats(t_single),
            "mean_steps": float(np.mean(steps)), "one_step_workspace_ms": _stats(t_ws),
            "one_step_qpsolvers_ms": _stats(t_qs), "replan_landing_ms": _stats(t_land), "n": n}


def main(argv: list[str] | None = None) -> None:
    """Print :func:`planner_times` of the default controller configuration as JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=500, help="random states per kind")
    args = ap.parse_args(argv)
    print(json.dumps(planner_times(load_config(), n=args.n), indent=2))


if __name__ == "__main__":
    main()
