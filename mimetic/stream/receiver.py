"""Receiver of the ``MMSK`` skeleton stream: a UDP socket thread, its counters and frames.

:class:`StreamReceiver` owns a UDP socket on loopback and a background thread that decodes
every datagram, keeps the latest valid frame per person and counts what happened
(:class:`~mimetic.stream.source.SkeletonStreamSource` serves its frames tick by tick). Memory is
bounded (a fixed sequence window, a bounded latency sample, a bounded queue for
:meth:`StreamReceiver.drain`); nothing a sender can put on the wire raises out of the loop.

Counting rules (per sender session and person; sessions are identified by the header's
random ``session`` id):

- FRAMEs are classified as **accepted**, **duplicate** or **reordered_stale**, and
  **lost** frames counted, by :class:`~mimetic.stream.tracking.SequenceTracker` (the rules
  are in :mod:`mimetic.stream.tracking`). Only accepted frames become
  :meth:`~StreamReceiver.latest`, are returned by :meth:`~StreamReceiver.poll_new` /
  :meth:`~StreamReceiver.drain`, and enter the latency and jitter statistics.
- A datagram that does not decode, or a frame that contradicts a known schema, is
  **rejected** and counted by :class:`~mimetic.stream.packets.RejectReason`.
- A packet with a new session id **restarts** tracking (counted in ``restarts``; the first
  session is not a restart). The previous session's loss count is kept in the totals.

- With a ``key`` (:mod:`mimetic.stream.auth`) only signed packets whose tag verifies count;
  the others are rejected as ``unsigned`` / ``bad_signature``. A FRAME whose sequence number
  was already seen, or that is older than the tracking window, is then a replay (rejected
  ``replayed``, not a duplicate), and so is a packet of an older session; a packet whose
  ``send_time`` is more than ``max_age_s`` from this machine's clock is ``clock_skew``
  (:class:`~mimetic.stream.auth.ReplayGuard`). Without a key a signed packet is ``no_key``.

Invariants: ``frames_received == frames_accepted + duplicates + reordered_stale`` and
``packets_received == frames_received + hello_received + bye_received + rejected_total``.
"""

from __future__ import annotations

import collections
import logging
import socket
import threading
import time
from collections.abc import Callable, Sequence

import numpy as np

from mimetic.errors import ConfigError
from mimetic.stream.auth import DEFAULT_MAX_AGE_S, ReplayGuard, check_peer
from mimetic.stream.decoding import decode
from mimetic.stream.packets import (
    AUTH_REASONS,
    Bye,
    Frame,
    Hello,
    Packet,
    PacketError,
    RejectReason,
    joint_set_id,
)
from mimetic.stream.received import ReceivedFrame, Schema
from mimetic.stream.tracking import SequenceTracker
from mimetic.stream.transport import resolve_host

log = logging.getLogger(__name__)

LATENCY_SAMPLES = 8192
"""Latency samples kept for median / p95 (the maximum is kept over the whole run)."""
RETIRED_SESSIONS = 16
SCHEMAS_KEPT = 64


class _PersonState:
    def __init__(self) -> None:
        self.tracker = SequenceTracker()
        self.last_accept: tuple[float, float] | None = None  # (source_time, recv monotonic)


