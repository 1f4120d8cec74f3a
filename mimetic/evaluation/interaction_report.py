"""Readable report of a ``mimetic eval interaction`` result (the JSON of
:func:`mimetic.evaluation.interaction.evaluate_interaction`)."""

from __future__ import annotations

from typing import Any

from mimetic.evaluation.interaction_reply import BASELINES
from mimetic.evaluation.report import _matrix_table

__all__ = ["format_interaction_report"]


def _rec(d: dict[str, Any]) -> str:
    at = d.get("accuracy_at", {})
    return (f"{d.get('accuracy', float('nan')):6.3f}  "
            + "  ".join(f"{at.get(k, float('nan')):6.3f}" for k in ("0.25", "0.5", "0.75")))


def _rep(d: dict[str, Any]) -> str:
    return (f"{d.get('reply_accuracy', float('nan')):6.3f}  {d.get('reply_dtw', float('nan')):7.3f}"
            f"  {d.get('reply_frame', float('nan')):7.3f}")


def format_interaction_report(result: dict[str, Any], *, data: str = "") -> str:
    """Tables of recognition, replies, baselines, per class, confusion and unknown classes."""
    no_rep = "     -        -        -"
    no_rec = "     -       -       -       -"
    lines = [
        f"mimetic eval interaction {data}".rstrip(),
        f"  test recordings {result['n_sequences']} (known classes), folds {result['n_folds']} "
        f"({result['cv']}), seed {result['seed']}, {result['timing_s']['total']:.0f} s",
        "",
        "  method                       accuracy   @0.25   @0.5   @0.75 | reply_acc  dtw[rad]"
        " frame[rad]",
        f"  symbol route (meta, observed) {_rec(result)} | {_rep(result)}",
        f"  symbol route (closed loop)    {_rec(result['closed_loop'])} |{no_rep}",
        f"  closed loop, reply by {result['reply_other']['reply']:<7} "
        f"{_rec(result['reply_other']['closed_loop'])} | {_rep(result['reply_other'])}",
        f"  plain HMMs, both parties      {_rec(result['plain']['both'])} |{no_rep}",
        f"  plain HMMs, person only       {_rec(result['plain']['person'])} |{no_rep}",
    ]
    fl = result.get("plain_var_floor")
    if "both_floor" in result["plain"]:
        for k, name in (("both_floor", "both parties"), ("person_floor", "person only")):
            lines.append(f"  plain HMMs, {name}, floor {fl}".ljust(31)
                         + f"{_rec(result['plain'][k])} |{no_rep}")
    order = [b for b in BASELINES if b in result["baselines"]]
    for b, v in ((b, result["baselines"][b]) for b in order):
        rec = _rec(result["nearest_recognition"]) if b == "nearest" else no_rec
        lines.append(f"  baseline {b:<20} {rec} | {_rep(v)}")
    lines += [
        f"  (reply classifier on the real reactors' replies: "
        f"{result['reply_classifier']['accuracy_on_real']:.3f})",
        "",
        f"  settings chosen inside the training folds ({result['selection']['inner_folds']}"
        f"-fold inner cross-validation; folds per candidate):",
    ]
    for c in result["selection"]["chosen"]:
        cand = ", ".join(f"{k} {v}" for k, v in c["candidate"].items()) or "defaults"
        lines.append(f"    {cand:<40} {c['folds']:>3}")
    lines += [
        "",
        "  per class (n, accuracy, closed loop, reply_accuracy, reply_dtw [rad]):",
    ]
    for c, v in result["per_class"].items():
        lines.append(f"    {c:<16} {v['n']:>4}  {v['accuracy']:.3f}  {v['closed_loop']:.3f}  "
                     f"{v.get('reply_accuracy', float('nan')):.3f}  "
                     f"{v.get('reply_dtw', float('nan')):.3f}")
    conf = result["confusion"]
    lines.append("  confusion, meta recognition of whole recordings (rows true, columns "
                 "predicted):")
    lines.extend("    " + ln for ln in _matrix_table(conf["labels"], conf["matrix"]))
    unk = result["unknown"]
    if unk["n"]:
        lines.append(f"  classes unknown to training, reported apart ({unk['n']} recordings; "
                     "not in any figure above):")
        for c, v in unk["classes"].items():
            pred = ", ".join(f"{k} {n}" for k, n in sorted(v["predicted"].items()))
            lines.append(f"    {c:<16} {v['n']:>4}  taken for: {pred}")
    return "\n".join(lines)
