"""MMSK wire format: round trips, typed rejections, decoder fuzzing, sequence tracking."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mimetic.errors import DataFormatError
from mimetic.stream import protocol as P
from mimetic.stream.receiver import SequenceTracker, StreamReceiver

NAMES = ("head", "neck", "torso", "pelvis", "l_wrist", "r_wrist", "l_ankle", "r_ankle", "x")


def _frame(seq: int = 7, n: int = len(NAMES), **kw) -> bytes:
    rng = np.random.default_rng(seq)
    pos = rng.normal(size=(n, 3))
    valid = rng.random(n) > 0.3
    args = dict(joint_set=P.joint_set_id(NAMES[:n]), session=0xDEADBEEF, seq=seq,
                source_time=1.25, send_time=1.7e9, frame_index=3, person=1,
                flags=P.FLAG_LOOPING)
    args.update(kw)
    return P.encode_frame(pos, valid, **args)


def _hello(**kw) -> bytes:
    args = dict(fps=30.0, rate=60.0, n_frames=120, n_persons=2, person=1, session=5, seq=0,
                source_time=0.0, send_time=1.7e9)
    args.update(kw)
    return P.encode_hello(NAMES, **args)


def _recrc(body: bytes) -> bytes:
    """Replace the CRC of a (possibly mutated) packet so only field checks can reject it."""
    body = body[:-4]
    return body + struct.pack("<I", zlib.crc32(body) & 0xFFFFFFFF)


def test_header_layout_is_documented_size() -> None:
    assert P.HEADER_SIZE == 40 and P.MIN_PACKET_SIZE == 44
    pkt = _frame()
    assert pkt[:4] == b"MMSK" and pkt[4] == P.UNSIGNED_VERSION and pkt[5] == P.PacketType.FRAME
    assert len(pkt) == P.frame_packet_size(len(NAMES))
    assert struct.unpack_from("<I", pkt, 8)[0] == 0xDEADBEEF  # session at offset 8
    assert struct.unpack_from("<I", pkt, 12)[0] == 7  # seq at offset 12
    assert struct.unpack_from("<d", pkt, 16)[0] == 1.25  # source time at 16
    assert struct.unpack_from("<I", pkt, len(pkt) - 4)[0] == zlib.crc32(pkt[:-4])


def test_frame_round_trip() -> None:
    rng = np.random.default_rng(1)
    pos = rng.normal(size=(len(NAMES), 3))
    pos[2] = np.nan  # non-finite joints go out as invalid zeros
    valid = np.ones(len(NAMES), bool)
    valid[4] = False
    pkt = P.encode_frame(pos, valid, joint_set=P.joint_set_id(NAMES), session=9,
                         seq=0xFFFFFFFF, source_time=2.5, send_time=123.0, frame_index=42,
                         person=0, flags=P.FLAG_LOOP_START)
    f = P.decode(pkt)
    assert isinstance(f, P.Frame)
    h = f.header
    assert (h.ptype, h.session, h.seq, h.person, h.flags) == (
        P.PacketType.FRAME, 9, 0xFFFFFFFF, 0, P.FLAG_LOOP_START)
    assert (h.source_time, h.send_time, h.n_joints) == (2.5, 123.0, len(NAMES))
    assert f.frame_index == 42
    exp_valid = valid.copy()
    exp_valid[2] = False
    np.testing.assert_array_equal(f.valid, exp_valid)
    ok = exp_valid
    np.testing.assert_allclose(f.positions[ok], pos[ok], rtol=1e-6, atol=1e-6)
    assert np.all(f.positions[~ok] == 0)


def test_hello_and_bye_round_trip() -> None:
    h = P.decode(_hello())
    assert isinstance(h, P.Hello)
    assert h.joint_names == NAMES and (h.fps, h.rate, h.n_frames, h.n_persons) == (30, 60, 120, 2)
    assert h.header.joint_set == P.joint_set_id(NAMES) and h.header.person == 1
    b = P.decode(P.encode_bye(joint_set=1, n_joints=3, session=5, seq=99, source_time=3.0,
                              send_time=4.0, reason=P.ByeReason.INTERRUPTED))
    assert isinstance(b, P.Bye) and b.reason == P.ByeReason.INTERRUPTED and b.header.seq == 99


def test_unicode_names_round_trip() -> None:
    names = ("tête", "épaule_g", "手首")
    pkt = P.encode_hello(names, fps=10, rate=10, n_frames=0, session=1, seq=0,
                         source_time=0, send_time=0)
    assert P.decode(pkt).joint_names == names


def test_max_packet_size_enforced() -> None:
    jmax = P.max_frame_joints()
    assert P.frame_packet_size(jmax) <= P.MAX_PACKET_SIZE < P.frame_packet_size(jmax + 1)
    ok = P.encode_frame(np.zeros((jmax, 3)), joint_set=1, session=1, seq=0, source_time=0,
                        send_time=0)
    assert len(ok) <= P.MAX_PACKET_SIZE
    with pytest.raises(DataFormatError, match="MAX_PACKET_SIZE"):
        P.encode_frame(np.zeros((jmax + 1, 3)), joint_set=1, session=1, seq=0,
                       source_time=0, send_time=0)
    with pytest.raises(DataFormatError):
        P.encode_hello(["x" * 255] * 10, fps=1, rate=1, n_frames=0, session=1, seq=0,
                       source_time=0, send_time=0)
    with pytest.raises(P.PacketError) as ei:
        P.decode(b"MMSK" + bytes(P.MAX_PACKET_SIZE))
    assert ei.value.reason is P.RejectReason.TOO_LONG


@pytest.mark.parametrize(
    ("make", "reason"),
    [
        (lambda: b"", P.RejectReason.TOO_SHORT),
        (lambda: _frame()[:43], P.RejectReason.TOO_SHORT),
        (lambda: _frame()[:-1], P.RejectReason.TRUNCATED),
        (lambda: _frame() + b"\0", P.RejectReason.LENGTH_MISMATCH),
        (lambda: b"XXXX" + _frame()[4:], P.RejectReason.BAD_MAGIC),
        (lambda: _recrc(_frame()[:4] + b"\x03" + _frame()[5:]), P.RejectReason.BAD_VERSION),
        (lambda: _frame()[:-4] + b"\0\0\0\0", P.RejectReason.BAD_CRC),
        (lambda: _recrc(_frame()[:5] + b"\x09" + _frame()[6:]), P.RejectReason.BAD_TYPE),
        (lambda: _recrc(_frame()[:6] + b"\x80" + _frame()[7:]), P.RejectReason.BAD_FLAGS),
        # n_joints 8 instead of 9: payload no longer matches
        (lambda: _recrc(_frame()[:36] + struct.pack("<H", 8) + _frame()[38:]),
         P.RejectReason.N_JOINTS_MISMATCH),
        (lambda: _recrc(_frame()[:16] + struct.pack("<d", float("nan")) + _frame()[24:]),
         P.RejectReason.NON_FINITE),
        (lambda: _recrc(_frame()[:-8] + struct.pack("<f", float("nan")) + _frame()[-4:]),
         P.RejectReason.NON_FINITE),
        # padding bit 9 of the valid mask (9 joints -> 2 bytes)
        (lambda: _recrc(_frame()[:45] + bytes([_frame()[45] | 0x80]) + _frame()[46:]),
         P.RejectReason.BAD_FIELD),
        (lambda: _recrc(_hello()[:32] + struct.pack("<I", 1234) + _hello()[36:]),
         P.RejectReason.JOINT_SET_MISMATCH),
        (lambda: _recrc(_hello()[:7] + b"\x05" + _hello()[8:]), P.RejectReason.BAD_FIELD),
        (lambda: _recrc(_hello()[:40] + struct.pack("<d", -1.0) + _hello()[48:]),
         P.RejectReason.BAD_FIELD),
    ],
)
def test_typed_rejections(make, reason: P.RejectReason) -> None:
    data = make()
    with pytest.raises(P.PacketError) as ei:
        P.decode(data)
    assert ei.value.reason is reason, str(ei.value)
    assert isinstance(ei.value, DataFormatError)
    assert P.try_decode(data) == (None, reason)


def _valid_packets() -> list[bytes]:
    return [_frame(), _frame(seq=3, n=1), _hello(),
            P.encode_bye(joint_set=1, n_joints=2, session=3, seq=4, source_time=0,
                         send_time=0)]


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=1600))
def test_decoder_random_bytes_only_typed_rejections(data: bytes) -> None:
    try:
        P.decode(data)
    except P.PacketError as exc:
        assert isinstance(exc.reason, P.RejectReason)


@settings(max_examples=400, deadline=None)
@given(st.data())
def test_decoder_mutated_packets(data: st.DataObject) -> None:
    """Mutations of valid packets: CRC catches them; with a fixed CRC, field checks do."""
    pkt = bytearray(data.draw(st.sampled_from(_valid_packets())))
    n_mut = data.draw(st.integers(1, 6))
    for _ in range(n_mut):
        op = data.draw(st.sampled_from(["flip", "set", "cut", "extend"]))
        if op == "flip" and pkt:
            i = data.draw(st.integers(0, len(pkt) - 1))
            pkt[i] ^= 1 << data.draw(st.integers(0, 7))
        elif op == "set" and pkt:
            i = data.draw(st.integers(0, len(pkt) - 1))
            pkt[i] = data.draw(st.integers(0, 255))
        elif op == "cut" and pkt:
            del pkt[data.draw(st.integers(0, len(pkt) - 1)):]
        elif op == "extend":
            pkt += data.draw(st.binary(min_size=1, max_size=8))
    fix_crc = data.draw(st.booleans())
    raw = bytes(pkt)
    if fix_crc and len(raw) >= 4:
        raw = _recrc(raw)
    try:
        out = P.decode(raw)
    except P.PacketError as exc:
        assert isinstance(exc.reason, P.RejectReason)
    else:
        # accepted only if consistent: re-encoding-level invariants hold
        assert isinstance(out, P.Hello | P.Frame | P.Bye)
        if isinstance(out, P.Frame):
            assert np.isfinite(out.positions).all()
            assert out.positions.shape == (out.header.n_joints, 3)
        if not fix_crc:  # CRC-32 detects these mutations unless they cancel out
            assert raw in _valid_packets()


def test_receiver_handles_garbage_without_raising() -> None:
    with StreamReceiver(0) as rx:  # not started thread usage: call the handler directly
        rx.handle_datagram(b"\x00" * 10)
        rx.handle_datagram(_frame()[:-1])
        rx.handle_datagram(_frame())
        rx.handle_datagram(_frame())
        st_ = rx.stats()
    assert st_["rejected"] == {"too_short": 1, "truncated": 1}
    assert st_["frames_accepted"] == 1 and st_["duplicates"] == 1


def test_receiver_rejects_frames_contradicting_schema() -> None:
    with StreamReceiver(0, joint_names=NAMES[:3]) as rx:
        rx.handle_datagram(_frame())  # joint set of 9 names
        assert rx.stats()["rejected"] == {"unexpected_joint_set": 1}
    with StreamReceiver(0) as rx:
        rx.handle_datagram(_hello())
        # a frame claiming NAMES' joint set but with 8 joints
        bad = P.encode_frame(np.zeros((8, 3)), joint_set=P.joint_set_id(NAMES), session=5,
                             seq=0, source_time=0, send_time=0)
        rx.handle_datagram(bad)
        st_ = rx.stats()
        assert st_["rejected"] == {"schema_mismatch": 1} and st_["frames_received"] == 0


def test_seq_diff_wraps() -> None:
    assert P.seq_diff(0, 0xFFFFFFFF) == 1
    assert P.seq_diff(0xFFFFFFFF, 0) == -1
    assert P.seq_diff(5, 3) == 2 and P.seq_diff(3, 5) == -2


def test_sequence_tracker_classifies_and_counts_lost() -> None:
    t = SequenceTracker(window=64)
    start = 0xFFFFFFFF - 2  # crosses the wrap
    seqs = [start + i for i in (0, 1, 3, 2, 3, 6, 5, 9, 1)]
    verdicts = [t.classify(s & 0xFFFFFFFF)[0] for s in seqs]
    assert verdicts == ["new", "new", "new", "stale", "duplicate", "new", "stale", "new",
                        "duplicate"]
    # seen: 0,1,2,3,5,6,9 of 0..9 -> lost 4, 7, 8
    assert t.lost == 3
    assert t.newest == start + 9  # unwrapped past 2**32
    t.mark_end((start + 12) & 0xFFFFFFFF)  # BYE: frames 10, 11 were sent and never came
    assert t.lost == 5


def test_sequence_tracker_window_is_bounded() -> None:
    t = SequenceTracker(window=16)
    for s in range(100):
        t.classify(s)
    assert t.classify(10) == ("expired", 10)  # too old to tell: expired, not unique
    assert t.classify(90)[0] == "duplicate"
    assert t.lost == 0 and len(t._seen) == 16


def test_frames_before_schema_are_used_and_named_later() -> None:
    with StreamReceiver(0) as rx:
        rx.handle_datagram(_frame(seq=1, session=5, person=0))  # its HELLO was lost
        first = rx.poll_new()
        rx.handle_datagram(_hello(person=0))
        rx.handle_datagram(_frame(seq=2, session=5, person=0))
        second = rx.poll_new()
        st_ = rx.stats()
    assert first.joint_names is None and second.joint_names == NAMES
    assert st_["frames_without_schema"] == 1 and st_["frames_accepted"] == 2


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 40), st.integers(0, 3), st.booleans()),
                max_size=60))
def test_receiver_invariants_under_any_datagram_sequence(events) -> None:
    """Frames of a few sessions in any order, some corrupted: counters stay consistent."""
    rx = StreamReceiver(0)  # thread not started: datagrams fed directly
    try:
        for seq, session, corrupt in events:
            pkt = _frame(seq=seq, session=session, person=0)
            if corrupt:
                pkt = pkt[:-2] + bytes([pkt[-2] ^ 0xFF, pkt[-1]])
            rx.handle_datagram(pkt)
            s = rx.stats()
            assert (s["frames_received"]
                    == s["frames_accepted"] + s["duplicates"] + s["reordered_stale"])
            assert s["packets_received"] == (s["frames_received"] + s["hello_received"]
                                             + s["bye_received"] + s["rejected_total"])
            assert s["lost"] >= 0 and s["rejected"].get("internal_error", 0) == 0
        polled = [f for f in rx.drain()]
        by_session: dict[int, list[int]] = {}
        for f in polled:
            by_session.setdefault(f.session, []).append(f.seq)
        for seqs in by_session.values():
            assert all(b > a for a, b in zip(seqs, seqs[1:], strict=False))
    finally:
        rx.close()
