"""Signed stream: keys, tags, and a keyed receiver on real loopback UDP sockets that drops
unsigned, wrongly signed and replayed packets (counted) while the keyed sender's frames all
arrive."""

from __future__ import annotations

import socket
import struct
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from mimetic.errors import ConfigError, DataNotFoundError
from mimetic.mocap.skeleton import SkeletonMotion
from mimetic.stream import protocol as P
from mimetic.stream.auth import KEY_ENV, KEY_FILE_ENV, load_key, write_new_key
from mimetic.stream.receiver import StreamReceiver
from mimetic.stream.sender import StreamSender
from mimetic.stream.source import SkeletonStreamSource
from mimetic.stream.transport import UdpTransport

KEY = b"k" * 16 + b"-shared-secret"
OTHER = b"x" * 16 + b"-another-secret"
N = 40  # frames per sender
WAIT = 10.0  # [s] bound on waiting for datagrams already sent (never reached)


def motion(seed: int = 0, n: int = N, fps: float = 400.0) -> SkeletonMotion:
    rng = np.random.default_rng(seed)
    pos = rng.normal(scale=0.3, size=(n, 5, 3)) + np.array([0.0, 0.0, 1.0])
    return SkeletonMotion(joint_names=("head", "neck", "torso", "l_hand", "r_hand"),
                          positions=pos, fps=fps, source="synthetic")


