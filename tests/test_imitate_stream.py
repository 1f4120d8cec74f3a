"""Imitation fed from the live MMSK stream over loopback UDP (sender thread in-process)."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from mimetic_control.config import load_config
from mimetic_control.loop import run_closed_loop
from mimetic_robot.model import STAND_POSE
from mimetic_robot.motions import sample_demonstration
from mimetic_scenarios.imitation import (
    ImitationConfig,
    ImitationReference,
    StreamFeed,
    robot_skeleton_motion,
    train_imitation_space,
)

from mimetic.stream import StreamReceiver, StreamSender

DT = 0.03


@pytest.fixture(scope="module")
def space():
    return train_imitation_space(ImitationConfig())


def test_stream_fed_imitation_over_loopback(space) -> None:
    rng = np.random.default_rng(3)
    hold = np.repeat(STAND_POSE[None], 15, axis=0)
    q = np.concatenate([hold, sample_demonstration("punch_right", rng).q, hold])
    motion = robot_skeleton_motion(q, DT)
    with StreamReceiver(port=0) as rx:
        tx = StreamSender(motion, port=rx.port, rng=np.random.default_rng(0))
        feed = StreamFeed(rx, dt=DT)
        ref = ImitationReference(space, feed, ImitationConfig())
        th = threading.Thread(target=tx.run, daemon=True)
        th.start()
        try:
            res = run_closed_loop(load_config(), ref, len(q) * DT + 1.5)
        finally:
            th.join(timeout=10)
            tx.close()
        stats = rx.stats()
    m = res.metrics
    assert m["fell"] is False and m["nan_count"] == 0 and m["self_contacts"] == 0
    assert feed.frames_in == len(q)  # every streamed frame was retargeted online
    assert ref.summary()["performed"] == ["punch_right"]
    assert ref.latest is not None and ref.latest.skeleton.shape == (12, 3)
    assert isinstance(stats, dict)


def test_stream_feed_without_sender_times_out_to_guard(space) -> None:
    with StreamReceiver(port=0) as rx:
        feed = StreamFeed(rx, dt=DT, connect_s=0.2, wait_s=0.05)
        ref = ImitationReference(space, feed, ImitationConfig())
        out = [ref.reference(k * DT) for k in range(3)]
    assert all(lab == "double" and np.allclose(qr, STAND_POSE) for qr, lab in out)
    assert ref.person_frames == 0 and feed.waits >= 1
