"""One sweep run: (controller overrides, scenario, seed) -> a record of figures.

The driver builds every :class:`Job` before anything runs (the scenario spec and the full
controller config travel with it, so a Ray worker on another machine needs the installed
package only, not the YAML files); :func:`run_job` is what a Ray task executes. A run is keyed
by :func:`run_key`, a hash of its overrides, the resolved scenario and controller config, the
seed and the duration: the same run has the same key in every invocation, so a finished run
is found again and skipped, and a changed scenario or controller file is run afresh.
"""

from __future__ import annotations

import hashlib
import json
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from mimetic_control.config import ControllerConfig
from mimetic_scenarios.expect import evaluate_expectations
from mimetic_scenarios.runner import push_sweep, run_scenario
from mimetic_scenarios.schema import ScenarioSpec
from mimetic_scenarios.sweep_spec import FIGURES, apply_overrides

from mimetic.config import to_dict

__all__ = ["COUNTERS", "Job", "failure_reasons", "make_jobs", "run_job", "run_key"]

#: counters that must stay 0 in a healthy run (a run breaking one is listed as failing)
COUNTERS = ("self_contacts", "joint_limit_violations", "nan_count", "qp_failures_unrecovered",
            "decision_errors")


@dataclass(frozen=True)
class Job:
    """Everything one run needs (picklable)."""

    key: str
    overrides: dict[str, Any]
    scenario: str  # as given in the sweep file
    spec: ScenarioSpec
    cfg: ControllerConfig  # with the overrides applied
    seed: int
    duration_s: float | None


def run_key(overrides: dict[str, Any], spec: ScenarioSpec, cfg: ControllerConfig, seed: int,
            duration_s: float | None) -> str:
    """Stable 16-hex-digit key of a run (see the module doc)."""
    blob = json.dumps({"overrides": overrides, "scenario": to_dict(spec),
                       "controller": to_dict(cfg), "seed": int(seed),
                       "duration_s": duration_s}, sort_keys=True, default=repr)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()[:16]


def make_jobs(overrides: dict[str, Any],
              scenarios: Sequence[tuple[str, ScenarioSpec, ControllerConfig]],
              seeds: Sequence[int], duration_s: float | None) -> list[Job]:
    """The jobs of one override set: every scenario (label, spec, base controller config)
    x every seed, the overrides applied to the base config. A ``push_sweep`` scenario runs
    once per seed of its own ``push_sweep.seeds`` (default only 0, the nominal bisection:
    :func:`mimetic_scenarios.runner.push_sweep`), not per seed of the sweep: a seed of the
    sweep seeds the closed-loop scenarios, a push bisection is a much longer job.

    Raises:
        ConfigError: the controller config refuses an override (naming the key).
    """
    jobs = []
    for label, spec, base in scenarios:
        cfg = apply_overrides(base, overrides)
        for seed in (spec.push_sweep.seeds if spec.push_sweep is not None else seeds):
            jobs.append(Job(key=run_key(overrides, spec, cfg, seed, duration_s),
                            overrides=dict(overrides), scenario=label, spec=spec, cfg=cfg,
                            seed=int(seed), duration_s=duration_s))
    return jobs


def failure_reasons(spec: ScenarioSpec, metrics: dict[str, Any]) -> list[str]:
    """Why a run counts as failing: ``fell``, a counter above 0 (``self_contacts=3``) or a
    broken expectation of the scenario's ``expect:`` block (empty: the run is fine)."""
    out = ["fell"] if metrics.get("fell") else []
    out += [f"{c}={metrics[c]}" for c in COUNTERS if metrics.get(c)]
    seen = {r.split("=")[0] for r in out}
    out += [f"expect {msg}" for msg in evaluate_expectations(spec, metrics)
            if msg.split(":")[0].strip() not in seen]  # fell and the counters: said above
    return out


def _figures(metrics: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k in FIGURES:
        if k in metrics:
            v = metrics[k]
            out[k] = v if v is None or isinstance(v, bool | int) else float(v)  # counters: int
    return out


def run_job(job: Job) -> dict[str, Any]:
    """Run one job (closed loop, or the push bisection for a ``push_sweep`` scenario).

    Returns the record written to ``runs/<key>.json``: key, overrides, scenario, seed,
    duration_s, figures ({name: value}), failed (reasons, see :func:`failure_reasons`), error
    (the exception text if the run raised, else None), wall_s [s] and the full metrics.
    """
    t0 = time.perf_counter()
    record: dict[str, Any] = {"key": job.key, "overrides": job.overrides,
                              "scenario": job.scenario, "scenario_name": job.spec.name,
                              "seed": int(job.seed), "duration_s": job.duration_s}
    try:
        if job.spec.push_sweep is not None:
            table = push_sweep(job.cfg, job.spec.push_sweep, seed=job.seed)
            figures: dict[str, Any] = {f"push_limit_{d}_Ns": float(v) for d, v in table.items()}
            figures["push_limit_min_Ns"] = float(min(table.values()))
            metrics: dict[str, Any] = {"push_sweep_max_impulse_Ns": table}
            failed: list[str] = []
        else:
            res = run_scenario(job.spec, job.seed, duration=job.duration_s, cfg=job.cfg)
            metrics = res.metrics
            figures = _figures(metrics)
            failed = failure_reasons(job.spec, metrics)
        record.update(figures=figures, failed=failed, error=None, metrics=metrics)
    except Exception as exc:  # noqa: BLE001 - one broken run must not end the sweep
        record.update(figures={}, failed=["error"], metrics={},
                      error=f"{type(exc).__name__}: {exc}",
                      traceback=traceback.format_exc(limit=8))
    record["wall_s"] = time.perf_counter() - t0
    return json.loads(json.dumps(record, default=_plain))  # plain JSON types only


def _plain(x: Any) -> Any:
    if hasattr(x, "tolist"):
        return x.tolist()
    return repr(x)
