"""The virtual fight against real attackers: ``mimetic eval fight --data DIR --cv subject``.

For every subject of a strike dataset (PRECOG: 12 subjects, 350 labelled strikes) in turn:
the interaction model is trained on the *other* subjects' retargeted strikes
(:func:`mimetic_scenarios.fight.real.train_real_model`: the robot's space from its own motion
library, the person's space on the training subjects' strikes, the meta space from one
demonstrated interaction per training strike), then every strike of the held-out subject is
streamed into the virtual fight as the attacker (:class:`~mimetic_scenarios.fight.real.
RecordedAttacker`: the retargeted strike replayed at real time as the person's ghost), one
short episode per strike, in the MuJoCo closed loop with the whole-body controller and the
fight of ``scenarios/virtual_fight.yaml`` (short-circuit strategy).

Reported over all episodes, per subject and per strike class (``--json OUT`` writes them all,
with one row per episode):

- ``right_reply_rate``: the robot's first reply is the demonstrated defence (a duck for
  punches, back fists and elbow strikes; a leg guard for kicks) *and* its next pattern is the
  demonstrated counter (:data:`~mimetic_scenarios.fight.real.REAL_REPLIES`); ``defence_rate``
  and ``counter_rate`` count the two halves alone (scoring: :mod:`mimetic_scenarios.fight.
  scoring`);
- ``reaction_latency_s``: reply onset - strike onset (the label's first frame), median and
  p90 over the episodes with the right defence;
- ``hits_taken`` (virtual hit test) and the stability counters summed over the episodes:
  ``falls``, ``self_contacts``, ``joint_limit_violations``, ``nan_count``,
  ``qp_failures_unrecovered``; the worst ``min_com_margin_m``;
- ``confusion``: strike class (rows) against the robot's reply (columns: defence + counter).

Nothing is tuned on a held-out subject: every setting is :class:`~mimetic_scenarios.fight.
real.RealFightConfig`'s default or the fight scenario's, fixed before the evaluation ran.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from mimetic_control.config import ControllerConfig, load_config
from mimetic_robot.body_points import BodyPoints
from mimetic_scenarios.fight.clips import (
    CROSS_DATASET,
    ClipAttacker,
    annotate_strikes,
    clip_q,
    load_clip_strikes,
)
from mimetic_scenarios.fight.config import FightSpec
from mimetic_scenarios.fight.real import (
    REAL_REPLIES,
    RealFightConfig,
    RecordedAttacker,
    StrikeEpisode,
    load_strikes,
    strike_episode,
    train_real_model,
)
from mimetic_scenarios.fight.run import run_fight
from mimetic_scenarios.fight.session import check_model_folder, progress_bar
from mimetic_scenarios.schema import SCENARIO_DIR, load_scenario
from mimetic_scenarios.sweep import ray_map

from mimetic.config import to_dict
from mimetic.errors import ConfigError
from mimetic.interaction.model import InteractionModel
from mimetic.outputs import write_json

__all__ = ["fight_spec", "run_episode", "subject_rows", "evaluate", "evaluate_clips", "summarise",
           "format_tables", "main"]

_STABILITY = ("falls", "self_contacts", "joint_limit_violations", "nan_count",
              "qp_failures_unrecovered")


def fight_spec() -> FightSpec:
    """The fight block of ``scenarios/virtual_fight.yaml`` (strategy, distance, lookahead,
    hysteresis), as the procedural fight uses it."""
    spec = load_scenario(SCENARIO_DIR / "virtual_fight.yaml").fight
    assert spec is not None
    return spec


def _reply_name(reply: str | None, counter: str | None) -> str:
    if reply is None:
        return "no reply"
    return f"{reply} -> {counter}" if counter else f"{reply} (no counter)"


def run_episode(model: InteractionModel, episode: StrikeEpisode, spec: FightSpec,
                ctrl: ControllerConfig) -> dict[str, Any]:
    """One strike episode in the closed loop; its row (reply, latency, hit, stability)."""
    run = run_fight(spec, 0, episode.duration, ctrl, model=model,
                    person=RecordedAttacker(episode))
    m = run.metrics
    seg = episode.segment
    a = m["per_attack"][0] if m["per_attack"] else {}
    defence, counter = REAL_REPLIES[seg.name]
    right_def = bool(a.get("right_reply"))
    right_ctr = bool(a.get("right_counter"))
    return {
        "subject": seg.subject, "strike": seg.name, "source": seg.source,
        "strike_s": round(seg.q.shape[0] * seg.dt, 3), "want": f"{defence} -> {counter}",
        "reply": a.get("reply"), "counter": a.get("counter"),
        "reply_kind": _reply_name(a.get("reply"), a.get("counter")),
        "latency_s": a.get("latency_s"), "right_defence": right_def,
        "right_counter": right_ctr, "right_reply": right_def and right_ctr,
        "hit": a.get("hit", "missed"), "counter_landed": bool(a.get("counter_landed")),
        "fell": bool(m["fell"]), "self_contacts": int(m["self_contacts"]),
        "joint_limit_violations": int(m["joint_limit_violations"]),
        "nan_count": int(m["nan_count"]),
        "qp_failures_unrecovered": int(m["qp_failures_unrecovered"]),
        "min_com_margin_m": float(m["min_com_margin_m"]),
        "max_tilt_deg": float(m["max_tilt_deg"]), "decisions_late": int(m["decisions_late"]),
        "sim_s": float(m["sim_time_s"]), "wall_s": float(m["fight_wall_s"]),
    }


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Aggregate figures of episode rows (module doc)."""
    n = len(rows)
    lat = np.array([r["latency_s"] for r in rows if r["right_defence"]], dtype=float)
    out: dict[str, Any] = {
        "episodes": n,
        "right_reply_rate": sum(r["right_reply"] for r in rows) / n if n else None,
        "defence_rate": sum(r["right_defence"] for r in rows) / n if n else None,
        "counter_rate": sum(r["right_counter"] for r in rows) / n if n else None,
        "reaction_latency_s": {"median": float(np.median(lat)) if lat.size else None,
                               "p90": float(np.percentile(lat, 90)) if lat.size else None},
        "hits_taken": sum(r["hit"] == "hit" for r in rows),
        "blocked": sum(r["hit"] == "blocked" for r in rows),
        "counters_landed": sum(r["counter_landed"] for r in rows),
        "falls": sum(r["fell"] for r in rows),
    }
    for k in _STABILITY[1:]:
        out[k] = sum(r[k] for r in rows)
    out["min_com_margin_m"] = min((r["min_com_margin_m"] for r in rows), default=None)
    out["max_tilt_deg"] = max((r["max_tilt_deg"] for r in rows), default=None)
    out["decisions_late"] = sum(r["decisions_late"] for r in rows)
    return out


