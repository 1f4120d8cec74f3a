"""Readable report of a ``mimetic eval symbols`` result (the JSON of
:func:`mimetic.evaluation.symbols.evaluate_symbols`): accuracies, stress, generation RMSE [rad],
confusion tables, per-subject folds, misclassified sequences and data quirks."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["format_report"]


def _matrix_table(labels: Sequence[str], matrix: Sequence[Sequence[int]]) -> list[str]:
    w = max(6, *(len(c) for c in labels)) + 1
    lines = [" " * w + "".join(f"{c[:w - 1]:>{w}}" for c in labels)]
    for c, row in zip(labels, matrix, strict=True):
        lines.append(f"{c:<{w}}" + "".join(f"{v:>{w}d}" for v in row))
    return lines


def format_report(result: dict[str, Any], *, data: str = "") -> str:
    """Readable table of an :func:`~mimetic.evaluation.symbols.evaluate_symbols` result."""
    conf = np.asarray(result["confusion"]["matrix"])
    wconf = np.asarray(result["window_confusion"]["matrix"])
    labels = result["confusion"]["labels"]
    pert = result["perturb"]
    pert_s = "none" if pert is None else f"noise {pert['noise']} rad, warp {pert['warp']}"
    cv_s = {"sequence": "leave-one-sequence-out", "subject": "leave-one-subject-out"}.get(
        result["cv"], result["cv"])
    gen = result["generation_rmse"]
    lines = [
        f"mimetic eval symbols {data}".rstrip(),
        f"  sequences {result['n_sequences']}, symbols {result['n_symbols']}, states "
        f"{result['n_states']}, cv {cv_s} ({result['n_folds']} folds), perturb {pert_s}",
        f"  loo_accuracy      {result['loo_accuracy']:.4f}  ({int(np.trace(conf))}/"
        f"{int(conf.sum())} sequences)",
        f"  window_accuracy   {result['window_accuracy']:.4f}  ({int(np.trace(wconf))}/"
        f"{int(wconf.sum())} windows of {result['window_frames']} frames, every phase)",
        f"  mds_stress        {result['mds_stress']:.4f}",
        f"  generation_rmse   {gen['mean']:.4f} rad mean; "
        + ", ".join(f"{k} {v:.3f}" for k, v in gen["per_symbol"].items()),
        f"  (demonstrations' own RMSE to their mean: {gen['demo_spread_mean']:.4f} rad)",
        "  confusion, whole sequences (rows true, columns predicted):",
        *("    " + ln for ln in _matrix_table(labels, conf.tolist())),
        "  confusion, windows (rows true, columns predicted):",
        *("    " + ln for ln in _matrix_table(labels, wconf.tolist())),
    ]
    if result.get("per_fold"):
        lines.append("  per held-out subject (whole-sequence accuracy / window accuracy):")
        lines.extend(f"    {f['subject']:<16} {f['accuracy']:.3f} / {f['window_accuracy']:.3f}"
                     f"  ({f['n_sequences']} sequences)" for f in result["per_fold"])
        accs = [f["accuracy"] for f in result["per_fold"]]
        lines.append(f"    min {min(accs):.3f}, mean {float(np.mean(accs)):.3f}, max "
                     f"{max(accs):.3f}")
    if result["errors"]:
        lines.append("  misclassified: " + ", ".join(
            f"{e['name']} -> {e['predicted']}" for e in result["errors"]))
    if result["quirks"]:
        kinds: dict[str, int] = {}
        for q in result["quirks"]:
            kinds[q["kind"]] = kinds.get(q["kind"], 0) + 1
        lines.append("  data quirks: " + ", ".join(f"{k} x{v}" for k, v in kinds.items())
                     + " (details in the JSON)")
    t = result["timing_s"]
    lines.append(f"  time {t['total']:.1f} s ({t['hmm_fits']} HMM fits)")
    return "\n".join(lines)
