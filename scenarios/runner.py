"""``mimetic run SCENARIO`` -- run a scenario YAML in the MuJoCo closed loop.

Writes ``runs/<name>-<seed>/`` (or ``--out``): ``metrics.json``, ``traces.png`` (CoM/CoP
margin, tilt, support phase, tracking error), ``config.yaml`` (the resolved controller
config), ``scenario.yaml`` (a copy), and on request ``--video`` an MP4. A scenario with a
``push_sweep`` block runs the push bisection instead (:func:`push_sweep`) and writes its
table into metrics.json.

This module imports nothing heavy at import time: ``MUJOCO_GL`` must be set (``egl`` when a
video is requested and nothing is set) before MuJoCo is imported.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mimetic_control.loop import NAMED_DIRECTIONS, Push, run_closed_loop
from mimetic_control.metrics import write_json
from mimetic_control.reference import ConstantReference
from mimetic_control.render import PassiveViewer, VideoRecorder
from mimetic_robot import model as robot_model
from mimetic_scenarios.build import controller_config, make_imitation, make_pushes, make_reference
from mimetic_scenarios.fight.run import run_fight
from mimetic_scenarios.fight.session import fight_scenario_main
from mimetic_scenarios.imitation.video import GhostVideoRecorder
from mimetic_scenarios.schema import load_scenario, resolve_scenario_path

from mimetic.config import to_dict

if TYPE_CHECKING:
    from mimetic_control.config import ControllerConfig
    from mimetic_control.loop import RunResult
    from mimetic_scenarios.schema import PushSweepSpec, ScenarioSpec


def run_scenario(spec: ScenarioSpec, seed: int, *, duration: float | None = None,
                 cfg: ControllerConfig | None = None, scenario_path: Path | None = None,
                 frame_callback: Any = None, session: Any = None) -> RunResult:
    """Run one scenario headless (or with a frame callback); returns the loop's result.

    An ``imitate`` scenario uses ``session`` (:func:`mimetic_scenarios.build.make_imitation`;
    built and closed here if None); its metrics gain ``recognised_symbol``, ``performed`` and
    ``imitation`` (the summary), and ``res.imitation`` is the reference (timeline).
    """

    cfg = controller_config(spec, scenario_path) if cfg is None else cfg
    if spec.reference.kind == "fight" and spec.fight is not None:
        res = run_fight(spec.fight, seed, spec.duration_s if duration is None else duration,
                        cfg, frame_callback=frame_callback).result
        res.metrics.update(scenario=spec.name, seed=int(seed))
        return res
    own = None
    dur = spec.duration_s
    if spec.reference.kind == "imitate":
        if session is None:

            session = own = make_imitation(spec, seed)
        ref = session.reference
        if session.duration is not None and spec.imitate is not None:
            dur = min(dur, session.duration + spec.imitate.tail_s)
    else:
        ref = make_reference(spec.reference, seed)
    dur = dur if duration is None else float(duration)
    try:
        res = run_closed_loop(cfg, ref, dur, pushes=make_pushes(spec),
                              frame_callback=frame_callback)
    finally:
        if own is not None:
            own.close()
    if session is not None:
        summary = ref.summary()
        res.metrics["recognised_symbol"] = summary["recognised_symbol"]
        res.metrics["performed"] = summary["performed"]
        res.metrics["imitation"] = {"source": session.source, **summary}
        res.imitation = ref  # type: ignore[attr-defined]
    res.metrics["scenario"] = spec.name
    res.metrics["seed"] = int(seed)
    res.metrics["pattern_switches"] = int(getattr(ref, "switches", 0))
    return res


def survives_push(cfg: ControllerConfig, direction: tuple[float, float, float],
                  impulse: float, *, push_time: float = 1.0, duration: float = 0.1,
                  settle_s: float = 2.0) -> bool:
    """True if the standing robot survives one trunk push (no fall within ``settle_s``)."""

    push = Push(time=push_time, direction=direction, impulse=impulse, duration=duration)
    res = run_closed_loop(cfg, ConstantReference(robot_model.STAND_POSE),
                          push_time + duration + settle_s, pushes=[push])
    return not res.metrics["fell"]


def push_sweep(cfg: ControllerConfig, sweep: PushSweepSpec) -> dict[str, float]:
    """Largest survived impulse [N s] per direction, by bisection in [0, max_impulse]."""

    out = {}
    for name in sweep.directions:
        d = NAMED_DIRECTIONS[name]
        kw = {"push_time": sweep.push_time, "duration": sweep.duration,
              "settle_s": sweep.settle_s}
        lo, hi = 0.0, sweep.max_impulse
        if survives_push(cfg, d, hi, **kw):
            out[name] = hi
            continue
        while hi - lo > sweep.tolerance:
            mid = 0.5 * (lo + hi)
            if survives_push(cfg, d, mid, **kw):
                lo = mid
            else:
                hi = mid
        out[name] = lo
    return out


def main(args: argparse.Namespace) -> int:
    """Entry point of ``mimetic run`` (see the module doc)."""
    if (args.video or getattr(args, "viewer", False)) and "MUJOCO_GL" not in os.environ:
        os.environ["MUJOCO_GL"] = "glfw" if args.viewer and not args.video else "egl"
    import yaml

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
    return 0