def _confusion(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    classes = [c for c in REAL_REPLIES if any(r["strike"] == c for r in rows)]
    cnt = Counter((r["strike"], r["reply_kind"]) for r in rows)
    wanted = sorted({f"{d} -> {c}" for d, c in REAL_REPLIES.values()})
    others = sorted({k for _, k in cnt} - set(wanted))
    cols = wanted + others
    return {"rows": classes, "columns": cols,
            "matrix": [[cnt[(c, k)] for k in cols] for c in classes]}


def subject_rows(strikes: Sequence[Any], idles: Sequence[Any], subj: str, cfg: RealFightConfig,
                 spec: FightSpec, max_per_subject: int | None = None,
                 tell: Callable[[int, int], None] | None = None
                 ) -> tuple[list[dict[str, Any]], float]:
    """One fold (a Ray task): train without ``subj``, then fight each of its strikes. Returns
    ``(rows, train_s)``: a row per episode (:func:`run_episode`), the training time [s]."""
    t1 = time.perf_counter()
    model = train_real_model([s for s in strikes if s.subject != subj],
                             [s for s in idles if s.subject != subj], cfg)
    train_s = round(time.perf_counter() - t1, 1)
    test = [s for s in strikes if s.subject == subj]
    if max_per_subject is not None and len(test) > max_per_subject:
        pick = np.linspace(0, len(test) - 1, max_per_subject).round().astype(int)
        test = [test[k] for k in pick]
    ctrl, body = load_config(), BodyPoints()
    rows = []
    for j, seg in enumerate(test):
        if tell is not None:
            tell(j, len(test))
        ep = strike_episode(seg, lead_s=cfg.lead_s, answer_s=cfg.answer_s, body=body)
        rows.append(run_episode(model, ep, spec, ctrl))
    return rows, train_s


def evaluate(data: str | Path, *, cfg: RealFightConfig | None = None,
             spec: FightSpec | None = None, subjects: Sequence[str] | None = None,
             max_per_subject: int | None = None, cache: bool = True,
             progress: Callable[[str, float], None] | None = None,
             workers: int | None = None, address: str | None = None) -> dict[str, Any]:
    """Leave-one-subject-out fights (module doc).

    Args:
        data: the dataset folder (or one CSV).
        cfg: settings (default :class:`RealFightConfig`).
        spec: the fight block (default :func:`fight_spec`).
        subjects: held-out subjects to run (default all; training always uses every other).
        max_per_subject: at most this many strikes per held-out subject (tests), evenly
            spread over the subject's strikes.
        cache: use the retargeting cache.
        progress: ``f(stage, fraction done)``.
        workers, address: one Ray task per held-out subject, on a local Ray of ``workers``
            CPUs or the cluster at ``address`` (both None: in this process); the same rows.
    """
    cfg = RealFightConfig() if cfg is None else cfg
    spec = fight_spec() if spec is None else spec
    tell = progress or (lambda stage, frac: None)
    t0 = time.perf_counter()
    strikes, idles, skipped = load_strikes(data, dt=cfg.training.dt, cache=cache)
    every = sorted({s.subject for s in strikes})
    if len(every) < 2:
        raise ConfigError(f"--cv subject needs strikes of at least 2 subjects, found "
                          f"{len(every)} ({', '.join(every)}) in {data}", field="--cv")
    chosen = list(every if subjects is None else subjects)
    unknown = [s for s in chosen if s not in every]
    if unknown:
        raise ConfigError(f"unknown subjects {unknown}: the data has {', '.join(every)}",
                          field="subjects")
    folds: list[tuple[list[dict[str, Any]], float]] = []
    if workers is None and address is None:
        for i, subj in enumerate(chosen):
            tell(f"{subj}: training", i / len(chosen))
            folds.append(subject_rows(strikes, idles, subj, cfg, spec, max_per_subject,
                                      lambda j, n, i=i, subj=subj: tell(
                                          f"{subj}: strike {j + 1}/{n}",
                                          (i + (j + 1) / n) / len(chosen))))
    else:
        folds = ray_map(subject_rows, [(subj, cfg, spec, max_per_subject) for subj in chosen],
                        shared=(strikes, idles), workers=workers, address=address,
                        on_done=lambda k, n, i: tell(f"{k}/{n} subjects", k / n))
    rows = [r for fold_rows, _ in folds for r in fold_rows]
    train_s = {subj: t for subj, (_, t) in zip(chosen, folds, strict=True)}
    tell("done", 1.0)
    out = summarise(rows)
    out.update({
        "cv": "subject", "data": str(data), "subjects": chosen, "skipped_classes": skipped,
        "n_strikes": len(strikes), "n_idle_segments": len(idles),
        "per_subject": {s: summarise([r for r in rows if r["subject"] == s]) for s in chosen},
        "per_class": {c: summarise([r for r in rows if r["strike"] == c])
                      for c in REAL_REPLIES if any(r["strike"] == c for r in rows)},
        "confusion": _confusion(rows),
        "settings": {"real": to_dict(cfg), "fight": to_dict(spec)},
        "train_s": train_s, "sim_s": round(sum(r["sim_s"] for r in rows), 1),
        "wall_s": round(time.perf_counter() - t0, 1), "episodes_rows": rows,
    })
    return out


def _clip_run(model: InteractionModel, clip: str | Path, spec: FightSpec,
              ctrl: ControllerConfig, *, tail_s: float) -> dict[str, Any]:
    """The whole clip as ``--source`` plays it, its annotated strikes the score's attacks."""
    dt = ctrl.rates.decision_period_s
    q = clip_q(clip, dt)
    att = ClipAttacker(q, dt, annotate_strikes(q, dt))
    m = run_fight(spec, 0, att.duration + tail_s, ctrl, model=model, person=att).metrics
    per = m["per_attack"]
    return {"clip": Path(clip).stem, "strikes": len(per),
            "right_replies": sum(bool(a.get("right_reply") and a.get("right_counter"))
                                 for a in per),
            "replies": [_reply_name(a.get("reply"), a.get("counter")) for a in per],
            "latency_s": [a.get("latency_s") for a in per],
            **{k: m[k] for k in ("fell", "self_contacts", "joint_limit_violations",
                                 "nan_count", "qp_failures_unrecovered", "min_com_margin_m",
                                 "hits_taken", "sim_time_s")}}


def evaluate_clips(data: str | Path, clips: Sequence[str | Path], *,
                   cfg: RealFightConfig | None = None, spec: FightSpec | None = None,
                   train_clips: bool = True, whole: bool = True, cache: bool = True,
                   progress: Callable[[str, float], None] | None = None) -> dict[str, Any]:
    """The fight against the strikes of unlabelled clips (Bandai-Namco; annotated by
    :func:`~mimetic_scenarios.fight.clips.annotate_strikes`), one clip held out at a time:
    the model trained on every subject of ``data`` (PRECOG) and, with ``train_clips``, the
    strikes of the *other* clips (never the test clip's); every strike of the held-out clip
    as an episode (:func:`run_episode`), and with ``whole`` the whole clip in one run, as
    ``mimetic run --source CLIP`` plays it (``whole_clip``). The report is
    :func:`evaluate`'s, with the clips as the subjects. ``cfg`` default: the
    :data:`~mimetic_scenarios.fight.clips.CROSS_DATASET` settings."""
    cfg = replace(RealFightConfig(), **CROSS_DATASET) if cfg is None else cfg
    spec = fight_spec() if spec is None else spec
    tell = progress or (lambda stage, frac: None)
    t0 = time.perf_counter()
    dt = cfg.training.dt
    clips = [Path(c).resolve() if Path(c).exists() else c for c in clips]  # else $MIMETIC_DATA
    strikes, idles, _ = load_strikes(data, dt=dt, cache=cache)
    c_strikes, c_idles = load_clip_strikes(clips, dt=dt)
    ctrl = load_config()
    body = BodyPoints()
    rows: list[dict[str, Any]] = []
    runs: list[dict[str, Any]] = []
    train_s: dict[str, float] = {}
    model: InteractionModel | None = None
    names = [Path(c).stem for c in clips]
    for i, (clip, name) in enumerate(zip(clips, names, strict=True)):
        tell(f"{name}: training", i / len(clips))
        t1 = time.perf_counter()
        if train_clips or model is None:
            keep = [s for s in c_strikes if s.subject != name] if train_clips else []
            rest = [s for s in c_idles if s.subject != name] if train_clips else []
            model = train_real_model([*strikes, *keep], [*idles, *rest], cfg)
        train_s[name] = round(time.perf_counter() - t1, 1)
        assert name not in model.info["subjects"]
        for seg in (s for s in c_strikes if s.subject == name):
            ep = strike_episode(seg, lead_s=cfg.lead_s, answer_s=cfg.answer_s, body=body)
            rows.append(run_episode(model, ep, spec, ctrl))
        if whole:
            runs.append(_clip_run(model, clip, spec, ctrl, tail_s=cfg.answer_s))
    tell("done", 1.0)
    out = summarise(rows)
    out.update({
        "cv": "clip", "data": str(data), "clips": [str(c) for c in clips],
        "subjects": names, "train_clips": train_clips,
        "per_subject": {n: summarise([r for r in rows if r["subject"] == n]) for n in names},
        "per_class": {c: summarise([r for r in rows if r["strike"] == c])
                      for c in REAL_REPLIES if any(r["strike"] == c for r in rows)},
        "confusion": _confusion(rows), "whole_clip": runs,
        "settings": {"real": to_dict(cfg), "fight": to_dict(spec)}, "train_s": train_s,
        "sim_s": round(sum(r["sim_s"] for r in rows), 1),
        "wall_s": round(time.perf_counter() - t0, 1), "episodes_rows": rows,
    })
    return out


def _rate(x: float | None) -> str:
    return "–" if x is None else f"{x:.3f}"


def _lat(s: dict[str, Any]) -> str:
    lat = s["reaction_latency_s"]
    return "–" if lat["median"] is None else f"{lat['median']:.2f} / {lat['p90']:.2f} s"


def format_tables(r: dict[str, Any]) -> str:
    """The README tables: overall and per subject, per class, the confusion."""
    head = ("| | strikes | right replies | defences | counters | latency median / p90 | "
            "hits taken | falls | self-contacts | limit violations | NaN |")
    lines = [head, "|---" * 11 + "|"]

    def row(name: str, s: dict[str, Any]) -> str:
        return (f"| {name} | {s['episodes']} | {_rate(s['right_reply_rate'])} | "
                f"{_rate(s['defence_rate'])} | {_rate(s['counter_rate'])} | {_lat(s)} | "
                f"{s['hits_taken']} | {s['falls']} | {s['self_contacts']} | "
                f"{s['joint_limit_violations']} | {s['nan_count']} |")

    lines.append(row("**all**", r))
    lines += [row(k, v) for k, v in r["per_subject"].items()]
    lines += ["", head.replace("| |", "| strike class |", 1), "|---" * 11 + "|"]
    lines += [row(k, v) for k, v in r["per_class"].items()]
    c = r["confusion"]
    lines += ["", "| strike \\ reply | " + " | ".join(c["columns"]) + " |",
              "|---" * (len(c["columns"]) + 1) + "|"]
    lines += [f"| {name} | " + " | ".join(str(x) for x in m) + " |"
              for name, m in zip(c["rows"], c["matrix"], strict=True)]
    return "\n".join(lines)


def _config(args: argparse.Namespace) -> RealFightConfig:
    """The :class:`RealFightConfig` of a command line: the training seed, ``--clips`` /
    ``--cross-dataset`` (:data:`CROSS_DATASET`), ``--set KEY=VALUE`` (module CLI only)."""
    base = RealFightConfig()
    base = replace(base, training=replace(base.training, seed=int(getattr(args, "seed", 0) or 0)))
    if getattr(args, "clips", None) or getattr(args, "cross_dataset", False):
        base = replace(base, **CROSS_DATASET)
    over: dict[str, Any] = {}
    for kv in getattr(args, "set", None) or ():
        key, _, val = kv.partition("=")
        if key == "training" or not hasattr(base, key):
            raise ConfigError(f"--set {kv!r}: RealFightConfig has no number field {key!r}",
                              field="--set")
        over[key] = type(getattr(base, key))(float(val))
    return replace(base, **over)


def main(args: argparse.Namespace) -> int:
    """``mimetic eval fight --data DIR [--cv subject] [--subjects S ...] [--max-per-subject N]
    [--clips CLIP ... [--no-train-clips] [--no-whole]] [--cross-dataset] [--save-model DIR]
    [--json OUT] [--no-cache] [--seed N]`` (``--seed``: the training seed): :func:`evaluate`
    leaving one subject out, or with ``--clips`` :func:`evaluate_clips`; ``--save-model DIR``
    only trains on every subject (and the clips' strikes) and saves the model folder."""
    if getattr(args, "cv", "subject") != "subject":
        raise ConfigError(f"unknown --cv {args.cv!r}: expected subject", field="--cv")
    cfg = _config(args)
    clips = getattr(args, "clips", None)
    if (getattr(args, "workers", None) or getattr(args, "address", None)) and (
            clips or getattr(args, "save_model", None)):
        raise ConfigError("--workers / --address: the held-out subjects of --cv subject as Ray "
                          "tasks; not with --clips or --save-model", field="--workers")
    cache = not getattr(args, "no_cache", False)
    if getattr(args, "save_model", None):
        force = bool(getattr(args, "force", False))
        check_model_folder(args.save_model, None, force, option="--save-model")
        strikes, idles, _ = load_strikes(args.data, dt=cfg.training.dt, cache=cache)
        extra = load_clip_strikes(clips, dt=cfg.training.dt) if clips else ([], [])
        model = train_real_model([*strikes, *extra[0]], [*idles, *extra[1]], cfg,
                                 progress=progress_bar)
        print(f"saved {model.save(args.save_model, overwrite=force)}",
              file=sys.stderr)
        return 0
    if clips:
        r = evaluate_clips(args.data, clips, cfg=cfg,
                           train_clips=not getattr(args, "no_train_clips", False),
                           whole=not getattr(args, "no_whole", False), progress=progress_bar)
        for run in r["whole_clip"]:
            print(f"whole clip {run['clip']}: {run['right_replies']}/{run['strikes']} right, "
                  f"replies {run['replies']}, fell {run['fell']}", file=sys.stderr)
    else:
        r = evaluate(args.data, cfg=cfg, subjects=getattr(args, "subjects", None),
                     max_per_subject=getattr(args, "max_per_subject", None), cache=cache,
                     progress=progress_bar, workers=getattr(args, "workers", None),
                     address=getattr(args, "address", None))
    print(format_tables(r))
    print(f"({r['episodes']} strikes, {r['sim_s']:.0f} s simulated; wall {r['wall_s']:.0f} s)",
          file=sys.stderr)
    if getattr(args, "json_out", None):
        write_json(args.json_out, r)
    return 0
