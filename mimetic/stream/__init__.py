"""Live skeleton stream: ``MMSK`` UDP wire format, sender, receiver, shared-key signing.

- :mod:`mimetic.stream.protocol`: the versioned binary packet format in one namespace; defined
  in :mod:`~mimetic.stream.packets`, encoded by :mod:`~mimetic.stream.encoding`, decoded and
  validated by :mod:`~mimetic.stream.decoding`.
- :mod:`mimetic.stream.auth`: the shared key (:func:`load_key`: a file or an environment
  variable, never the command line), HMAC-SHA256 tags, the loopback-or-key rule and the
  receiver's replay checks. Loopback needs no key; a network address needs one (or
  ``insecure``).
- :mod:`mimetic.stream.sender`: :class:`StreamSender` (real-time replay of a
  SkeletonMotion) over a :mod:`~mimetic.stream.transport` (:class:`UdpTransport`), and
  :class:`LossyChannel` (:mod:`~mimetic.stream.lossy`, seeded fault injection for tests);
  :mod:`~mimetic.stream.skeleton_npz` is a minimal skeleton file to replay.
- :mod:`mimetic.stream.receiver`: :class:`StreamReceiver` (threaded UDP receiver with
  loss / duplicate / reorder / restart counting, :mod:`~mimetic.stream.tracking`) handing out
  :class:`ReceivedFrame` (:mod:`~mimetic.stream.received`), and :class:`SkeletonStreamSource`
  (:mod:`~mimetic.stream.source`, per-tick frames for the decision loop; and the scenarios'
  ``udp:`` sources: :func:`~mimetic.stream.source.open_receiver`,
  :func:`~mimetic.stream.source.wait_for_sender`, :class:`StreamConnectError`).

The format is documented in ``docs/stream-protocol.md`` and in :mod:`mimetic.stream.packets`.
"""

from mimetic.stream.auth import load_key
from mimetic.stream.decoding import decode
from mimetic.stream.lossy import LossyChannel
from mimetic.stream.packets import MAX_PACKET_SIZE, PROTOCOL_VERSION, PacketError, RejectReason
from mimetic.stream.received import ReceivedFrame
from mimetic.stream.receiver import StreamReceiver
from mimetic.stream.sender import StreamSender
from mimetic.stream.source import SkeletonStreamSource, StreamConnectError, StreamSample
from mimetic.stream.transport import UdpTransport

__all__ = [
    "MAX_PACKET_SIZE",
    "PROTOCOL_VERSION",
    "LossyChannel",
    "PacketError",
    "ReceivedFrame",
    "RejectReason",
    "SkeletonStreamSource",
    "StreamConnectError",
    "StreamReceiver",
    "StreamSample",
    "StreamSender",
    "UdpTransport",
    "decode",
    "load_key",
]
