"""The person for the imitation loop: one retargeted frame per decision tick.

A :class:`PersonFeed` hands the decision loop (:mod:`mimetic_scenarios.imitation.decision`)
the person's newest :class:`PersonFrame` (retargeted joint angles [rad]
and skeleton [m]) at each loop time [s]: :class:`FileFeed` replays a motion file retargeted
offline once (:func:`load_person_motion` reads it from ``$MIMETIC_DATA``), :class:`StreamFeed`
retargets the live ``MMSK`` stream online and paces the loop to it (no sender within
``connect_s``: an error before the run; a stream that stops: the run goes on without the
person after ``stop_s``, counted in :meth:`StreamFeed.stats`).
:func:`robot_skeleton_motion` makes a synthetic person of the robot's own joint angles.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from mimetic_robot import model as rm
from mimetic_robot.retarget import (
    REQUIRED_JOINTS,
    ROBOT_POINTS,
    OnlineRetargeter,
    Retargeter,
    canonical_arrays,
)

from mimetic.errors import DataFormatError, DataNotFoundError
from mimetic.mocap.registry import load_motion
from mimetic.mocap.skeleton import SkeletonMotion
from mimetic.paths import data_root
from mimetic.stream.source import DEFAULT_CONNECT_S, DEFAULT_STOP_S, wait_for_sender

if TYPE_CHECKING:  # pragma: no cover
    from mimetic_robot.retarget import RetargetResult

    from mimetic.stream import StreamReceiver

QUEUE_FRAMES = 8192
"""Retargeted stream frames kept until the loop reaches their time (about 4.5 min at 30 Hz)."""

__all__ = [
    "PersonFrame",
    "PersonFeed",
    "load_person_motion",
    "FileFeed",
    "StreamFeed",
    "robot_skeleton_motion",
]


@dataclass(frozen=True)
class PersonFrame:
    """The person at one decision tick.

    Attributes:
        q: (20,) retargeted joint angles [rad] (``JOINT_NAMES`` order).
        skeleton: (12, 3) joint positions [m] of ``REQUIRED_JOINTS`` (source world; the
            Kalman-filtered ones for a file, the received ones for a stream).
        time: the person's time of the frame [s] (from the first frame).
        is_new: a frame not returned before (False: the person's feed had nothing newer).
    """

    q: np.ndarray
    skeleton: np.ndarray
    time: float
    is_new: bool


class PersonFeed(Protocol):
    """Source of the person's retargeted frames for the decision loop."""

    dt: float

    def frame_at(self, t: float) -> PersonFrame | None:
        """The person's newest frame at loop time ``t`` [s] (None: no person / ended)."""
        ...

    def close(self) -> None:
        """Release resources."""
        ...


def load_person_motion(path: str | Path) -> SkeletonMotion:
    """Load a one-person motion file (absolute, or relative to ``$MIMETIC_DATA``).

    Raises:
        DataNotFoundError: the file is missing (the message names ``MIMETIC_DATA``).
    """

    p = Path(path).expanduser()
    if not p.is_absolute():
        p = data_root() / p
    if not p.is_file():
        raise DataNotFoundError(
            f"person motion file {p} not found; relative paths are read from $MIMETIC_DATA "
            f"(now {data_root()}): set MIMETIC_DATA to the data folder or give an absolute "
            "path")
    motion = load_motion(p)
    if isinstance(motion, list):
        motion = motion[0]
    return motion


class FileFeed:
    """A recorded person replayed at real time: retargeted offline once, then frame by frame.

    Args:
        result: the motion retargeted at ``1 / dt`` (:meth:`Retargeter.retarget` with
            ``rate``); needs ``positions`` (the filtered skeleton).
        start: loop time [s] at which the person's frame 0 is shown.
    """

    def __init__(self, result: RetargetResult, *, start: float = 0.0) -> None:
        if result.positions is None:
            raise DataFormatError("the retargeted motion has no skeleton positions",
                                  field="positions")
        self.result = result
        self.dt = float(result.dt)
        self.start = float(start)
        self._last = -1

    @classmethod
    def from_motion(cls, motion: SkeletonMotion, dt: float = 0.03, *,
                    start: float = 0.0) -> FileFeed:
        """Retarget ``motion`` at ``1 / dt`` [Hz] and wrap it."""
        return cls(Retargeter().retarget(motion, rate=1.0 / dt), start=start)

    @property
    def duration(self) -> float:
        """Duration of the recording [s]."""
        return self.result.n_frames * self.dt

    def frame_at(self, t: float) -> PersonFrame | None:
        """Frame ``floor((t - start) / dt)`` (None before the start and after the end)."""
        k = int(np.floor((t - self.start) / self.dt + 1e-9))
        if k < 0 or k >= self.result.n_frames:
            return None
        new = k != self._last
        self._last = k
        return PersonFrame(q=self.result.q[k], skeleton=self.result.positions[k],
                           time=k * self.dt, is_new=new)

    def close(self) -> None:
        """Nothing to release."""


class StreamFeed:
    """The live person from a :class:`~mimetic.stream.StreamReceiver`, retargeted online.

    The closed loop runs in simulated time, usually faster than real time; the feed paces it
    to the stream: :meth:`frame_at` waits (wall clock, at most ``wait_s``) until a frame of
    stream time ``>= t`` has arrived (stream time = sender ``source_time`` minus that of the
    first frame received), so loop time and the person's time stay aligned. Every received
    frame goes through the causal Kalman filter and warm-started IK
    (:class:`~mimetic_robot.retarget.OnlineRetargeter`); the decision at ``t`` uses the newest
    frame of stream time ``<= t``. Frames that arrived while the loop was not running yet
    (the robot's space trains after the receiver listens) are therefore played in order, the
    loop running unpaced until it has caught up, not skipped.

    Before the loop, :meth:`connect` waits for the sender (an error if none comes within
    ``connect_s``). A stream that has sent nothing new for ``stop_s`` [s] wall time (or said
    BYE) has *ended*: from then on :meth:`frame_at` returns None at once, so the rest of the
    run is the robot without the person, simulated without waiting (``ended_s``,
    ``end_reason`` and ``timeouts`` in :meth:`stats`).

    Args:
        receiver: a started receiver. person: wire person index.
        dt: decision period [s] (the stream may run at any rate).
        connect_s: wall time [s] :meth:`connect` (or else the first call) waits for the first
            frame, counted from when the feed was made.
        wait_s: wall time [s] any later call waits for a frame catching up with ``t`` (a
            person who is not streaming costs this much per decision tick; counted in
            ``waits``).
        stop_s: wall time [s] without a new frame after which the stream has ended.
        calib_frames: frames used to estimate the body-size factor of the filter.
        owns_receiver: :meth:`close` closes the receiver.
    """

    def __init__(self, receiver: StreamReceiver, *, person: int = 0, dt: float = 0.03,
                 connect_s: float = DEFAULT_CONNECT_S, wait_s: float = 0.5,
                 stop_s: float = DEFAULT_STOP_S, calib_frames: int = 5,
                 owns_receiver: bool = False) -> None:
        self.receiver = receiver
        self.person = person
        self.dt = float(dt)
        self.connect_s = float(connect_s)
        self.wait_s = float(wait_s)
        self.stop_s = float(stop_s)
        self.calib_frames = int(calib_frames)
        self.owns_receiver = owns_receiver
        self._made = time.monotonic()
        self.connected_after_s: float | None = None
        self.ended_s: float | None = None
        self.end_reason: str | None = None
        self.timeouts = 0
        self._online: Any = None
        self._pending: list[tuple[np.ndarray, np.ndarray, float]] = []
        self._t0: float | None = None
        self._queue: deque[PersonFrame] = deque(maxlen=QUEUE_FRAMES)  # not shown yet
        self._newest: float | None = None  # stream time of the newest retargeted frame
        self._latest: PersonFrame | None = None  # the frame shown
        self._returned_time: float | None = None
        self._ended = False
        self._connecting_done = False
        self.frames_in = 0
        self.waits = 0
        self.unusable = 0

    def _canonical(self, frame: Any) -> tuple[np.ndarray, np.ndarray]:
        names = frame.joint_names
        if names is None:
            raise DataFormatError("stream frame without a joint schema (no HELLO yet)",
                                  field="joint_names")
        m = SkeletonMotion(joint_names=tuple(names), positions=np.asarray(frame.positions)[None],
                           valid=np.asarray(frame.valid)[None], fps=30.0, source="stream")
        pos, valid = canonical_arrays(m)
        return pos[0], valid[0]

    def _ingest(self) -> None:
        for fr in self.receiver.drain():
            if fr.person != self.person or fr.joint_names is None:
                continue
            try:
                pos, valid = self._canonical(fr)
            except DataFormatError:  # joints the robot cannot follow (checked at connect)
                self.unusable += 1
                continue
            if self._t0 is None:
                self._t0 = fr.source_time
            st = fr.source_time - self._t0
            if self._online is None:
                self._pending.append((pos, valid, st))
                if len(self._pending) < self.calib_frames:
                    continue
                P = np.stack([p for p, _, _ in self._pending])
                V = np.stack([v for _, v, _ in self._pending])
                sch = self.receiver.schema(fr.joint_set)
                rate = float(sch.rate) if sch is not None and sch.rate > 0 else 1.0 / self.dt
                self._online = OnlineRetargeter(1.0 / rate,
                                                scale=OnlineRetargeter.scale_from(P, V))
                todo, self._pending = self._pending, []
            else:
                todo = [(pos, valid, st)]
            for p, v, s in todo:
                q, _, _ = self._online.step(p, v)
                self._queue.append(PersonFrame(q=np.asarray(q, dtype=float).copy(),
                                               skeleton=np.array(p, dtype=float),
                                               time=float(s), is_new=True))
                self._newest = float(s)
                self.frames_in += 1

    def _show(self, t: float) -> None:
        """Make the newest queued frame of stream time ``<= t`` the one shown."""
        while self._queue and self._queue[0].time <= t + 1e-9:
            self._latest = self._queue.popleft()

    def connect(self) -> None:
        """Wait for the person's first frame (until ``connect_s`` after the feed was made).

        Raises:
            StreamConnectError: none came; the message says what did arrive (nothing,
                rejected packets and why, frames of another person).
            DataFormatError: the frames' joints cannot be retargeted to the robot.
        """
        frame = wait_for_sender(self.receiver, self.connect_s, person=self.person,
                                started=self._made)
        try:
            self._canonical(frame)
        except DataFormatError as exc:
            raise DataFormatError(
                f"the robot cannot follow this stream's skeleton: {exc.detail}",
                path=f"udp://{self.receiver.host}:{self.receiver.port}", field="joint_names",
            ) from None
        self.connected_after_s = time.monotonic() - self._made
        self._connecting_done = True

    @property
    def ended(self) -> bool:
        """True once the stream has ended (BYE, or no new frame for ``stop_s``)."""
        return self.ended_s is not None

    def _end(self, t: float, reason: str) -> None:
        if self.ended_s is None:
            self.ended_s, self.end_reason = float(t), reason
            self.timeouts += reason == "timeout"

    def _stopped(self) -> bool:
        """No new frame (nor, before the first, since the feed was made) for ``stop_s``."""
        newest = self.receiver.latest(self.person)
        since = self._made if newest is None else newest.receive_monotonic
        return time.monotonic() - since > self.stop_s

    def frame_at(self, t: float) -> PersonFrame | None:
        """Newest retargeted frame once the stream has reached time ``t`` [s] (see class)."""
        if self.ended_s is not None and self.end_reason == "timeout":
            return None
        if self._ended and self._latest is None:
            return None
        first = not self._connecting_done
        self._connecting_done = True
        deadline = time.monotonic() + (self.connect_s if first else self.wait_s)
        while True:
            self._ingest()
            reached = self._newest is not None and self._newest + 1e-9 >= t
            if reached or self.receiver.ended(self.person):
                break
            if time.monotonic() >= deadline:
                self.waits += 1
                break
            time.sleep(0.002)
        self._show(t)
        if self.receiver.ended(self.person) and not self._queue and (
                self._latest is None or self._latest.time + self.dt < t):
            self._ended = True
            self._end(t, "bye")
            return None
        if (not first and not self._queue and not self.receiver.ended(self.person)
                and self._stopped()):  # (a BYE: ended at the next frame time, as "bye")
            self._end(t, "timeout")
            return None
        if self._latest is None:
            return None
        f = self._latest
        new = f.time != self._returned_time
        self._returned_time = f.time
        return PersonFrame(q=f.q, skeleton=f.skeleton, time=f.time, is_new=new)

    def stats(self) -> dict[str, Any]:
        """What the stream did (JSON-ready): frames retargeted, waits, when and why it ended
        (``ended_s`` loop time [s], ``end_reason`` "bye" / "timeout"), ``timeouts`` (0 or 1)
        and the receiver's counters (``receiver``, :meth:`StreamReceiver.stats`)."""
        return {
            "connect_s": self.connect_s, "stop_s": self.stop_s,
            "connected_after_s": (None if self.connected_after_s is None
                                  else round(self.connected_after_s, 3)),
            "frames_in": self.frames_in, "frames_unusable": self.unusable,
            "waits": self.waits, "timeouts": self.timeouts,
            "ended_s": self.ended_s, "end_reason": self.end_reason,
            "receiver": self.receiver.stats(),
        }

    def close(self) -> None:
        """Close the receiver if the feed owns it (``owns_receiver``)."""
        if self.owns_receiver:
            self.receiver.close()


def robot_skeleton_motion(q: np.ndarray, dt: float) -> SkeletonMotion:
    """A synthetic "person": the robot's own joints (``REQUIRED_JOINTS`` points) by forward
    kinematics of joint angles ``q (T, 20)`` [rad] standing at the origin; ``fps = 1 / dt``."""
    import mujoco

    m, d = rm.load_mujoco(scene=False)
    ids = [m.body(ROBOT_POINTS[j]).id for j in REQUIRED_JOINTS]
    pos = np.empty((len(q), len(ids), 3))
    for t, qt in enumerate(np.asarray(q, dtype=float)):
        d.qpos[:] = rm.make_mujoco_qpos(m, qt)
        mujoco.mj_kinematics(m, d)
        pos[t] = d.xpos[ids]
    return SkeletonMotion(joint_names=tuple(REQUIRED_JOINTS), positions=pos, fps=1.0 / dt,
                          source="robot forward kinematics")
