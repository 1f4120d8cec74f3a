"""A ready imitation loop for a motion file or the live stream (:func:`open_imitation`).

Puts together the robot's space (:mod:`mimetic_scenarios.imitation.training`), the person's feed
(:mod:`mimetic_scenarios.imitation.feeds`) and the decision loop
(:mod:`mimetic_scenarios.imitation.decision`) into an :class:`ImitationSession`, which owns
the stream receiver it started.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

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
from mimetic.stream import StreamReceiver
from mimetic.symbols.space import ProtoSymbolSpace

__all__ = ["ImitationSession", "open_imitation"]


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
    connect_s: float = 10.0,
    person: int = 0,
) -> ImitationSession:
    """Build the imitation loop for a motion file or the live stream.

    Args:
        source: a motion file (any format :func:`mimetic.mocap.registry.load_motion` reads;
            relative paths are read from ``$MIMETIC_DATA``), retargeted once offline at
            ``1 / cfg.dt`` and replayed at real time from loop time 0.
        stream_port: instead of a file: listen on ``127.0.0.1:stream_port`` for ``MMSK``
            frames (``mimetic stream serve FILE --port PORT``); 0 = any free port.
        cfg: loop parameters. space: a trained space (default :func:`train_imitation_space`).
        connect_s: stream only: wall time [s] to wait for the first frame.
        person: stream only: wire person index.

    Raises:
        ConfigError: neither or both of ``source`` and ``stream_port``.
        DataNotFoundError: the file is missing (names ``MIMETIC_DATA``).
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

    rx = StreamReceiver(port=int(stream_port)).start()
    try:
        feed = StreamFeed(rx, person=person, dt=cfg.dt, connect_s=connect_s)
        space = space if space is not None else train_imitation_space(cfg)
        ref = ImitationReference(space, feed, cfg)
    except BaseException:
        rx.close()
        raise
    return ImitationSession(ref, feed, f"udp://127.0.0.1:{rx.port}", None, rx)
