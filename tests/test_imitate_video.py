"""Closed-loop imitation video with the person's ghost: rendered offscreen, physics untouched."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent('''
    import json, sys
    import numpy as np
    from mimetic_control.config import load_config
    from mimetic_control.loop import run_closed_loop
    from mimetic_robot.model import STAND_POSE
    from mimetic_robot.motions import sample_demonstration
    from mimetic_scenarios.imitation import (FileFeed, ImitationConfig, ImitationReference,
                                   robot_skeleton_motion, train_imitation_space)
    from mimetic_scenarios.imitation.video import GhostVideoRecorder

    space = train_imitation_space(ImitationConfig())
    hold = np.repeat(STAND_POSE[None], 10, axis=0)
    q = np.concatenate([hold, sample_demonstration("punch_left", np.random.default_rng(1)).q])
    motion = robot_skeleton_motion(q, 0.03)

    def run(video):
        ref = ImitationReference(space, FileFeed.from_motion(motion, 0.03), ImitationConfig())
        seen = {}
        rec = GhostVideoRecorder(sys.argv[1], ref, width=320, height=240) if video else None
        def cb(m, d):
            seen["ghost_in_physics"] = any(m.body(i).name.startswith("ghost")
                                           for i in range(m.nbody))
            rec(m, d)
        res = run_closed_loop(load_config(), ref, 1.5, frame_callback=cb if video else None)
        out = {k: v for k, v in res.metrics.items() if k not in ("rtf", "wbc_solve_ms",
                                                                "wall_s", "loop_ms")}
        if rec is not None:
            dd, md = rec._data, rec._model
            g = dd.mocap_pos[md.body("ghost_p13").mocapid[0]]
            out["ghost_hips"] = [float(x) for x in g]
            out["frames"] = rec.frames
            out["ghost_contype"] = [int(md.geom_contype[i]) | int(md.geom_conaffinity[i])
                                    for i in range(md.ngeom) if md.body(
                                        int(md.geom_bodyid[i])).name.startswith("ghost")]
            rec.close()
        out["seen"] = seen
        return out

    print(json.dumps({"with": run(True), "without": run(False)}, default=str))
''')


def test_ghost_video_renders_and_does_not_touch_physics(tmp_path) -> None:
    out = tmp_path / "imitate.mp4"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(out)], env=env,
                          capture_output=True, text=True, timeout=300)
    if proc.returncode != 0 and any(k in proc.stderr.lower() for k in ("egl", "opengl", "gl ")):
        pytest.skip(f"offscreen rendering unavailable: {proc.stderr.strip()[-300:]}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    w, wo = r["with"], r["without"]
    assert w["frames"] >= 40 and out.stat().st_size > 1000
    assert w["seen"] == {"ghost_in_physics": False}
    assert w["ghost_contype"] and not any(w["ghost_contype"])
    assert 0.3 < w["ghost_hips"][1] < 0.7  # beside the robot, 0.5 m to its left
    strip = {k: v for k, v in w.items() if k in wo and k != "seen"}
    assert strip == {k: wo[k] for k in strip}  # identical physics with and without video
