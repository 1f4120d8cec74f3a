"""``mimetic run SCENARIO``: the command around :func:`mimetic_scenarios.runner.run_scenario`.

Writes ``runs/<name>-<seed>/`` (or ``--out``): ``metrics.json``, ``traces.png`` (CoM/CoP
margin, tilt, support phase, tracking error), ``config.yaml`` (the resolved controller
config), ``scenario.yaml`` (a copy), and on request ``--video`` an MP4. A scenario with a
``push_sweep`` block runs the push bisection instead and writes its table into metrics.json.
A scenario's ``expect:`` block is checked on the metrics (:mod:`mimetic_scenarios.expect`):
the command exits 1 and names every broken expectation, 0 otherwise.

``MUJOCO_GL`` must be set (``egl`` when a video is requested and nothing is set) before MuJoCo
is imported: the CLI does it before importing this module.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
from pathlib import Path
from typing import Any

import yaml
from mimetic_control.render import PassiveViewer, VideoRecorder
from mimetic_scenarios.build import controller_config, make_imitation
from mimetic_scenarios.expect import evaluate_expectations
from mimetic_scenarios.fight.session import fight_scenario_main
from mimetic_scenarios.imitation.video import GhostVideoRecorder
from mimetic_scenarios.runner import push_sweep, run_scenario
from mimetic_scenarios.schema import load_scenario, resolve_scenario_path

from mimetic.config import to_dict
from mimetic.outputs import write_json


def main(args: argparse.Namespace) -> int:
    """Entry point of ``mimetic run`` (see the module doc)."""
    if (args.video or getattr(args, "viewer", False)) and "MUJOCO_GL" not in os.environ:
        os.environ["MUJOCO_GL"] = "glfw" if args.viewer and not args.video else "egl"
    path = resolve_scenario_path(args.scenario)
    spec = load_scenario(path)
    cfg = controller_config(spec, path)
    out = Path(args.out) if args.out else Path("runs") / f"{spec.name}-{args.seed}"
    out.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(path, out / "scenario.yaml")
    (out / "config.yaml").write_text(yaml.safe_dump(to_dict(cfg), sort_keys=False),
                                     encoding="utf-8")
    write_json(out / "config_resolved.json", {"controller": to_dict(cfg),
                                              "scenario": to_dict(spec)})

    if spec.reference.kind == "fight":
        return fight_scenario_main(args, spec, cfg, out)
    if spec.push_sweep is not None:
        table = push_sweep(cfg, spec.push_sweep)
        metrics = {"scenario": spec.name, "push_sweep_max_impulse_Ns": table,
                   "push_duration_s": spec.push_sweep.duration}
        write_json(out / "metrics.json", metrics)
        if args.json_out:
            write_json(args.json_out, metrics)
        print(f"{'direction':<10} largest survived 0.1 s push [N s]")
        for k, v in table.items():
            print(f"{k:<10} {v:.3f}")
        return 0

    callbacks = []
    video = viewer = session = None
    if spec.reference.kind == "imitate":

        session = make_imitation(spec, args.seed, source=getattr(args, "source", None))
    if args.video and session is not None:

        video = GhostVideoRecorder(args.video, session.reference)  # person's ghost beside
        callbacks.append(video)
    elif args.video:

        video = VideoRecorder(args.video)
        callbacks.append(video)
    if args.viewer:

        viewer = PassiveViewer()
        callbacks.append(viewer)

    def frame(m: Any, d: Any) -> None:
        for cb in callbacks:
            cb(m, d)

    try:
        res = run_scenario(spec, args.seed, duration=args.duration, cfg=cfg,
                           scenario_path=path, frame_callback=frame if callbacks else None,
                           session=session)
    finally:
        if session is not None:
            session.close()
        if video is not None:
            video.close()
        if viewer is not None:
            viewer.close()
    m = res.metrics
    write_json(out / "metrics.json", m)
    res.recorder.plot(out / "traces.png")
    if session is not None:  # imitation_timeline.json / .png: recognised and performed
        res.imitation.write(out, title=f"{spec.name}: {session.source}")
    if args.json_out:
        write_json(args.json_out, m)
    keys = ("fell", "self_contacts", "joint_limit_violations", "nan_count", "qp_failures",
            "qp_failures_unrecovered", "min_com_margin_m", "max_tilt_deg",
            "max_swing_foot_height_m", "single_support_s", "rtf")
    print(json.dumps({k: m[k] for k in keys}, indent=None))
    if session is not None:
        print(json.dumps({k: m[k] for k in ("recognised_symbol", "performed")}))
    print(f"run folder: {out}", file=sys.stderr)
    broken = evaluate_expectations(spec, m)
    for msg in broken:
        print(f"mimetic: expectation broken: {msg}", file=sys.stderr)
    return 1 if broken else 0
