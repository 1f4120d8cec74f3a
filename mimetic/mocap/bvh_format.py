"""The BVH (Biovision hierarchy) file format: :class:`BVHData`, its parser and its writer.

The parser supports any hierarchy (one or more ``ROOT``, nested ``JOINT``, ``End Site``),
``CHANNELS`` with 0-6 entries in any order per joint, and the ``MOTION`` block (``Frames:``,
``Frame Time:``, one line of channel values per frame). The hierarchy is parsed with an explicit
stack (no recursion), so deep nesting cannot overflow; the frame count is checked against the
lines actually present before anything is allocated. Values stay in file units (rotations in
degrees); :mod:`mimetic.mocap.bvh` turns them into a
:class:`~mimetic.mocap.skeleton.SkeletonMotion`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mimetic.errors import DataFormatError
from mimetic.mocap._io import parse_float, parse_int

_CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
_CHANNEL_KEY = {c.lower(): c for c in _CHANNELS}


@dataclass(frozen=True)
class BVHData:
    """The content of a BVH file, in file units.

    Attributes:
        names: joint names (End Sites named ``<parent>_end``), parents first.
        parents: parent index per joint, -1 for roots.
        offsets: (J, 3) OFFSET of each joint in its parent's frame [file units].
        channels: per joint, the channel names in file order (``()`` for End Sites).
        end_site: per joint, True for End Sites.
        frame_time: frame period [s].
        motion: (T, C) channel values, C = total number of channels.
    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...]
    end_site: tuple[bool, ...]
    frame_time: float
    motion: np.ndarray

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.motion.shape[0])


