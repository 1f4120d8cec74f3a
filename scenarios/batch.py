"""Run scenarios over many seeds and check the stability targets.

    python -m mimetic_scenarios.batch [NAME ...] [--seeds 10] [--duration S] [--jobs 2]
                                      [--address ADDR] [--json OUT]

The runs are Ray tasks: a local Ray with ``--jobs`` CPUs by default, or an existing cluster
with ``--address`` (:func:`mimetic_scenarios.sweep.ray_session`, the same as ``mimetic sweep``).

Targets checked per run (motion scenarios and switch_storm): no fall, zero self-contacts,
zero joint-limit violations, no NaN, every QP failure recovered, min CoM margin >= 0; for
kicks and leg guards additionally single support with the swing foot >= 3 cm off the floor.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import ray
from mimetic_scenarios.runner import run_scenario
from mimetic_scenarios.schema import load_scenario, resolve_scenario_path
from mimetic_scenarios.sweep import ray_session

from mimetic.outputs import write_json
from mimetic.progress import progress

SINGLE_SUPPORT = ("kick_left", "kick_right", "leg_guard")
DEFAULT = ("guard", "punch_left", "punch_right", "duck", "leg_guard", "kick_left",
           "kick_right", "step_back", "idle_sway", "switch_storm", "stand")


def check_targets(name: str, m: dict[str, Any]) -> list[str]:
    """Names of the stability targets a run's metrics miss (empty: all met)."""
    bad = []
    if m["fell"]:
        bad.append("fell")
    for key in ("self_contacts", "joint_limit_violations", "nan_count",
                "qp_failures_unrecovered"):
        if m[key] != 0:
            bad.append(key)
    if m["min_com_margin_m"] < 0:
        bad.append("min_com_margin_m")
    if name in SINGLE_SUPPORT and (m["single_support_s"] <= 0
                                   or m["max_swing_foot_height_m"] < 0.03):
        bad.append("swing_foot")
    return bad


def _one(job: tuple[str, int, float | None]) -> dict[str, Any]:

    name, seed, duration = job
    path = resolve_scenario_path(name)
    res = run_scenario(load_scenario(path), seed, duration=duration, scenario_path=path)
    m = res.metrics
    m["failed_targets"] = check_targets(name, m)
    return m


def main(argv: list[str] | None = None) -> int:
    """Command line entry point (see module doc)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", default=list(DEFAULT))
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--jobs", type=int, default=2, help="local Ray: CPUs to use")
    ap.add_argument("--address", default=None, help="join an existing Ray cluster")
    ap.add_argument("--json", dest="json_out", default=None)
    a = ap.parse_args(argv)
    jobs = [(n, s, a.duration) for n in a.names for s in range(a.seeds)]
    with ray_session(a.address, a.jobs):
        remote = ray.remote(num_cpus=1)(_one)
        refs = [remote.remote(job) for job in jobs]
        with progress(total=len(refs), desc="batch: runs", unit="run") as bar:
            pending = list(refs)
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                bar.update(len(done))
        results = ray.get(refs)
    table: dict[str, Any] = {}
    for n in a.names:
        rs = [r for r in results if r["scenario"] == Path(n).stem or r["scenario"] == n]
        table[n] = {
            "runs": len(rs),
            "passed": sum(not r["failed_targets"] for r in rs),
            "falls": sum(r["fell"] for r in rs),
            "self_contacts": sum(r["self_contacts"] for r in rs),
            "joint_limit_violations": sum(r["joint_limit_violations"] for r in rs),
            "nan_count": sum(r["nan_count"] for r in rs),
            "qp_failures": sum(r["qp_failures"] for r in rs),
            "qp_failures_unrecovered": sum(r["qp_failures_unrecovered"] for r in rs),
            "min_com_margin_m": min(r["min_com_margin_m"] for r in rs),
            "min_cop_margin_m": min(r["min_cop_margin_m"] for r in rs),
            "max_tilt_deg": max(r["max_tilt_deg"] for r in rs),
            "min_max_swing_foot_height_m": min(r["max_swing_foot_height_m"] for r in rs),
            "single_support_s_mean": sum(r["single_support_s"] for r in rs) / len(rs),
            "rtf_median": sorted(r["rtf"] for r in rs)[len(rs) // 2],
            "failed": {r["seed"]: r["failed_targets"] for r in rs if r["failed_targets"]},
        }
        t = table[n]
        print(f"{n:<13} pass {t['passed']}/{t['runs']} falls {t['falls']} "
              f"selfc {t['self_contacts']} jlv {t['joint_limit_violations']} "
              f"nan {t['nan_count']} qpf {t['qp_failures']}/{t['qp_failures_unrecovered']} "
              f"minCoM {t['min_com_margin_m'] * 100:.2f}cm tilt {t['max_tilt_deg']:.1f}deg "
              f"swing {t['min_max_swing_foot_height_m'] * 100:.1f}cm "
              f"ss {t['single_support_s_mean']:.2f}s rtf {t['rtf_median']:.1f} "
              f"{t['failed'] or ''}", flush=True)
    if a.json_out:
        write_json(a.json_out, {"table": table, "runs": results})
    return 0 if all(t["passed"] == t["runs"] for t in table.values()) else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
