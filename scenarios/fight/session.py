"""The fight's commands: ``mimetic train``, ``mimetic run`` of a fight scenario, ``mimetic demo``.

- :func:`train_main` -- ``mimetic train [CONFIG.yaml] --out MODEL``: trains the robot's and
  the person's proto spaces and the meta space on procedural fights
  (:class:`~.training.FightTrainingConfig` from the YAML; defaults without one) with a
  progress bar, and saves the model folder (``.npz`` + ``model.json``, versioned, no pickle).
- :func:`run_fight_folder` -- one fight into a run folder: ``metrics.json``, ``traces.png``
  (stability), ``fight_timeline.png`` (attacks, recognised symbols, interaction state, the
  robot's replies, hits), ``person_space.png`` / ``robot_space.png`` / ``meta_space.png``
  (the recognised trajectories), ``fight.json`` (the decision log) and, on request,
  ``fight.mp4`` (the robot and the person's ghost facing it). A scenario's ``pushes:`` reach
  the closed loop (:func:`~mimetic_scenarios.build.make_pushes`); ``metrics.json`` lists them
  (``pushes``) and ``mimetic run`` prints a line of them (:func:`push_summary`).
- :func:`demo_main` -- ``mimetic demo``: on a fresh machine with no external data, trains on
  procedural fights, fights 30 s and writes ``runs/demo/`` with ``fight.mp4`` (unless
  ``--no-video``); ``mimetic demo --symbols`` is the former symbol-level demo.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from mimetic_control.config import ControllerConfig, load_config
from mimetic_control.loop import Push
from mimetic_scenarios.build import make_pushes
from mimetic_scenarios.demo import main as symbol_demo
from mimetic_scenarios.fight.config import FightSpec
from mimetic_scenarios.fight.plots import plot_fight_spaces, plot_fight_timeline
from mimetic_scenarios.fight.run import FightRun, fight_model, run_fight
from mimetic_scenarios.fight.training import FightTrainingConfig, train_fight_model
from mimetic_scenarios.fight.video import FightVideoRecorder
from mimetic_scenarios.schema import ImitateStreamSpec

from mimetic.config import check_option, load, to_dict
from mimetic.errors import ConfigError
from mimetic.interaction.model import InteractionModel
from mimetic.outputs import (
    OutputError,
    check_output_folder,
    mark_folder,
    record_status,
    same_file,
    staged_files,
    write_json,
)
from mimetic.progress import progress

__all__ = ["progress_bar", "train_main", "run_fight_folder", "demo_main", "push_summary",
           "STABILITY_KEYS", "FIGHT_KEYS", "FIGHT_FILES", "DEMO_FILES", "close_video",
           "check_model_folder"]

STABILITY_KEYS = ("fell", "self_contacts", "joint_limit_violations", "nan_count",
                  "qp_failures", "qp_failures_unrecovered", "min_com_margin_m",
                  "max_tilt_deg", "rtf")
FIGHT_KEYS = ("attacks", "right_reply_rate", "counter_rate", "reaction_latency_s",
              "hits_taken", "counters_landed", "decisions_late")
#: files :func:`run_fight_folder` writes into its folder; ``mimetic demo`` adds DEMO_FILES
FIGHT_FILES = ("metrics.json", "traces.png", "fight_timeline.png", "person_space.png",
               "robot_space.png", "meta_space.png", "fight.json")
DEMO_FILES = ("config.json", "fight.mp4")
#: files of ``mimetic demo --symbols`` (:func:`mimetic_scenarios.demo.run_demo`)
SYMBOL_DEMO_FILES = ("metrics.json", "space.png", "timeline.png", "space.npz")


def close_video(video: Any, *, keep: bool) -> None:
    """Close a video recorder (:class:`mimetic_control.render.VideoRecorder` or a subclass);
    unless ``keep`` (the run failed or was interrupted) the partial video is dropped and the
    file that was there before survives."""
    if video is None:
        return
    if not keep:
        video.frames = 0  # close() then removes its hidden temporary file
    video.close()


def check_model_folder(out: str | Path, config: str | Path | None, overwrite: bool, *,
                       option: str = "--out") -> Path:
    """Refuse, before any training, a ``mimetic train --out`` that :meth:`InteractionModel.save`
    would refuse after it, or that would delete the training YAML (inside the folder).

    Raises:
        OutputError: naming ``option`` (``--out``) and what to do.
    """
    p = Path(out)
    if config is not None and (same_file(p, config) or Path(config).resolve().is_relative_to(
            p.resolve())):
        raise OutputError(option, p, f"holds the training config {config} (an input, which "
                                      "replacing the folder would delete): choose another folder")
    if p.is_symlink():
        raise OutputError(option, p, "is a symbolic link: refusing to replace it")
    if p.exists() and not (overwrite and (p / "model.json").is_file()):
        raise OutputError(option, p, "exists; refusing to replace it (choose a new folder, or "
                                      "pass --force (--overwrite) for a model folder)")
    check_output_folder(p.parent if str(p.parent) else Path("."), force=True)
    return p


_BAR: dict[str, Any] = {}  # the open bar of progress_bar: its stage and tqdm
_BAR_LOCK = threading.Lock()  # training reports from worker threads


def progress_bar(stage: str, frac: float) -> None:
    """``f(stage, fraction done)`` for training and fights: one :func:`mimetic.progress.progress`
    bar per stage (in percent; a new stage closes the previous bar, a fraction >= 1 closes
    it), so it is drawn only on a terminal and never when quiet (``mimetic -q``,
    ``MIMETIC_QUIET``)."""
    with _BAR_LOCK:
        bar = _BAR.get("bar")
        if bar is not None and _BAR.get("stage") != stage:
            bar.close()
            bar = None
        if bar is None:
            bar = progress(total=100, desc=stage, unit="%", file=sys.stderr,
                           bar_format="{l_bar}{bar}| {n:.0f}%")
            _BAR.update(stage=stage, bar=bar)
        bar.update(round(100.0 * min(max(frac, 0.0), 1.0), 1) - bar.n)
        if frac >= 1.0:
            bar.close()
            _BAR.clear()


def train_main(args: argparse.Namespace) -> int:
    """``mimetic train [CONFIG.yaml] --out MODEL [--overwrite]``."""
    cfg = load(FightTrainingConfig, args.config) if args.config else FightTrainingConfig()
    check_model_folder(args.out, args.config, bool(args.overwrite))
    t0 = time.perf_counter()
    model = train_fight_model(cfg, progress=progress_bar)
    out = model.save(args.out, overwrite=bool(args.overwrite))
    info = model.info
    print(f"trained in {time.perf_counter() - t0:.1f} s: robot {len(model.robot_space.names)} "
          f"proto-symbols, person {len(model.person_space.names)}, meta "
          f"{len(model.meta.names)} ({', '.join(model.meta.names)}); segments "
          f"{info['segments']}")
    print(f"model folder: {out}")
    return 0


def _status(holder: dict[str, Any], model: InteractionModel) -> str:
    ref = holder.get("ref")
    if ref is None or not ref.log.t:
        return ""
    log = ref.log
    return (f"person: {model.person_space.names[log.person_best[-1]]}   interaction: "
            f"{model.meta.names[log.meta_best[-1]]} ({log.meta_weight[-1]:.2f}) -> playing "
            f"{model.meta.names[log.meta_playing[-1]]}   robot: {ref.pattern}")


def run_fight_folder(spec: FightSpec, seed: int, duration: float, cfg: ControllerConfig,
                     out: Path, *, model: InteractionModel | None = None,
                     video: str | None = None, source: str | None = None,
                     pushes: Sequence[Push] = (), connect_s: float | None = None) -> FightRun:
    """One fight written into the folder ``out`` (module doc); returns the run (``pushes``,
    ``connect_s``: :func:`~.run.run_fight`'s).

    The folder's files are written atomically once the fight is over, ``metrics.json`` last
    (with ``"status": "ok"``); the caller checks the folder before (:mod:`mimetic.outputs`)."""
    out.mkdir(parents=True, exist_ok=True)
    model = fight_model(spec, progress=progress_bar) if model is None else model
    holder: dict[str, Any] = {}
    rec = None
    if video:
        rec = FightVideoRecorder(video, lambda: holder["points"][-1],
                                 status=lambda: _status(holder, model))
    ok = False
    try:
        run = run_fight(spec, seed, duration, cfg, model=model, frame_callback=rec,
                        source=source, pushes=pushes, connect_s=connect_s,
                        on_start=lambda ref, pts: holder.update(ref=ref, points=pts),
                        progress=lambda f: progress_bar(f"fight ({duration:.0f} s)", f))
        ok = True
    finally:
        close_video(rec, keep=ok)
    progress_bar(f"fight ({duration:.0f} s)", 1.0)
    m = run.metrics
    m["status"] = "ok"
    log = run.reference.log.arrays()
    with staged_files(out) as stage:
        run.result.recorder.plot(stage / "traces.png", title=f"virtual fight, seed {seed}")
        plot_fight_timeline(log, m["per_attack"], model, run.reference.player.history,
                            stage / "fight_timeline.png", hits=run.hits,
                            t_end=float(m["sim_time_s"]), title=f"virtual fight, seed {seed}",
                            pushes=m.get("pushes", ()))
        plot_fight_spaces(model, log, stage)
        arrays = {k: np.asarray(v).tolist() for k, v in log.items() if k != "person_q"}
        (stage / "fight.json").write_text(json.dumps({"decisions": arrays}) + "\n")
    write_json(out / "metrics.json", m)
    return run


def push_summary(m: dict[str, Any]) -> dict[str, Any]:
    """The pushes of a fight's metrics in one line: how many were applied, how many landed
    during an attack or a reply (the robot not in guard), the recovery counters."""
    rows = m.get("pushes", [])
    return {"pushes": sum(r["applied"] for r in rows),
            "during_attack_or_reply": sum(r["applied"] and (r["attack"] is not None
                                                            or r["robot"] != "guard")
                                          for r in rows),
            **{k: m.get(k) for k in ("recovery_triggers", "recovery_steps", "return_steps",
                                     "unrecovered_pushes")}}


def _print_summary(m: dict[str, Any], out: Path) -> None:
    print(json.dumps({k: m[k] for k in STABILITY_KEYS}))
    print(json.dumps({k: m[k] for k in FIGHT_KEYS}))
    if m.get("pushes"):
        print(json.dumps(push_summary(m)))
    if m.get("attacks_from") == "recognised":
        print("note: this person has no ground truth: the attacks scored are the runs of the "
              "recognised symbol, so a misrecognition counts as an attack (`mimetic eval "
              "fight` scores labelled strikes)", file=sys.stderr)
    print(f"run folder: {out}", file=sys.stderr)


def fight_scenario_main(args: argparse.Namespace, spec: Any, cfg: ControllerConfig,
                        out: Path) -> int:
    """``mimetic run`` of a scenario whose reference kind is ``fight``."""
    if spec.fight is None:
        raise ConfigError("a fight scenario needs a 'fight:' block", field="fight")
    dur = spec.duration_s if args.duration is None else float(args.duration)
    connect_s = getattr(args, "connect_s", None)
    if connect_s is not None:
        connect_s = check_option(connect_s, ImitateStreamSpec, "connect_s", "--connect-s")
    run = run_fight_folder(spec.fight, args.seed, dur, cfg, out, video=args.video,
                           source=getattr(args, "source", None), pushes=make_pushes(spec),
                           connect_s=connect_s)
    if args.json_out:
        write_json(args.json_out, run.metrics)
    _print_summary(run.metrics, out)
    return 0


def demo_main(args: argparse.Namespace) -> int:
    """``mimetic demo [--out DIR] [--seed N] [--no-video] [--duration S]``: the virtual fight
    on the embedded procedural default (module doc); ``--symbols``: the symbol-level demo
    (:func:`mimetic_scenarios.demo.main`)."""
    symbols = bool(getattr(args, "symbols", False))
    if not symbols and not getattr(args, "no_video", False) and "MUJOCO_GL" not in os.environ:
        os.environ["MUJOCO_GL"] = "egl"
    out = Path(args.out)
    files = SYMBOL_DEMO_FILES if symbols else FIGHT_FILES + DEMO_FILES
    check_output_folder(out, files=files, force=bool(getattr(args, "force", False)))
    mark_folder(out, "mimetic demo", files)
    info = {"command": "mimetic demo" + (" --symbols" if symbols else ""),
            "seed": int(args.seed), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    write_json(out / "metrics.json", {**info, "status": "running"})
    with record_status([out / "metrics.json"], info):
        if not symbols:
            return _demo(args, out)
        code = symbol_demo(args)
        m = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
        write_json(out / "metrics.json", {**m, "status": "ok"})
        return code


def _demo(args: argparse.Namespace, out: Path) -> int:
    t0 = time.perf_counter()
    spec = FightSpec(training=FightTrainingConfig(seed=int(args.seed)))
    print("mimetic demo: training the robot's, the person's and the meta proto-symbol spaces "
          "on procedural fights", file=sys.stderr)
    model = train_fight_model(spec.training, progress=progress_bar)
    t_train = time.perf_counter() - t0
    video = None if getattr(args, "no_video", False) else str(out / "fight.mp4")
    print(f"fighting {args.duration:.0f} s in the MuJoCo closed loop"
          + (" (rendering fight.mp4)" if video else ""), file=sys.stderr)
    run = run_fight_folder(spec, int(args.seed), float(args.duration), load_config(), out,
                           model=model, video=video)
    m = run.metrics
    m["timing_s"] = {"train": round(t_train, 1), "total": round(time.perf_counter() - t0, 1)}
    write_json(out / "metrics.json", m)
    write_json(out / "config.json", {"command": "mimetic demo", "seed": int(args.seed),
                                     "duration_s": float(args.duration),
                                     "fight": to_dict(spec)})
    print(f"mimetic demo (seed {args.seed}): {m['attacks']} attacks, right replies "
          f"{m['right_reply_rate']:.0%}, reaction latency median "
          f"{m['reaction_latency_s']['median']:.2f} s, hits taken {m['hits_taken']}, counters "
          f"landed {m['counters_landed']}; fell: {m['fell']}, self-contacts "
          f"{m['self_contacts']}, min CoM margin {100 * m['min_com_margin_m']:.1f} cm; "
          f"{m['timing_s']['total']:.0f} s in all")
    print(f"run folder: {out.resolve()}")
    return 0
