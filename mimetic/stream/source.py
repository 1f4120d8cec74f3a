"""Per-tick skeleton frames for the decision loop, served from a running stream receiver.

:class:`SkeletonStreamSource` answers "what is the latest frame of this person at time ``t``,
and how old is it" for a started :class:`~mimetic.stream.receiver.StreamReceiver`; frames older
than its ``timeout`` [s] count as the person being lost.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mimetic.errors import ConfigError
from mimetic.stream.received import ReceivedFrame, Schema
from mimetic.stream.receiver import StreamReceiver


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
