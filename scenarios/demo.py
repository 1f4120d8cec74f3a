"""``mimetic demo``: the symbol level end to end on the embedded procedural default.

No external data: the robot's own procedural motion patterns (:mod:`mimetic_robot.motions`)
are the demonstrations. The demo

1. samples ``n_train`` varied demonstrations of every pattern (random amplitude and speed,
   the library's own random variation) and trains one proto-symbol per pattern
   (:meth:`ProtoSymbolSpace.fit`), building the proto-symbol space;
2. classifies ``n_test`` new whole demonstrations per pattern (held-out random generator);
3. builds a held-out stream: every pattern ``stream_repeats`` times, in random order, new
   variations, concatenated; recognises it by stepwise moving recognition (span 0.18 s,
   step 0.03 s, as in the paper) and scores each window's most likely symbol against the true
   pattern at the window's last frame;
4. fits the sparseness compensation on the recognised trajectory, and writes a run folder:
   ``metrics.json``, ``config.json``, ``space.png`` (space + recognised trajectory +
   compensation ellipses + eigenvalues), ``timeline.png`` (true vs recognised symbol) and
   ``space.npz`` (the saved space).

Randomness: the training demonstrations use ``default_rng([seed, 0])``, the held-out
demonstrations and stream ``default_rng([seed, 1])`` (a different stream of numbers, so test
motions are new variations).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mimetic_robot.motions import PATTERN_NAMES, sample_demonstration
from mimetic_scenarios.symbol_training import SymbolTrainingConfig

from mimetic.config import field
from mimetic.plotting.space import plot_space, plot_timeline
from mimetic.symbols.recognition import SparsenessCompensation, StepwiseRecogniser
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = [
    "DemoConfig",
    "sample_varied",
    "train_procedural_space",
    "procedural_stream",
    "run_demo",
    "main",
]


@dataclass(frozen=True, kw_only=True)
class DemoConfig(SymbolTrainingConfig):
    """What the demo runs: the training fields of :class:`SymbolTrainingConfig` (seed,
    n_train = 8, amplitude, speed, variation, n_states, n_dims, n_iter, dt, span), plus:

    Attributes:
        n_test: held-out whole demonstrations per pattern (classification accuracy).
        stream_repeats: times each pattern appears in the held-out stream.
        step: recognition window step [s].
    """

    n_test: int = field(3, lo=1)
    stream_repeats: int = field(2, lo=1)
    step: float = field(0.03, gt=0.0, unit="s")


def sample_varied(name: str, rng: np.random.Generator, cfg: SymbolTrainingConfig) -> Any:
    """One demonstration of pattern ``name`` with random amplitude and speed (see cfg)."""

    return sample_demonstration(
        name, rng,
        amplitude=float(rng.uniform(*cfg.amplitude)),
        speed=float(rng.uniform(*cfg.speed)),
        variation=cfg.variation,
        dt=cfg.dt,
    )


def train_procedural_space(cfg: DemoConfig) -> tuple[Any, dict[str, list[np.ndarray]]]:
    """Train the proto-symbol space on ``cfg.n_train`` demonstrations of every pattern.

    Returns:
        ``(space, demonstrations by pattern name)``; joint angles [rad], ``cfg.dt`` [s].
    """


    rng = np.random.default_rng([cfg.seed, 0])
    demos = {n: [np.asarray(sample_varied(n, rng, cfg).q) for _ in range(cfg.n_train)]
             for n in PATTERN_NAMES}
    space = ProtoSymbolSpace.fit(demos, dt=cfg.dt, n_states=cfg.n_states, n_dims=cfg.n_dims,
                                 n_iter=cfg.n_iter, rng=np.random.default_rng([cfg.seed, 2]))
    return space, demos


def procedural_stream(
    cfg: DemoConfig, names: list[str], rng: np.random.Generator | None = None
) -> tuple[np.ndarray, np.ndarray, list[dict[str, Any]]]:
    """Held-out stream: every pattern ``cfg.stream_repeats`` times, random order, concatenated.

    Args:
        cfg: demo configuration.
        names: symbol names; the true label of a frame is the index of its pattern in it.
        rng: generator (default ``default_rng([cfg.seed, 1])``).

    Returns:
        ``(q (T, 20) [rad], true (T,) int symbol index per frame, segments)`` where each
        segment is ``{"pattern", "start", "stop"}`` in frames.
    """
    rng = np.random.default_rng([cfg.seed, 1]) if rng is None else rng
    order = [n for n in names for _ in range(cfg.stream_repeats)]
    order = [order[i] for i in rng.permutation(len(order))]
    parts, labels, segments = [], [], []
    start = 0
    for n in order:
        q = np.asarray(sample_varied(n, rng, cfg).q)
        parts.append(q)
        labels.append(np.full(q.shape[0], names.index(n)))
        segments.append({"pattern": n, "start": start, "stop": start + q.shape[0]})
        start += q.shape[0]
    return np.concatenate(parts), np.concatenate(labels), segments


def _window_end_frames(times: np.ndarray, dt: float, n_frames: int) -> np.ndarray:
    """Index of the last frame of each recognition window from its time [s].

    ``RecognitionTrace.times`` is the time of the window's last frame (frame index * dt).
    """
    return np.clip(np.round(np.asarray(times) / dt).astype(int), 0, n_frames - 1)


def run_demo(out: str | Path, cfg: DemoConfig) -> dict[str, Any]:
    """Run the demo into the folder ``out`` and return the metrics (also in metrics.json)."""

    t_all = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    space, _ = train_procedural_space(cfg)
    t_fit = time.perf_counter() - t0
    names = list(space.names)

    rng = np.random.default_rng([cfg.seed, 1])
    correct = 0
    total = 0
    per_pattern: dict[str, float] = {}
    for j, n in enumerate(names):
        hits = sum(int(space.classify(np.asarray(sample_varied(n, rng, cfg).q)) == j)
                   for _ in range(cfg.n_test))
        per_pattern[n] = hits / cfg.n_test
        correct += hits
        total += cfg.n_test

    stream, true, segments = procedural_stream(cfg, names, rng)
    rec = StepwiseRecogniser(space, span=cfg.span, step=cfg.step)
    t0 = time.perf_counter()
    trace = rec.run(stream)
    t_rec = time.perf_counter() - t0
    ends = _window_end_frames(trace.times, cfg.dt, stream.shape[0])
    true_w = true[ends]
    best = np.asarray(trace.best)
    ok = best == true_w
    span_frames = max(1, int(round(cfg.span / cfg.dt)))
    starts = np.maximum(ends - span_frames + 1, 0)
    pure = true[starts] == true_w  # windows that do not straddle a pattern switch
    comp = SparsenessCompensation.from_trace(space, trace)

    plot_space(space, out / "space.png", trace=trace, compensation=comp,
               title="procedural robot motions: held-out stream")
    plot_timeline(trace.times, true_w, best, names, out / "timeline.png",
                  weights=np.asarray(trace.weights),
                  title="held-out stream of procedural patterns (random order)")
    space.save(out / "space.npz")

    n_win = len(best)
    metrics = {
        "window_accuracy": float(ok.mean()) if n_win else float("nan"),
        "window_accuracy_within_patterns": float(ok[pure].mean()) if pure.any() else
        float("nan"),
        "n_windows": int(n_win),
        "classification_accuracy": correct / total,
        "classification_per_pattern": per_pattern,
        "n_symbols": len(names),
        "symbols": names,
        "stress": float(space.stress),
        "eigenvalues": [float(v) for v in np.asarray(space.eigenvalues)],
        "coords": np.asarray(space.coords).tolist(),
        "stream": {"n_frames": int(stream.shape[0]), "duration_s": stream.shape[0] * cfg.dt,
                   "segments": segments},
        "confusion_windows": {
            "labels": names,
            "matrix": np.histogram2d(true_w, best, bins=[np.arange(len(names) + 1)] * 2)[0]
            .astype(int).tolist(),
        },
        "timing_s": {
            "fit": t_fit,
            "recognition_total": t_rec,
            "recognition_per_window_ms": 1e3 * t_rec / max(n_win, 1),
            "total": time.perf_counter() - t_all,
        },
    }
    config = {"command": "mimetic demo", **asdict(cfg),
              "patterns": names, "recogniser": {"span_s": cfg.span, "step_s": cfg.step}}
    (out / "config.json").write_text(json.dumps(config, indent=2) + "\n")
    metrics["timing_s"]["total"] = time.perf_counter() - t_all
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics


def main(args: argparse.Namespace) -> int:
    """``mimetic demo --symbols [--out DIR] [--seed N]``: the symbol-level demo (``mimetic
    demo`` without ``--symbols`` is the virtual fight,
    :func:`mimetic_scenarios.fight.session.demo_main`)."""
    cfg = DemoConfig(seed=args.seed)
    out = Path(args.out)
    m = run_demo(out, cfg)
    print(f"mimetic demo (seed {cfg.seed}): {m['n_symbols']} proto-symbols from "
          f"{cfg.n_train} procedural demonstrations each")
    print(f"  MDS stress {m['stress']:.4f}; eigenvalues "
          + ", ".join(f"{v:.3g}" for v in m["eigenvalues"][:5]))
    print(f"  whole-demonstration classification {m['classification_accuracy']:.1%} "
          f"({cfg.n_test} held-out per pattern)")
    print(f"  stream of {m['stream']['duration_s']:.1f} s: window accuracy "
          f"{m['window_accuracy']:.1%} of {m['n_windows']} windows "
          f"({m['window_accuracy_within_patterns']:.1%} away from pattern switches)")
    t = m["timing_s"]
    print(f"  time: fit {t['fit']:.1f} s, recognition {t['recognition_per_window_ms']:.2f} ms "
          f"per window, total {t['total']:.1f} s")
    print(f"run folder: {out.resolve()}")
    return 0
