"""``mimetic bench fight``: the fight's decision step, and the fight's real-time factor.

(a) **Decision step** (:meth:`InteractionDecider.step` + the robot's pattern player: person
    recognition, meta recognition, the strategy, meta generation unfolded in time, proto
    generation and one reference frame) with 16 proto-symbols in each party's space (20
    states, 20-D) and 8 meta-symbols (12 states over the 30-D joint points), random
    left-to-right models; the windows are sampled from the models. The reference in the
    same process: the two recognitions (16 person symbols on the 6-frame window, 8 meta
    symbols on the meta window) scored with hmmlearn's ``GaussianHMM.score`` looped over the
    models (uniform start, same parameters), the rest of the step unchanged. Printed: median
    and p99 [us], and the ratio.
(b) **Headless fight**: ``rtf`` (simulated / wall time) of a fight of the default scenario
    with a model trained on procedural fights (physics 1 kHz, WBC 100 Hz, decisions 30 ms).
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from mimetic_benchmarks.symbols import hmmlearn_models, random_model, time_us
from mimetic_benchmarks.targets import Target, attach, format_assessment
from mimetic_control.config import load_config
from mimetic_scenarios.fight.config import FightSpec
from mimetic_scenarios.fight.run import run_fight
from mimetic_scenarios.fight.training import FightTrainingConfig, train_fight_model

from mimetic.interaction.decision import InteractionDecider
from mimetic.interaction.meta import MetaSpace
from mimetic.interaction.playback import PatternPlayer
from mimetic.interaction.strategy import Strategy, make_strategy
from mimetic.outputs import write_json
from mimetic.symbols.generation import MotionGenerator
from mimetic.symbols.recognition import SparsenessCompensation
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = ["synthetic_decider", "bench_decision", "bench_rtf", "run", "main"]

N_PROTO, N_META, S_META, K = 16, 8, 12, 15


def _space(rng: np.random.Generator, n: int, states: int, dim: int, k: int, name: str
           ) -> tuple[ProtoSymbolSpace, SparsenessCompensation, MotionGenerator]:
    models = [random_model(rng, states, dim) for _ in range(n)]
    coords = rng.normal(0.0, 10.0, (n, k))
    space = ProtoSymbolSpace([f"{name}{i}" for i in range(n)], models, coords,
                             np.zeros((n, n)), np.zeros(n), 0.0, dt=0.03)
    comp = SparsenessCompensation(coords, np.repeat(np.eye(k)[None] * 4.0, n, axis=0))
    gen = MotionGenerator(space, comp, rng=rng, n_frames=100,
                          patterns=rng.normal(0.0, 1.0, (n, 100, dim)),
                          natural_frames=rng.integers(30, 100, n))
    return space, comp, gen


def synthetic_decider(rng: np.random.Generator, strategy: Strategy
                      ) -> tuple[InteractionDecider, PatternPlayer, ProtoSymbolSpace]:
    """A decider over random 16-symbol proto spaces and an 8-symbol meta space."""
    robot, _, robot_gen = _space(rng, N_PROTO, 20, 20, K, "r")
    person, _, _ = _space(rng, N_PROTO, 20, 20, K, "p")
    mspace, mcomp, mgen = _space(rng, N_META, S_META, 2 * K, N_META - 1, "m")
    meta = MetaSpace(mspace, K, mcomp, mgen, span_frames=5)
    dec = InteractionDecider(robot, person, meta, strategy, rest_symbol="r0", meta_rest="m0")
    return dec, PatternPlayer(robot_gen, rest=0), person


def bench_decision(rng: np.random.Generator, quick: bool, strategy: Strategy
                   ) -> dict[str, Any]:
    """Part (a) for one strategy."""
    dec, player, person = synthetic_decider(rng, strategy)
    windows = [person.models[i % N_PROTO].sample(6, rng)[0] for i in range(64)]
    state = {"i": 0, "t": 0.0}

    def step() -> None:
        i = state["i"] = state["i"] + 1
        t = state["t"] = state["t"] + 0.03
        d = dec.step(windows[i % len(windows)], t, player.point())
        player.update(d.x_robot_next, t)
        player.sample(t)

    reps = 300 if quick else 3000
    ours = time_us(step, reps, 50)
    hp = hmmlearn_models(person.models)
    hm = hmmlearn_models(dec.meta.space.models)
    meta_win = dec.meta_window

    def reference() -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            w = windows[state["i"] % len(windows)]
            [h.score(w) for h in hp]
            [h.score(meta_win) for h in hm]
        step()

    ref = time_us(reference, 30 if quick else 200, 3)
    return {"decision_step_us": {"median": float(np.median(ours)),
                                 "p99": float(np.percentile(ours, 99))},
            "hmmlearn_step_us": {"median": float(np.median(ref)),
                                 "p99": float(np.percentile(ref, 99))},
            "speedup": float(np.median(ref) / np.median(ours)),
            "proto_symbols": N_PROTO, "meta_symbols": N_META, "strategy": strategy.name}


def bench_rtf(quick: bool, strategies: tuple[str, ...]) -> dict[str, Any]:
    """Part (b), one fight per strategy with the same model."""
    t0 = time.perf_counter()
    training = FightTrainingConfig(n_fights=2 if quick else 6)
    model = train_fight_model(training)
    t_train = time.perf_counter() - t0
    duration = 5.0 if quick else 20.0
    out: dict[str, Any] = {"fight_s": duration, "train_s": round(t_train, 1)}
    for name in strategies:
        m = run_fight(FightSpec(training=training, strategy=name), 0, duration, load_config(),
                      model=model).metrics
        out[name] = {"rtf": float(m["rtf"]), "decision_step_us": m["decision_step_us"],
                     "decisions_late": m["decisions_late"], "fell": m["fell"]}
    return out


STRATEGY_NAMES = ("short_circuit", "counter")
TARGETS = tuple(
    t for n in STRATEGY_NAMES for t in (
        Target(f"decision.{n}.decision_step_us.median", "<=", 1000.0, "us",
               "a decision uses < 1/30 of the 30 ms decision period"),
        Target(f"fight.{n}.rtf", ">=", 5.0, "x", "the headless fight >= 5x real time"),
    )
)


def run(*, quick: bool = False, seed: int = 0) -> dict[str, Any]:
    """Both parts, for the short-circuit and the designed (counter) strategy."""
    rng = np.random.default_rng(seed)
    out = {"decision": {n: bench_decision(rng, quick, make_strategy(n))
                        for n in STRATEGY_NAMES},
           "fight": bench_rtf(quick, STRATEGY_NAMES)}
    attach(out, TARGETS)
    return out


def format_table(r: dict[str, Any]) -> str:
    """Human-readable summary."""
    lines = []
    for name, d in r["decision"].items():
        lines += [
            f"decision step, {name} ({d['proto_symbols']} proto-symbols per party, "
            f"{d['meta_symbols']} meta-symbols):",
            f"  ours     median {d['decision_step_us']['median']:8.1f} us, p99 "
            f"{d['decision_step_us']['p99']:8.1f} us (target median <= 1000, ratio "
            f"{d['decision_step_us']['median'] / 1000:.2f})",
            f"  hmmlearn median {d['hmmlearn_step_us']['median']:8.1f} us (recognitions "
            f"scored by GaussianHMM.score): {d['speedup']:.1f}x"]
    f = r["fight"]
    for name in STRATEGY_NAMES:
        g = f[name]
        lines.append(f"headless fight, {name}: rtf {g['rtf']:.1f}x over {f['fight_s']:.0f} s "
                     f"(target >= 5, ratio {g['rtf'] / 5:.2f}); decision step in the fight "
                     f"median {g['decision_step_us']['median']:.0f} us; late decisions "
                     f"{g['decisions_late']}; fell {g['fell']}")
    if "targets" in r:
        lines.append(format_assessment(r["targets"]))
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    """Entry point of ``mimetic bench fight [--json OUT] [--quick]``."""
    result = run(quick=bool(getattr(args, "quick", False)))
    print(format_table(result))
    out = getattr(args, "json_out", None)
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        write_json(out, result)
    return 0
