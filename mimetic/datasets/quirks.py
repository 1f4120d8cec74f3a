"""File-format readers for the symbol level (one module per format).

Readers never fix data silently: every repair or oddity they notice is returned as a
:class:`Quirk` on the result, so evaluations can report what was done to the data.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Quirk"]


@dataclass(frozen=True)
class Quirk:
    """One data oddity noticed (and possibly repaired) while reading a file.

    Attributes:
        kind: short machine-readable tag, e.g. ``"extra_pose_row"``, ``"sampling_time_header"``,
            ``"wrap_fixed"``, ``"jump"``, ``"duplicate"``.
        message: what was found and what was done about it.
        path: the file (or sequence name) concerned.
        line: 1-based line number in that file, if one applies.
    """

    kind: str
    message: str
    path: str = ""
    line: int | None = None

    def __str__(self) -> str:
        where = self.path + (f":{self.line}" if self.line is not None else "")
        text = f"[{self.kind}] {self.message}"
        return f"{where}: {text}" if where else text

    def to_dict(self) -> dict[str, object]:
        """Return a JSON-serialisable dict (``kind``, ``message``, ``path``, ``line``)."""
        return {"kind": self.kind, "message": self.message, "path": self.path, "line": self.line}
