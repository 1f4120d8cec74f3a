"""Wire format of the live skeleton stream (``MMSK`` versions 1 and 2).

One UDP datagram carries exactly one packet; one FRAME packet carries one skeleton frame of
one person. All integers and floats are **little-endian**; coordinates are metres in the
sender's world frame (right-handed, z up), times are seconds.

Version 1 is the unsigned packet; version 2 is the same packet followed by an HMAC-SHA256
tag (a *signed* packet, sent by a sender that has the shared key). Nothing else differs.

Packet layout (``struct`` format ``<4sBBBBIIddIHH`` for the 40-byte header)::

    offset size type     field
    0      4    bytes    magic        b"MMSK"
    4      1    u8       version      1 unsigned, 2 signed (PROTOCOL_VERSION = 2)
    5      1    u8       type         1 HELLO, 2 FRAME, 3 BYE
    6      1    u8       flags        bit0 LOOPING (sender replays forever),
                                      bit1 LOOP_START (FRAME: first frame of pass >= 2);
                                      bits 2-7 reserved, must be 0
    7      1    u8       person       0-based person index (< n_persons of the HELLO)
    8      4    u32      session      random per sender start; a new value = sender restart
    12     4    u32      seq          FRAME: frame sequence number (0, 1, 2, ... per session,
                                      wraps 2**32 -> 0, compared with serial-number arithmetic);
                                      HELLO and BYE: the seq of the next FRAME to be sent
                                      (BYE: one past the last FRAME sent)
    16     8    f64      source_time  sender monotonic clock [s] since the stream started
    24     8    f64      send_time    sender wall clock time.time() [s] at encoding (latency;
                                      for signed packets also their freshness, see below)
    32     4    u32      joint_set    CRC-32 of "\\n".join(joint_names) in UTF-8
    36     2    u16      n_joints     J (>= 1)
    38     2    u16      payload_len  L, bytes of payload that follow
    40     L    bytes    payload      depends on type, below
    40+L   4    u32      crc32        zlib.crc32 of bytes [0, 40+L)
    44+L   32   bytes    tag          version 2 only: HMAC-SHA256(key, bytes [0, 44+L))

FRAME payload (L = 4 + ceil(J/8) + 12 J)::

    u32            frame_index   index of the frame in the recording (resets on each pass)
    ceil(J/8) u8   valid         bit j % 8 of byte j // 8 (LSB first) = joint j is valid;
                                 padding bits must be 0
    J*3 f32        positions     x, y, z [m] of joint 0, then joint 1, ...; invalid joints
                                 are sent as 0.0; NaN / inf is never allowed

HELLO (schema) payload (L = 24 + sum(1 + len(name_j)))::

    f64  fps         frame rate of the recording [Hz]
    f64  rate        rate the sender sends at [Hz]
    u32  n_frames    frames in the recording (0 = unknown)
    u8   n_persons   persons this sender streams (person < n_persons)
    3 u8 reserved    0
    J x (u8 length, UTF-8 bytes)   joint names, 1..255 bytes each, no "\\n"

BYE payload (L = 4): ``u8 reason`` (0 end of recording, 1 interrupted), 3 reserved zero bytes.

A sender sends HELLO for every person first and then every ``hello_interval`` seconds (so
a receiver that starts late, or lost the first HELLO, learns the joint names), then one
FRAME per person per tick, and one BYE per person when it stops. A datagram is never longer
than :data:`MAX_PACKET_SIZE` (1472 bytes = an Ethernet MTU minus IPv4 and UDP headers, so a
packet is never fragmented), which bounds J at 117 joints per frame (114 signed).

**Signing** (:mod:`mimetic.stream.auth`). The key is a shared secret of at least 16 bytes,
read from a file or an environment variable (never the command line). A receiver *with* a
key accepts only version-2 packets whose tag verifies (constant-time compare), and rejects
replays: a FRAME whose sequence number it has already seen or that is older than its
tracking window, a packet of an older session (one it retired, or whose ``send_time`` is
not later than the newest packet of the current session), and a packet whose ``send_time``
is further than ``max_age_s`` from its own clock (an old capture replayed to a receiver that
just started; the two machines' clocks must agree within ``max_age_s``). A receiver
*without* a key accepts version 1 and rejects version 2 (``no_key``: it could not verify it),
so unsigned loopback streaming works unchanged when neither end has a key.

Encoding is in :mod:`mimetic.stream.encoding`, decoding and validation in
:mod:`mimetic.stream.decoding`; :mod:`mimetic.stream.protocol` gathers the API in one namespace.
"""

from __future__ import annotations

import enum
import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mimetic.errors import DataFormatError

MAGIC = b"MMSK"
PROTOCOL_VERSION = 2
"""Newest version: 2 = signed (tag after the CRC); 1 = unsigned (still sent and accepted)."""
UNSIGNED_VERSION = 1
SIGNED_VERSION = 2
TAG_SIZE = 32
"""Bytes of the HMAC-SHA256 tag that ends a signed (version 2) packet."""
MAX_PACKET_SIZE = 1472
"""Largest datagram [bytes] a sender emits and a decoder accepts."""