class StreamReceiver:
    """Background UDP receiver of ``MMSK`` packets.

    Args:
        port: UDP port to bind on ``host`` (0 = any free port; see :attr:`port`).
        host: address to bind; one that is not loopback needs ``key`` or ``insecure``.
        key: shared key (:func:`~mimetic.stream.auth.load_key`): accept signed packets only.
        insecure: allow a non-loopback ``host`` without a key (unsigned packets).
        max_age_s: with a key, the freshness bound of ``send_time`` [s].
        joint_names: if given, frames of any other joint set are rejected
            (``unexpected_joint_set``) and frames carry these names before any HELLO.
        queue_size: bound of the :meth:`drain` queue (oldest dropped and counted).
        rcvbuf: requested socket receive buffer [bytes] (the OS may cap it).
        poll_interval: socket timeout of the thread [s] (bounds the shutdown delay).

    Use as a context manager (``with StreamReceiver(0) as rx: ...``) or call :meth:`start`
    and :meth:`close`.
    """

    def __init__(
        self,
        port: int = 47800,
        *,
        host: str = "127.0.0.1",
        joint_names: Sequence[str] | None = None,
        key: bytes | None = None,
        insecure: bool = False,
        max_age_s: float = DEFAULT_MAX_AGE_S,
        queue_size: int = 4096,
        rcvbuf: int = 4 << 20,
        poll_interval: float = 0.05,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not 0 <= port <= 65535:
            raise ConfigError(f"port must be 0..65535, got {port}", field="port")
        if queue_size < 1:
            raise ConfigError(f"queue_size must be >= 1, got {queue_size}", field="queue_size")
        addr = resolve_host(host, allow_non_loopback=True)
        check_peer(addr, host, port, key=key, insecure=insecure, role="listen")
        self._key = key
        self._guard = ReplayGuard(max_age_s) if key is not None else None
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        except OSError:  # pragma: no cover - platform dependent
            pass
        try:
            self._sock.bind((addr, port))
        except OSError as exc:
            self._sock.close()
            raise ConfigError(f"cannot bind UDP {addr}:{port}: {exc}", field="port") from None
        self._sock.settimeout(poll_interval)
        self.host, self.port = self._sock.getsockname()
        self._expected = None if joint_names is None else tuple(joint_names)
        self._expected_set = None if joint_names is None else joint_set_id(joint_names)
        self._clock = clock
        self._lock = threading.Lock()
        self._cond = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._closed = False
        # state (guarded by _lock)
        self._session: int | None = None
        self._retired: collections.deque[int] = collections.deque(maxlen=RETIRED_SESSIONS)
        self._persons: dict[int, _PersonState] = {}
        self._schemas: collections.OrderedDict[int, Schema] = collections.OrderedDict()
        self._latest: dict[int, ReceivedFrame] = {}
        self._polled: dict[int, tuple[int, int]] = {}  # person -> (session, seq) returned
        self._queue: collections.deque[ReceivedFrame] = collections.deque(maxlen=queue_size)
        self._latencies: collections.deque[float] = collections.deque(maxlen=LATENCY_SAMPLES)
        self._c: collections.Counter[str] = collections.Counter()
        self._rejected: collections.Counter[str] = collections.Counter()
        self._lost_retired = 0
        self._latency_max = 0.0
        self._jitter = 0.0
        self._ended: set[int] = set()

    # -- lifecycle -----------------------------------------------------------------------
    def start(self) -> StreamReceiver:
        """Start the receive thread (idempotent)."""
        if self._closed:
            raise ConfigError("receiver is closed", field="start")
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name=f"mmsk-rx-{self.port}",
                                            daemon=True)
            self._thread.start()
        return self

    def close(self) -> None:
        """Stop the thread and close the socket (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if not self._closed:
            self._sock.close()
            self._closed = True
        with self._cond:
            self._cond.notify_all()

    @property
    def running(self) -> bool:
        """True while the receive thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    def __enter__(self) -> StreamReceiver:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _run(self) -> None:
        sock = self._sock
        while not self._stop.is_set():
            try:
                data = sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                if self._stop.is_set():
                    break
                continue
            self.handle_datagram(data)

    # -- packet handling -----------------------------------------------------------------
    def handle_datagram(self, data: bytes, *, now: float | None = None,
                        wall: float | None = None) -> None:
        """Process one datagram (the receive thread calls this; tests may too).

        Never raises: anything malformed is counted in ``rejected``.
        """
        wall = time.time() if wall is None else wall
        now = self._clock() if now is None else now
        with self._cond:
            self._c["packets_received"] += 1
            try:
                packet = decode(data, self._key)
                reason = self._apply(packet, now, wall)
            except PacketError as exc:
                reason = exc.reason
            except Exception:  # never let the loop die on a bug
                log.exception("internal error handling a datagram")
                reason = RejectReason.INTERNAL_ERROR
            if reason is not None:
                self._rejected[reason.value] += 1
            self._cond.notify_all()

    def _switch_session(self, session: int) -> bool:
        """Make ``session`` current; False if it is a retired (old) one."""
        if session == self._session:
            return True
        if session in self._retired:
            return False
        if self._session is not None:
            self._c["restarts"] += 1
            self._retired.append(self._session)
            self._lost_retired += sum(p.tracker.lost for p in self._persons.values())
        self._session = session
        if self._guard is not None:
            self._guard.new_session()
        self._persons = {}
        self._ended = set()
        self._c["sessions"] += 1
        return True

    def _apply(self, packet: Packet, now: float, wall: float) -> RejectReason | None:
        h = packet.header
        guard = self._guard
        if guard is not None:
            reason = guard.check(h, current=self._session, retired=self._retired, wall=wall)
            if reason is None:
                reason = self._apply_packet(packet, now, wall)
            if reason is None and h.session == self._session:
                guard.accepted(h)
            return reason
        return self._apply_packet(packet, now, wall)

    def _apply_packet(self, packet: Packet, now: float, wall: float) -> RejectReason | None:
        h = packet.header
        if isinstance(packet, Hello):
            self._c["hello_received"] += 1
            if self._switch_session(h.session):
                self._schemas[h.joint_set] = Schema(packet.joint_names, packet.fps,
                                                    packet.rate, packet.n_frames,
                                                    packet.n_persons)
                self._schemas.move_to_end(h.joint_set)
                while len(self._schemas) > SCHEMAS_KEPT:
                    self._schemas.popitem(last=False)
            return None
        if isinstance(packet, Bye):
            self._c["bye_received"] += 1
            if self._switch_session(h.session):
                self._state(h.person).tracker.mark_end(h.seq)
                self._ended.add(h.person)
            return None
        assert isinstance(packet, Frame)
        if self._expected_set is not None and h.joint_set != self._expected_set:
            return RejectReason.UNEXPECTED_JOINT_SET
        schema = self._schemas.get(h.joint_set)
        if schema is not None and len(schema.joint_names) != h.n_joints:
            return RejectReason.SCHEMA_MISMATCH
        if self._expected is not None and len(self._expected) != h.n_joints:
            return RejectReason.SCHEMA_MISMATCH
        if not self._switch_session(h.session):
            self._c["frames_received"] += 1
            self._c["reordered_stale"] += 1
            return None
        st = self._state(h.person)
        verdict, useq = st.tracker.classify(h.seq)
        if self._key is not None and verdict in ("duplicate", "expired"):
            return RejectReason.REPLAYED
        self._c["frames_received"] += 1
        if verdict == "duplicate":
            self._c["duplicates"] += 1
            return None
        if verdict in ("stale", "expired"):
            self._c["reordered_stale"] += 1
            return None
        self._c["frames_accepted"] += 1
        names = schema.joint_names if schema is not None else self._expected
        if names is None:
            self._c["frames_without_schema"] += 1
        positions = packet.positions.astype(np.float64)
        positions[~packet.valid] = np.nan  # SkeletonMotion convention
        positions.flags.writeable = False
        packet.valid.flags.writeable = False
        frame = ReceivedFrame(
            positions=positions, valid=packet.valid,
            joint_names=names, seq=useq, session=h.session, person=h.person,
            joint_set=h.joint_set, flags=h.flags, frame_index=packet.frame_index,
            source_time=h.source_time, send_time=h.send_time, receive_time=wall,
            receive_monotonic=now,
        )
        self._latest[h.person] = frame
        if len(self._queue) == self._queue.maxlen:
            self._c["queue_overflow"] += 1
        self._queue.append(frame)
        latency = wall - h.send_time
        self._latencies.append(latency)
        self._latency_max = max(self._latency_max, latency)
        if st.last_accept is not None:
            d = (now - st.last_accept[1]) - (h.source_time - st.last_accept[0])
            self._jitter += (abs(d) - self._jitter) / 16.0  # RFC 3550 estimator
        st.last_accept = (h.source_time, now)
        return None

    def _state(self, person: int) -> _PersonState:
        st = self._persons.get(person)
        if st is None:
            st = self._persons[person] = _PersonState()
        return st

    # -- consumer API --------------------------------------------------------------------
    def latest(self, person: int = 0) -> ReceivedFrame | None:
        """The newest accepted frame of ``person`` (None before any)."""
        with self._lock:
            return self._latest.get(person)

    def poll_new(self, person: int = 0) -> ReceivedFrame | None:
        """The newest accepted frame if :meth:`poll_new` has not returned it yet, else None.

        Within one session the returned ``seq`` strictly increases (frames accepted between
        two calls are skipped; use :meth:`drain` to see every one).
        """
        with self._lock:
            frame = self._latest.get(person)
            if frame is None:
                return None
            key = (frame.session, frame.seq)
            if self._polled.get(person) == key:
                return None
            self._polled[person] = key
            return frame

    def drain(self) -> list[ReceivedFrame]:
        """Every accepted frame (all persons) since the last call, in acceptance order."""
        with self._lock:
            out = list(self._queue)
            self._queue.clear()
            return out

    def schema(self, joint_set: int | None = None) -> Schema | None:
        """Schema of ``joint_set`` (default: that of the latest frame of person 0)."""
        with self._lock:
            if joint_set is None:
                frame = self._latest.get(0)
                if frame is None:
                    return None
                joint_set = frame.joint_set
            return self._schemas.get(joint_set)

    def ended(self, person: int = 0) -> bool:
        """True once a BYE of the current session arrived for ``person``."""
        with self._lock:
            return person in self._ended

    def wait_for(self, predicate: Callable[[dict], bool], timeout: float) -> bool:
        """Block until ``predicate(self.stats())`` holds or ``timeout`` [s] passes."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                if predicate(self._stats_locked()):
                    return True
                left = deadline - time.monotonic()
                if left <= 0 or self._closed:
                    return predicate(self._stats_locked())
                self._cond.wait(min(left, 0.1))

    def stats(self) -> dict:
        """Counters and timing (JSON-ready). Latencies in ms, see the module docstring."""
        with self._lock:
            return self._stats_locked()

    def _stats_locked(self) -> dict:
        c = self._c
        lat = np.asarray(self._latencies, dtype=np.float64) * 1e3
        if lat.size:
            latency = {"median": float(np.median(lat)), "p95": float(np.percentile(lat, 95)),
                       "max": self._latency_max * 1e3, "n": int(lat.size)}
        else:
            latency = {"median": None, "p95": None, "max": None, "n": 0}
        lost = self._lost_retired + sum(p.tracker.lost for p in self._persons.values())
        return {
            "packets_received": c["packets_received"],
            "frames_received": c["frames_received"],
            "frames_accepted": c["frames_accepted"],
            "lost": lost,
            "duplicates": c["duplicates"],
            "reordered_stale": c["reordered_stale"],
            "rejected": dict(sorted(self._rejected.items())),
            "rejected_total": sum(self._rejected.values()),
            "signed": self._key is not None,
            "auth_rejected": sum(self._rejected[r.value] for r in AUTH_REASONS),
            "restarts": c["restarts"],
            "sessions": c["sessions"],
            "session": self._session,
            "persons": sorted(self._latest),
            "hello_received": c["hello_received"],
            "bye_received": c["bye_received"],
            "frames_without_schema": c["frames_without_schema"],
            "queue_overflow": c["queue_overflow"],
            "latency_ms": latency,
            "jitter_ms": self._jitter * 1e3,
        }
