"""Sender -> real UDP loopback socket -> receiver, with a seeded faulty channel.

Expected counters come from the channel's own log of what it put on the wire (an oracle of a
few lines, independent of the receiver's code) and must match the receiver's exactly.
"""

from __future__ import annotations

import collections
import threading
import time

import numpy as np
import pytest

from mimetic.errors import ConfigError
from mimetic.mocap.skeleton import SkeletonMotion
from mimetic.stream import protocol as P
from mimetic.stream.lossy import LossyChannel
from mimetic.stream.receiver import StreamReceiver
from mimetic.stream.sender import StreamSender
from mimetic.stream.source import SkeletonStreamSource
from mimetic.stream.transport import UdpTransport, resolve_host

WAIT = 10.0  # [s] upper bound to wait for datagrams that are already sent (never reached)


def make_motion(n_frames: int = 120, n_joints: int = 16, fps: float = 500.0,
                seed: int = 0) -> SkeletonMotion:
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames)[:, None, None] / fps
    base = rng.normal(scale=0.3, size=(1, n_joints, 3))
    pos = base + 0.05 * np.sin(2 * np.pi * t + rng.uniform(0, 6, size=(1, n_joints, 3)))
    pos[:, :, 2] += 1.0
    valid = rng.random((n_frames, n_joints)) > 0.05
    pos[~valid] = np.nan
    return SkeletonMotion(joint_names=tuple(f"joint_{j}" for j in range(n_joints)),
                          positions=pos, valid=valid, fps=fps, source="synthetic")


def oracle(wire: list) -> dict:
    """Expected receiver counters from the datagrams really sent, in wire order."""
    c = collections.Counter()
    newest: int | None = None
    seen: set[int] = set()
    accepted: list[int] = []
    end: int | None = None
    reasons = collections.Counter()
    for ev in wire:
        if ev.kind == "garbage":
            packet, reason = P.try_decode(ev.data)
            assert packet is None, f"garbage {ev.garbage_kind} decoded"
            reasons[reason.value] += 1
            continue
        packet = P.decode(ev.data)
        if isinstance(packet, P.Hello):
            c["hello_received"] += 1
            continue
        if isinstance(packet, P.Bye):
            c["bye_received"] += 1
            end = packet.header.seq
            continue
        seq = packet.header.seq
        c["frames_received"] += 1
        if seq in seen:
            c["duplicates"] += 1
        elif newest is None or seq > newest:
            c["frames_accepted"] += 1
            newest = seq
            accepted.append(seq)
        else:
            c["reordered_stale"] += 1
        seen.add(seq)
    last = max(max(seen), end - 1 if end is not None else -1)
    c["lost"] = last - min(seen) + 1 - len(seen)
    c["rejected_total"] = sum(reasons.values())
    return {"counts": dict(c), "accepted": accepted, "reasons": dict(reasons)}


class Poller(threading.Thread):
    """Consumer calling poll_new() in a loop, like a decision loop ticking fast."""

    def __init__(self, rx: StreamReceiver) -> None:
        super().__init__(daemon=True)
        self.rx = rx
        self.stop = threading.Event()
        self.frames = []

    def run(self) -> None:
        while not self.stop.is_set():
            f = self.rx.poll_new()
            if f is not None:
                self.frames.append(f)
            else:
                time.sleep(0.0005)


