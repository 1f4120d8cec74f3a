"""Sequence-number bookkeeping of one ``MMSK`` stream: new, duplicate, late and lost frames.

:class:`SequenceTracker` classifies the FRAME sequence numbers of one (session, person) stream
for :class:`~mimetic.stream.receiver.StreamReceiver`, in bounded memory (a window of
:data:`SEQ_WINDOW` sequence numbers):

- A FRAME is **accepted** (new) when its sequence number is ahead of the newest accepted one
  (serial-number arithmetic, so the 2**32 wrap is handled).
- A FRAME whose sequence number was already seen (accepted or late) is a **duplicate**.
- A FRAME older than the newest accepted one and not seen before is **reordered_stale**: it
  arrived late; it is never used as new. (So are frames older than the tracking window of
  :data:`SEQ_WINDOW` sequence numbers, and, at the receiver, frames of an earlier, retired
  session.)
- **lost** = frames that never arrived: for every session, ``(last - first + 1) - unique``
  where ``first`` / ``last`` are the lowest / highest sequence numbers seen (``last`` also
  includes the BYE's "one past the last frame sent", so trailing losses count when the BYE
  arrives) and ``unique`` counts distinct sequence numbers that arrived, late ones included.
  A late frame therefore *reduces* ``lost`` (it was delivered) while being counted in
  ``reordered_stale``. Frames sent before the receiver's first packet are not counted.
"""

from __future__ import annotations

from mimetic.stream.packets import U32_MASK, seq_diff

SEQ_WINDOW = 4096
"""Sequence numbers (behind the newest) whose arrival is remembered for duplicate checks."""


class SequenceTracker:
    """Classifies the sequence numbers of one (session, person) stream; bounded memory.

    ``classify(seq)`` returns ``("new" | "duplicate" | "stale" | "expired", unwrapped_seq)``
    ("expired": older than the window, so whether it was seen is not known; the receiver
    counts it as ``reordered_stale``, or, with a key, as a replay).
    """

    def __init__(self, window: int = SEQ_WINDOW) -> None:
        self.window = window
        self._seen = bytearray(window)
        self.first: int | None = None  # lowest unwrapped seq seen
        self.newest: int | None = None  # newest accepted unwrapped seq
        self.end: int | None = None  # one past the last frame (from BYE), unwrapped
        self.unique = 0

    def _unwrap(self, seq: int) -> int:
        assert self.newest is not None
        return self.newest + seq_diff(seq, self.newest & U32_MASK)

    def classify(self, seq: int) -> tuple[str, int]:
        """Classify one FRAME sequence number (u32) and record it."""
        w = self.window
        if self.newest is None:
            self.first = self.newest = seq
            self._seen[seq % w] = 1
            self.unique = 1
            return "new", seq
        u = self._unwrap(seq)
        if u > self.newest:
            gap = u - self.newest
            if gap >= w:
                self._seen[:] = bytes(w)
            else:
                for s in range(self.newest + 1, u):
                    self._seen[s % w] = 0
            self._seen[u % w] = 1
            self.newest = u
            self.unique += 1
            return "new", u
        if u == self.newest:
            return "duplicate", u
        if self.newest - u >= w:
            return "expired", u  # too old to know: not counted as unique
        if self._seen[u % w]:
            return "duplicate", u
        self._seen[u % w] = 1
        self.unique += 1
        assert self.first is not None
        self.first = min(self.first, u)
        return "stale", u

    def mark_end(self, next_seq: int) -> None:
        """Record a BYE: ``next_seq`` = one past the last frame the sender sent (u32)."""
        if self.newest is None:
            return
        u = self._unwrap(next_seq)
        if u > self.newest:
            self.end = u if self.end is None else max(self.end, u)

    @property
    def lost(self) -> int:
        """Frames in [first, last] that never arrived."""
        if self.newest is None or self.first is None:
            return 0
        last = self.newest if self.end is None else max(self.newest, self.end - 1)
        return max(0, last - self.first + 1 - self.unique)
