"""Real-time replay of a skeleton recording as ``MMSK`` UDP packets (loopback by default).

:class:`StreamSender` sends frame ``k`` at the deadline ``t0 + k / rate`` of a monotonic clock
(sleeping until each deadline, so errors never accumulate: a late frame is sent at once and
the next deadline is unchanged). At a rate other than the recording's fps the frame shown at
time ``t = k / rate`` is the recording frame ``floor(t * fps)`` (nearest earlier sample, no
interpolation, so validity masks stay true to the data).

:class:`LossyChannel` is a testing hook: it wraps a transport and, driven by a seeded
``numpy.random.Generator``, drops, holds back (reorders), duplicates packets and injects
garbage datagrams, logging every datagram it really puts on the wire so a test can predict
the receiver's counters exactly.
"""

from __future__ import annotations

import ipaddress
import json
import logging
import math
import socket
import time
import zipfile
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from mimetic.errors import ConfigError, DataFormatError
from mimetic.mocap.skeleton import SkeletonMotion
from mimetic.stream import protocol as P

log = logging.getLogger(__name__)

DEFAULT_PORT = 47800


@runtime_checkable
class MotionLike(Protocol):
    """What the sender needs of a :class:`mimetic.mocap.skeleton.SkeletonMotion`."""

    joint_names: tuple[str, ...]
    positions: np.ndarray  # (T,J,3) [m]
    valid: np.ndarray  # (T,J) bool
    fps: float  # [Hz]


class Transport(Protocol):
    """Something that puts one datagram on the wire."""

    def send(self, data: bytes) -> None: ...

    def close(self) -> None: ...


def resolve_host(host: str, *, allow_non_loopback: bool = False) -> str:
    """Resolve ``host`` to an IPv4 address, refusing non-loopback addresses.

    Raises:
        ConfigError: unknown host, or not loopback and ``allow_non_loopback`` is False.
    """
    try:
        infos = socket.getaddrinfo(host, None, socket.AF_INET, socket.SOCK_DGRAM)
    except (socket.gaierror, UnicodeError) as exc:
        raise ConfigError(f"cannot resolve host {host!r}: {exc}", field="host") from None
    addr = infos[0][4][0]
    if not ipaddress.ip_address(addr).is_loopback and not allow_non_loopback:
        raise ConfigError(
            f"host {host!r} ({addr}) is not a loopback address; this machine only allows "
            "loopback traffic (use 127.0.0.1, or pass allow_non_loopback / "
            "--allow-non-loopback on purpose)",
            field="host",
        )
    return addr