@pytest.mark.parametrize("seed", [1234, 7])
def test_lossy_channel_counters_exact(seed: int) -> None:
    motion = make_motion(n_frames=300, fps=600.0)
    with StreamReceiver(0) as rx:
        poller = Poller(rx)
        poller.start()
        channel = LossyChannel(UdpTransport("127.0.0.1", rx.port), np.random.default_rng(seed),
                               loss=0.10, reorder=0.08, duplicate=0.05, garbage=0.05,
                               max_delay=5)
        with StreamSender(motion, transport=channel, session=42) as tx:
            summary = tx.run()
        # the channel flushed held packets on close: everything is on the wire now
        n_wire = len(channel.wire)
        assert rx.wait_for(lambda s: s["packets_received"] >= n_wire, WAIT), rx.stats()
        time.sleep(0.02)
        poller.stop.set()
        poller.join()
        stats = rx.stats()
        drained = rx.drain()

    exp = oracle(channel.wire)
    assert summary.frames_sent == 300
    n_in = summary.packets_sent
    assert 0.05 * n_in < len(channel.dropped) < 0.15 * n_in  # ~10 % loss injected
    kinds = collections.Counter(ev.kind for ev in channel.wire)
    assert kinds["dup"] > 0 and kinds["release"] > 0 and kinds["garbage"] > 0
    assert exp["counts"]["reordered_stale"] > 0  # the scenario really reorders
    got = {k: stats[k] for k in exp["counts"]}
    assert got == exp["counts"]
    assert stats["packets_received"] == n_wire
    assert stats["rejected"] == exp["reasons"]
    assert stats["restarts"] == 0 and stats["sessions"] == 1 and stats["session"] == 42
    assert (stats["frames_received"] == stats["frames_accepted"] + stats["duplicates"]
            + stats["reordered_stale"])
    # every accepted frame, in order, and nothing else, reached the drain queue
    assert [f.seq for f in drained] == exp["accepted"]
    # poll_new never returned a stale frame as new: strictly increasing sequence numbers
    polled = [f.seq for f in poller.frames]
    assert polled and all(b > a for a, b in zip(polled, polled[1:], strict=False))
    assert set(polled) <= set(exp["accepted"])
    # payload integrity: each accepted frame carries its recording frame
    for f in drained:
        src = motion.positions[f.frame_index]
        np.testing.assert_array_equal(f.valid, motion.valid[f.frame_index])
        np.testing.assert_allclose(f.positions[f.valid], src[f.valid], atol=1e-6)
        assert np.isnan(f.positions[~f.valid]).all()
        assert f.frame_index == f.seq  # rate == fps here: tick k shows frame k
    lat = stats["latency_ms"]
    assert lat["n"] == stats["frames_accepted"]
    assert 0 <= lat["median"] <= lat["p95"] <= lat["max"] < 1000.0  # loose, loopback
    assert drained[-1].joint_names == motion.joint_names or stats["frames_without_schema"]


class DropTransport:
    """Real UDP transport that drops the FRAMEs whose sequence number is in ``drop``."""

    def __init__(self, port: int, drop: set[int]) -> None:
        self.inner = UdpTransport("127.0.0.1", port)
        self.drop = drop
        self.sent = 0

    def send(self, data: bytes) -> None:
        p = P.decode(data)
        if isinstance(p, P.Frame) and p.header.seq in self.drop:
            return
        self.sent += 1
        self.inner.send(data)

    def close(self) -> None:
        self.inner.close()


def test_sender_restart_detected() -> None:
    motion = make_motion(n_frames=50)
    with StreamReceiver(0) as rx:
        sent = 0
        tx_a = StreamSender(motion, transport=DropTransport(rx.port, {10, 11, 12}),
                            session=111)
        with tx_a:
            tx_a.run(send_bye=False)  # "crashes": no BYE
        sent += tx_a.transport.sent
        assert rx.wait_for(lambda s: s["packets_received"] >= sent, WAIT)
        first_session = rx.poll_new()
        assert first_session.session == 111 and first_session.seq == 49
        tx_b = StreamSender(motion.slice(0, 30), port=rx.port,
                            rng=np.random.default_rng(5))
        assert tx_b.session != 111
        with tx_b:
            tx_b.run()
        sent += tx_b.summary.packets_sent
        assert rx.wait_for(lambda s: s["packets_received"] >= sent, WAIT)
        # a late datagram of the old session must not count as new nor flip back
        late = P.encode_frame(motion.positions[5], motion.valid[5],
                              joint_set=P.joint_set_id(motion.joint_names), session=111,
                              seq=60, source_time=9.0, send_time=time.time())
        UdpTransport("127.0.0.1", rx.port).send(late)
        sent += 1
        assert rx.wait_for(lambda s: s["packets_received"] >= sent, WAIT)
        stats = rx.stats()
        newest = rx.latest()
    assert stats["restarts"] == 1 and stats["sessions"] == 2
    assert stats["session"] == tx_b.session
    assert stats["frames_accepted"] == 47 + 30  # B's seq restarts at 0: accepted as new
    assert stats["lost"] == 3  # A's gap stays counted after the restart
    assert stats["reordered_stale"] == 1  # the late old-session frame
    assert newest.session == tx_b.session and newest.seq == 29


def test_sequence_wrap_over_loopback() -> None:
    motion = make_motion(n_frames=40)
    first = (1 << 32) - 15
    with StreamReceiver(0) as rx:
        with StreamSender(motion, port=rx.port, first_seq=first, session=3) as tx:
            s = tx.run()
        assert rx.wait_for(lambda st: st["packets_received"] >= s.packets_sent, WAIT)
        stats = rx.stats()
        seqs = [f.seq for f in rx.drain()]
    assert s.next_seq == (first + 40) & 0xFFFFFFFF == 25
    assert stats["frames_accepted"] == 40 and stats["lost"] == 0
    assert stats["reordered_stale"] == 0 and stats["duplicates"] == 0
    assert seqs == list(range(first, first + 40))  # unwrapped, past 2**32


