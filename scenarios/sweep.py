"""``mimetic sweep SWEEP.yaml``: controller keys x scenarios x seeds on Ray.

The sweep file (:mod:`mimetic_scenarios.sweep_spec`) is loaded and every key and value is
checked against the controller schema, then every run is planned (:mod:`..sweep_jobs`) before
Ray starts. ``grid`` and ``random`` runs are Ray tasks (one CPU each); ``tune`` runs Ray Tune
with OptunaSearch, one trial per override set (every scenario x seed inside the trial). By
default a local Ray is started (``--workers`` CPUs, no dashboard); ``--address`` joins an
existing cluster instead (its nodes need ``pip install 'mimetic[cluster]'``; the scenario and
controller configs travel with each task, so the YAML files need not be there). A Ray already
started in the calling process (``ray.init`` in a notebook or a test) is used as it is.

Outputs in ``--out`` (default ``runs/sweep-<name>``): ``runs/<key>.json`` written as each run
finishes (rerunning the same sweep into the same folder skips them; runs that raised are run
again), then ``results.csv`` (+ ``.parquet``), ``failures.csv``, ``plots/``, ``overview.png``,
``summary.md`` (:mod:`..sweep_report`) and for ``tune`` ``best.json``. Exit status: 0, or 1
when a run raised an error (runs that fell are results, listed as failing, not errors).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import math
import shutil
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mimetic_control.config import ControllerConfig, load_config
from mimetic_scenarios.build import controller_config
from mimetic_scenarios.schema import ScenarioSpec, load_scenario
from mimetic_scenarios.sweep_jobs import Job, make_jobs, run_job
from mimetic_scenarios.sweep_report import (
    constant_figures,
    format_summary,
    plot_figures,
    push_seed_table,
    value_text,
    write_failures,
    write_results,
)
from mimetic_scenarios.sweep_spec import SweepSpec, key_info, load_sweep, points, scenario_paths

from mimetic.errors import ConfigError, MimeticError
from mimetic.outputs import write_json

try:  # the `cluster` extra (ray.tune and Optuna are imported by the tune mode only: ~2 s)
    import ray
except ImportError:  # pragma: no cover - reported by run_sweep() with the install command
    ray = None

__all__ = ["SWEEP_DIR", "RunStore", "main", "plan", "ray_map", "ray_session",
           "resolve_sweep_path", "run_sweep"]

Scenarios = list[tuple[str, ScenarioSpec, ControllerConfig]]
#: the packaged example sweeps (``tiny``, ``balance_gains``, ``random_gains``, ``push_limit_tune``)
SWEEP_DIR = Path(__file__).parent / "sweeps"


class RunStore:
    """``OUT/runs/<key>.json``: one finished run per file, written atomically."""

    def __init__(self, out: Path) -> None:
        self.dir = out / "runs"
        self.dir.mkdir(parents=True, exist_ok=True)

    def finished(self) -> dict[str, dict[str, Any]]:
        """Records of the finished runs by key (a run that raised does not count)."""
        out = {}
        for p in sorted(self.dir.glob("*.json")):
            try:
                rec = json.loads(p.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue  # unreadable: run again
            if isinstance(rec, dict) and rec.get("key") == p.stem and not rec.get("error"):
                out[p.stem] = rec
        return out

    def write(self, record: dict[str, Any]) -> None:
        write_json(self.dir / f"{record['key']}.json", record)


def _scenarios(spec: SweepSpec, sweep_path: Path) -> Scenarios:
    base = None
    if spec.controller:
        p = Path(spec.controller)
        base = load_config(p if p.is_absolute() else sweep_path.parent / p)
    out = []
    for label, path in scenario_paths(spec, sweep_path):
        scn = load_scenario(path)
        out.append((label, scn, base if base is not None else controller_config(scn, path)))
    return out


def plan(spec: SweepSpec, sweep_path: Path) -> tuple[Scenarios, list[Job]]:
    """The scenarios (label, spec, base controller config) and, for grid / random, every job.

    Raises:
        ConfigError: a missing scenario or controller file, or an override the config refuses.
    """
    scenarios = _scenarios(spec, sweep_path)
    jobs: list[Job] = []
    for p in points(spec):
        try:
            jobs += make_jobs(p, scenarios, spec.seeds, spec.duration_s)
        except ConfigError as exc:
            raise ConfigError(exc.detail, path=sweep_path, field="grid") from None
    return scenarios, jobs


def _describe(rec: dict[str, Any]) -> str:
    ov = " ".join(f"{k}={value_text(v)}" for k, v in rec["overrides"].items())
    return f"{ov} {rec['scenario']} seed {rec['seed']}"


def _progress(total: int | None) -> Callable[[dict[str, Any]], None]:
    count = [0]

    def report(rec: dict[str, Any]) -> None:
        count[0] += 1
        status = ("ERROR " + rec["error"]) if rec["error"] else (
            "FAILING " + ";".join(rec["failed"]) if rec["failed"] else "ok")
        n = f"/{total}" if total else ""
        print(f"[{count[0]}{n}] {_describe(rec)}: {status} ({rec['wall_s']:.1f} s)",
              flush=True)
    return report


@contextlib.contextmanager
def ray_session(address: str | None, workers: int | None) -> Iterator[int]:
    """Start (and at the end stop) a local Ray, or join ``address``; a Ray the caller has
    already started in this process is used as it is and left running. Yields its CPUs."""
    own = not ray.is_initialized()
    if own:
        kw: dict[str, Any] = {"logging_level": logging.WARNING, "log_to_driver": False}
        if address:
            ray.init(address=address, **kw)
        else:
            ray.init(address="local", num_cpus=workers, include_dashboard=False, **kw)
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        print(f"Ray: {cpus} CPUs ({'cluster ' + address if address else 'local'})", flush=True)
        yield cpus
    finally:
        if own:
            ray.shutdown()


def ray_map(fn: Callable[..., Any], args: Sequence[Sequence[Any]], *,
            shared: Sequence[Any] = (), workers: int | None = None, address: str | None = None,
            on_done: Callable[[int, int, int], None] | None = None) -> list[Any]:
    """``[fn(*shared, *a) for a in args]`` as Ray tasks of one CPU each (:func:`ray_session`),
    in the order of ``args``; ``shared`` is put in the object store once for all tasks, and
    ``on_done(done, total, index)`` is called as each task finishes."""
    with ray_session(address, workers):
        task = ray.remote(num_cpus=1)(fn)
        common = [ray.put(x) for x in shared]
        refs = [task.remote(*common, *a) for a in args]
        index = {r: i for i, r in enumerate(refs)}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            if on_done is not None:
                on_done(len(refs) - len(pending), len(refs), index[ready[0]])
        return list(ray.get(refs))


def _run_tasks(jobs: Sequence[Job], store: RunStore, limit: int,
               report: Callable[[dict[str, Any]], None]) -> list[dict[str, Any]]:
    """Run the jobs as Ray tasks (at most ``limit`` in flight), writing each as it finishes."""
    remote = ray.remote(num_cpus=1)(run_job)
    todo = list(jobs)
    pending: dict[Any, Job] = {}
    out = []
    while todo or pending:
        while todo and len(pending) < limit:
            job = todo.pop(0)
            pending[remote.remote(job)] = job
        done, _ = ray.wait(list(pending), num_returns=1)
        for ref in done:
            job = pending.pop(ref)
            try:
                rec = ray.get(ref)
            except ray.exceptions.RayError as exc:  # the worker died (run_job catches errors)
                rec = {"key": job.key, "overrides": job.overrides, "scenario": job.scenario,
                       "scenario_name": job.spec.name, "seed": job.seed,
                       "duration_s": job.duration_s, "figures": {}, "failed": ["error"],
                       "error": f"{type(exc).__name__}: {exc}", "metrics": {}, "wall_s": 0.0}
            store.write(rec)
            report(rec)
            out.append(rec)
    return out


@dataclass(frozen=True)
class _TrialContext:
    keys: tuple[str, ...]
    scenarios: Scenarios
    seeds: tuple[int, ...]
    duration_s: float | None
    metric: str
    mode: str
    aggregate: str
    cache: dict[str, dict[str, Any]]


def _param(key: str) -> str:
    return key.replace(".", "__")  # Tune and Optuna nest on '/', keep names plain


def _trial(config: dict[str, Any], ctx: _TrialContext) -> None:
    """One Tune trial: every scenario x seed with the proposed overrides."""
    from ray import tune

    overrides = {k: config[_param(k)] for k in ctx.keys}
    recs = [ctx.cache.get(j.key) or run_job(j)
            for j in make_jobs(overrides, ctx.scenarios, ctx.seeds, ctx.duration_s)]
    vals = [float(v) for r in recs if isinstance(v := r["figures"].get(ctx.metric), int | float)]
    if vals:
        value = {"mean": sum(vals) / len(vals), "min": min(vals), "max": max(vals)}[ctx.aggregate]
    else:  # no run gave the figure (errors): the worst value for the search
        value = -math.inf if ctx.mode == "max" else math.inf
    tune.report({ctx.metric: value, "runs_json": json.dumps(recs)})


def _run_tune(spec: SweepSpec, scenarios: Scenarios, store: RunStore, out: Path,
              cpus: int, report: Callable[[dict[str, Any]], None]
              ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    from ray import tune
    from ray.tune.search.optuna import OptunaSearch

    ts = spec.tune
    assert ts is not None
    space = {_param(k): (tune.randint(int(lo), int(hi) + 1) if key_info(k).kind is int
                         else tune.uniform(float(lo), float(hi)))
             for k, (lo, hi) in ts.ranges.items()}
    ctx = _TrialContext(spec.keys, scenarios, spec.seeds, spec.duration_s, ts.metric, ts.mode,
                        ts.aggregate, store.finished())
    records: dict[str, dict[str, Any]] = {}

    class WriteRuns(tune.Callback):
        def on_trial_result(self, iteration: int, trials: Any, trial: Any, result: dict,
                            **info: Any) -> None:
            for rec in json.loads(result["runs_json"]):
                if rec["key"] not in records:
                    records[rec["key"]] = rec
                    if rec["key"] not in ctx.cache:
                        store.write(rec)
                        report(rec)

    tuner = tune.Tuner(
        tune.with_resources(tune.with_parameters(_trial, ctx=ctx), {"cpu": 1}),
        param_space=space,
        tune_config=tune.TuneConfig(metric=ts.metric, mode=ts.mode, num_samples=ts.samples,
                                    search_alg=OptunaSearch(seed=ts.seed),
                                    max_concurrent_trials=max(1, cpus), reuse_actors=True),
        run_config=tune.RunConfig(name=spec.name, storage_path=str((out / "tune").resolve()),
                                  verbose=0, callbacks=[WriteRuns()]),
    )
    best = tuner.fit().get_best_result()
    return list(records.values()), {
        "metric": ts.metric, "mode": ts.mode, "aggregate": ts.aggregate,
        "value": best.metrics[ts.metric],
        "overrides": {k: best.config[_param(k)] for k in spec.keys}}


def resolve_sweep_path(name_or_path: str | Path) -> Path:
    """A path as given, or ``scenarios/sweeps/<name>.yaml`` of the package for a bare name
    (``mimetic sweep balance_gains``)."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        return p
    return SWEEP_DIR / f"{p}.yaml"


