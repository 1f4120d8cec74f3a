"""Fight video and figures: a short fight rendered with the person's ghost, the timeline and
the three spaces written as PNGs.

The fight runs in a subprocess so that ``MUJOCO_GL=egl`` is set before MuJoCo is imported; the
test is skipped when offscreen rendering is impossible. The ghost is switched off for the first
frames (``person_points`` returns None), so one run shows the pixel difference it makes.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent('''
    import json, sys
    from pathlib import Path
    import numpy as np
    import imageio.v2 as imageio
    from mimetic_control.config import load_config
    from mimetic_scenarios.fight.config import FightSpec
    from mimetic_scenarios.fight.plots import plot_fight_spaces, plot_fight_timeline
    from mimetic_scenarios.fight.run import run_fight
    from mimetic_scenarios.fight.training import FightTrainingConfig, train_fight_model
    from mimetic_scenarios.fight.video import FightVideoRecorder

    out = Path(sys.argv[1])
    spec = FightSpec(training=FightTrainingConfig(n_fights=1, fight_s=20, n_robot_demos=3,
                                                  n_person_demos=3, n_iter=5))
    model = train_fight_model(spec.training)
    held = {}
    NO_GHOST = 8  # frames without the ghost

    def points():
        pts = held["points"]
        return None if len(pts) <= NO_GHOST else pts[-1]

    def status():
        log = held["ref"].log
        return f"person: {model.person_space.names[log.person_best[-1]]}" if log.t else "start"

    rec = FightVideoRecorder(out / "fight.mp4", points, status=status, width=320, height=240)
    run = run_fight(spec, 4, 2.0, load_config(), model=model, frame_callback=rec,
                    on_start=lambda ref, pts: held.update(ref=ref, points=pts))
    before = {"final": (out / "fight.mp4").exists(), "tmp": rec._tmp.exists()}
    rec.close()
    frames = np.stack([fr for fr in imageio.get_reader(str(out / "fight.mp4"))])
    f = frames.astype(int)
    r, g, b = f[..., 0], f[..., 1], f[..., 2]
    ghost = (r > 170) & (r - b > 90) & (g > 50) & (g < 190) & (r - g > 40)
    per_frame = ghost.reshape(len(f), -1).sum(axis=1)
    cols = np.nonzero(ghost[NO_GHOST + 2:])[2]  # image columns of the ghost's pixels
    log = run.reference.log.arrays()
    tl = plot_fight_timeline(log, run.metrics["per_attack"], model,
                             run.reference.player.history, out / "fight_timeline.png",
                             hits=run.hits)
    spaces = plot_fight_spaces(model, log, out)
    pngs = {p.name: list(imageio.imread(p).shape) for p in [tl, *spaces]}
    print(json.dumps({
        "frames": rec.frames, "decoded": int(len(frames)), "shape": list(frames.shape[1:]),
        "points": len(run.person_points), "before_close": before,
        "tmp_after": rec._tmp.exists(), "std": float(frames.std(axis=(1, 2, 3)).min()),
        "ghost_off": int(per_frame[:NO_GHOST - 1].max()),
        "ghost_on": int(np.median(per_frame[NO_GHOST + 2:])),
        "ghost_x": float(cols.mean() / frames.shape[2]) if cols.size else None,
        "band": float(frames[:, :8].mean()), "below": float(frames[:, 30:60].mean()),
        "ms": 1000 * rec.render_s / max(rec.frames, 1), "pngs": pngs}))
''')


def test_fight_video_and_plots(tmp_path) -> None:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path)], env=env,
                          capture_output=True, text=True, timeout=300)
    if proc.returncode != 0 and any(k in proc.stderr.lower() for k in ("egl", "opengl", "gl ")):
        pytest.skip(f"offscreen rendering unavailable: {proc.stderr.strip()[-300:]}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    # one frame per frame callback, 30 fps over 2 s, all of them in the MP4
    assert r["frames"] == r["points"] == r["decoded"]
    assert 58 <= r["frames"] <= 62
    assert r["shape"] == [240, 320, 3]
    # atomic: a temporary file until close, then the MP4 in place
    assert r["before_close"] == {"final": False, "tmp": True} and not r["tmp_after"]
    assert r["std"] > 10.0  # no blank frame
    # the ghost: no ghost colour while it is off, plenty when on, right of the robot (+x)
    assert r["ghost_off"] < 20 and r["ghost_on"] > 300
    assert r["ghost_x"] is not None and r["ghost_x"] > 0.52  # right of the middle
    assert r["band"] < r["below"] - 30  # the status band is drawn (dark over the sky)
    assert set(r["pngs"]) == {"fight_timeline.png", "person_space.png", "robot_space.png",
                              "meta_space.png"}
    assert all(s[0] > 300 and s[1] > 600 for s in r["pngs"].values())
