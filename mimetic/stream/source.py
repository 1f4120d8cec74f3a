"""Per-tick skeleton frames for the decision loop, served from a running stream receiver.

:class:`SkeletonStreamSource` answers "what is the latest frame of this person at time ``t``,
and how old is it" for a started :class:`~mimetic.stream.receiver.StreamReceiver`; frames older
than its ``timeout`` [s] count as the person being lost.

For the scenarios' ``udp:`` person sources: :func:`parse_udp_source` reads ``udp:[HOST:]PORT``,
:func:`open_receiver` starts a receiver there with the key of the environment
(:func:`~mimetic.stream.auth.load_key`), and :func:`wait_for_sender` waits at most
``connect_s`` for the person's first frame and otherwise raises :class:`StreamConnectError`
saying what did (not) arrive.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from mimetic.errors import ConfigError, MimeticError
from mimetic.stream.auth import KEY_ENV, KEY_FILE_ENV, KEY_HINT, check_peer, load_key
from mimetic.stream.received import ReceivedFrame, Schema
from mimetic.stream.receiver import StreamReceiver
from mimetic.stream.transport import DEFAULT_PORT, resolve_host

DEFAULT_CONNECT_S = 10.0
"""Wall time [s] a ``udp:`` person source waits for its first frame (YAML ``connect_s``)."""
DEFAULT_STOP_S = 2.0
"""A stream with no new frame for this long [s] (wall time) has stopped: the run goes on
without the person (counted as a stream timeout)."""

RUN_REMEDY = (f"set the sender's key in ${KEY_FILE_ENV}=FILE or ${KEY_ENV}=KEY: a scenario "
              "takes a person from the network only signed")

_HINTS = {
    "unsigned": "this receiver has a key and the sender signs nothing: give the sender the "
                "same key",
    "bad_signature": "the sender signs with another key",
    "no_key": f"the sender signs and this receiver has no key: set it ({KEY_HINT})",
    "replayed": "replayed packets (or a sender restarted with its clock set back)",
    "clock_skew": "the sender's clock and this machine's disagree by more than max_age_s "
                  "(or packets replayed from an old capture)",
}


class StreamConnectError(MimeticError, TimeoutError):
    """No usable frame of the person arrived within ``connect_s``."""


def parse_udp_source(source: str) -> tuple[str, int] | None:
    """``"udp:PORT"`` or ``"udp:HOST:PORT"`` -> ``(host, port)``; None if not ``udp:``.

    Raises:
        ConfigError: a ``udp:`` source whose port is not an integer 0..65535.
    """
    if not source.startswith("udp:"):
        return None
    host, _, port_s = source[4:].rpartition(":")
    try:
        port = int(port_s)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535 or (host == "" and ":" in source[4:]):
        raise ConfigError(f"expected udp:PORT or udp:HOST:PORT with PORT 0..65535, got "
                          f"{source!r}", field="source")
    return host or "127.0.0.1", port


def open_receiver(host: str = "127.0.0.1", port: int = DEFAULT_PORT, *,
                  environ: Mapping[str, str] | None = None) -> StreamReceiver:
    """A started receiver on ``host:port`` with the environment's stream key, if any.

    A non-loopback ``host`` is refused without a key (no ``--insecure`` here: a scenario
    takes a person from the network only signed).

    Raises:
        ConfigError: bad key, port in use, or a network address without a key.
    """
    key = load_key(environ=environ)
    check_peer(resolve_host(host, allow_non_loopback=True), host, port, key=key,
               insecure=False, role="listen", remedy=RUN_REMEDY)
    return StreamReceiver(port, host=host, key=key).start()


def _what_arrived(rx: StreamReceiver, person: int) -> str:
    st = rx.stats()
    if st["packets_received"] == 0:
        return "nothing arrived"
    rej = {k: v for k, v in st["rejected"].items() if v}
    parts = [f"{st['packets_received']} packets arrived"]
    if st["frames_accepted"] == 0 and rej:
        parts.append("all rejected: " + ", ".join(f"{k} {v}" for k, v in rej.items()))
        parts += [_HINTS[k] for k in rej if k in _HINTS]
    elif st["frames_accepted"] == 0:
        parts.append("but no FRAME")
    elif person not in st["persons"]:
        parts.append(f"with frames of person(s) {st['persons']} but none of person {person}")
    else:
        parts.append("frames but no HELLO with their joint names")
    return "; ".join(parts)


def wait_for_sender(rx: StreamReceiver, connect_s: float, *, person: int = 0,
                    started: float | None = None) -> ReceivedFrame:
    """Wait until a frame of ``person`` with its joint names has arrived.

    Args:
        rx: a started receiver. connect_s: the wait [s] (wall time).
        started: ``time.monotonic()`` when the wait began (default now; the caller may have
            listened while it was busy with something else).

    Raises:
        StreamConnectError: nothing usable within ``connect_s``; the message says what came.
    """
    deadline = (time.monotonic() if started is None else started) + connect_s
    while True:
        frame = rx.latest(person)
        if frame is not None and frame.joint_names is not None:
            return frame
        if time.monotonic() >= deadline:
            break
        time.sleep(0.01)
    raise StreamConnectError(
        f"no MMSK stream on udp://{rx.host}:{rx.port} within {connect_s:g} s (connect_s): "
        f"{_what_arrived(rx, person)}; start a sender (mimetic stream serve FILE --port "
        f"{rx.port}), check the port, or raise connect_s")


@dataclass(frozen=True)
class StreamSample:
    """What :meth:`SkeletonStreamSource.frame_at` returns.

    ``age`` [s] = query time minus arrival time; ``is_new`` = not returned by an earlier
    ``frame_at`` call.
    """

    frame: ReceivedFrame
    age: float
    is_new: bool

    @property
    def positions(self) -> np.ndarray:
        """(J,3) joint positions [m]."""
        return self.frame.positions

    @property
    def valid(self) -> np.ndarray:
        """(J,) bool validity."""
        return self.frame.valid


class SkeletonStreamSource:
    """Per-tick skeleton source for the decision loop, backed by a :class:`StreamReceiver`.

    Args:
        receiver: a started receiver.
        timeout: a frame older than this [s] is not returned (the person is "lost").
        person: which person's frames to serve.
        clock: the time base of ``t`` in :meth:`frame_at` (default: the receiver's
            monotonic clock, so ``t=None`` means "now").
    """

    def __init__(self, receiver: StreamReceiver, *, timeout: float = 0.25, person: int = 0,
                 clock: Callable[[], float] | None = None) -> None:
        if not timeout > 0:
            raise ConfigError(f"timeout must be > 0 s, got {timeout}", field="timeout")
        self.receiver = receiver
        self.timeout = float(timeout)
        self.person = person
        self._clock = clock if clock is not None else receiver._clock
        self._last: tuple[int, int] | None = None
        self.timeouts = 0
        self.ticks = 0

    @property
    def joint_names(self) -> tuple[str, ...] | None:
        """Joint names of the latest frame (None if unknown yet)."""
        frame = self.receiver.latest(self.person)
        return None if frame is None else frame.joint_names

    @property
    def schema(self) -> Schema | None:
        """HELLO schema (names, fps, rate) of the latest frame's joint set, if known."""
        frame = self.receiver.latest(self.person)
        return None if frame is None else self.receiver.schema(frame.joint_set)

    def frame_at(self, t: float | None = None) -> StreamSample | None:
        """Latest frame and its age at time ``t`` [s] (default now), or None if too old.

        None is returned before the first frame or when the latest frame is older than
        ``timeout`` (counted in ``timeouts``).
        """
        self.ticks += 1
        t = self._clock() if t is None else t
        frame = self.receiver.latest(self.person)
        if frame is None:
            self.timeouts += 1
            return None
        age = t - frame.receive_monotonic
        if age > self.timeout:
            self.timeouts += 1
            return None
        key = (frame.session, frame.seq)
        is_new = key != self._last
        self._last = key
        return StreamSample(frame, max(0.0, age), is_new)
