"""``mimetic stream serve`` / ``receive`` as real subprocesses over loopback UDP."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mimetic.cli import main
from mimetic.errors import DataFormatError
from mimetic.mocap.skeleton import SkeletonMotion
from mimetic.stream.cli import load_stream_motion
from mimetic.stream.receiver import StreamReceiver
from mimetic.stream.sender import StreamSender
from mimetic.stream.skeleton_npz import load_skeleton_npz, save_skeleton_npz

ROOT = Path(__file__).resolve().parents[1]


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _motion(n_frames: int = 60, fps: float = 100.0) -> SkeletonMotion:
    rng = np.random.default_rng(3)
    pos = rng.normal(size=(n_frames, 7, 3))
    pos[min(5, n_frames - 1), 2] = np.nan
    return SkeletonMotion(joint_names=("head", "neck", "torso", "pelvis", "l_wrist",
                                       "r_wrist", "l_ankle"), positions=pos, fps=fps)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_skeleton_npz_round_trip(tmp_path: Path) -> None:
    m = _motion()
    path = tmp_path / "clip.npz"
    save_skeleton_npz(path, m)
    back = load_stream_motion(path)
    assert back.joint_names == m.joint_names and back.fps == m.fps
    np.testing.assert_array_equal(back.valid, m.valid)
    np.testing.assert_array_equal(np.isnan(back.positions), np.isnan(m.positions))
    np.testing.assert_allclose(back.positions[m.valid], m.positions[m.valid])
    np.savez(tmp_path / "other.npz", q=np.zeros((3, 20)))
    with pytest.raises(DataFormatError):
        load_skeleton_npz(tmp_path / "other.npz")


def test_serve_subprocess_received_in_process(tmp_path: Path) -> None:
    m = _motion(60, fps=100.0)
    path = tmp_path / "clip.npz"
    save_skeleton_npz(path, m)
    with StreamReceiver(0) as rx:
        proc = subprocess.run(
            [sys.executable, "-m", "mimetic.cli", "stream", "serve", str(path),
             "--port", str(rx.port)],
            capture_output=True, text=True, timeout=60, env=_env(),
        )
        assert proc.returncode == 0, proc.stderr
        assert rx.wait_for(lambda s: s["bye_received"] >= 1, 10.0)
        stats = rx.stats()
        last = rx.latest()
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith(f"serving {path}: 1 person(s), 7 joints, 60 frames at 100 Hz")
    assert "sent 60 frames" in proc.stdout
    summary = json.loads(lines[-1])["summary"]
    assert summary["frames_sent"] == 60 and summary["session"] == stats["session"]
    assert stats["frames_accepted"] == 60 and stats["lost"] == 0
    assert stats["rejected_total"] == 0 and stats["hello_received"] >= 1
    assert last.seq == 59 and last.frame_index == 59 and last.joint_names == m.joint_names
    np.testing.assert_allclose(last.positions, m.positions[59], atol=1e-6)
    assert stats["latency_ms"]["max"] < 1000.0


def test_receive_subprocess_prints_json_summary() -> None:
    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "mimetic.cli", "stream", "receive", "--port", str(port),
         "--seconds", "20", "--until-bye"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(),
    )
    try:
        first = proc.stdout.readline()  # printed once the socket is bound
        assert first.startswith(f"listening on udp://127.0.0.1:{port}"), proc.stderr.read()
        with StreamSender(_motion(40, fps=200.0), port=port, session=77) as tx:
            tx.run()
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    result = json.loads(out.strip().splitlines()[-1])
    assert result["frames_accepted"] == 40 and result["lost"] == 0
    assert result["session"] == 77 and result["bye_received"] == 1
    assert result["seconds"] < 20  # stopped at the BYE, not at --seconds


def test_cli_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stream", "serve", str(tmp_path / "missing.npz")]) == 2
    assert "no such file" in capsys.readouterr().err
    path = tmp_path / "clip.npz"
    save_skeleton_npz(path, _motion(5))
    assert main(["stream", "serve", str(path), "--host", "8.8.8.8"]) == 2
    assert "loopback" in capsys.readouterr().err


def test_serve_in_process_with_rate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "clip.npz"
    save_skeleton_npz(path, _motion(20, fps=100.0))
    with StreamReceiver(0) as rx:
        t0 = time.monotonic()
        assert main(["stream", "serve", str(path), "--port", str(rx.port),
                     "--rate", "200"]) == 0
        assert time.monotonic() - t0 >= 0.19  # paced: 40 ticks at 200 Hz take ~0.2 s
        assert rx.wait_for(lambda s: s["bye_received"] >= 1, 10.0)
        frames = rx.drain()
    assert [f.frame_index for f in frames] == [k // 2 for k in range(40)]
    assert "at 200 Hz" in capsys.readouterr().out


BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 10 0
    }
  }
}
MOTION
Frames: 12
Frame Time: 0.01
""" + "".join(f"{i} 90 0 0 0 0 0 {5 * i} 0\n" for i in range(12))