def run_sweep(sweep_path: Path, out: Path | None = None, *, address: str | None = None,
              workers: int | None = None) -> dict[str, Any]:
    """Run a sweep file (see the module doc); returns {records, failures, best, out}.

    Raises:
        ConfigError: a bad sweep file, key or value (nothing has run).
        MimeticError: Ray is not installed.
    """
    sweep_path = resolve_sweep_path(sweep_path)
    spec = load_sweep(sweep_path)
    scenarios, jobs = plan(spec, sweep_path)
    if ray is None:
        raise MimeticError("mimetic sweep runs on Ray: pip install 'mimetic[cluster]'")
    if workers is not None and workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {workers}", field="--workers")
    out = Path("runs") / f"sweep-{spec.name}" if out is None else Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out} is a file: give a folder", field="--out")
    out.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(sweep_path, out / "sweep.yaml")
    store = RunStore(out)
    finished = store.finished()
    best: dict[str, Any] = {}
    t0 = time.perf_counter()
    if spec.tune is None:
        todo = [j for j in jobs if j.key not in finished]
        n_pts = len(points(spec))
        pushed = [s.push_sweep.seeds for _, s, _ in scenarios if s.push_sweep is not None]
        note = (", a push sweep on its own push_sweep.seeds: "
                + ", ".join(str(len(p)) for p in pushed)) if pushed else ""
        print(f"sweep {spec.name}: {len(jobs)} runs ({n_pts} override sets x "
              f"{len(scenarios)} scenarios x {len(spec.seeds)} seeds{note}); "
              f"{len(jobs) - len(todo)} finished runs skipped, {len(todo)} to run", flush=True)
        new: list[dict[str, Any]] = []
        if todo:
            with ray_session(address, workers) as cpus:
                new = _run_tasks(todo, store, workers or cpus, _progress(len(todo)))
        by_key = {**finished, **{r["key"]: r for r in new}}
        records = [by_key[j.key] for j in jobs]
    else:
        print(f"sweep {spec.name}: Ray Tune + Optuna, {spec.tune.samples} trials x "
              f"{len(scenarios)} scenarios x {len(spec.seeds)} seeds, {spec.tune.mode} "
              f"{spec.tune.aggregate} {spec.tune.metric}; {len(finished)} finished runs in "
              f"{out / 'runs'} are reused", flush=True)
        with ray_session(address, workers) as cpus:
            records, best = _run_tune(spec, scenarios, store, out, workers or cpus,
                                      _progress(None))
        write_json(out / "best.json", best)
    wall = time.perf_counter() - t0
    keys = list(spec.keys)
    write_results(out, records, keys)
    failures = write_failures(out, records, keys)
    plot_figures(out, records, keys, spec.name)
    summary = format_summary(records, keys) + push_seed_table(records, keys)
    same = constant_figures(records)
    if same:
        summary += ("\nthe same in every run (not plotted): "
                    + ", ".join(f"{k} = {v:g}" for k, v in same.items()) + "\n")
    (out / "summary.md").write_text(summary, encoding="utf-8")
    return {"records": records, "failures": failures, "best": best, "out": out,
            "wall_s": wall, "keys": keys, "summary": summary}