class Sniffer:
    """The attacker's capture: a UDP socket on loopback that every packet is copied to."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]

    def captured(self, expected: int) -> list[bytes]:
        out: list[bytes] = []
        deadline = time.monotonic() + WAIT
        while len(out) < expected and time.monotonic() < deadline:
            try:
                out.append(self.sock.recv(65536))
            except TimeoutError:
                continue
        return out


class Tee:
    """A transport that sends every datagram to the receiver and to the sniffer (what an
    eavesdropper on the motion-capture network sees)."""

    def __init__(self, *ports: int) -> None:
        self.out = [UdpTransport("127.0.0.1", p) for p in ports]

    def send(self, data: bytes) -> None:
        for t in self.out:
            t.send(data)

    def close(self) -> None:
        for t in self.out:
            t.close()


def _send(sender: StreamSender) -> None:
    with sender:
        sender.run()


def _wait_packets(rx: StreamReceiver, n: int) -> dict:
    assert rx.wait_for(lambda st: st["packets_received"] >= n, WAIT), rx.stats()
    time.sleep(0.05)  # nothing more is coming; let a stray datagram show up if any
    return rx.stats()


def test_keyed_receiver_drops_unsigned_wrong_key_and_replays() -> None:
    sniff = Sniffer()
    # an earlier session of the real sender, captured by the attacker, never seen by rx
    old = StreamSender(motion(1), transport=Tee(sniff.port), key=KEY, rate=400.0)
    _send(old)
    old_packets = sniff.captured(old.summary.packets_sent)
    assert len(old_packets) == old.summary.packets_sent
    with StreamReceiver(0, key=KEY) as rx:
        src = SkeletonStreamSource(rx, timeout=10.0)
        # 1) a sender without the key, 2) a sender with another key: nothing moves
        unsigned = StreamSender(motion(2), port=rx.port, rate=400.0)
        wrong = StreamSender(motion(3), port=rx.port, key=OTHER, rate=400.0)
        _send(unsigned)
        _send(wrong)
        n_bad = unsigned.summary.packets_sent + wrong.summary.packets_sent
        st = _wait_packets(rx, n_bad)
        assert rx.latest() is None and src.frame_at() is None and rx.drain() == []
        assert st["frames_accepted"] == 0 and st["sessions"] == 0
        assert st["rejected"] == {"bad_signature": wrong.summary.packets_sent,
                                  "unsigned": unsigned.summary.packets_sent}
        # 3) the keyed sender: every frame arrives (and the attacker captures it all)
        good = StreamSender(motion(4), transport=Tee(rx.port, sniff.port), key=KEY,
                            rate=400.0)
        _send(good)
        st = _wait_packets(rx, n_bad + good.summary.packets_sent)
        assert st["frames_accepted"] == good.summary.frames_sent == N
        frames = rx.drain()
        assert [f.seq for f in frames] == list(range(N))
        assert {f.session for f in frames} == {good.session}
        last = rx.latest()
        np.testing.assert_allclose(last.positions, motion(4).positions[-1], atol=1e-6)
        good_packets = sniff.captured(good.summary.packets_sent)
        assert len(good_packets) == good.summary.packets_sent
        # 4) the replayer: the captured signed packets of this and of the earlier session
        replay = UdpTransport("127.0.0.1", rx.port)
        for data in good_packets + old_packets:
            replay.send(data)
        replay.close()
        total = n_bad + good.summary.packets_sent + len(good_packets) + len(old_packets)
        st = _wait_packets(rx, total)
    assert st["packets_received"] == total
    assert st["rejected"] == {"bad_signature": wrong.summary.packets_sent,
                              "replayed": len(good_packets) + len(old_packets),
                              "unsigned": unsigned.summary.packets_sent}
    assert st["auth_rejected"] == st["rejected_total"] and st["signed"] is True
    # nothing of the replay moved anything: same frames, same session, no restart
    assert st["frames_accepted"] == N and st["sessions"] == 1 and st["restarts"] == 0
    assert st["hello_received"] == good.summary.hellos_sent
    assert st["bye_received"] == good.summary.byes_sent
    assert rx.drain() == [] and rx.latest() is last


def test_fresh_receiver_rejects_an_old_capture_by_its_age() -> None:
    sniff = Sniffer()
    old = StreamSender(motion(5), transport=Tee(sniff.port), key=KEY, rate=400.0)
    _send(old)
    packets = sniff.captured(old.summary.packets_sent)
    time.sleep(0.5)  # the capture is now older than max_age_s
    with StreamReceiver(0, key=KEY, max_age_s=0.3) as rx:
        replay = UdpTransport("127.0.0.1", rx.port)
        for data in packets:
            replay.send(data)
        st = _wait_packets(rx, len(packets))
    assert st["rejected"] == {"clock_skew": len(packets)} and st["frames_accepted"] == 0


def test_keyless_receiver_still_takes_unsigned_and_refuses_signed() -> None:
    with StreamReceiver(0) as rx:
        plain = StreamSender(motion(6), port=rx.port, rate=400.0)
        _send(plain)
        signed = StreamSender(motion(7), port=rx.port, key=KEY, rate=400.0)
        _send(signed)
        st = _wait_packets(rx, plain.summary.packets_sent + signed.summary.packets_sent)
    assert st["frames_accepted"] == N and st["signed"] is False
    assert st["rejected"] == {"no_key": signed.summary.packets_sent}


def test_signed_packet_format() -> None:
    names = ("a", "b", "c")
    kw = dict(joint_set=P.joint_set_id(names), session=7, seq=3, source_time=0.1,
              send_time=time.time())
    pos = np.arange(9.0).reshape(3, 3)
    plain = P.encode_frame(pos, **kw)
    signed = P.encode_frame(pos, key=KEY, **kw)
    assert plain[4] == P.UNSIGNED_VERSION and signed[4] == P.SIGNED_VERSION
    assert len(signed) == len(plain) + P.TAG_SIZE == P.frame_packet_size(3, signed=True)
    assert signed[5:-P.TAG_SIZE] == plain[5:-4] + signed[-P.TAG_SIZE - 4:-P.TAG_SIZE]
    assert P.verify(signed[:-P.TAG_SIZE], signed[-P.TAG_SIZE:], KEY)
    frame = P.decode(signed, KEY)
    np.testing.assert_array_equal(frame.positions, pos)
    assert P.decode(plain).header.seq == 3
    reasons = {
        "unsigned": P.try_decode(plain, KEY)[1],
        "bad_signature": P.try_decode(P.encode_frame(pos, key=OTHER, **kw), KEY)[1],
        "no_key": P.try_decode(signed)[1],
    }
    assert {k: v.value for k, v in reasons.items()} == {k: k for k in reasons}
    # one altered coordinate byte, CRC recomputed by the attacker: the tag no longer fits
    body = bytearray(signed[:-P.TAG_SIZE - 4])
    body[-1] ^= 0x01
    forged = bytes(body) + struct.pack("<I", zlib.crc32(body)) + signed[-P.TAG_SIZE:]
    assert P.try_decode(forged, KEY)[1] is P.RejectReason.BAD_SIGNATURE
    assert P.max_frame_joints(signed=True) == 114 < P.max_frame_joints() == 117


def test_non_loopback_needs_a_key_or_insecure() -> None:
    with pytest.raises(ConfigError, match="refusing to listen on udp://0.0.0.0.*--insecure"):
        StreamReceiver(0, host="0.0.0.0")
    for kw in ({"insecure": True}, {"key": KEY}):
        with StreamReceiver(0, host="0.0.0.0", **kw) as rx:
            assert rx.host == "0.0.0.0"
    with pytest.raises(ConfigError, match="refusing to send unsigned packets"):
        StreamSender(motion(), host="10.1.2.3", port=9)
    StreamSender(motion(), host="10.1.2.3", port=9, key=KEY).close()


def test_key_sources(tmp_path: Path) -> None:
    f = tmp_path / "key"
    f.write_text("  " + KEY.decode() + "\n")
    f.chmod(0o600)
    assert load_key(f, environ={}) == KEY
    assert load_key(environ={}) is None
    assert load_key(environ={KEY_ENV: ""}) is None
    assert load_key(environ={KEY_ENV: KEY.decode()}) == KEY
    assert load_key(environ={KEY_FILE_ENV: str(f)}) == KEY
    assert load_key(f, environ={KEY_ENV: OTHER.decode()}) == KEY  # --key-file wins
    with pytest.raises(ConfigError, match="set only one"):
        load_key(environ={KEY_FILE_ENV: str(f), KEY_ENV: KEY.decode()})
    with pytest.raises(ConfigError, match="too short"):
        load_key(environ={KEY_ENV: "short"})
    f.chmod(0o644)
    with pytest.raises(ConfigError, match="chmod 600"):  # checked on the mode, even as root
        load_key(f, environ={})
    with pytest.raises(DataNotFoundError, match="no such key file"):
        load_key(tmp_path / "missing", environ={})
    new = write_new_key(tmp_path / "new.key")
    assert new.stat().st_mode & 0o777 == 0o600 and len(load_key(new, environ={})) == 64
    with pytest.raises(ConfigError, match="never overwritten"):
        write_new_key(new)
