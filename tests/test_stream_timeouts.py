"""``udp:`` person sources that never send or stop sending: a clear error and exit 2 within
``connect_s``, a stream that stops mid-run ends after ``stop_s`` and is counted; and the
``mimetic stream receive`` / non-loopback command-line checks (one line, exit 2)."""

from __future__ import annotations

import argparse
import io
import json
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from mimetic_control.config import load_config
from mimetic_robot.model import STAND_POSE
from mimetic_scenarios.fight.config import FightSpec
from mimetic_scenarios.fight.run import _feed_person, run_fight
from mimetic_scenarios.fight.training import FightTrainingConfig, train_fight_model
from mimetic_scenarios.imitation import StreamFeed, robot_skeleton_motion

from mimetic.cli import main
from mimetic.errors import ConfigError, DataFormatError
from mimetic.mocap.skeleton import SkeletonMotion
from mimetic.stream import StreamReceiver, StreamSender
from mimetic.stream.auth import KEY_ENV, KEY_FILE_ENV
from mimetic.stream.cli import receive_main
from mimetic.stream.source import StreamConnectError, wait_for_sender

DT = 0.03
KEY = "s" * 20 + "-test-key"


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _listening(port: int) -> bool:
    """A UDP socket is bound to ``port`` (read from /proc/net/udp: no probe bind that could
    race the receiver's own)."""
    rows = Path("/proc/net/udp").read_text().splitlines()[1:]
    return any(int(r.split()[1].split(":")[1], 16) == port for r in rows)


def _person(seconds: float) -> object:
    q = np.repeat(np.asarray(STAND_POSE, dtype=float)[None], int(round(seconds / DT)), axis=0)
    return robot_skeleton_motion(q, DT)


def _sender_thread(port: int, seconds: float, *, bye: bool) -> tuple[threading.Thread, dict]:
    """Streams ``seconds`` of a standing person to ``port`` once it is listening."""
    out: dict = {}

    def run() -> None:
        deadline = time.monotonic() + 120.0
        while not _listening(port) and time.monotonic() < deadline:
            time.sleep(0.02)
        with StreamSender(_person(seconds), port=port, rng=np.random.default_rng(1)) as tx:
            out["summary"] = tx.run(send_bye=bye)
        out["stopped"] = time.monotonic()

    th = threading.Thread(target=run, daemon=True)
    th.start()
    return th, out


def _scenario(tmp_path: Path, port: int, *, connect_s: float, duration: float) -> Path:
    p = tmp_path / "imitate_stream.yaml"
    p.write_text(f"name: imitate_stream\ndescription: live person\nduration_s: {duration}\n"
                 f"reference:\n  kind: imitate\nimitate:\n  stream: {{port: {port}, "
                 f"connect_s: {connect_s}}}\n")
    return p


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    return lines[0]


def test_run_without_sender_exits_2_within_connect_s(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str],
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(KEY_ENV, raising=False)
    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    port = _free_port()
    yaml = _scenario(tmp_path, _free_port(), connect_s=60.0, duration=3.0)
    t0 = time.monotonic()  # --source and --connect-s override the YAML's stream block
    code = main(["run", str(yaml), "--out", str(tmp_path / "run"), "--source", f"udp:{port}",
                 "--connect-s", "0.5"])
    elapsed = time.monotonic() - t0
    line = _one_line(capsys.readouterr().err)
    assert code == 2
    assert line == (f"mimetic: error: no MMSK stream on udp://127.0.0.1:{port} within 0.5 s "
                    f"(connect_s): nothing arrived; start a sender (mimetic stream serve FILE "
                    f"--port {port}), check the port, or raise connect_s")
    # connect_s counts from when the receiver listens, the robot's space trains meanwhile
    # (2 s on an idle machine, 30 s with 8 jobs on 2 cores), so the error comes after
    # max(connect_s, training); before: 50 s of 0.5 s waits per decision tick, then exit 0
    assert elapsed < 60.0
    print(f"no sender: exit 2 after {elapsed:.1f} s")


