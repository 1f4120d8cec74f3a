"""Decoding and validation of ``MMSK`` datagrams (format in :mod:`mimetic.stream.packets`).

Decoding (:func:`decode`) checks, in this order: size bounds, magic, version (1 unsigned or
2 signed), payload length against the datagram size, CRC, the signature (with a key: a
version-1 packet is ``unsigned``, a tag that does not verify ``bad_signature``; without a key
a version-2 packet is ``no_key``), type, reserved flag bits, then the fields (finite times,
n_joints against the payload size, padding bits, finite coordinates, UTF-8 names whose CRC-32
equals ``joint_set``). So nothing of a packet that fails authentication is interpreted beyond
its length. Any failure raises :class:`PacketError` whose ``reason`` is one of
:class:`RejectReason`; no other exception escapes :func:`decode` for any input bytes.
"""

from __future__ import annotations

import math
import zlib

import numpy as np

from mimetic.stream.auth import verify
from mimetic.stream.packets import (
    BYE_FIXED,
    CRC,
    FRAME_FIXED,
    HEADER,
    HEADER_SIZE,
    HELLO_FIXED,
    MAGIC,
    MAX_PACKET_SIZE,
    MIN_PACKET_SIZE,
    RESERVED_FLAGS,
    SIGNED_VERSION,
    TAG_SIZE,
    U32_MASK,
    UNSIGNED_VERSION,
    Bye,
    Frame,
    Header,
    Hello,
    Packet,
    PacketError,
    PacketType,
    RejectReason,
    joint_set_id,
)


def decode(data: bytes | bytearray | memoryview, key: bytes | None = None) -> Packet:
    """Decode one datagram; with ``key``, only a signed packet whose tag verifies.

    Returns:
        a :class:`Hello`, :class:`Frame` or :class:`Bye`.

    Raises:
        PacketError: with a typed ``reason`` for anything malformed (the only exception this
            function raises, whatever the input bytes).
    """
    if not isinstance(data, bytes | bytearray | memoryview):
        raise PacketError(RejectReason.BAD_FIELD, f"expected bytes, got {type(data).__name__}")
    buf = bytes(data)
    size = len(buf)
    if size < MIN_PACKET_SIZE:
        raise PacketError(
            RejectReason.TOO_SHORT, f"{size} bytes < minimum {MIN_PACKET_SIZE}"
        )
    if size > MAX_PACKET_SIZE:
        raise PacketError(RejectReason.TOO_LONG, f"{size} bytes > maximum {MAX_PACKET_SIZE}")
    (magic, version, ptype, flags, person, session, seq, source_time, send_time, joint_set,
     n_joints, payload_len) = HEADER.unpack_from(buf, 0)
    if magic != MAGIC:
        raise PacketError(RejectReason.BAD_MAGIC, f"magic {magic!r} != {MAGIC!r}", field="magic")
    if version not in (UNSIGNED_VERSION, SIGNED_VERSION):
        raise PacketError(
            RejectReason.BAD_VERSION,
            f"version {version} not supported (expected {UNSIGNED_VERSION} or "
            f"{SIGNED_VERSION})",
            field="version",
        )
    signed = version == SIGNED_VERSION
    tag_size = TAG_SIZE if signed else 0
    expected_size = HEADER_SIZE + payload_len + CRC.size + tag_size
    if expected_size != size:
        # checked before the CRC so that a truncated packet gets its own reason
        raise PacketError(
            RejectReason.TRUNCATED if size < expected_size else RejectReason.LENGTH_MISMATCH,
            f"payload_len {payload_len} needs {expected_size} bytes, datagram has {size}",
            field="payload_len",
        )
    end = size - tag_size  # bytes covered by the tag: header, payload, CRC
    (crc,) = CRC.unpack_from(buf, end - CRC.size)
    if zlib.crc32(buf[: end - CRC.size]) & U32_MASK != crc:
        raise PacketError(RejectReason.BAD_CRC, "CRC-32 mismatch", field="crc32")
    if key is not None and not signed:
        raise PacketError(RejectReason.UNSIGNED, "unsigned packet, but a key is set",
                          field="version")
    if key is None and signed:
        raise PacketError(RejectReason.NO_KEY, "signed packet, but no key is set to verify it",
                          field="tag")
    if key is not None and not verify(buf[:end], buf[end:], key):
        raise PacketError(RejectReason.BAD_SIGNATURE, "HMAC-SHA256 tag does not verify "
                          "(another key, or altered)", field="tag")
    try:
        kind = PacketType(ptype)
    except ValueError:
        raise PacketError(RejectReason.BAD_TYPE, f"unknown type {ptype}", field="type") from None
    if flags & RESERVED_FLAGS:
        raise PacketError(RejectReason.BAD_FLAGS, f"reserved bits in {flags:#04x}", field="flags")
    if not (math.isfinite(source_time) and math.isfinite(send_time)):
        raise PacketError(RejectReason.NON_FINITE, "non-finite time", field="source_time")
    if n_joints < 1:
        raise PacketError(RejectReason.N_JOINTS_MISMATCH, "n_joints is 0", field="n_joints")
    header = Header(kind, flags, person, session, seq, source_time, send_time, joint_set,
                    n_joints)
    payload = buf[HEADER_SIZE: HEADER_SIZE + payload_len]
    if kind is PacketType.FRAME:
        return _decode_frame(header, payload)
    if kind is PacketType.HELLO:
        return _decode_hello(header, payload)
    return _decode_bye(header, payload)


