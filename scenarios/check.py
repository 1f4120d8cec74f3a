"""``mimetic check [--quick] [--update] [--only NAME ...] [--json OUT]``: stability regressions.

Reruns every stored baseline of ``scenarios/baselines/`` (:mod:`mimetic_scenarios.check_spec`:
a scenario or a push sweep, a seed, the key figures of the reference run with a tolerance next
to each, the counters that must stay 0) and compares. A figure worse than its baseline by more
than its tolerance, a counter above 0, a fall or a figure the run no longer reports is a
*regression*: the command prints the table of all figures, then one line per regression
(entry, figure, baseline, value, tolerance, accepted range) and exits 1; 0 when nothing
regressed. ``--quick`` runs the entries marked ``quick: true`` (what the test suite runs:
about 46 s of simulated time); ``--only`` selects entries by name; ``--json`` writes the
results. ``--update`` rewrites the selected baselines from this run (atomically), keeping
their tolerances; it refuses an entry whose run fell or broke a counter, since that is no
reference (exit 1, nothing written for that entry).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mimetic_scenarios.build import controller_config
from mimetic_scenarios.check_spec import (
    BASELINE_DIR,
    DEFAULT_TOLERANCE,
    PUSH_PREFIX,
    PUSH_TOLERANCE,
    BaselineSpec,
    FigureSpec,
    apply_overrides,
    baseline_text,
    load_baseline,
)
from mimetic_scenarios.runner import push_sweep_seeds, run_scenario
from mimetic_scenarios.schema import PushSweepSpec, load_scenario, resolve_scenario_path

from mimetic.errors import ConfigError
from mimetic.outputs import atomic_write_text, check_output_file, write_json

__all__ = ["EntryResult", "check_entry", "load_entries", "main", "run_check", "run_entry"]


@dataclass
class EntryResult:
    """Outcome of one baseline entry: the figures of this run against the stored ones."""

    name: str
    path: Path
    spec: BaselineSpec
    values: dict[str, Any]
    sweep_tolerance: float | None = None  # the push sweep's bisection step [N s]
    rows: list[dict[str, Any]] = field(default_factory=list)
    regressions: list[str] = field(default_factory=list)
    blocked: list[str] = field(default_factory=list)  # a fall / a counter: no reference
    sim_s: float = 0.0
    wall_s: float = 0.0

    def as_json(self) -> dict[str, Any]:
        """Plain-JSON form (``--json``)."""
        return {"name": self.name, "path": str(self.path), "scenario": self.spec.scenario,
                "seed": self.spec.seed, "quick": self.spec.quick, "sim_s": self.sim_s,
                "wall_s": self.wall_s, "figures": self.rows, "failed": self.regressions,
                "passed": not self.regressions}


def load_entries(quick: bool = False, only: list[str] | None = None,
                 folder: Path = BASELINE_DIR) -> list[tuple[Path, BaselineSpec]]:
    """The baseline entries of ``folder`` (sorted by file name), the quick ones or ``only``.

    Raises:
        ConfigError: a bad baseline file, or a name of ``only`` that no entry has.
    """
    entries = [(p, load_baseline(p)) for p in sorted(folder.glob("*.yaml"))]
    names = [s.name for _, s in entries]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise ConfigError(f"entry name {n!r} is used twice", path=entries[i][0],
                              field="name")
    if only:
        unknown = [n for n in only if n not in names]
        if unknown:
            raise ConfigError(f"no baseline entry named {', '.join(map(repr, unknown))}; "
                              f"entries: {', '.join(names)}", field="--only")
        entries = [e for e in entries if e[1].name in only]
    if quick:
        entries = [e for e in entries if e[1].quick]
    return entries


def scenario_path(spec: BaselineSpec, path: Path) -> Path:
    """The scenario file of an entry: a YAML path relative to the baseline file, or a name."""
    if spec.scenario.endswith((".yaml", ".yml")):
        p = Path(spec.scenario)
        return p if p.is_absolute() else path.parent / p
    return resolve_scenario_path(spec.scenario)


def entry_sweep(spec: BaselineSpec, path: Path) -> PushSweepSpec | None:
    """The push sweep an entry runs (its own block, else its scenario's), None for a run."""
    if spec.push_sweep is not None:
        return spec.push_sweep
    return load_scenario(scenario_path(spec, path)).push_sweep


def run_entry(spec: BaselineSpec, path: Path) -> tuple[dict[str, Any], float]:
    """Run an entry: (its figures and counters by name, simulated time [s])."""
    sp = scenario_path(spec, path)
    scen = load_scenario(sp)
    sweep = entry_sweep(spec, path)
    cfg = apply_overrides(controller_config(scen, sp), spec.overrides)
    if sweep is not None:
        log: list[dict[str, Any]] = []
        table = push_sweep_seeds(cfg, sweep, log=log)["min"]  # the limit every seed survived
        return ({PUSH_PREFIX + k: v for k, v in table.items()},
                sum(r["sim_s"] for r in log))
    res = run_scenario(scen, spec.seed, duration=spec.duration_s, cfg=cfg, scenario_path=sp)
    return res.metrics, float(res.metrics["sim_time_s"])


def check_entry(spec: BaselineSpec, path: Path) -> EntryResult:
    """Run one entry and compare it with its baseline."""
    t0 = time.perf_counter()
    values, sim_s = run_entry(spec, path)
    sweep = entry_sweep(spec, path)
    res = EntryResult(spec.name, path, spec, values, sim_s=sim_s,
                      wall_s=time.perf_counter() - t0,
                      sweep_tolerance=None if sweep is None else sweep.tolerance)
    if values.get("fell"):
        when = values.get("fall_time_s")
        res.blocked.append(f"fell (at {when:.2f} s)" if isinstance(when, float) else "fell")
    for c in spec.counters:  # (a push sweep reports none: its entries list none)
        got = values.get(c)
        if got is None:
            res.blocked.append(f"{c}: not reported by this run")
        elif got != 0:
            res.blocked.append(f"{c} = {got} (must stay 0)")
    for f in spec.figures:
        got = values.get(f.metric)
        row = {"metric": f.metric, "baseline": f.value, "value": got, "worse": f.worse,
               "rel": f.rel, "abs": f.abs, "allowed": f.allowed(), "accepted": f.bound_text()}
        ok = isinstance(got, int | float) and not isinstance(got, bool) and not f.regressed(
            float(got))
        row["ok"] = bool(ok)
        res.rows.append(row)
        if not ok:
            shown = "not reported" if got is None else f"{got:.6g}"
            res.regressions.append(f"{f.metric}: baseline {f.value:.6g}, now {shown}, "
                                   f"tolerance {_tol(f)}, accepted {f.bound_text()}")
    res.regressions = res.blocked + res.regressions
    return res


def _tol(f: FigureSpec) -> str:
    return f"max({f.rel:.0%}, {f.abs:g})"


def updated_spec(res: EntryResult) -> BaselineSpec:
    """The entry's spec with this run's values (default figures when it lists none)."""
    spec = res.spec
    figs = list(spec.figures)
    if not figs:
        keys = sorted(k for k in res.values if k.startswith(PUSH_PREFIX))
        if keys:  # a bisection result moves by a whole step for a tiny change: abs >= step
            step = 1.5 * (res.sweep_tolerance or 0.0)
            figs = [FigureSpec(metric=k, value=float(res.values[k]), worse=PUSH_TOLERANCE[0],
                               rel=PUSH_TOLERANCE[1], abs=max(PUSH_TOLERANCE[2], step))
                    for k in keys]
        else:
            figs = [FigureSpec(metric=k, value=float(res.values[k]), worse=w, rel=r, abs=a)
                    for k, (w, r, a) in DEFAULT_TOLERANCE.items()
                    if k in res.values and res.values[k] != 0]
    figs = [dataclasses.replace(f, value=float(res.values[f.metric])) for f in figs]
    return dataclasses.replace(spec, figures=tuple(figs))


def table_text(results: list[EntryResult]) -> str:
    """Every figure of every entry: baseline, value, tolerance, accepted range, status."""
    head = (f"{'entry':<27} {'figure':<38} {'baseline':>10} {'value':>10} "
            f"{'tolerance':>14} {'accepted':>20}  status")
    lines = [head, "-" * len(head)]
    for r in results:
        for row in r.rows:
            v = row["value"]
            vs = f"{v:>10.4g}" if isinstance(v, int | float) else f"{'-':>10}"
            tol = f"max({row['rel']:.0%}, {row['abs']:g})"
            lines.append(f"{r.name:<27} {row['metric']:<38} {row['baseline']:>10.4g} {vs} "
                         f"{tol:>14} {row['accepted']:>20}  "
                         f"{'ok' if row['ok'] else 'REGRESSED'}")
        for b in r.blocked:
            lines.append(f"{r.name:<27} {b}  REGRESSED")
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    """Entry point of ``mimetic check`` (see the module doc)."""
    entries = load_entries(bool(args.quick), args.only)
    if not entries:
        raise ConfigError(f"no baseline entries selected in {BASELINE_DIR}", field="--only")
    if args.json_out:
        inputs = [p for p, _ in entries] + [scenario_path(s, p) for p, s in entries]
        check_output_file(args.json_out, option="--json", inputs=inputs,
                          force=bool(getattr(args, "force", False)))
    return run_check(entries, update=bool(args.update), json_out=args.json_out,
                     quick=bool(args.quick))


def run_check(entries: list[tuple[Path, BaselineSpec]], *, update: bool = False,
              json_out: str | Path | None = None, quick: bool = False) -> int:
    """Check ``entries`` (see the module doc); returns the exit status (0, or 1 on a
    regression / a refused update)."""
    t0 = time.perf_counter()
    results = []
    for p, spec in entries:
        res = check_entry(spec, p)
        results.append(res)
        state = "ok" if not res.regressions else f"{len(res.regressions)} regressed"
        print(f"{spec.name}: {state} ({res.sim_s:.1f} s simulated, {res.wall_s:.1f} s wall)",
              file=sys.stderr, flush=True)
    print(table_text(results))
    failed = [(r.name, m) for r in results for m in r.regressions]
    sim = sum(r.sim_s for r in results)
    print(f"\n{len(results)} entries, {sum(len(r.rows) for r in results)} figures, "
          f"{len(failed)} regressions; {sim:.1f} s simulated in "
          f"{time.perf_counter() - t0:.1f} s")
    for name, msg in failed:
        print(f"mimetic check: REGRESSED {name}: {msg}", file=sys.stderr)
    if json_out:
        write_json(json_out, {"passed": not failed, "quick": quick, "sim_s": sim,
                              "entries": [r.as_json() for r in results]})
    if not update:
        return 1 if failed else 0
    status = 0
    for r in results:
        if r.blocked:
            print(f"mimetic check: NOT updated {r.path}: {'; '.join(r.blocked)}",
                  file=sys.stderr)
            status = 1
            continue
        atomic_write_text(r.path, baseline_text(updated_spec(r), {}))
        print(f"updated {r.path}")
    return status