def parse_bvh(text: str, *, source: str | Path | None = None) -> BVHData:
    """Parse BVH text; malformed input -> :class:`DataFormatError` with line and field."""
    src = None if source is None else str(source)
    lines = text.splitlines()

    def err(msg: str, line: int | None, fld: str | None = None) -> DataFormatError:
        return DataFormatError(msg, path=src, line=line, field=fld)

    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float] | None] = []
    channels: list[tuple[str, ...] | None] = []
    end_site: list[bool] = []
    stack: list[int] = []  # open joints (explicit stack: no recursion)
    pending: int | None = None  # joint declared, waiting for its "{"
    seen_header = False
    motion_line: int | None = None
    last_line = 0

    for ln, raw in enumerate(lines, start=1):
        toks = raw.replace("{", " { ").replace("}", " } ").split()
        if not toks:
            continue
        last_line = ln
        i = 0
        while i < len(toks):
            tok = toks[i]
            kw = tok.upper()
            if not seen_header:
                if kw != "HIERARCHY":
                    raise err(f"expected 'HIERARCHY' at the start of the file, got {tok[:40]!r}",
                              ln)
                seen_header = True
                i += 1
                continue
            if kw in ("ROOT", "JOINT"):
                if pending is not None:
                    raise err(f"expected '{{' after the declaration of {names[pending]!r}", ln)
                j = i + 1
                while j < len(toks) and toks[j] not in ("{", "}"):
                    j += 1
                name = " ".join(toks[i + 1 : j])
                if not name:
                    raise err(f"expected a joint name after {tok}", ln, "name")
                if kw == "ROOT" and stack:
                    raise err("ROOT inside another joint; expected JOINT", ln)
                if kw == "JOINT" and not stack:
                    raise err("JOINT outside any ROOT; expected ROOT first", ln)
                if stack and end_site[stack[-1]]:
                    raise err("JOINT inside an End Site; End Sites have no children", ln)
                if name in names:
                    raise err(f"duplicate joint name {name!r}", ln, "name")
                names.append(name)
                parents.append(stack[-1] if stack else -1)
                offsets.append(None)
                channels.append(None)
                end_site.append(False)
                pending = len(names) - 1
                i = j
            elif kw == "END":
                if i + 1 >= len(toks) or toks[i + 1].upper() != "SITE":
                    raise err("expected 'End Site'", ln)
                if pending is not None:
                    raise err(f"expected '{{' after the declaration of {names[pending]!r}", ln)
                if not stack or end_site[stack[-1]]:
                    raise err("End Site outside a joint", ln)
                base = names[stack[-1]] + "_end"
                name, k = base, 1
                while name in names:
                    k += 1
                    name = f"{base}{k}"
                names.append(name)
                parents.append(stack[-1])
                offsets.append(None)
                channels.append(())
                end_site.append(True)
                pending = len(names) - 1
                i += 2
            elif tok == "{":
                if pending is None:
                    raise err("unexpected '{'; expected ROOT, JOINT or End Site before it", ln)
                stack.append(pending)
                pending = None
                i += 1
            elif tok == "}":
                if pending is not None or not stack:
                    raise err("unexpected '}'", ln)
                j = stack.pop()
                if offsets[j] is None:
                    raise err(f"joint {names[j]!r} has no OFFSET; expected 'OFFSET x y z'", ln,
                              "OFFSET")
                if channels[j] is None:
                    raise err(f"joint {names[j]!r} has no CHANNELS; expected 'CHANNELS n ...'",
                              ln, "CHANNELS")
                i += 1
            elif kw == "OFFSET":
                if pending is not None or not stack:
                    raise err("OFFSET outside a joint block", ln, "OFFSET")
                j = stack[-1]
                if offsets[j] is not None:
                    raise err(f"second OFFSET for joint {names[j]!r}", ln, "OFFSET")
                vals = toks[i + 1 : i + 4]
                if len(vals) != 3:
                    raise err(f"expected 3 numbers after OFFSET, got {len(vals)}", ln, "OFFSET")
                offsets[j] = [parse_float(v, path=src, line=ln, field="OFFSET") for v in vals]
                i += 4
            elif kw == "CHANNELS":
                if pending is not None or not stack:
                    raise err("CHANNELS outside a joint block", ln, "CHANNELS")
                j = stack[-1]
                if end_site[j]:
                    raise err("End Site with CHANNELS; End Sites have none", ln, "CHANNELS")
                if channels[j] is not None:
                    raise err(f"second CHANNELS for joint {names[j]!r}", ln, "CHANNELS")
                if i + 1 >= len(toks):
                    raise err("expected a channel count after CHANNELS", ln, "CHANNELS")
                n = parse_int(toks[i + 1], path=src, line=ln, field="CHANNELS")
                if not 0 <= n <= 6:
                    raise err(f"channel count {n} out of range; expected 0..6", ln, "CHANNELS")
                cnames = toks[i + 2 : i + 2 + n]
                if len(cnames) != n:
                    raise err(f"CHANNELS {n} lists {len(cnames)} channel names", ln, "CHANNELS")
                norm = []
                for c in cnames:
                    key = _CHANNEL_KEY.get(c.lower())
                    if key is None:
                        raise err(f"unknown channel {c[:40]!r}; expected one of "
                                  f"{', '.join(_CHANNELS)}", ln, "CHANNELS")
                    if key in norm:
                        raise err(f"channel {key} listed twice", ln, "CHANNELS")
                    norm.append(key)
                channels[j] = tuple(norm)
                i += 2 + n
            elif kw == "MOTION":
                if pending is not None or stack:
                    raise err("MOTION before the hierarchy was closed; expected '}'", ln)
                if not names:
                    raise err("empty hierarchy; expected at least one ROOT", ln)
                if i + 1 != len(toks):
                    raise err("unexpected text after MOTION", ln)
                motion_line = ln
                break
            elif kw == "HIERARCHY":
                raise err("second HIERARCHY keyword", ln)
            else:
                raise err(f"unexpected token {tok[:40]!r}; expected ROOT, JOINT, End Site, "
                          "OFFSET, CHANNELS, '{', '}' or MOTION", ln)
        if motion_line is not None:
            break

    if not seen_header:
        raise err("empty file; expected a BVH file starting with 'HIERARCHY'", None)
    if motion_line is None:
        raise err("file ends inside the hierarchy; expected MOTION", last_line or None)

    n_channels = sum(len(c or ()) for c in channels)
    if n_channels == 0:
        raise err("the hierarchy declares no channels; expected at least one", motion_line,
                  "CHANNELS")

    # -- MOTION header ------------------------------------------------------------------------
    k = motion_line  # index of the next line (0-based) == 1-based number of MOTION line

    def next_nonblank(start: int) -> int:
        while start < len(lines) and not lines[start].strip():
            start += 1
        return start

    k = next_nonblank(k)
    if k >= len(lines):
        raise err("file ends after MOTION; expected 'Frames: N'", motion_line, "Frames")
    head = lines[k].split(":", 1)
    if len(head) != 2 or head[0].strip().lower() != "frames":
        raise err(f"expected 'Frames: N', got {lines[k].strip()[:60]!r}", k + 1, "Frames")
    n_frames = parse_int(head[1], path=src, line=k + 1, field="Frames")
    if n_frames < 1:
        raise err(f"frame count {n_frames}; expected at least 1", k + 1, "Frames")
    k = next_nonblank(k + 1)
    if k >= len(lines):
        raise err("file ends after Frames; expected 'Frame Time: seconds'", k, "Frame Time")
    head = lines[k].split(":", 1)
    if len(head) != 2 or " ".join(head[0].split()).lower() != "frame time":
        raise err(f"expected 'Frame Time: seconds', got {lines[k].strip()[:60]!r}", k + 1,
                  "Frame Time")
    frame_time = parse_float(head[1].strip(), path=src, line=k + 1, field="Frame Time")
    if frame_time <= 0.0:
        raise err(f"frame time {frame_time}; expected > 0 seconds", k + 1, "Frame Time")

    # -- frames: count lines before allocating --------------------------------------------------
    data_idx = [i for i in range(k + 1, len(lines)) if lines[i].strip()]
    if len(data_idx) < n_frames:
        raise err(f"'Frames: {n_frames}' but only {len(data_idx)} frame lines follow",
                  (data_idx[-1] + 1) if data_idx else k + 1, "Frames")
    if len(data_idx) > n_frames:
        raise err(f"more frame lines than 'Frames: {n_frames}'; expected the file to end",
                  data_idx[n_frames] + 1, "Frames")
    flat: list[str] = []
    for i in data_idx:
        parts = lines[i].split()
        if len(parts) != n_channels:
            raise err(f"{len(parts)} values on a frame line; expected {n_channels} "
                      "(one per channel)", i + 1)
        flat.extend(parts)
    try:
        motion = np.array(flat, dtype=float).reshape(n_frames, n_channels)
        ok = bool(np.all(np.isfinite(motion)))
    except (ValueError, OverflowError):
        ok = False
    if not ok:
        chan_names = [f"{names[j]}.{c}" for j in range(len(names)) for c in (channels[j] or ())]
        for i in data_idx:
            for col, tok in enumerate(lines[i].split()):
                parse_float(tok, path=src, line=i + 1, field=chan_names[col])
        raise err("non-numeric frame data", None)  # pragma: no cover (found above)

    return BVHData(
        names=tuple(names),
        parents=tuple(parents),
        offsets=np.array(offsets, dtype=float).reshape(len(names), 3),
        channels=tuple(tuple(c or ()) for c in channels),
        end_site=tuple(end_site),
        frame_time=frame_time,
        motion=motion,
    )


