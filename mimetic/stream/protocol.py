"""The ``MMSK`` wire protocol in one namespace (``from mimetic.stream import protocol as P``).

Wire format versions: **1** = unsigned packet (40-byte header, payload, CRC-32); **2** =
signed packet (the same bytes with version 2, then a 32-byte HMAC-SHA256 tag over them, made
with a shared key; :mod:`mimetic.stream.auth`). A sender with a key sends version 2, one
without sends version 1; a receiver with a key accepts only version 2 packets that verify and
are not replays, one without accepts only version 1.

The format (layout table, constants, typed packets, :class:`PacketError`, the signing and
replay rules) is defined in :mod:`mimetic.stream.packets`, the encoders in
:mod:`mimetic.stream.encoding`, the decoder and its validation in
:mod:`mimetic.stream.decoding`, keys and tags in :mod:`mimetic.stream.auth`;
``docs/stream-protocol.md`` describes version 1 for other implementations. This module
re-exports the names that users of the protocol (the stream tests) reach as ``P.<name>``.
"""

from mimetic.stream.auth import sign, verify
from mimetic.stream.decoding import decode, try_decode
from mimetic.stream.encoding import encode_bye, encode_frame, encode_hello
from mimetic.stream.packets import (
    FLAG_LOOP_START,
    FLAG_LOOPING,
    HEADER_SIZE,
    MAX_PACKET_SIZE,
    MIN_PACKET_SIZE,
    PROTOCOL_VERSION,
    SIGNED_VERSION,
    TAG_SIZE,
    UNSIGNED_VERSION,
    Bye,
    ByeReason,
    Frame,
    Hello,
    PacketError,
    PacketType,
    RejectReason,
    frame_packet_size,
    joint_set_id,
    max_frame_joints,
    seq_diff,
)

__all__ = [
    "FLAG_LOOPING",
    "FLAG_LOOP_START",
    "HEADER_SIZE",
    "MAX_PACKET_SIZE",
    "MIN_PACKET_SIZE",
    "PROTOCOL_VERSION",
    "SIGNED_VERSION",
    "TAG_SIZE",
    "UNSIGNED_VERSION",
    "Bye",
    "ByeReason",
    "Frame",
    "Hello",
    "PacketError",
    "PacketType",
    "RejectReason",
    "decode",
    "encode_bye",
    "encode_frame",
    "encode_hello",
    "frame_packet_size",
    "joint_set_id",
    "max_frame_joints",
    "seq_diff",
    "sign",
    "try_decode",
    "verify",
]
