"""Encoding of ``MMSK`` packets: HELLO, FRAME and BYE datagrams.

The format is defined in :mod:`mimetic.stream.packets`. Every encoder checks its fields (u32
ranges, finite times, reserved flag bits, the packet size against
:data:`~mimetic.stream.packets.MAX_PACKET_SIZE`) and raises
:class:`~mimetic.errors.DataFormatError` rather than put a packet on the wire that a receiver
would reject. With a ``key`` (bytes, :mod:`mimetic.stream.auth`) an encoder writes a signed
(version 2) packet: the version-1 bytes with version 2 and the HMAC-SHA256 tag appended.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence

import numpy as np

from mimetic.errors import DataFormatError
from mimetic.stream.auth import sign
from mimetic.stream.packets import (
    BYE_FIXED,
    CRC,
    FRAME_FIXED,
    HEADER,
    HELLO_FIXED,
    MAGIC,
    MAX_PACKET_SIZE,
    MIN_PACKET_SIZE,
    RESERVED_FLAGS,
    SIGNED_VERSION,
    TAG_SIZE,
    U32_MASK,
    UNSIGNED_VERSION,
    ByeReason,
    PacketType,
    joint_set_id,
    max_frame_joints,
)


def check_u32(name: str, value: int) -> None:
    """Raise :class:`DataFormatError` (``field=name``) unless ``value`` fits in a u32."""
    if not 0 <= value <= U32_MASK:
        raise DataFormatError(f"must be a u32 (0..{U32_MASK}), got {value}", field=name)


def _pack(
    ptype: PacketType,
    payload: bytes,
    *,
    flags: int,
    person: int,
    session: int,
    seq: int,
    source_time: float,
    send_time: float,
    joint_set: int,
    n_joints: int,
    key: bytes | None = None,
) -> bytes:
    if flags & RESERVED_FLAGS or not 0 <= flags <= 0xFF:
        raise DataFormatError(f"reserved flag bits set: {flags:#x}", field="flags")
    if not 0 <= person <= 0xFF:
        raise DataFormatError(f"person must be 0..255, got {person}", field="person")
    check_u32("session", session)
    check_u32("seq", seq)
    check_u32("joint_set", joint_set)
    if not 1 <= n_joints <= 0xFFFF:
        raise DataFormatError(f"n_joints must be 1..65535, got {n_joints}", field="n_joints")
    if not (math.isfinite(source_time) and math.isfinite(send_time)):
        raise DataFormatError("times must be finite", field="source_time")
    signed = key is not None
    total = MIN_PACKET_SIZE + len(payload) + (TAG_SIZE if signed else 0)
    if total > MAX_PACKET_SIZE:
        raise DataFormatError(
            f"packet of {total} bytes exceeds MAX_PACKET_SIZE={MAX_PACKET_SIZE} "
            f"({n_joints} joints; at most {max_frame_joints(signed=signed)} joints fit in a "
            f"{'signed ' if signed else ''}FRAME)",
            field="payload",
        )
    head = HEADER.pack(
        MAGIC, SIGNED_VERSION if signed else UNSIGNED_VERSION, int(ptype), flags, person,
        session, seq, float(source_time), float(send_time), joint_set, n_joints, len(payload),
    )
    body = head + payload
    body += CRC.pack(zlib.crc32(body) & U32_MASK)
    return body + sign(body, key) if key is not None else body


def encode_hello(
    joint_names: Sequence[str],
    *,
    fps: float,
    rate: float,
    n_frames: int,
    n_persons: int = 1,
    person: int = 0,
    session: int,
    seq: int,
    source_time: float,
    send_time: float,
    flags: int = 0,
    key: bytes | None = None,
) -> bytes:
    """Encode a HELLO (schema) packet.

    Args:
        joint_names: ordered joint names (1..255 UTF-8 bytes each, no newline).
        fps: frame rate of the recording [Hz]; rate: send rate [Hz].
        n_frames: frames in the recording (0 = unknown); n_persons: persons streamed.
        seq: sequence number of the next FRAME to be sent.
        source_time: sender monotonic time since stream start [s]; send_time: time.time() [s].
        key: sign the packet with this key (version 2); None = unsigned (version 1).

    Raises:
        DataFormatError: a field is out of range or the packet would be too large.
    """
    names = tuple(joint_names)
    if not names:
        raise DataFormatError("at least one joint name is needed", field="joint_names")
    if not (math.isfinite(fps) and fps > 0 and math.isfinite(rate) and rate > 0):
        raise DataFormatError(f"fps and rate must be > 0, got {fps}, {rate}", field="fps")
    check_u32("n_frames", int(n_frames))
    if not 1 <= n_persons <= 0xFF or not 0 <= person < n_persons:
        raise DataFormatError(
            f"need 1 <= n_persons <= 255 and 0 <= person < n_persons, got {n_persons}, {person}",
            field="n_persons",
        )
    parts = [HELLO_FIXED.pack(float(fps), float(rate), int(n_frames), int(n_persons))]
    for name in names:
        raw = name.encode("utf-8")
        if not 1 <= len(raw) <= 255 or "\n" in name:
            raise DataFormatError(
                f"joint name {name!r} must be 1..255 UTF-8 bytes without newline",
                field="joint_names",
            )
        parts.append(bytes([len(raw)]) + raw)
    return _pack(
        PacketType.HELLO, b"".join(parts), flags=flags, person=person, session=session,
        seq=seq, source_time=source_time, send_time=send_time,
        joint_set=joint_set_id(names), n_joints=len(names), key=key,
    )


def pack_frame_bodies(positions: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The FRAME payload after ``frame_index``, for one frame or many: valid bits, coordinates.

    Args:
        positions: (..., J, 3) positions [m]; may be non-finite only where ``ok`` is False.
        ok: (..., J) bool, the joints sent as valid.

    Returns:
        ``(bits, pos32)``: (..., ceil(J/8)) uint8 valid bits (LSB first) and (..., J, 3)
        little-endian float32 coordinates, 0.0 where not ``ok``.

    Raises:
        DataFormatError: a valid coordinate is beyond the float32 range.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        pos32 = np.where(ok[..., None], positions, 0.0).astype("<f4")
    if not np.isfinite(pos32).all():  # finite float64 beyond float32 range
        raise DataFormatError("positions overflow float32", field="positions")
    return np.packbits(ok, axis=-1, bitorder="little"), pos32


def encode_frame(
    positions: np.ndarray,
    valid: np.ndarray | None = None,
    *,
    joint_set: int,
    session: int,
    seq: int,
    source_time: float,
    send_time: float,
    frame_index: int = 0,
    person: int = 0,
    flags: int = 0,
    key: bytes | None = None,
) -> bytes:
    """Encode a FRAME packet.

    Args:
        positions: (J,3) joint positions [m]; a joint with a non-finite coordinate is sent
            as invalid; invalid joints are sent as 0.
        valid: (J,) bool; None = all finite joints valid.
        joint_set: :func:`joint_set_id` of the joint names.
        seq: frame sequence number (u32). frame_index: index in the recording.
        source_time: sender monotonic time since stream start [s]; send_time: time.time() [s].
        key: sign the packet with this key (version 2); None = unsigned (version 1).

    Raises:
        DataFormatError: bad shapes or fields, or more joints than fit in a packet.
    """
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] < 1:
        raise DataFormatError(f"positions must be (J,3), got {pos.shape}", field="positions")
    n = pos.shape[0]
    finite = np.isfinite(pos).all(axis=1)
    check_u32("frame_index", int(frame_index))
    ok = finite if valid is None else (np.asarray(valid, dtype=bool).reshape(n) & finite)
    bits, pos32 = pack_frame_bodies(pos, ok)
    payload = FRAME_FIXED.pack(frame_index) + bits.tobytes() + pos32.tobytes()
    return _pack(
        PacketType.FRAME, payload, flags=flags, person=person, session=session, seq=seq,
        source_time=source_time, send_time=send_time, joint_set=joint_set, n_joints=n, key=key,
    )


def encode_frame_raw(
    payload_body: bytes,
    *,
    n_joints: int,
    joint_set: int,
    session: int,
    seq: int,
    source_time: float,
    send_time: float,
    frame_index: int,
    person: int = 0,
    flags: int = 0,
    key: bytes | None = None,
) -> bytes:
    """Fast path of :func:`encode_frame` for pre-packed ``valid bits + float32 coords``.

    ``payload_body`` must be ``bits.tobytes() + pos32.tobytes()`` of one frame of
    :func:`pack_frame_bodies` (the sender prepares these once per recording).
    """
    return _pack(
        PacketType.FRAME, FRAME_FIXED.pack(frame_index) + payload_body, flags=flags,
        person=person, session=session, seq=seq, source_time=source_time,
        send_time=send_time, joint_set=joint_set, n_joints=n_joints, key=key,
    )


def encode_bye(
    *,
    joint_set: int,
    n_joints: int,
    session: int,
    seq: int,
    source_time: float,
    send_time: float,
    reason: ByeReason = ByeReason.END,
    person: int = 0,
    flags: int = 0,
    key: bytes | None = None,
) -> bytes:
    """Encode a BYE packet; ``seq`` = one past the last FRAME sequence number sent."""
    return _pack(
        PacketType.BYE, BYE_FIXED.pack(int(reason)), flags=flags, person=person,
        session=session, seq=seq, source_time=source_time, send_time=send_time,
        joint_set=joint_set, n_joints=n_joints, key=key,
    )