def format_bvh(data: BVHData, *, precision: int = 6) -> str:
    """Write :class:`BVHData` as BVH text (the inverse of :func:`parse_bvh`).

    Joints must be listed parents first with each subtree contiguous (as :func:`parse_bvh`
    returns them). Used to make fixtures and to export edited motions.
    """
    n_j = len(data.names)
    children: list[list[int]] = [[] for _ in range(n_j)]
    for j, p in enumerate(data.parents):
        if p >= 0:
            children[p].append(j)
    out = ["HIERARCHY"]
    fmt = f"{{:.{precision}g}}"
    # explicit stack of (joint, depth, closing?) to avoid recursion
    stack: list[tuple[int, int, bool]] = [
        (j, 0, False) for j in reversed(range(n_j)) if data.parents[j] < 0
    ]
    while stack:
        j, depth, closing = stack.pop()
        pad = "  " * depth
        if closing:
            out.append(pad + "}")
            continue
        if data.end_site[j]:
            out.append(pad + "End Site")
        else:
            out.append(pad + ("ROOT " if data.parents[j] < 0 else "JOINT ") + data.names[j])
        out.append(pad + "{")
        out.append(pad + "  OFFSET " + " ".join(fmt.format(v) for v in data.offsets[j]))
        if not data.end_site[j]:
            out.append(pad + f"  CHANNELS {len(data.channels[j])} " + " ".join(data.channels[j]))
        stack.append((j, depth, True))
        for c in reversed(children[j]):
            stack.append((c, depth + 1, False))
    out.append("MOTION")
    out.append(f"Frames: {data.n_frames}")
    out.append(f"Frame Time: {data.frame_time:.9g}")
    for row in data.motion:
        out.append(" ".join(fmt.format(v) for v in row))
    return "\n".join(out) + "\n"
