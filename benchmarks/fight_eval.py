"""Evaluate the virtual fight over many seeds and strategies (the README's fight table).

``python -m mimetic_benchmarks.fight_eval [--seeds 20] [--strategies short_circuit,counter,hold]
[--duration 30] [--scenario FILE [--no-pushes]] [--model DIR] [--workers N] [--address ADDR]
[--json OUT]``: one model (trained once on procedural fights with the scenario's training
settings, or loaded), then the fight of ``--scenario`` (default
``scenarios/virtual_fight.yaml``; ``scenarios/fight_push.yaml``: a fight with trunk
``pushes:``; ``--no-pushes``: that fight without them, the reference to compare with) for
every seed and strategy in the MuJoCo closed loop. Per strategy: attacks, right-reply rate,
counter rate, reaction latency (median and p90 over all right replies), hits taken, counters
landed, late decisions, the pushes (applied; during an attack or a reply), the stepping
recovery (triggers, steps, unrecovered) and the stability figures (falls, self-contacts,
joint-limit violations, NaN, the worst CoM margin). ``hold`` is the baseline robot that only
holds its guard. Every fight is a Ray task (a local Ray with
``--workers`` CPUs, or an existing cluster with ``--address``;
:func:`mimetic_scenarios.sweep.ray_map`); the model is trained once and shared with the
workers through Ray's object store. About 3 s of CPU per 30 s fight; the per-fight real-time
factor and decision times are those of a worker sharing the machine.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from mimetic_control.config import ControllerConfig
from mimetic_control.loop import Push
from mimetic_scenarios.build import controller_config, make_pushes
from mimetic_scenarios.fight.config import FightSpec
from mimetic_scenarios.fight.run import fight_model, run_fight
from mimetic_scenarios.fight.session import push_summary
from mimetic_scenarios.schema import SCENARIO_DIR, ScenarioSpec, load_scenario
from mimetic_scenarios.sweep import ray_map

from mimetic.errors import ConfigError
from mimetic.interaction.model import InteractionModel
from mimetic.interaction.strategy import STRATEGIES
from mimetic.outputs import write_json

__all__ = ["evaluate", "fight_setup", "format_table", "main"]

#: per-fight figures kept in the JSON (``strategies.<name>.fights``), with each push's row
FIGHT_FIELDS = ("fell", "fall_time_s", "self_contacts", "joint_limit_violations", "attacks",
                "right_reply_rate", "recovery_triggers", "recovery_steps", "unrecovered_pushes",
                "pushes")


def _fight(model: InteractionModel, fight: FightSpec, seed: int, duration: float,
           pushes: list[Push], cfg: ControllerConfig) -> dict[str, Any]:
    """One fight in the closed loop (what a Ray task runs): its metrics."""
    return run_fight(fight, seed, duration, cfg, model=model, pushes=pushes).metrics


def fight_setup(scenario: str | Path | None, no_pushes: bool = False
                ) -> tuple[ScenarioSpec, FightSpec, list[Push], ControllerConfig]:
    """A fight scenario's spec, ``fight:`` block, pushes (none with ``no_pushes``) and
    controller configuration (its ``controller:`` key; default ``virtual_fight.yaml``).

    Raises:
        ConfigError: the scenario has no ``fight:`` block.
    """
    path = SCENARIO_DIR / "virtual_fight.yaml" if scenario is None else Path(scenario)
    spec = load_scenario(path)
    if spec.fight is None:
        raise ConfigError(f"{path} is not a fight scenario (no 'fight:' block)", field="fight")
    pushes = [] if no_pushes else make_pushes(spec)
    return spec, spec.fight, pushes, controller_config(spec, path)


def evaluate(seeds: int, strategies: tuple[str, ...], *, duration: float = 30.0,
             model: InteractionModel | None = None, workers: int | None = None,
             address: str | None = None, scenario: str | Path | None = None,
             no_pushes: bool = False) -> dict[str, Any]:
    """Fights of every strategy for seeds ``0..seeds-1`` as Ray tasks; aggregate figures per
    strategy (``workers``: CPUs of a local Ray; ``address``: join a cluster instead;
    ``scenario``: a fight scenario YAML, default ``virtual_fight.yaml``, whose ``fight:``
    block and ``pushes:`` are used, the pushes dropped with ``no_pushes``)."""
    spec, fight, pushes, cfg = fight_setup(scenario, no_pushes)
    t0 = time.perf_counter()
    model = fight_model(fight) if model is None else model
    out: dict[str, Any] = {"scenario": spec.name, "seeds": seeds, "duration_s": duration,
                           "pushes": len(pushes), "strategies": {},
                           "train_s": round(time.perf_counter() - t0, 1)}
    done = ray_map(_fight, [(replace(fight, strategy=name), s, duration, pushes, cfg)
                            for name in strategies for s in range(seeds)],
                   shared=(model,), workers=workers, address=address)
    fights = {name: done[i * seeds:(i + 1) * seeds] for i, name in enumerate(strategies)}
    for name in strategies:
        rows = fights[name]
        per = [a for r in rows for a in r["per_attack"]]
        lat = np.array([a["latency_s"] for a in per if a["right_reply"]])
        n = len(per)
        pushed = [push_summary(r) for r in rows]
        out["strategies"][name] = {
            "attacks": n,
            "right_reply_rate": sum(a["right_reply"] for a in per) / n if n else None,
            "counter_rate": sum(a["right_counter"] for a in per) / n if n else None,
            "reaction_latency_s": {"median": float(np.median(lat)) if lat.size else None,
                                   "p90": float(np.percentile(lat, 90)) if lat.size else None},
            "hits_taken": sum(r["hits_taken"] for r in rows),
            "counters_landed": sum(r["counters_landed"] for r in rows),
            "decisions_late": sum(r["decisions_late"] for r in rows),
            "pushes": sum(p["pushes"] for p in pushed),
            "pushes_during_attack_or_reply": sum(p["during_attack_or_reply"] for p in pushed),
            "recovery_triggers": sum(p["recovery_triggers"] for p in pushed),
            "recovery_steps": sum(p["recovery_steps"] for p in pushed),
            "unrecovered_pushes": sum(p["unrecovered_pushes"] for p in pushed),
            "falls": sum(bool(r["fell"]) for r in rows),
            "fell_seeds": [s for s, r in enumerate(rows) if r["fell"]],
            "self_contacts": sum(r["self_contacts"] for r in rows),
            "joint_limit_violations": sum(r["joint_limit_violations"] for r in rows),
            "nan_count": sum(r["nan_count"] for r in rows),
            "qp_failures_unrecovered": sum(r["qp_failures_unrecovered"] for r in rows),
            "min_com_margin_m": min(r["min_com_margin_m"] for r in rows),
            "decision_step_us_median": float(np.median(
                [r["decision_step_us"]["median"] for r in rows])),
            "rtf_median": float(np.median([r["rtf"] for r in rows])),
            "fights": [{"seed": k, **{f: r.get(f) for f in FIGHT_FIELDS}}
                       for k, r in enumerate(rows)],
        }
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    return out


def format_table(r: dict[str, Any]) -> str:
    """The README table."""
    lines = ["| strategy | attacks | right replies | latency median / p90 | counters | hits "
             "taken | counters landed | pushes (in attacks/replies) | recovery triggers / "
             "steps | falls | self-contacts | limit violations | NaN | min CoM margin |",
             "|---" * 14 + "|"]
    for name, s in r["strategies"].items():
        lat = s["reaction_latency_s"]
        lat_s = (f"{lat['median']:.2f} / {lat['p90']:.2f} s" if lat["median"] is not None
                 else "–")
        lines.append(
            f"| {name} | {s['attacks']} | {s['right_reply_rate']:.3f} | {lat_s} | "
            f"{s['counter_rate']:.3f} | {s['hits_taken']} | {s['counters_landed']} | "
            f"{s['pushes']} ({s['pushes_during_attack_or_reply']}) | "
            f"{s['recovery_triggers']} / {s['recovery_steps']} | {s['falls']} | "
            f"{s['self_contacts']} | {s['joint_limit_violations']} | "
            f"{s['nan_count']} | {100 * s['min_com_margin_m']:.2f} cm |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command line (module doc)."""
    ap = argparse.ArgumentParser(prog="python -m mimetic_benchmarks.fight_eval")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--strategies", default="short_circuit,counter,hold")
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--scenario", default=None, help="a fight scenario YAML (default "
                    "scenarios/virtual_fight.yaml; scenarios/fight_push.yaml: with pushes)")
    ap.add_argument("--no-pushes", action="store_true",
                    help="the scenario's fight without its pushes (the reference)")
    ap.add_argument("--model", default=None, help="a saved model folder (mimetic train)")
    ap.add_argument("--workers", type=int, default=None, help="local Ray: CPUs (default all)")
    ap.add_argument("--address", default=None, help="join an existing Ray cluster")
    ap.add_argument("--json", dest="json_out", default=None)
    a = ap.parse_args(argv)
    names = tuple(x for x in a.strategies.split(",") if x)
    unknown = [x for x in names if x not in STRATEGIES]
    if unknown:
        ap.error(f"unknown strategies {unknown}: expected {', '.join(STRATEGIES)}")
    model = InteractionModel.load(a.model) if a.model else None
    r = evaluate(a.seeds, names, duration=a.duration, model=model, workers=a.workers,
                 address=a.address, scenario=a.scenario, no_pushes=a.no_pushes)
    print(format_table(r))
    print(f"({r['scenario']}: {a.seeds} seeds x {a.duration:.0f} s per strategy, "
          f"{r['pushes']} pushes per fight; wall {r['wall_s']} s)")
    if a.json_out:
        write_json(a.json_out, r)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