def test_connect_error_says_what_arrived(monkeypatch: pytest.MonkeyPatch) -> None:
    with StreamReceiver(0, key=KEY.encode()) as rx:
        t0 = time.monotonic()
        with StreamSender(_person(0.3), port=rx.port) as tx:  # no key
            tx.run()
        with pytest.raises(StreamConnectError) as exc:
            wait_for_sender(rx, 0.8, started=t0)
        assert 0.8 <= time.monotonic() - t0 < 2.0
    n = tx.summary.packets_sent
    assert f"{n} packets arrived; all rejected: unsigned {n}; this receiver has a key" in str(
        exc.value)
    # the fight's udp: source fails the same way, within its connect_s
    monkeypatch.delenv(KEY_ENV, raising=False)
    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    port = _free_port()
    t0 = time.monotonic()
    with pytest.raises(StreamConnectError, match=f"udp://127.0.0.1:{port} within 0.3 s"):
        _feed_person(f"udp:{port}", DT, connect_s=0.3)
    assert 0.3 <= time.monotonic() - t0 < 2.0


def test_connect_refuses_a_skeleton_the_robot_cannot_follow() -> None:
    bogus = SkeletonMotion(joint_names=("a", "b", "c"), positions=np.zeros((10, 3, 3)),
                           fps=100.0)
    with StreamReceiver(0) as rx:
        feed = StreamFeed(rx, dt=DT, connect_s=5.0)
        with StreamSender(bogus, port=rx.port) as tx:
            tx.run()
        with pytest.raises(DataFormatError) as exc:
            feed.connect()
    assert str(exc.value) == (f"udp://127.0.0.1:{rx.port}, field 'joint_names': the robot "
                              "cannot follow this stream's skeleton: no canonical joint found "
                              "among a, b, c")


def test_feed_ends_on_timeout_or_bye() -> None:
    for bye, stop_s in ((False, 0.6), (True, 5.0)):
        with StreamReceiver(0) as rx:
            feed = StreamFeed(rx, dt=DT, connect_s=20.0, stop_s=stop_s)
            th, out = _sender_thread(rx.port, 0.6, bye=bye)
            feed.connect()
            t, frames = 0.0, 0
            while feed.frame_at(t) is not None and t < 10.0:  # (bounded if it never ends)
                frames += 1
                t += DT
            ended = time.monotonic()
            th.join(10)
            st = feed.stats()
        assert feed.ended and st["end_reason"] == ("bye" if bye else "timeout")
        assert st["timeouts"] == (0 if bye else 1) and st["frames_in"] == 20
        assert st["receiver"]["frames_accepted"] == 20 and 0.5 < st["ended_s"] < 0.75
        wait = ended - out["stopped"]
        assert (wait < 1.0) if bye else (stop_s - 0.1 < wait < stop_s + 1.5), wait
        assert feed.frame_at(t + 1.0) is None  # ended: at once, no more waiting
        assert frames >= 18


def test_stream_stopping_mid_run_ends_and_is_counted(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str],
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(KEY_ENV, raising=False)
    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    port = _free_port()
    yaml = _scenario(tmp_path, port, connect_s=120.0, duration=6.0)
    th, out = _sender_thread(port, 1.5, bye=False)  # 50 frames, then silence (no BYE)
    code = main(["run", str(yaml), "--out", str(tmp_path / "run")])
    th.join(10)
    capsys.readouterr()
    assert code == 0
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    st = m["imitation"]["stream"]
    assert st["timeouts"] == 1 and st["end_reason"] == "timeout" and st["stop_s"] == 2.0
    assert 1.4 < st["ended_s"] < 1.8 and st["frames_in"] == 50
    assert st["receiver"]["frames_accepted"] == 50 and st["receiver"]["rejected_total"] == 0
    # the run ends at the first decision tick after the stream was marked ended
    assert m["fell"] is False and m["ended_by_reference_s"] is not None
    assert st["ended_s"] - 0.05 <= m["ended_by_reference_s"] <= st["ended_s"] + 0.1
    assert m["sim_time_s"] == pytest.approx(m["ended_by_reference_s"], abs=0.02)


@pytest.mark.parametrize("value", ["nan", "-1", "inf", "1e12", "0"])
def test_receive_seconds_range_checked(value: str, capsys: pytest.CaptureFixture[str]) -> None:
    t0 = time.monotonic()
    assert main(["stream", "receive", "--port", "0", "--seconds", value]) == 2
    line = _one_line(capsys.readouterr().err)
    assert line.startswith(f"mimetic: error: option --seconds: value {float(value)!r} out of "
                           "range: expected float in (0.0, 86400.0] [s]")
    assert time.monotonic() - t0 < 5.0


