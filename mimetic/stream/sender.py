"""Real-time replay of a skeleton recording as ``MMSK`` UDP packets (loopback by default).

:class:`StreamSender` sends frame ``k`` at the deadline ``t0 + k / rate`` of a monotonic clock
(sleeping until each deadline, so errors never accumulate: a late frame is sent at once and
the next deadline is unchanged). At a rate other than the recording's fps the frame shown at
time ``t = k / rate`` is the recording frame ``floor(t * fps)`` (nearest earlier sample, no
interpolation, so validity masks stay true to the data).

Datagrams go through a :class:`~mimetic.stream.transport.Transport` (UDP by default, or a
:class:`~mimetic.stream.lossy.LossyChannel` in tests). With a ``key`` every packet is signed
(:mod:`mimetic.stream.auth`); a destination that is not loopback needs a key or ``insecure``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from mimetic.errors import ConfigError, DataFormatError
from mimetic.stream.auth import check_peer
from mimetic.stream.encoding import (
    check_u32,
    encode_bye,
    encode_frame_raw,
    encode_hello,
    pack_frame_bodies,
)
from mimetic.stream.packets import (
    FLAG_LOOP_START,
    FLAG_LOOPING,
    MAX_PACKET_SIZE,
    U32_MASK,
    ByeReason,
    frame_packet_size,
    joint_set_id,
    max_frame_joints,
)
from mimetic.stream.transport import DEFAULT_PORT, Transport, UdpTransport, resolve_host


@runtime_checkable
class MotionLike(Protocol):
    """What the sender needs of a :class:`mimetic.mocap.skeleton.SkeletonMotion`."""

    joint_names: tuple[str, ...]
    positions: np.ndarray  # (T,J,3) [m]
    valid: np.ndarray  # (T,J) bool
    fps: float  # [Hz]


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
    signed: bool = False
    extra: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """JSON-ready dict."""
        d = dict(self.__dict__)
        d.pop("extra")
        d.update(self.extra)
        return d


class _PreparedPerson:
    """Per-person payloads packed once (valid bits + float32 coordinates per frame)."""

    def __init__(self, motion: MotionLike, person: int, *, signed: bool = False) -> None:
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
        if frame_packet_size(n_joints, signed=signed) > MAX_PACKET_SIZE:
            raise DataFormatError(
                f"{n_joints} joints do not fit in one {'signed ' if signed else ''}packet "
                f"(max {max_frame_joints(signed=signed)})",
                path=getattr(motion, "source", None), field="joint_names",
            )
        finite = np.isfinite(pos).all(axis=2)
        bits, pos32 = pack_frame_bodies(pos, valid & finite)
        self.bodies = [bits[t].tobytes() + pos32[t].tobytes() for t in range(len(pos))]
        self.names = names
        self.n_joints = n_joints
        self.joint_set = joint_set_id(names)
        self.n_frames = len(pos)
        self.person = person


class StreamSender:
    """Replay one or more skeleton recordings (persons) in real time as ``MMSK`` packets.

    Args:
        motions: a SkeletonMotion (or a sequence of them, one per person, same fps; the
            shortest sets the length). The wire ``person`` index is the position in this
            sequence (0-based), not ``SkeletonMotion.person`` (1-based).
        port, host: destination (a non-loopback host needs ``key`` or ``insecure``).
        rate: send rate [Hz] (default: the recording's fps).
        loop: replay forever (frame sequence numbers keep increasing across passes).
        hello_interval: seconds between periodic HELLO packets (>0).
        transport: a ready transport (e.g. a :class:`LossyChannel`); overrides host/port.
        key: shared key (:func:`~mimetic.stream.auth.load_key`): sign every packet.
        insecure: allow unsigned packets to a non-loopback host (``allow_non_loopback`` is
            the older name of the same permission).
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
        key: bytes | None = None,
        insecure: bool = False,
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
        self.key = key
        self.persons = [_PreparedPerson(m, i, signed=key is not None)
                        for i, m in enumerate(items)]
        self.fps = fps
        self.rate = fps if rate is None else float(rate)
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise ConfigError(f"rate must be > 0 Hz, got {rate}", field="rate")
        if not hello_interval > 0:
            raise ConfigError(f"hello_interval must be > 0 s, got {hello_interval}",
                              field="hello_interval")
        check_u32("first_seq", first_seq)
        self.n_frames = min(p.n_frames for p in self.persons)
        self.loop = loop
        self.hello_interval = float(hello_interval)
        if transport is None:
            addr = resolve_host(host, allow_non_loopback=True)
            check_peer(addr, host, port, key=key, insecure=insecure or allow_non_loopback,
                       role="send")
            transport = UdpTransport(addr, port, allow_non_loopback=True)
        self.transport: Transport = transport
        if session is None:
            gen = rng if rng is not None else np.random.default_rng()
            session = int(gen.integers(0, 1 << 32, dtype=np.uint64))
        check_u32("session", session)
        self.session = session
        self.first_seq = first_seq
        self._clock = clock
        self._sleep = sleep
        self._seq = first_seq
        self._t0: float | None = None
        self.summary = SendSummary(session=session, rate=self.rate, first_seq=first_seq,
                                   next_seq=first_seq, persons=len(self.persons),
                                   signed=key is not None)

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
        return FLAG_LOOPING if self.loop else 0

    def _put(self, data: bytes) -> None:
        self.transport.send(data)
        self.summary.packets_sent += 1
        self.summary.bytes_sent += len(data)

    def send_hello(self) -> None:
        """Send one HELLO per person (its ``seq`` = next frame's sequence number)."""
        for p in self.persons:
            self._put(encode_hello(
                p.names, fps=self.fps, rate=self.rate, n_frames=p.n_frames,
                n_persons=len(self.persons), person=p.person, session=self.session,
                seq=self._seq, source_time=self._now(), send_time=time.time(),
                flags=self._flags(), key=self.key,
            ))
            self.summary.hellos_sent += 1

    def send_frame(self, index: int, *, loop_start: bool = False) -> None:
        """Send recording frame ``index`` of every person with the next sequence number."""
        flags = self._flags() | (FLAG_LOOP_START if loop_start else 0)
        t = self._now()
        for p in self.persons:
            self._put(encode_frame_raw(
                p.bodies[index], n_joints=p.n_joints, joint_set=p.joint_set,
                session=self.session, seq=self._seq, source_time=t, send_time=time.time(),
                frame_index=index, person=p.person, flags=flags, key=self.key,
            ))
        self._seq = (self._seq + 1) & U32_MASK
        self.summary.frames_sent += 1
        self.summary.next_seq = self._seq

    def send_bye(self, reason: ByeReason = ByeReason.END) -> None:
        """Send one BYE per person (``seq`` = one past the last frame sent)."""
        for p in self.persons:
            self._put(encode_bye(
                joint_set=p.joint_set, n_joints=p.n_joints, session=self.session,
                seq=self._seq, source_time=self._now(), send_time=time.time(),
                reason=reason, person=p.person, flags=self._flags(), key=self.key,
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
        reason = ByeReason.END
        try:
            while True:
                if max_frames is not None and k >= max_frames:
                    break
                if duration is not None and k * period >= duration:
                    break
                if should_stop is not None and should_stop():
                    reason = ByeReason.INTERRUPTED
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
                self.send_bye(ByeReason.INTERRUPTED)
            s.duration_s = self._clock() - start
            raise
        if send_bye:
            self.send_bye(reason)
        s.duration_s = self._clock() - start
        return s