def test_serve_bvh_through_load_motion(tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "clip.bvh"
    path.write_text(BVH)
    motion = load_stream_motion(path)  # mimetic.mocap.registry.load_motion
    with StreamReceiver(0) as rx:
        assert main(["stream", "serve", str(path), "--port", str(rx.port)]) == 0
        assert rx.wait_for(lambda s: s["bye_received"] >= 1, 10.0)
        frames = rx.drain()
    assert len(frames) == 12 and frames[-1].joint_names == motion.joint_names
    np.testing.assert_allclose(frames[-1].positions, motion.positions[-1], atol=1e-6)
    assert "12 frames at 100 Hz" in capsys.readouterr().out


def test_serve_loop_interrupted_sends_bye(tmp_path: Path) -> None:
    import signal

    path = tmp_path / "clip.npz"
    save_skeleton_npz(path, _motion(10, fps=200.0))
    with StreamReceiver(0) as rx:
        proc = subprocess.Popen(
            [sys.executable, "-m", "mimetic.cli", "stream", "serve", str(path), "--port",
             str(rx.port), "--loop"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(),
        )
        try:
            assert rx.wait_for(lambda s: s["frames_accepted"] >= 30, 30.0), proc.stderr
            proc.send_signal(signal.SIGINT)
            out, err = proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        assert proc.returncode == 130, err
        assert rx.wait_for(lambda s: s["bye_received"] >= 1, 10.0)
        stats = rx.stats()
        frames = rx.drain()
    assert stats["bye_received"] == 1
    assert json.loads(out.strip().splitlines()[-1])["summary"]["interrupted"] is True
    # looping: frame_index cycles 0..9 while seq keeps increasing
    assert [f.frame_index for f in frames[:25]] == [k % 10 for k in range(25)]
    assert stats["lost"] == 0 and stats["frames_accepted"] == len(frames)


def test_signed_serve_to_keyed_receive(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                       monkeypatch: pytest.MonkeyPatch) -> None:
    for var in ("MIMETIC_STREAM_KEY", "MIMETIC_STREAM_KEY_FILE"):
        monkeypatch.delenv(var, raising=False)
    key = tmp_path / "stream.key"
    assert main(["stream", "keygen", "--out", str(key)]) == 0
    assert f"wrote a new 256-bit stream key to {key}" in capsys.readouterr().out
    assert main(["stream", "keygen", "--out", str(key)]) == 2  # never over an existing file
    err = capsys.readouterr().err.strip()
    assert err == (f"mimetic: error: {key}: exists: a key file is never overwritten (remove "
                   "it first)")
    clip = tmp_path / "clip.npz"
    save_skeleton_npz(clip, _motion(40, fps=200.0))
    env = {k: v for k, v in _env().items() if not k.startswith("MIMETIC_STREAM_KEY")}
    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "mimetic.cli", "stream", "receive", "--port", str(port),
         "--seconds", "30", "--until-bye", "--key-file", str(key)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )
    try:
        first = proc.stdout.readline()
        assert first.strip().endswith("signed packets only"), proc.stderr.read()
        # an unsigned sender first: dropped, its BYE too (so the receiver keeps listening)
        assert main(["stream", "serve", str(clip), "--port", str(port)]) == 0
        plain = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["summary"]
        assert main(["stream", "serve", str(clip), "--port", str(port),
                     "--key-file", str(key)]) == 0
        out = capsys.readouterr().out
        assert "bytes a frame, signed (HMAC-SHA256)" in out
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    lines = out.strip().splitlines()
    result = json.loads(lines[-1])
    assert result["frames_accepted"] == 40 and result["bye_received"] == 1
    assert result["rejected"] == {"unsigned": plain["packets_sent"]}
    assert f"unsigned={plain['packets_sent']}  bad_sig=0  replayed=0" in lines[-2]
