"""The virtual fight fed from the live MMSK stream over loopback UDP: a real Bandai-Namco
punch clip (a boxer in a crouched stance) streamed in real time by a sender thread, received,
retargeted online and recognised in a person space trained on PRECOG only (``CROSS_DATASET``
settings); the robot replies to the strike with a duck and a counter-punch, and the run ends
when the stream has ended and the reply has played out (not at ``duration``)."""

from __future__ import annotations

import dataclasses
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import _require_dataset
from mimetic_benchmarks.fight_real import fight_spec
from mimetic_control.config import load_config
from mimetic_scenarios.fight.run import run_fight
from mimetic_scenarios.imitation import load_person_motion

from mimetic.interaction.model import InteractionModel
from mimetic.mocap.skeleton import SkeletonMotion
from mimetic.stream import StreamSender
from mimetic.stream.auth import KEY_ENV, KEY_FILE_ENV

CLIP = "dataset-1_punch_normal_002.bvh"  # right punches at 1.6, 3.3, 5.0, 6.7, 8.3 s
STREAM_S = (2.3, 4.9)  # the clip's second punch, 1 s of guard before it, 1.6 s after
DURATION_S = 30.0


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _listening(port: int) -> bool:
    rows = Path("/proc/net/udp").read_text().splitlines()[1:]
    return any(int(r.split()[1].split(":")[1], 16) == port for r in rows)


def _cut(motion: SkeletonMotion, start: float, stop: float) -> SkeletonMotion:
    """``[start, stop)`` [s] of a motion (every per-frame array cut)."""
    a, b = int(round(start * motion.fps)), int(round(stop * motion.fps))
    cut = {f.name: getattr(motion, f.name)[a:b] for f in dataclasses.fields(motion)
           if isinstance(getattr(motion, f.name), np.ndarray)}
    return dataclasses.replace(motion, **cut)


@pytest.fixture(scope="module")
def model(cross_dataset_model: InteractionModel) -> InteractionModel:
    return cross_dataset_model


def test_streamed_boxer_is_answered_and_the_run_ends_with_the_stream(
        model: InteractionModel, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(KEY_ENV, raising=False)  # loopback: unsigned
    monkeypatch.delenv(KEY_FILE_ENV, raising=False)
    motion = _cut(load_person_motion(_require_dataset("bandai_namco_motion_1") / "data" / CLIP),
                  *STREAM_S)
    port = _free_port()
    sent: dict = {}

    def send() -> None:
        deadline = time.monotonic() + 60.0
        while not _listening(port) and time.monotonic() < deadline:
            time.sleep(0.02)
        with StreamSender(motion, port=port, rng=np.random.default_rng(0)) as tx:
            sent["summary"] = tx.run()  # real time, then BYE

    th = threading.Thread(target=send, daemon=True)
    th.start()
    try:
        run = run_fight(fight_spec(), 0, DURATION_S, load_config(), model=model,
                        source=f"udp:{port}", connect_s=60.0)
    finally:
        th.join(timeout=30)
    m = run.metrics
    st = m["stream"]
    n = motion.positions.shape[0]
    assert st["end_reason"] == "bye" and st["receiver"]["frames_accepted"] == n, st
    assert st["frames_in"] == n, st  # every frame retargeted online
    # the robot replied to the punch: a duck, then the counter with the other hand
    played = [model.robot_space.names[p.symbol] for p in run.reference.player.history]
    replies = [x for x in played if x != "guard"]
    assert replies[:2] == ["duck", "punch_left"], played
    assert m["attacks"] >= 1 and m["right_reply_rate"] > 0, m["per_attack"]
    assert m["attacks_from"] == "recognised"  # no ground truth on a stream: said so
    # the run ended with the stream (once the reply had played out), not at DURATION_S
    end = m["ended_by_reference_s"]
    assert end is not None and st["ended_s"] <= end < st["ended_s"] + 8.0, (end, st)
    assert m["sim_time_s"] < DURATION_S / 2
    assert not m["fell"] and m["self_contacts"] == 0 and m["nan_count"] == 0
    assert m["joint_limit_violations"] == 0
