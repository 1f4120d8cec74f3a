"""The ``MMSK`` wire protocol in one namespace (``from mimetic.stream import protocol as P``).

The format (layout table, constants, typed packets, :class:`PacketError`) is defined in
:mod:`mimetic.stream.packets`, the encoders in :mod:`mimetic.stream.encoding`, the decoder and
its validation in :mod:`mimetic.stream.decoding`; ``docs/stream-protocol.md`` describes it for
other implementations. This module re-exports the names that users of the protocol (the
stream tests) reach as ``P.<name>``.
"""

from mimetic.stream.decoding import decode, try_decode
from mimetic.stream.encoding import encode_bye, encode_frame, encode_hello
from mimetic.stream.packets import (
    FLAG_LOOP_START,
    FLAG_LOOPING,
    HEADER_SIZE,
    MAX_PACKET_SIZE,
    MIN_PACKET_SIZE,
    PROTOCOL_VERSION,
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
    "try_decode",
]