def test_two_persons_and_loop() -> None:
    m1, m2 = make_motion(20, fps=400, seed=1), make_motion(20, n_joints=5, fps=400, seed=2)
    with StreamReceiver(0) as rx:
        with StreamSender([m1, m2], port=rx.port, loop=True, session=8) as tx:
            s = tx.run(max_frames=50)
        assert rx.wait_for(lambda st: st["packets_received"] >= s.packets_sent, WAIT)
        stats = rx.stats()
        frames = rx.drain()
        a, b = rx.latest(0), rx.latest(1)
    assert s.frames_sent == 50 and s.passes == 3 and s.packets_sent == 50 * 2 + 2 + 2
    assert stats["frames_accepted"] == 100 and stats["lost"] == 0
    assert a.joint_names == m1.joint_names and b.joint_names == m2.joint_names
    assert a.positions.shape == (16, 3) and b.positions.shape == (5, 3)
    p0 = [f for f in frames if f.person == 0]
    assert [f.frame_index for f in p0] == [k % 20 for k in range(50)]
    assert [f.seq for f in p0] == list(range(50))
    starts = [f.seq for f in p0 if f.flags & P.FLAG_LOOP_START]
    assert starts == [20, 40] and all(f.flags & P.FLAG_LOOPING for f in p0)


def test_rate_resampling_maps_ticks_to_frames() -> None:
    tx = StreamSender(make_motion(10, fps=30.0), port=9, rate=60.0)
    try:
        assert [tx.frame_index_at(k)[0] for k in range(6)] == [0, 0, 1, 1, 2, 2]
        assert tx.frame_index_at(19) == (9, 0) and tx.frame_index_at(20) is None
    finally:
        tx.close()


def test_pacing_has_no_drift() -> None:
    """With a fake clock and 0.4 ms of work per frame, frame k still goes out at k/rate."""
    now = [100.0]

    def clock() -> float:
        return now[0]

    def sleep(dt: float) -> None:
        now[0] += dt

    times = []

    class Recorder:
        def send(self, data: bytes) -> None:
            p = P.decode(data)
            if isinstance(p, P.Frame):
                times.append(now[0])
            now[0] += 0.0004  # cost of sending

        def close(self) -> None:
            pass

    tx = StreamSender(make_motion(200, fps=100.0), transport=Recorder(), clock=clock,
                      sleep=sleep, session=1)
    s = tx.run()
    err = np.asarray(times) - (100.0 + np.arange(200) / 100.0)
    assert s.frames_sent == 200 and s.late_frames == 0
    assert err.max() < 0.001  # only this frame's own HELLO/work, never accumulated


def test_stream_source_ages_and_timeouts() -> None:
    motion = make_motion(10)
    with StreamReceiver(0) as rx:
        src = SkeletonStreamSource(rx, timeout=0.5)
        assert src.frame_at() is None and src.timeouts == 1
        with StreamSender(motion, port=rx.port, session=2) as tx:
            s = tx.run()
        assert rx.wait_for(lambda st: st["packets_received"] >= s.packets_sent, WAIT)
        f = rx.latest()
        sample = src.frame_at(f.receive_monotonic + 0.1)
        assert sample is not None and sample.is_new and sample.frame.seq == 9
        assert sample.age == pytest.approx(0.1)
        assert src.joint_names == motion.joint_names
        assert src.schema.fps == motion.fps and src.schema.n_frames == 10
        again = src.frame_at(f.receive_monotonic + 0.2)
        assert again is not None and not again.is_new
        assert src.frame_at(f.receive_monotonic + 0.6) is None  # older than the timeout
        assert src.timeouts == 2
        np.testing.assert_allclose(sample.positions[sample.valid],
                                   motion.positions[9][sample.valid], atol=1e-6)


def test_clean_shutdown_and_errors() -> None:
    rx = StreamReceiver(0).start()
    assert rx.running
    rx.close()
    rx.close()
    assert not rx.running
    with pytest.raises(ConfigError):
        rx.start()
    with pytest.raises(ConfigError, match="loopback"):
        StreamSender(make_motion(3), host="8.8.8.8", port=9)
    with pytest.raises(ConfigError, match="loopback"):
        StreamReceiver(0, host="10.1.2.3")
    assert resolve_host("localhost").startswith("127.")
    with pytest.raises(ConfigError):
        StreamSender(make_motion(3), port=9, rate=0.0)


def test_no_packets_is_not_an_error() -> None:
    with StreamReceiver(0) as rx:
        assert rx.latest() is None and rx.poll_new() is None and rx.drain() == []
        st = rx.stats()
    assert st["frames_accepted"] == 0 and st["lost"] == 0 and st["latency_ms"]["n"] == 0
