"""Seeded fault injection between a stream sender and its transport (a testing hook).

:class:`LossyChannel` wraps a transport and, driven by a seeded
``numpy.random.Generator``, drops, holds back (reorders), duplicates packets and injects
garbage datagrams, logging every datagram it really puts on the wire so a test can predict
the receiver's counters exactly.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mimetic.errors import ConfigError
from mimetic.stream.packets import CRC, HEADER_SIZE, PROTOCOL_VERSION, U32_MASK, PacketType
from mimetic.stream.transport import Transport


@dataclass
class ChannelEvent:
    """One datagram a :class:`LossyChannel` put on the wire (in wire order).

    ``kind``: "pass", "dup" (second copy), "release" (a held packet, late), "garbage"
    (``garbage_kind`` says which). ``source`` = index of the packet handed to ``send``
    (-1 for random garbage).
    """

    kind: str
    data: bytes
    source: int
    garbage_kind: str | None = None


GARBAGE_KINDS = ("random", "truncated", "bitflip", "bad_magic", "bad_version", "nan")


class LossyChannel:
    """Seeded fault injector between a sender and a real transport (testing hook).

    For each packet given to :meth:`send`: first, with probability ``garbage``, one garbage
    datagram is emitted (kind drawn from ``garbage_kinds``: random bytes, a truncated or
    bit-flipped copy of the packet, or a copy with wrong magic / version / a NaN coordinate
    and a re-computed CRC); then one draw ``u`` decides the packet's fate: ``u < loss`` drop;
    ``< loss + reorder`` hold it and release it after 1..``max_delay`` further ``send`` calls;
    ``< loss + reorder + duplicate`` send it twice; else send it. :meth:`flush` (called by
    :meth:`close`) releases what is still held.

    Attributes:
        wire: every datagram really sent, in order (:class:`ChannelEvent`).
        dropped: indices of dropped packets.
    """

    def __init__(
        self,
        transport: Transport,
        rng: np.random.Generator,
        *,
        loss: float = 0.0,
        reorder: float = 0.0,
        duplicate: float = 0.0,
        garbage: float = 0.0,
        max_delay: int = 4,
        garbage_kinds: Sequence[str] = GARBAGE_KINDS,
    ) -> None:
        if min(loss, reorder, duplicate, garbage) < 0 or loss + reorder + duplicate > 1:
            raise ConfigError("probabilities must be >= 0 with loss+reorder+duplicate <= 1",
                              field="loss")
        if max_delay < 1:
            raise ConfigError(f"max_delay must be >= 1, got {max_delay}", field="max_delay")
        unknown = set(garbage_kinds) - set(GARBAGE_KINDS)
        if unknown:
            raise ConfigError(f"unknown garbage kinds {sorted(unknown)}; valid: {GARBAGE_KINDS}",
                              field="garbage_kinds")
        self.transport = transport
        self.rng = rng
        self.loss, self.reorder, self.duplicate, self.garbage = loss, reorder, duplicate, garbage
        self.max_delay = max_delay
        self.garbage_kinds = tuple(garbage_kinds)
        self.wire: list[ChannelEvent] = []
        self.dropped: list[int] = []
        self._held: list[tuple[int, int, bytes]] = []  # (release_at_call, source, data)
        self._calls = 0

    def _emit(self, kind: str, data: bytes, source: int, gkind: str | None = None) -> None:
        self.wire.append(ChannelEvent(kind, data, source, gkind))
        self.transport.send(data)

    def _make_garbage(self, data: bytes) -> tuple[str, bytes]:
        rng = self.rng
        kind = self.garbage_kinds[int(rng.integers(len(self.garbage_kinds)))]
        if kind == "random":
            n = int(rng.integers(0, 200))
            return kind, rng.integers(0, 256, size=n, dtype=np.uint8).tobytes()
        if kind == "truncated":
            return kind, data[: int(rng.integers(0, len(data)))]
        if kind == "bitflip":
            buf = bytearray(data)
            i = int(rng.integers(len(buf)))
            buf[i] ^= 1 << int(rng.integers(8))
            return kind, bytes(buf)
        buf = bytearray(data[:-4])
        if kind == "bad_magic":
            buf[0:4] = b"XXXX"
        elif kind == "bad_version":
            buf[4] = PROTOCOL_VERSION + 1 + int(rng.integers(100))
        elif kind == "nan":
            if buf[5] == PacketType.FRAME:
                n_joints = int.from_bytes(buf[36:38], "little")
                off = HEADER_SIZE + 4 + (n_joints + 7) // 8
                j = int(rng.integers(3 * n_joints))
                buf[off + 4 * j: off + 4 * j + 4] = np.array([np.nan], "<f4").tobytes()
            else:  # not a frame: make the time non-finite instead
                buf[16:24] = np.array([np.inf], "<f8").tobytes()
        return kind, bytes(buf) + CRC.pack(zlib.crc32(bytes(buf)) & U32_MASK)

    def send(self, data: bytes) -> None:
        """Pass one packet through the faulty channel."""
        source = self._calls
        self._calls += 1
        rng = self.rng
        if self.garbage > 0 and rng.random() < self.garbage:
            gkind, junk = self._make_garbage(data)
            self._emit("garbage", junk, -1 if gkind == "random" else source, gkind)
        u = rng.random()
        if u < self.loss:
            self.dropped.append(source)
        elif u < self.loss + self.reorder:
            delay = int(rng.integers(1, self.max_delay + 1))
            self._held.append((source + delay, source, data))
        elif u < self.loss + self.reorder + self.duplicate:
            self._emit("pass", data, source)
            self._emit("dup", data, source)
        else:
            self._emit("pass", data, source)
        due = [h for h in self._held if h[0] <= source]
        if due:
            self._held = [h for h in self._held if h[0] > source]
            for _, src, held in due:
                self._emit("release", held, src)

    def flush(self) -> None:
        """Release every held packet now (in hold order)."""
        held, self._held = self._held, []
        for _, src, data in held:
            self._emit("release", data, src)

    def close(self) -> None:
        """Flush, then close the wrapped transport."""
        self.flush()
        self.transport.close()