@pytest.mark.parametrize("value", ["nan", "-1", "0.01", "1e9"])
def test_run_connect_s_range_checked(value: str, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    yaml = _scenario(tmp_path, _free_port(), connect_s=1.0, duration=3.0)
    assert main(["run", str(yaml), "--out", str(tmp_path / "r"), "--connect-s", value]) == 2
    line = _one_line(capsys.readouterr().err)
    assert line == (f"mimetic: error: option --connect-s: value {float(value)!r} out of "
                    "range: expected float in [0.1, 3600.0] [s]")


def test_run_udp_source_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                               monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(KEY_ENV, raising=False)
    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    yaml = _scenario(tmp_path, _free_port(), connect_s=1.0, duration=3.0)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        taken = busy.getsockname()[1]
        cases = {
            "udp:notaport": "mimetic: error: field 'source': expected udp:PORT or "
                            "udp:HOST:PORT with PORT 0..65535, got 'udp:notaport'",
            "udp:0.0.0.0:47800": "mimetic: error: field 'host': refusing to listen on "
                                 "udp://0.0.0.0:47800 ('0.0.0.0') without a stream key",
            f"udp:{taken}": f"mimetic: error: field 'port': cannot bind UDP "
                            f"127.0.0.1:{taken}: [Errno 98] Address already in use",
        }
        for source, expected in cases.items():
            t0 = time.monotonic()
            assert main(["run", str(yaml), "--out", str(tmp_path / "r"), "--force",
                         "--source", source]) == 2
            assert _one_line(capsys.readouterr().err).startswith(expected)
            assert time.monotonic() - t0 < 20.0  # before the robot's space is trained


def test_receive_main_checks_seconds_itself() -> None:
    """The command runs it after the option checks, but a listen must never be unbounded."""
    for bad in (float("nan"), float("inf"), -1.0):
        args = argparse.Namespace(port=0, seconds=bad, until_bye=False)
        raised: list[BaseException] = []

        def listen(a: argparse.Namespace = args, out: list = raised) -> None:
            try:
                receive_main(a, out=io.StringIO())
            except ConfigError as exc:
                out.append(exc)

        th = threading.Thread(target=listen, daemon=True)  # (a missing check never returns)
        th.start()
        th.join(5.0)
        assert not th.is_alive() and len(raised) == 1, bad
        assert "option --seconds: value" in str(raised[0])


def test_receive_network_bind_needs_key_or_insecure(monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.delenv(KEY_ENV, raising=False)
    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    args = ["stream", "receive", "--host", "0.0.0.0", "--port", "0", "--seconds", "0.2"]
    assert main(args) == 2
    line = _one_line(capsys.readouterr().err)
    assert line.startswith("mimetic: error: field 'host': refusing to listen on "
                           "udp://0.0.0.0:0 ('0.0.0.0') without a stream key")
    assert line.endswith("or pass --insecure to accept that")
    assert main([*args, "--insecure"]) == 0
    out = capsys.readouterr().out
    assert "listening on udp://0.0.0.0:" in out and "unsigned packets" in out
    monkeypatch.setenv(KEY_ENV, KEY)
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "signed packets only" in out and json.loads(out.splitlines()[-1])["signed"] is True


def test_fight_stream_stopping_is_counted(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(KEY_ENV, raising=False)
    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    spec = FightSpec(training=FightTrainingConfig(n_fights=1, fight_s=20, n_robot_demos=3,
                                                  n_person_demos=3, n_iter=5))
    model = train_fight_model(spec.training)
    port = _free_port()
    th, _ = _sender_thread(port, 1.5, bye=False)
    run = run_fight(spec, 0, 5.0, load_config(), model=model, source=f"udp:{port}")
    th.join(10)
    st = run.metrics["stream"]
    assert st["timeouts"] == 1 and st["end_reason"] == "timeout" and st["frames_in"] == 50
    assert 1.4 < st["ended_s"] < 1.8 and st["receiver"]["frames_accepted"] == 50
    assert run.metrics["fell"] is False
