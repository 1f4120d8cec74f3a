"""A ready imitation loop for a motion file or the live stream (:func:`open_imitation`).

Puts together the robot's space (:mod:`mimetic_scenarios.imitation.training`), the person's feed
(:mod:`mimetic_scenarios.imitation.feeds`) and the decision loop
(:mod:`mimetic_scenarios.imitation.decision`) into an :class:`ImitationSession`, which owns
the stream receiver it started. A stream session waits for its sender before the run (an
error after ``connect_s``) and its summary carries the stream's counters
(:class:`StreamImitationReference`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from mimetic_scenarios.imitation.config import ImitationConfig
from mimetic_scenarios.imitation.decision import ImitationReference
from mimetic_scenarios.imitation.feeds import (
    FileFeed,
    PersonFeed,
    StreamFeed,
    load_person_motion,
)
from mimetic_scenarios.imitation.training import train_imitation_space

from mimetic.errors import ConfigError
from mimetic.stream.source import DEFAULT_CONNECT_S, DEFAULT_STOP_S, open_receiver
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = ["ImitationSession", "StreamImitationReference", "open_imitation"]


class StreamImitationReference(ImitationReference):
    """The imitation loop on a live stream: :meth:`summary` adds ``stream`` (the feed's
    :meth:`~StreamFeed.stats`: timeouts, when and why the stream ended, the receiver's
    counters), and :attr:`finished` says when the person's stream has ended."""

    @property
    def finished(self) -> bool:
        """True once the stream has ended (BYE or ``stop_s`` without a frame)."""
        return cast(StreamFeed, self.feed).ended

    def summary(self) -> dict[str, Any]:
        """:meth:`ImitationReference.summary` plus ``stream``."""
        out = super().summary()
        out["stream"] = cast(StreamFeed, self.feed).stats()
        return out


@dataclass
class ImitationSession:
    """A ready imitation loop: the reference source, its person feed and what to close.

    Attributes:
        reference: the :class:`ImitationReference` to hand the closed loop.
        feed: the person's feed. source: description (file path or ``udp://127.0.0.1:port``).
        duration: the recording's duration [s] for a file, None for a stream.
        receiver: the stream receiver this session started (None for a file).
    """

    reference: ImitationReference
    feed: PersonFeed
    source: str
    duration: float | None
    receiver: Any = None

    def close(self) -> None:
        """Stop the stream receiver (if any)."""
        self.feed.close()
        if self.receiver is not None:
            self.receiver.close()
            self.receiver = None


def open_imitation(
    source: str | Path | None = None,
    *,
    stream_port: int | None = None,
    cfg: ImitationConfig | None = None,
    space: ProtoSymbolSpace | None = None,
    stream_host: str = "127.0.0.1",
    connect_s: float = DEFAULT_CONNECT_S,
    stop_s: float = DEFAULT_STOP_S,
    person: int = 0,
) -> ImitationSession:
    """Build the imitation loop for a motion file or the live stream.

    Args:
        source: a motion file (any format :func:`mimetic.mocap.registry.load_motion` reads;
            relative paths are read from ``$MIMETIC_DATA``), retargeted once offline at
            ``1 / cfg.dt`` and replayed at real time from loop time 0.
        stream_port: instead of a file: listen on ``stream_host:stream_port`` for ``MMSK``
            frames (``mimetic stream serve FILE --port PORT``); 0 = any free port. The key of
            the environment (``$MIMETIC_STREAM_KEY`` / ``$MIMETIC_STREAM_KEY_FILE``), if set,
            is required of every packet; a non-loopback ``stream_host`` needs one.
        cfg: loop parameters. space: a trained space (default :func:`train_imitation_space`).
        connect_s: stream only: wall time [s] from when the receiver listens (the space is
            trained meanwhile) until the first frame must have arrived.
        stop_s: stream only: wall time [s] without a new frame after which the stream ended.
        person: stream only: wire person index.

    Raises:
        ConfigError: neither or both of ``source`` and ``stream_port``; a bad key.
        DataNotFoundError: the file is missing (names ``MIMETIC_DATA``).
        StreamConnectError: no frame of the person within ``connect_s``.
    """
    if (source is None) == (stream_port is None):
        raise ConfigError("give exactly one person source: a motion file or a stream port",
                          field="source")
    cfg = cfg or ImitationConfig()
    if source is not None:
        motion = load_person_motion(source)
        feed: PersonFeed = FileFeed.from_motion(motion, cfg.dt)
        space = space if space is not None else train_imitation_space(cfg)
        return ImitationSession(ImitationReference(space, feed, cfg), feed, str(motion.source),
                                feed.duration)

    rx = open_receiver(stream_host, int(stream_port))
    try:
        stream = StreamFeed(rx, person=person, dt=cfg.dt, connect_s=connect_s, stop_s=stop_s,
                            owns_receiver=True)
        space = space if space is not None else train_imitation_space(cfg)
        ref = StreamImitationReference(space, stream, cfg)
        stream.connect()
    except BaseException:
        rx.close()
        raise
    return ImitationSession(ref, stream, f"udp://{rx.host}:{rx.port}", None, rx)