HEADER = struct.Struct("<4sBBBBIIddIHH")
CRC = struct.Struct("<I")
HEADER_SIZE = HEADER.size  # 40
MIN_PACKET_SIZE = HEADER_SIZE + CRC.size  # 44

HELLO_FIXED = struct.Struct("<ddIB3x")  # 24 bytes
FRAME_FIXED = struct.Struct("<I")
BYE_FIXED = struct.Struct("<B3x")

FLAG_LOOPING = 0x01
FLAG_LOOP_START = 0x02
RESERVED_FLAGS = 0xFF & ~(FLAG_LOOPING | FLAG_LOOP_START)

SEQ_MODULO = 1 << 32
U32_MASK = SEQ_MODULO - 1


class PacketType(enum.IntEnum):
    """Packet type (byte 5)."""

    HELLO = 1
    FRAME = 2
    BYE = 3


class ByeReason(enum.IntEnum):
    """Why a sender stopped (BYE payload)."""

    END = 0
    INTERRUPTED = 1


class RejectReason(str, enum.Enum):
    """Why a datagram (or, at the receiver, a frame) was rejected."""

    TOO_SHORT = "too_short"
    TRUNCATED = "truncated"
    TOO_LONG = "too_long"
    BAD_MAGIC = "bad_magic"
    BAD_VERSION = "bad_version"
    BAD_CRC = "bad_crc"
    BAD_TYPE = "bad_type"
    BAD_FLAGS = "bad_flags"
    LENGTH_MISMATCH = "length_mismatch"
    N_JOINTS_MISMATCH = "n_joints_mismatch"
    NON_FINITE = "non_finite"
    BAD_FIELD = "bad_field"
    BAD_SCHEMA = "bad_schema"
    JOINT_SET_MISMATCH = "joint_set_mismatch"
    # receiver level (the packet decoded, but does not fit what the receiver knows)
    SCHEMA_MISMATCH = "schema_mismatch"
    UNEXPECTED_JOINT_SET = "unexpected_joint_set"
    INTERNAL_ERROR = "internal_error"
    # authentication (a receiver with a key; mimetic.stream.auth)
    UNSIGNED = "unsigned"
    BAD_SIGNATURE = "bad_signature"
    NO_KEY = "no_key"
    REPLAYED = "replayed"
    CLOCK_SKEW = "clock_skew"


AUTH_REASONS = (RejectReason.UNSIGNED, RejectReason.BAD_SIGNATURE, RejectReason.NO_KEY,
                RejectReason.REPLAYED, RejectReason.CLOCK_SKEW)
"""The reject reasons of packets dropped for authentication or as replays."""


class PacketError(DataFormatError):
    """A datagram that is not a valid ``MMSK`` packet.

    Args:
        reason: the typed reason (:class:`RejectReason`).
        message: human-readable detail.
        field: the offending header/payload field, if any.
    """

    def __init__(self, reason: RejectReason, message: str, *, field: str | None = None) -> None:
        self.reason = reason
        super().__init__(f"{reason.value}: {message}", path="<packet>", field=field)


@dataclass(frozen=True)
class Header:
    """Fields common to every packet (see the module docstring for units)."""

    ptype: PacketType
    flags: int
    person: int
    session: int
    seq: int
    source_time: float
    send_time: float
    joint_set: int
    n_joints: int


@dataclass(frozen=True)
class Hello:
    """Schema packet: joint names and rates of one person's stream."""

    header: Header
    fps: float
    rate: float
    n_frames: int
    n_persons: int
    joint_names: tuple[str, ...]


@dataclass(frozen=True)
class Frame:
    """One skeleton frame: ``positions`` (J,3) float32 [m], ``valid`` (J,) bool."""

    header: Header
    frame_index: int
    positions: np.ndarray = field(repr=False)
    valid: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class Bye:
    """End of a person's stream; ``header.seq`` is one past the last FRAME seq sent."""

    header: Header
    reason: int


Packet = Hello | Frame | Bye


def joint_set_id(joint_names: Sequence[str]) -> int:
    """CRC-32 (u32) identifying an ordered joint-name list."""
    return zlib.crc32("\n".join(joint_names).encode("utf-8")) & U32_MASK


def frame_packet_size(n_joints: int, *, signed: bool = False) -> int:
    """Size [bytes] of a FRAME packet with ``n_joints`` joints (``signed``: version 2)."""
    return (MIN_PACKET_SIZE + FRAME_FIXED.size + (n_joints + 7) // 8 + 12 * n_joints
            + (TAG_SIZE if signed else 0))


def max_frame_joints(*, signed: bool = False) -> int:
    """Largest joint count whose FRAME packet fits in :data:`MAX_PACKET_SIZE`."""
    j = 1
    while frame_packet_size(j + 1, signed=signed) <= MAX_PACKET_SIZE:
        j += 1
    return j


def seq_diff(new: int, ref: int) -> int:
    """Signed serial-number distance ``new - ref`` of two u32 sequence numbers.

    In ``[-2**31, 2**31)``: positive = ``new`` is ahead of ``ref`` (RFC 1982 style, so the wrap
    2**32 -> 0 is handled).
    """
    d = (new - ref) & U32_MASK
    return d - SEQ_MODULO if d >= (1 << 31) else d