def main(args: argparse.Namespace) -> int:
    """Entry point of ``mimetic sweep`` (see the module doc)."""
    res = run_sweep(Path(args.sweep), None if args.out is None else Path(args.out),
                    address=args.address, workers=args.workers)
    recs, fails, out = res["records"], res["failures"], res["out"]
    print()
    print(res["summary"], end="")
    errors = [r for r in recs if r["error"]]
    print(f"\n{len(recs)} runs, {len(fails)} failing, {len(errors)} errors; "
          f"wall time {res['wall_s']:.1f} s (Ray start-up and runs)")
    if fails:
        print(f"failing runs ({out / 'failures.csv'}):")
        for f in fails:
            ov = " ".join(f"{k}={value_text(f[k])}" for k in res["keys"])
            print(f"  {ov} {f['scenario']} seed {f['seed']}: {f['failed']}"
                  + (f" ({f['error']})" if f["error"] else ""))
    if res["best"]:
        b = res["best"]
        print(f"best ({b['mode']} {b['aggregate']} {b['metric']} = {b['value']:.4g}): "
              + " ".join(f"{k}={v:.4g}" for k, v in b["overrides"].items()))
    print(f"results: {out / 'results.csv'}, plots: {out / 'plots'}, {out / 'overview.png'}",
          file=sys.stderr)
    return 1 if errors else 0
