"""No command loses a file (mimetic.outputs and the commands that write).

Each case of issue 9's "Data lost" and "Tracebacks" lists: the exit code, the one-line message,
and that the file that was there before is byte-identical afterwards. Refusals come before
any work (no run folder is created); Ctrl-C leaves ``"status": "interrupted"`` and exit 130.
"""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mimetic_scenarios.schema import SCENARIO_DIR

from mimetic.cli import main
from mimetic.outputs import MARKER, atomic_path, check_output_file, write_json
from mimetic.symbols.space import ProtoSymbolSpace

BVH = """HIERARCHY
ROOT hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  End Site
  {
    OFFSET 0 10 0
  }
}
MOTION
Frames: 2
Frame Time: 0.033333
0 90 0 0 0 0
0 90 0 0 0 10
"""
USER = b"the user's own file: must survive\n"


def _cli(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str]:
    rc = main(argv)
    return rc, capsys.readouterr().err


def _line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("mimetic: error: ") and "Traceback" not in err, err
    return lines[0]


def _user_file(path: Path) -> Path:
    path.write_bytes(USER)
    return path


def _node(tmp_path: Path, kind: str) -> tuple[Path, int]:
    """A symlink (to a user file), a FIFO or a character device node; returns it and its mode."""
    p = tmp_path / f"node-{kind}"
    if kind == "symlink":
        p.symlink_to(_user_file(tmp_path / "target.txt"))
    elif kind == "fifo":
        os.mkfifo(p)
    else:
        try:
            os.mknod(p, stat.S_IFCHR | 0o600, os.makedev(1, 3))  # like /dev/null
        except (PermissionError, OSError) as exc:
            pytest.skip(f"cannot create a device node here: {exc}")
    return p, os.lstat(p).st_mode


# -- never over an input ------------------------------------------------------------------------

def test_retarget_out_is_the_input(tmp_path: Path, capsys) -> None:
    clip = tmp_path / "clip.bvh"
    clip.write_text(BVH)
    before = clip.read_bytes()
    hard = tmp_path / "hard.npz"
    os.link(clip, hard)
    for out in (clip, tmp_path / "sub" / ".." / "clip.bvh", hard):
        rc, err = _cli(capsys, ["retarget", str(clip), "--out", str(out), "--force"])
        assert rc == 2 and "is an input of this command" in _line(err), err
        assert clip.read_bytes() == before
    assert not (tmp_path / "sub").exists()


def test_run_json_is_the_scenario(tmp_path: Path, capsys) -> None:
    s = tmp_path / "S.yaml"
    s.write_bytes((SCENARIO_DIR / "stand.yaml").read_bytes())
    before = s.read_bytes()
    rc, err = _cli(capsys, ["run", str(s), "--json", str(s), "--out", str(tmp_path / "r"),
                            "--force"])
    assert rc == 2 and f"--json {s}: is an input of this command" in _line(err)
    assert s.read_bytes() == before and not (tmp_path / "r").exists()


def test_plot_out_is_the_space(tmp_path: Path, capsys) -> None:
    space = _user_file(tmp_path / "space.npz")
    rc, err = _cli(capsys, ["plot", "space", "--space", str(space), "--out", str(space)])
    assert rc == 2 and "is an input of this command" in _line(err)
    assert space.read_bytes() == USER


def test_plot_space_default_is_a_run_folder(tmp_path: Path, capsys, monkeypatch) -> None:
    rng = np.random.default_rng(2)
    data = {f"s{k}": [rng.normal(size=(20, 3)) + k for _ in range(3)] for k in range(3)}
    ProtoSymbolSpace.fit(data, dt=0.03, n_states=3).save(tmp_path / "sp.npz")
    monkeypatch.chdir(tmp_path)
    for _ in range(2):  # a rerun replaces the PNG of its own folder
        assert _cli(capsys, ["plot", "space", "--space", "sp.npz"])[0] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs", "sp.npz"]  # not in cwd
    assert (tmp_path / "runs" / "space-0" / "space.png").read_bytes()[:4] == b"\x89PNG"


# -- never a non-regular file -------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["symlink", "fifo", "device"])
def test_retarget_out_node_is_refused(tmp_path: Path, capsys, kind: str) -> None:
    node, mode = _node(tmp_path, kind)
    clip = tmp_path / "clip.bvh"
    clip.write_text(BVH)
    rc, err = _cli(capsys, ["retarget", str(clip), "--out", str(node), "--force"])
    line = _line(err)
    assert rc == 2 and "refusing to replace it" in line
    assert {"symlink": "symbolic link", "fifo": "FIFO", "device": "character device"}[kind] in line
    assert os.lstat(node).st_mode == mode  # the node itself, never replaced
    if kind == "symlink":
        assert (tmp_path / "target.txt").read_bytes() == USER