def _decode_frame(header: Header, payload: bytes) -> Frame:
    n = header.n_joints
    nbytes = (n + 7) // 8
    expected = FRAME_FIXED.size + nbytes + 12 * n
    if len(payload) != expected:
        raise PacketError(
            RejectReason.N_JOINTS_MISMATCH,
            f"FRAME payload of {len(payload)} bytes, {expected} expected for {n} joints",
            field="n_joints",
        )
    (frame_index,) = FRAME_FIXED.unpack_from(payload, 0)
    off = FRAME_FIXED.size
    bits = np.frombuffer(payload, dtype=np.uint8, count=nbytes, offset=off)
    valid_all = np.unpackbits(bits, bitorder="little")
    if valid_all[n:].any():
        raise PacketError(RejectReason.BAD_FIELD, "padding bits set", field="valid")
    pos = np.frombuffer(payload, dtype="<f4", count=3 * n, offset=off + nbytes).reshape(n, 3)
    if not np.isfinite(pos).all():
        raise PacketError(RejectReason.NON_FINITE, "NaN or inf coordinate", field="positions")
    return Frame(header, frame_index, pos.copy(), valid_all[:n].astype(bool))


def _decode_hello(header: Header, payload: bytes) -> Hello:
    if len(payload) < HELLO_FIXED.size:
        raise PacketError(RejectReason.BAD_SCHEMA, "HELLO payload too short", field="payload")
    fps, rate, n_frames, n_persons = HELLO_FIXED.unpack_from(payload, 0)
    if payload[HELLO_FIXED.size - 3: HELLO_FIXED.size] != b"\0\0\0":
        raise PacketError(RejectReason.BAD_FIELD, "reserved bytes not zero", field="reserved")
    if not (math.isfinite(fps) and math.isfinite(rate)):
        raise PacketError(RejectReason.NON_FINITE, "non-finite fps or rate", field="fps")
    if fps <= 0 or rate <= 0:
        raise PacketError(RejectReason.BAD_FIELD, f"fps {fps}, rate {rate} not > 0", field="fps")
    if n_persons < 1 or header.person >= n_persons:
        raise PacketError(
            RejectReason.BAD_FIELD,
            f"person {header.person} not < n_persons {n_persons}",
            field="n_persons",
        )
    names: list[str] = []
    off = HELLO_FIXED.size
    for j in range(header.n_joints):
        if off >= len(payload):
            raise PacketError(
                RejectReason.N_JOINTS_MISMATCH, f"only {j} of {header.n_joints} names",
                field="joint_names",
            )
        length = payload[off]
        raw = payload[off + 1: off + 1 + length]
        if length == 0 or len(raw) != length:
            raise PacketError(RejectReason.BAD_SCHEMA, f"name {j} truncated or empty",
                              field="joint_names")
        try:
            name = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise PacketError(RejectReason.BAD_SCHEMA, f"name {j} is not UTF-8",
                              field="joint_names") from None
        if "\n" in name:
            raise PacketError(RejectReason.BAD_SCHEMA, f"name {j} has a newline",
                              field="joint_names")
        names.append(name)
        off += 1 + length
    if off != len(payload):
        raise PacketError(
            RejectReason.N_JOINTS_MISMATCH,
            f"{len(payload) - off} bytes after {header.n_joints} names",
            field="joint_names",
        )
    if joint_set_id(names) != header.joint_set:
        raise PacketError(
            RejectReason.JOINT_SET_MISMATCH, "joint names do not hash to joint_set",
            field="joint_set",
        )
    return Hello(header, fps, rate, n_frames, n_persons, tuple(names))


def _decode_bye(header: Header, payload: bytes) -> Bye:
    if len(payload) != BYE_FIXED.size:
        raise PacketError(RejectReason.LENGTH_MISMATCH, "BYE payload must be 4 bytes",
                          field="payload")
    (reason,) = BYE_FIXED.unpack_from(payload, 0)
    if payload[1:] != b"\0\0\0":
        raise PacketError(RejectReason.BAD_FIELD, "reserved bytes not zero", field="reserved")
    return Bye(header, reason)


def try_decode(data: bytes | bytearray | memoryview, key: bytes | None = None
               ) -> tuple[Packet | None, RejectReason | None]:
    """Like :func:`decode` but returns ``(packet, None)`` or ``(None, reason)``."""
    try:
        return decode(data, key), None
    except PacketError as exc:
        return None, exc.reason
