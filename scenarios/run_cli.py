"""``mimetic run SCENARIO``: the command around :func:`mimetic_scenarios.runner.run_scenario`.

Writes ``runs/<name>-<seed>/`` (or ``--out``): ``metrics.json``, ``traces.png`` (CoM/CoP
margin, tilt, support phase, tracking error), ``config.yaml`` (the resolved controller
config), ``scenario.yaml`` (a copy), and on request ``--video`` an MP4. A scenario with a
``push_sweep`` block runs the push bisection instead and writes its table into metrics.json.
A scenario's ``expect:`` block is checked on the metrics (:mod:`mimetic_scenarios.expect`):
the command exits 1 and names every broken expectation, 0 otherwise.

Outputs (:mod:`mimetic.outputs`): before the simulation starts, the run folder, ``--json`` and
``--video`` are checked (never an input -- the scenario, its controller YAML, the person's
file --, never a symlink or a device, an existing folder only if mimetic wrote it or with
``--force``) and the folder gets its marker. ``metrics.json`` says ``"status": "running"``
while the run goes, then ``"ok"``, or ``"interrupted"`` / ``"failed"`` with the reason (also in
``--json``); the other files are written atomically, so a failure leaves the old ones. Rerunning
a run folder's own ``scenario.yaml`` into that folder keeps it (it is the same file).

``MUJOCO_GL`` must be set (``egl`` when a video is requested and nothing is set) before MuJoCo
is imported: the CLI does it before importing this module.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import yaml
from mimetic_control.config import packaged_config
from mimetic_control.render import PassiveViewer, VideoRecorder
from mimetic_scenarios.build import controller_config, make_imitation
from mimetic_scenarios.expect import evaluate_expectations
from mimetic_scenarios.fight.session import FIGHT_FILES, close_video, fight_scenario_main
from mimetic_scenarios.imitation.video import GhostVideoRecorder
from mimetic_scenarios.runner import push_sweep_seeds, push_table_text, run_scenario
from mimetic_scenarios.schema import ScenarioSpec, load_scenario, resolve_scenario_path

from mimetic.config import to_dict
from mimetic.outputs import (
    atomic_write_bytes,
    atomic_write_text,
    check_output_file,
    check_output_folder,
    mark_folder,
    record_status,
    same_file,
    staged_files,
    write_json,
)
from mimetic.paths import data_root
from mimetic.progress import progress

__all__ = ["main", "RUN_FILES", "run_inputs"]

#: files every run folder gets (plus FIGHT_FILES or the imitation timeline by kind)
RUN_FILES = ("scenario.yaml", "config.yaml", "config_resolved.json", "metrics.json",
             "traces.png")
IMITATION_FILES = ("imitation_timeline.json", "imitation_timeline.png")


def run_inputs(spec: ScenarioSpec, path: Path, source: str | None) -> list[Path]:
    """The files a run of ``spec`` (from ``path``) reads: the scenario, its controller YAML,
    the person's motion file, the fight's model folder."""
    inputs = [path]
    if spec.controller != "default":
        c = packaged_config(spec.controller) or Path(spec.controller)
        inputs.append(c if c.is_absolute() else path.parent / c)
    person = source if source is not None else (spec.imitate.source if spec.imitate else "")
    if person and not person.startswith("udp:"):
        inputs += [Path(person), data_root() / person]
    if spec.fight is not None and spec.fight.model:
        inputs.append(Path(spec.fight.model))
    return inputs


def _check_outputs(args: argparse.Namespace, spec: ScenarioSpec, path: Path,
                   out: Path) -> list[str]:
    """Check the run folder, ``--json`` and ``--video`` (module doc); returns the file names
    the run writes into the folder."""
    force = bool(getattr(args, "force", False))
    inputs = run_inputs(spec, path, getattr(args, "source", None))
    files = list(RUN_FILES)
    if spec.reference.kind == "fight":
        files += [f for f in FIGHT_FILES if f not in files]
    elif spec.reference.kind == "imitate":
        files += list(IMITATION_FILES)
    own_copy = same_file(path, out / "scenario.yaml")  # rerun of a run folder's scenario
    checked = [f for f in files if not (own_copy and f == "scenario.yaml")]
    check_output_folder(out, files=checked, inputs=inputs, force=force)
    others = [out / f for f in files if f != "metrics.json"]
    extra = []
    for value, option, clash in ((args.json_out, "--json", others),
                                 (args.video, "--video", [out / f for f in files])):
        if not value:
            continue
        check_output_file(value, option=option, inputs=[*inputs, *clash], force=force)
        if same_file(Path(value).parent, out):
            extra.append(Path(value).name)
    return files + extra


def main(args: argparse.Namespace) -> int:
    """Entry point of ``mimetic run`` (see the module doc)."""
    if (args.video or getattr(args, "viewer", False)) and "MUJOCO_GL" not in os.environ:
        os.environ["MUJOCO_GL"] = "glfw" if args.viewer and not args.video else "egl"
    path = resolve_scenario_path(args.scenario)
    spec = load_scenario(path)
    cfg = controller_config(spec, path)
    out = Path(args.out) if args.out else Path("runs") / f"{spec.name}-{args.seed}"
    files = _check_outputs(args, spec, path, out)
    mark_folder(out, "mimetic run", files)
    info = {"command": "mimetic run", "scenario": spec.name, "seed": int(args.seed),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    write_json(out / "metrics.json", {**info, "status": "running"})
    if not same_file(path, out / "scenario.yaml"):
        atomic_write_bytes(out / "scenario.yaml", path.read_bytes())
    atomic_write_text(out / "config.yaml", yaml.safe_dump(to_dict(cfg), sort_keys=False))
    write_json(out / "config_resolved.json", {"controller": to_dict(cfg),
                                              "scenario": to_dict(spec)})
    with record_status([out / "metrics.json", args.json_out], info):
        if spec.reference.kind == "fight":
            code = fight_scenario_main(args, spec, cfg, out)
            metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
            return code or _verdict(spec, metrics)
        if spec.push_sweep is not None:
            return _push_sweep(args, spec, cfg, out)
        return _closed_loop(args, spec, cfg, path, out)


def _push_sweep(args: argparse.Namespace, spec: ScenarioSpec, cfg: Any, out: Path) -> int:
    sweep = spec.push_sweep
    res = push_sweep_seeds(cfg, sweep)
    # the limit every seed survived; with one seed, that seed's table
    metrics = {"scenario": spec.name, "push_sweep_max_impulse_Ns": res["min"],
               "push_sweep_seeds": list(sweep.seeds),
               "push_sweep_median_Ns": res["median"], "push_sweep_max_Ns": res["max"],
               "push_sweep_by_seed": {str(k): v for k, v in res["by_seed"].items()},
               "push_duration_s": sweep.duration, "status": "ok"}
    write_json(out / "metrics.json", metrics)
    if args.json_out:
        write_json(args.json_out, metrics)
    n = len(sweep.seeds)
    print(push_table_text(res["min"], sweep.duration)
          + ("" if n == 1 else f" -- the smallest over {n} seeds"))
    if n > 1:
        print(push_table_text(res["median"], sweep.duration) + f" -- the median over {n} seeds")
    return 0


def _closed_loop(args: argparse.Namespace, spec: ScenarioSpec, cfg: Any, path: Path,
                 out: Path) -> int:
    callbacks = []
    video = viewer = session = None
    if spec.reference.kind == "imitate":
        session = make_imitation(spec, args.seed, source=getattr(args, "source", None),
                                 connect_s=getattr(args, "connect_s", None))
    if args.video and session is not None:
        video = GhostVideoRecorder(args.video, session.reference)  # person's ghost beside
        callbacks.append(video)
    elif args.video:
        video = VideoRecorder(args.video)
        callbacks.append(video)
    if args.viewer:
        viewer = PassiveViewer()
        callbacks.append(viewer)

    total = spec.duration_s if args.duration is None else float(args.duration)
    bar = progress(total=round(total, 2), desc=f"{spec.name}: simulated",
                   unit="s", bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s [{elapsed}]")
    shown = [0.0]

    def frame(m: Any, d: Any) -> None:
        for cb in callbacks:
            cb(m, d)
        bar.update(round(float(d.time) - shown[0], 3))  # simulated time since the last frame
        shown[0] = float(d.time)

    ok = False
    try:
        res = run_scenario(spec, args.seed, duration=args.duration, cfg=cfg,
                           scenario_path=path,
                           frame_callback=frame if callbacks or not bar.disable else None,
                           session=session)
        ok = True
    finally:
        bar.close()
        if session is not None:
            session.close()
        close_video(video, keep=ok)
        if viewer is not None:
            viewer.close()
    m = {**res.metrics, "status": "ok"}
    with staged_files(out) as stage:
        res.recorder.plot(stage / "traces.png", title=f"{spec.name}, seed {args.seed}")
        if session is not None:  # imitation_timeline.json / .png: recognised and performed
            res.imitation.write(stage, title=f"{spec.name}: {session.source}")
    write_json(out / "metrics.json", m)  # last: "ok" once everything else is in place
    if args.json_out:
        write_json(args.json_out, m)
    keys = ("fell", "self_contacts", "joint_limit_violations", "nan_count", "qp_failures",
            "qp_failures_unrecovered", "min_com_margin_m", "max_tilt_deg",
            "max_swing_foot_height_m", "single_support_s", "rtf")
    print(json.dumps({k: m[k] for k in keys}, indent=None))
    if session is not None:
        print(json.dumps({k: m[k] for k in ("recognised_symbol", "performed")}))
    print(f"run folder: {out}", file=sys.stderr)
    return _verdict(spec, m)


def _verdict(spec: ScenarioSpec, metrics: dict[str, Any]) -> int:
    """Exit code of a run: 1 (each broken expectation named on stderr) or 0."""
    broken = evaluate_expectations(spec, metrics)
    for msg in broken:
        print(f"mimetic: expectation broken: {msg}", file=sys.stderr)
    return 1 if broken else 0
