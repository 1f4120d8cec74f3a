"""What a stream receiver hands out: accepted skeleton frames and the HELLO schemas.

:class:`ReceivedFrame` is one accepted FRAME of :class:`~mimetic.stream.receiver.StreamReceiver`
(positions [m] with NaN where invalid, as in :class:`~mimetic.mocap.skeleton.SkeletonMotion`);
:class:`Schema` is what a HELLO announced for a joint set.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class ReceivedFrame:
    """An accepted skeleton frame.

    Attributes:
        positions: (J,3) float64 joint positions [m], NaN where not ``valid`` (the
            SkeletonMotion convention; the wire carries 0 there). Read-only.
        valid: (J,) bool.
        joint_names: names from the HELLO schema (None until a HELLO of this joint set came).
        seq: sequence number *unwrapped* to an unbounded int within its session (so it keeps
            increasing across the 2**32 wrap); ``seq & 0xFFFFFFFF`` is the wire value.
        session, person, joint_set, flags, frame_index: header / payload fields.
        source_time: sender monotonic time since stream start [s].
        send_time: sender wall time [s]; receive_time: receiver wall time [s] (time.time()).
        receive_monotonic: receiver monotonic time at arrival [s] (for ages).
    """

    positions: np.ndarray = field(repr=False)
    valid: np.ndarray = field(repr=False)
    joint_names: tuple[str, ...] | None
    seq: int
    session: int
    person: int
    joint_set: int
    flags: int
    frame_index: int
    source_time: float
    send_time: float
    receive_time: float
    receive_monotonic: float

    @property
    def latency(self) -> float:
        """Wall-clock receive time minus send time [s] (meaningful on one machine)."""
        return self.receive_time - self.send_time


@dataclass(frozen=True)
class Schema:
    """Joint names and rates announced by a HELLO."""

    joint_names: tuple[str, ...]
    fps: float
    rate: float
    n_frames: int
    n_persons: int