@pytest.mark.parametrize("kind", ["symlink", "fifo", "device"])
def test_run_json_node_is_refused(tmp_path: Path, capsys, kind: str) -> None:
    node, mode = _node(tmp_path, kind)
    rc, err = _cli(capsys, ["run", "stand", "--json", str(node), "--out",
                            str(tmp_path / "r"), "--force"])
    assert rc == 2 and "refusing to replace it" in _line(err)
    assert os.lstat(node).st_mode == mode and not (tmp_path / "r").exists()


# -- never an existing file or folder mimetic did not write, unless --force ---------------------

def test_existing_json_needs_force(tmp_path: Path, capsys) -> None:
    js = _user_file(tmp_path / "m.json")
    argv = ["run", "stand", "--duration", "0.2", "--json", str(js), "--out",
            str(tmp_path / "r")]
    rc, err = _cli(capsys, argv)
    assert rc == 2 and f"--json {js}: exists: pass --force" in _line(err)
    assert js.read_bytes() == USER and not (tmp_path / "r").exists()
    assert _cli(capsys, [*argv, "--force"])[0] == 0
    m = json.loads(js.read_text())
    assert m["status"] == "ok" and m == json.loads((tmp_path / "r" / "metrics.json").read_text())


def test_foreign_folder_needs_force_and_own_folder_reruns(tmp_path: Path, capsys) -> None:
    foreign = tmp_path / "mine"
    foreign.mkdir()
    note = _user_file(foreign / "notes.txt")
    for argv in (["run", "stand", "--out", str(foreign)],
                 ["demo", "--out", str(foreign), "--no-video"],
                 ["demo", "--symbols", "--out", str(foreign)]):
        rc, err = _cli(capsys, argv)
        assert rc == 2 and f"no {MARKER} in it): pass --force" in _line(err), argv
    assert note.read_bytes() == USER and sorted(foreign.iterdir()) == [note]

    run = tmp_path / "run"  # rerunning a run folder's own scenario.yaml into it (was:
    assert _cli(capsys, ["run", "stand", "--duration", "0.2", "--out", str(run)])[0] == 0
    own = run / "scenario.yaml"  # shutil.SameFileError)
    before = own.read_bytes()
    assert _cli(capsys, ["run", str(own), "--duration", "0.2", "--out", str(run)])[0] == 0
    assert own.read_bytes() == before
    assert json.loads((run / "metrics.json").read_text())["status"] == "ok"
    assert "metrics.json" in json.loads((run / MARKER).read_text())["files"]


def test_train_refuses_before_training(tmp_path: Path, capsys) -> None:
    folder = tmp_path / "notamodel"
    folder.mkdir()
    note = _user_file(folder / "notes.txt")
    t0 = time.perf_counter()
    rc, err = _cli(capsys, ["train", "--out", str(folder), "--overwrite"])
    assert rc == 2 and "refusing to replace it" in _line(err)
    assert time.perf_counter() - t0 < 60  # training takes minutes; the check is immediate
    assert note.read_bytes() == USER
    model = tmp_path / "model"  # a model folder holding its own training YAML
    model.mkdir()
    (model / "model.json").write_text("{}")
    cfg = model / "train.yaml"
    cfg.write_text("seed: 1\n")
    rc, err = _cli(capsys, ["train", str(cfg), "--out", str(model), "--overwrite"])
    assert rc == 2 and "holds the training config" in _line(err)
    assert cfg.read_text() == "seed: 1\n"


# -- write problems are found before the work, as one line --------------------------------------

def _read_only_folder(tmp_path: Path) -> Path:
    if os.geteuid() == 0:  # root writes anywhere chmod allows not; /sys is read-only
        if not Path("/sys").is_dir():
            pytest.skip("no read-only folder available to root")
        return Path("/sys")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    return ro