class UdpTransport:
    """Unconnected UDP socket sending to ``(host, port)``.

    Args:
        host: destination (loopback unless ``allow_non_loopback``).
        port: destination UDP port.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, *,
                 allow_non_loopback: bool = False) -> None:
        if not 1 <= port <= 65535:
            raise ConfigError(f"port must be 1..65535, got {port}", field="port")
        self.address = (resolve_host(host, allow_non_loopback=allow_non_loopback), port)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.send_errors = 0

    def send(self, data: bytes) -> None:
        """Send one datagram (an OS error is counted in ``send_errors``, not raised)."""
        try:
            self._sock.sendto(data, self.address)
        except OSError as exc:  # e.g. ENOBUFS; UDP is best effort
            self.send_errors += 1
            log.debug("send failed: %s", exc)

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()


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
            buf[4] = P.PROTOCOL_VERSION + 1 + int(rng.integers(100))
        elif kind == "nan":
            if buf[5] == P.PacketType.FRAME:
                n_joints = int.from_bytes(buf[36:38], "little")
                off = P.HEADER_SIZE + 4 + (n_joints + 7) // 8
                j = int(rng.integers(3 * n_joints))
                buf[off + 4 * j: off + 4 * j + 4] = np.array([np.nan], "<f4").tobytes()
            else:  # not a frame: make the time non-finite instead
                buf[16:24] = np.array([np.inf], "<f8").tobytes()
        return kind, bytes(buf) + P.CRC.pack(zlib.crc32(bytes(buf)) & P.U32_MASK)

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


@dataclass
class SendSummary:
    """What a :meth:`StreamSender.run` did (times in s)."""

    session: int
    frames_sent: int = 0
    hellos_sent: int = 0
    byes_sent: int = 0
    packets_sent: int = 0
    bytes_sent: int = 0
    duration_s: float = 0.0
    passes: int = 0
    late_frames: int = 0
    max_lateness_s: float = 0.0
    rate: float = 0.0
    interrupted: bool = False
    first_seq: int = 0
    next_seq: int = 0
    persons: int = 1
    extra: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """JSON-ready dict."""
        d = dict(self.__dict__)
        d.pop("extra")
        d.update(self.extra)
        return d


class _PreparedPerson:
    """Per-person payloads packed once (valid bits + float32 coordinates per frame)."""

    def __init__(self, motion: MotionLike, person: int) -> None:
        names = tuple(str(n) for n in motion.joint_names)
        pos = np.asarray(motion.positions, dtype=np.float64)
        if pos.ndim != 3 or pos.shape[2] != 3 or pos.shape[1] != len(names) or len(pos) == 0:
            raise DataFormatError(
                f"positions must be (T>=1, J={len(names)}, 3), got {pos.shape}",
                path=getattr(motion, "source", None), field="positions",
            )
        valid = np.asarray(motion.valid, dtype=bool)
        if valid.shape != pos.shape[:2]:
            raise DataFormatError(f"valid must be {pos.shape[:2]}, got {valid.shape}",
                                  path=getattr(motion, "source", None), field="valid")
        n_joints = len(names)
        if P.frame_packet_size(n_joints) > P.MAX_PACKET_SIZE:
            raise DataFormatError(
                f"{n_joints} joints do not fit in one packet (max {P.max_frame_joints()})",
                path=getattr(motion, "source", None), field="joint_names",
            )
        finite = np.isfinite(pos).all(axis=2)
        ok = valid & finite
        with np.errstate(over="ignore", invalid="ignore"):
            pos32 = np.where(ok[..., None], pos, 0.0).astype("<f4")
        if not np.isfinite(pos32).all():
            raise DataFormatError("positions overflow float32", field="positions")
        bits = np.packbits(ok, axis=1, bitorder="little")
        self.bodies = [bits[t].tobytes() + pos32[t].tobytes() for t in range(len(pos))]
        self.names = names
        self.n_joints = n_joints
        self.joint_set = P.joint_set_id(names)
        self.n_frames = len(pos)
        self.person = person


class StreamSender:
    """Replay one or more skeleton recordings (persons) in real time as ``MMSK`` packets.

    Args:
        motions: a SkeletonMotion (or a sequence of them, one per person, same fps; the
            shortest sets the length). The wire ``person`` index is the position in this
            sequence (0-based), not ``SkeletonMotion.person`` (1-based).
        port, host: destination (host must be loopback unless ``allow_non_loopback``).
        rate: send rate [Hz] (default: the recording's fps).
        loop: replay forever (frame sequence numbers keep increasing across passes).
        hello_interval: seconds between periodic HELLO packets (>0).
        transport: a ready transport (e.g. a :class:`LossyChannel`); overrides host/port.
        rng: draws the random session id (default: an unseeded generator).
        session: force the session id (u32) instead of drawing it.
        first_seq: sequence number of the first frame (u32; tests of the 2**32 wrap).
        clock, sleep: monotonic clock [s] and sleep function (replaceable for tests).
    """

    def __init__(
        self,
        motions: MotionLike | Sequence[MotionLike],
        *,
        port: int = DEFAULT_PORT,
        host: str = "127.0.0.1",
        rate: float | None = None,
        loop: bool = False,
        hello_interval: float = 1.0,
        transport: Transport | None = None,
        allow_non_loopback: bool = False,
        rng: np.random.Generator | None = None,
        session: int | None = None,
        first_seq: int = 0,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        items = [motions] if isinstance(motions, MotionLike) else list(motions)
        if not items or len(items) > 255:
            raise ConfigError(f"need 1..255 motions, got {len(items)}", field="motions")
        fps = float(items[0].fps)
        if not (math.isfinite(fps) and fps > 0):
            raise ConfigError(f"fps must be > 0, got {fps}", field="fps")
        if any(abs(float(m.fps) - fps) > 1e-9 * fps for m in items):
            raise ConfigError("all persons must share one fps", field="fps")
        self.persons = [_PreparedPerson(m, i) for i, m in enumerate(items)]
        self.fps = fps
        self.rate = fps if rate is None else float(rate)
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise ConfigError(f"rate must be > 0 Hz, got {rate}", field="rate")
        if not hello_interval > 0:
            raise ConfigError(f"hello_interval must be > 0 s, got {hello_interval}",
                              field="hello_interval")
        P._check_u32("first_seq", first_seq)
        self.n_frames = min(p.n_frames for p in self.persons)
        self.loop = loop
        self.hello_interval = float(hello_interval)
        self.transport: Transport = (
            transport if transport is not None
            else UdpTransport(host, port, allow_non_loopback=allow_non_loopback)
        )
        if session is None:
            gen = rng if rng is not None else np.random.default_rng()
            session = int(gen.integers(0, 1 << 32, dtype=np.uint64))
        P._check_u32("session", session)
        self.session = session
        self.first_seq = first_seq
        self._clock = clock
        self._sleep = sleep
        self._seq = first_seq
        self._t0: float | None = None
        self.summary = SendSummary(session=session, rate=self.rate, first_seq=first_seq,
                                   next_seq=first_seq, persons=len(self.persons))

    # -- context manager -----------------------------------------------------------------
    def __enter__(self) -> StreamSender:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the transport (a :class:`LossyChannel` flushes what it holds first)."""
        self.transport.close()

    # -- packets -------------------------------------------------------------------------
    def _now(self) -> float:
        if self._t0 is None:
            self._t0 = self._clock()
        return self._clock() - self._t0

    def _flags(self) -> int:
        return P.FLAG_LOOPING if self.loop else 0

    def _put(self, data: bytes) -> None:
        self.transport.send(data)
        self.summary.packets_sent += 1
        self.summary.bytes_sent += len(data)

    def send_hello(self) -> None:
        """Send one HELLO per person (its ``seq`` = next frame's sequence number)."""
        for p in self.persons:
            self._put(P.encode_hello(
                p.names, fps=self.fps, rate=self.rate, n_frames=p.n_frames,
                n_persons=len(self.persons), person=p.person, session=self.session,
                seq=self._seq, source_time=self._now(), send_time=time.time(),
                flags=self._flags(),
            ))
            self.summary.hellos_sent += 1

    def send_frame(self, index: int, *, loop_start: bool = False) -> None:
        """Send recording frame ``index`` of every person with the next sequence number."""
        flags = self._flags() | (P.FLAG_LOOP_START if loop_start else 0)
        t = self._now()
        for p in self.persons:
            self._put(P.encode_frame_raw(
                p.bodies[index], n_joints=p.n_joints, joint_set=p.joint_set,
                session=self.session, seq=self._seq, source_time=t, send_time=time.time(),
                frame_index=index, person=p.person, flags=flags,
            ))
        self._seq = (self._seq + 1) & P.U32_MASK
        self.summary.frames_sent += 1
        self.summary.next_seq = self._seq

    def send_bye(self, reason: P.ByeReason = P.ByeReason.END) -> None:
        """Send one BYE per person (``seq`` = one past the last frame sent)."""
        for p in self.persons:
            self._put(P.encode_bye(
                joint_set=p.joint_set, n_joints=p.n_joints, session=self.session,
                seq=self._seq, source_time=self._now(), send_time=time.time(),
                reason=reason, person=p.person, flags=self._flags(),
            ))
            self.summary.byes_sent += 1

    def frame_index_at(self, k: int) -> tuple[int, int] | None:
        """Recording frame and pass number for tick ``k`` (None past the end, no loop)."""
        if self.rate == self.fps:
            raw = k
        else:
            raw = int(math.floor(k * self.fps / self.rate + 1e-9))
        n_pass, index = divmod(raw, self.n_frames)
        if n_pass > 0 and not self.loop:
            return None
        return index, n_pass

    # -- real-time loop ------------------------------------------------------------------
    def run(
        self,
        *,
        max_frames: int | None = None,
        duration: float | None = None,
        should_stop: Callable[[], bool] | None = None,
        on_frame: Callable[[int, int, float], None] | None = None,
        send_bye: bool = True,
    ) -> SendSummary:
        """Send in real time until the recording ends (or a limit / stop request).

        Args:
            max_frames: stop after this many frames (ticks).
            duration: stop after this many seconds of stream time.
            should_stop: polled before every frame; True stops with a BYE "interrupted".
            on_frame: called after each tick with (tick, recording index, lateness [s]).
            send_bye: send BYE at the end.

        Returns:
            the :class:`SendSummary` (also in ``self.summary``). KeyboardInterrupt stops the
            loop with a BYE "interrupted" and is re-raised after it.
        """
        s = self.summary
        start = self._clock()
        self._t0 = start
        period = 1.0 / self.rate
        next_hello = 0.0
        k = 0
        reason = P.ByeReason.END
        try:
            while True:
                if max_frames is not None and k >= max_frames:
                    break
                if duration is not None and k * period >= duration:
                    break
                if should_stop is not None and should_stop():
                    reason = P.ByeReason.INTERRUPTED
                    s.interrupted = True
                    break
                where = self.frame_index_at(k)
                if where is None:
                    break
                index, n_pass = where
                deadline = start + k * period
                now = self._clock()
                if deadline > now:
                    self._sleep(deadline - now)
                    now = self._clock()
                lateness = now - deadline
                if lateness > period:
                    s.late_frames += 1
                s.max_lateness_s = max(s.max_lateness_s, lateness)
                if now - start >= next_hello:
                    self.send_hello()
                    next_hello += self.hello_interval
                    if next_hello <= now - start:  # stalled: don't burst HELLOs
                        next_hello = now - start + self.hello_interval
                self.send_frame(index, loop_start=n_pass > 0 and index == 0)
                s.passes = n_pass + 1
                if on_frame is not None:
                    on_frame(k, index, lateness)
                k += 1
        except KeyboardInterrupt:
            s.interrupted = True
            if send_bye:
                self.send_bye(P.ByeReason.INTERRUPTED)
            s.duration_s = self._clock() - start
            raise
        if send_bye:
            self.send_bye(reason)
        s.duration_s = self._clock() - start
        return s


# -- a minimal skeleton file format for replay (tests, tools) -------------------------------

SKELETON_NPZ_FORMAT = "mimetic.stream.skeleton"
SKELETON_NPZ_VERSION = 1


def save_skeleton_npz(path: str | Path, motion: MotionLike) -> None:
    """Write ``motion`` as a skeleton ``.npz`` (no pickle).

    Arrays: ``positions`` (T,J,3) float64 [m] (NaN where invalid), ``valid`` (T,J) bool,
    ``joint_names`` (J,) unicode, ``fps`` () float [Hz], ``meta_json`` with
    ``{"format": "mimetic.stream.skeleton", "format_version": 1}``.
    """
    meta = {"format": SKELETON_NPZ_FORMAT, "format_version": SKELETON_NPZ_VERSION,
            "source": str(getattr(motion, "source", "") or "")}
    np.savez(
        Path(path),
        positions=np.asarray(motion.positions, dtype=np.float64),
        valid=np.asarray(motion.valid, dtype=bool),
        joint_names=np.asarray([str(n) for n in motion.joint_names], dtype=np.str_),
        fps=np.float64(motion.fps),
        meta_json=np.asarray(json.dumps(meta)),
    )


def is_skeleton_npz(path: str | Path) -> bool:
    """True if ``path`` is a ``.npz`` written by :func:`save_skeleton_npz`."""
    p = Path(path)
    if p.suffix.lower() != ".npz" or not p.is_file():
        return False
    try:
        with np.load(p, allow_pickle=False) as z:
            if "meta_json" not in z.files:
                return False
            return json.loads(str(z["meta_json"])).get("format") == SKELETON_NPZ_FORMAT
    except (OSError, ValueError, json.JSONDecodeError, zipfile.BadZipFile):
        return False


def load_skeleton_npz(path: str | Path):  # -> mimetic.mocap.skeleton.SkeletonMotion
    """Read a skeleton ``.npz`` written by :func:`save_skeleton_npz` as a SkeletonMotion.

    Raises:
        DataFormatError: not such a file, wrong format version or inconsistent arrays.
    """

    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            missing = {"positions", "valid", "joint_names", "fps", "meta_json"} - set(z.files)
            if missing:
                raise DataFormatError(f"missing arrays {sorted(missing)}", path=p,
                                      field=sorted(missing)[0])
            meta = json.loads(str(z["meta_json"]))
            if meta.get("format") != SKELETON_NPZ_FORMAT:
                raise DataFormatError(f"format {meta.get('format')!r}, expected "
                                      f"{SKELETON_NPZ_FORMAT!r}", path=p, field="meta_json")
            if meta.get("format_version") != SKELETON_NPZ_VERSION:
                raise DataFormatError(
                    f"format_version {meta.get('format_version')!r} not supported "
                    f"(expected {SKELETON_NPZ_VERSION})", path=p, field="meta_json")
            positions = np.array(z["positions"], dtype=np.float64)
            valid = np.array(z["valid"], dtype=bool)
            names = tuple(str(n) for n in z["joint_names"].tolist())
            fps = float(z["fps"])
    except (OSError, ValueError, json.JSONDecodeError, zipfile.BadZipFile) as exc:
        raise DataFormatError(f"cannot read skeleton npz: {exc}", path=p) from None
    positions = np.where(valid[..., None], positions, np.nan) if valid.shape == \
        positions.shape[:2] else positions
    return SkeletonMotion(joint_names=names, positions=positions, valid=valid, fps=fps,
                          source=str(p))