@pytest.mark.parametrize("case", ["folder", "under-file", "read-only"])
def test_write_problems_before_the_run(tmp_path: Path, capsys, case: str) -> None:
    plain = _user_file(tmp_path / "plain.txt")
    (tmp_path / "folder").mkdir()
    target = {"folder": tmp_path / "folder", "under-file": plain / "m.json",
              "read-only": _read_only_folder(tmp_path) / "mimetic-test" / "m.json"}[case]
    expected = {"folder": "is a folder: expected a file path",
                "under-file": f"{plain} is a file, not a folder: cannot write under it",
                "read-only": "cannot write into"}[case]
    for argv in (["run", "stand", "--duration", "30", "--out", str(tmp_path / "r")],
                 ["eval", "symbols", "--data", str(tmp_path)],
                 ["bench", "control"]):
        rc, err = _cli(capsys, [*argv, "--json", str(target)])
        assert rc == 2 and expected in _line(err), (argv, err)
    assert plain.read_bytes() == USER and not (tmp_path / "r").exists()


# -- Ctrl-C and failures: the run folder says so ------------------------------------------------

def test_ctrl_c_during_run(tmp_path: Path) -> None:
    out, js = tmp_path / "r", tmp_path / "m.json"
    proc = subprocess.Popen([sys.executable, "-m", "mimetic.cli", "run", "stand", "--duration",
                             "120", "--out", str(out), "--json", str(js)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            m = out / "metrics.json"
            if m.exists() and '"running"' in m.read_text():
                break
            time.sleep(0.1)
        time.sleep(1.5)  # inside the closed loop
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["mimetic: interrupted"], err
    for f in (out / "metrics.json", js):
        m = json.loads(f.read_text())
        assert m["status"] == "interrupted" and "Ctrl-C" in m["reason"], m
        assert m["scenario"] == "stand"
    assert not (out / "traces.png").exists()  # nothing half-done is presented as a result


def test_failure_is_recorded_in_the_run_folder(tmp_path: Path, capsys) -> None:
    out = tmp_path / "r"
    missing = tmp_path / "missing.bvh"
    rc, err = _cli(capsys, ["run", "imitate", "--source", str(missing), "--out", str(out)])
    assert rc == 2 and str(missing) in _line(err)
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "failed" and str(missing) in m["reason"]


def test_eval_failure_is_recorded_in_its_json(tmp_path: Path, capsys) -> None:
    js = tmp_path / "eval.json"
    rc, err = _cli(capsys, ["eval", "symbols", "--data", str(tmp_path / "nothing"), "--json",
                            str(js)])
    assert rc == 2 and _line(err)
    m = json.loads(js.read_text())
    assert m["status"] == "failed" and m["command"] == "mimetic eval symbols"
    assert "nothing" in m["reason"]


# -- atomic writes ------------------------------------------------------------------------------

def test_old_file_survives_a_failed_write(tmp_path: Path) -> None:
    p = _user_file(tmp_path / "m.json")
    with pytest.raises(TypeError):
        write_json(p, {"x": object()})  # not JSON: fails half-way
    with pytest.raises(KeyboardInterrupt), atomic_path(p) as tmp:
        tmp.write_bytes(b"half")
        raise KeyboardInterrupt
    assert p.read_bytes() == USER and sorted(tmp_path.iterdir()) == [p]  # no temp file left
    write_json(tmp_path / "new.json", {"a": 1})
    mask = os.umask(0o022)
    os.umask(mask)
    assert stat.S_IMODE(os.stat(tmp_path / "new.json").st_mode) == 0o666 & ~mask
    p.chmod(0o640)
    write_json(p, {"a": 2})
    assert stat.S_IMODE(os.stat(p).st_mode) == 0o640 and json.loads(p.read_text()) == {"a": 2}


# -- the video: MUJOCO_GL set before any range check imports MuJoCo; a rerun replaces it ------

PROBE = ("import os; os.environ['MUJOCO_GL'] = 'egl'; import mujoco; "
         "mujoco.Renderer(mujoco.MjModel.from_xml_string('<mujoco/>'), 16, 16)")


def test_video_with_checked_duration(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    probe = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                           text=True, timeout=120)
    if probe.returncode != 0:
        pytest.skip(f"offscreen rendering unavailable: {probe.stderr.strip()[-300:]}")
    out = tmp_path / "r"
    argv = [sys.executable, "-m", "mimetic.cli", "run", "stand", "--duration", "0.3", "--out",
            str(out), "--video", str(out / "v.mp4")]
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (out / "v.mp4").stat().st_size > 1000
    assert "v.mp4" in json.loads((out / MARKER).read_text())["files"]
    check_output_file(out / "v.mp4", option="--video")  # a rerun may replace it: no --force
