"""Reader of the ``.beh`` motion format of the mimesis-model code (t-inamura/mimesis, ``mdb/``).

Layout (ASCII text, one record per line)::

    #dof            20
    #num_of_poses   70
    #sampling_time  33
    #angle_type     1
    #label          ashibum
    33,-0.179314,-0.0469532,...      <- sampling time [ms], then ``dof`` joint angles [rad]
    ...

Header keys and values are separated by tabs or spaces. ``#dof`` and ``#num_of_poses`` are
required and must come before the first pose row; ``#sampling_time`` [ms], ``#angle_type`` and
``#label`` are optional. Blank lines are ignored. Unknown ``#`` lines are ignored and reported.

Known quirks of the real files are handled explicitly and reported as :class:`Quirk` records on
the result, never silently:

* ``extra_pose_row``: the file holds exactly one pose row more than ``#num_of_poses`` and that
  row repeats the previous pose up to multiples of 2π in some joints (mimesis_mdb ashibum0–13:
  joint 8 shifted by −2π). The extra row is dropped. Any other count mismatch is an error.
* ``sampling_time_header``: ``#sampling_time`` disagrees with the value every pose row carries
  (ashibum2, ashibum8 say 3, every row says 33). The rows are trusted.
* ``sampling_time_rows``: pose rows disagree among themselves; the most common value is used.
* ``wrap_fixed``: a one-frame jump within ``wrap_tol`` of a non-zero multiple of 2π is an angle
  wrap; the rest of that joint's trajectory is shifted back by that multiple (``np.unwrap``
  style, but only for such jumps).
* ``jump``: any other one-frame jump larger than ``jump_threshold`` [rad] is left as it is
  (some look like Euler-angle flips of the capture) and reported.

A joint angle beyond :data:`MAX_ANGLE_RAD` (100 rad, 16 turns; the real files stay within
2.85 rad) is not a joint angle: an error naming file, line and field.

Malformed input raises :class:`~mimetic.errors.DataFormatError` naming the file, the 1-based
line and what was expected. The reader is linear in the input size (no regex backtracking, no
allocation from header counts), so it cannot hang on hostile input.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mimetic.datasets.quirks import Quirk
from mimetic.errors import DataFormatError, DataNotFoundError

__all__ = ["BehMotion", "parse_beh", "read_beh", "MAX_DOF", "MAX_ANGLE_RAD"]

#: Largest ``#dof`` accepted (sanity bound against garbage headers).
MAX_DOF = 4096
#: Largest accepted ``|joint angle|`` [rad] (16 turns; mimesis_mdb stays within 2.85 rad).
MAX_ANGLE_RAD = 100.0

# Unambiguous grammar: linear-time full match (no nested/overlapping quantifiers).
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_INT = re.compile(r"[+-]?[0-9]+")
_REQUIRED = ("dof", "num_of_poses")
_KNOWN = ("dof", "num_of_poses", "sampling_time", "angle_type", "label")
_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class BehMotion:
    """One ``.beh`` motion.

    Attributes:
        q: joint angles, shape (T, dof) [rad] (after the quirk repairs listed in ``quirks``).
        dt: frame period [s] (from the pose rows' sampling time).
        dof: number of joints.
        label: the ``#label`` value, or None.
        angle_type: the ``#angle_type`` value (undocumented; kept verbatim), or None.
        path: the file the motion came from (or the name given to :func:`parse_beh`).
        pose_lines: 1-based line number of each kept pose row, shape (T,).
        quirks: oddities found and what was done about them.
    """

    q: np.ndarray
    dt: float
    dof: int
    label: str | None
    angle_type: str | None
    path: str
    pose_lines: tuple[int, ...]
    quirks: tuple[Quirk, ...]


def _short(text: str, limit: int = 40) -> str:
    """``repr`` of ``text`` cut to ``limit`` characters (for error messages)."""
    return repr(text if len(text) <= limit else text[:limit] + "...")


def _parse_number(text: str, *, path: str, line: int, field: str) -> float:
    if _NUMBER.fullmatch(text) is None:
        raise DataFormatError(f"expected a decimal number, found {_short(text)}",
                              path=path, line=line, field=field)
    value = float(text)
    if not math.isfinite(value):
        raise DataFormatError(f"number {_short(text)} is out of the float range",
                              path=path, line=line, field=field)
    return value


def _parse_int(text: str, *, path: str, line: int, field: str, lo: int, hi: int) -> int:
    if _INT.fullmatch(text) is None:
        raise DataFormatError(f"expected an integer in [{lo}, {hi}], found {_short(text)}",
                              path=path, line=line, field=field)
    # Bounded length before int() (Python limits int() of huge digit strings).
    digits = text.lstrip("+-").lstrip("0")
    value = int(text) if len(digits) <= 18 else (hi + 1 if not text.startswith("-") else lo - 1)
    if not lo <= value <= hi:
        raise DataFormatError(f"expected an integer in [{lo}, {hi}], found {_short(text)}",
                              path=path, line=line, field=field)
    return value


def parse_beh(
    text: str,
    *,
    path: str = "<string>",
    fix_wraps: bool = True,
    jump_threshold: float = 1.0,
    wrap_tol: float = 0.05,
) -> BehMotion:
    """Parse the text of a ``.beh`` file.

    Args:
        text: the whole file as text.
        path: name used in errors and quirks.
        fix_wraps: repair one-frame jumps within ``wrap_tol`` of a non-zero multiple of 2π.
        jump_threshold: one-frame jumps larger than this [rad] are reported.
        wrap_tol: tolerance [rad] for a jump to count as a 2π wrap.

    Returns:
        The motion with its quirks.

    Raises:
        DataFormatError: missing/duplicate/invalid header, wrong number of fields,
            non-numeric or non-finite value, non-positive sampling time, no pose rows, or a
            pose count that differs from ``#num_of_poses`` (other than the known quirk).
    """
    header: dict[str, tuple[str, int]] = {}
    quirks: list[Quirk] = []
    rows: list[list[float]] = []
    row_lines: list[int] = []
    dof = -1
    lines = text.split("\n")
    for lineno, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            if rows:
                raise DataFormatError(
                    "header line after pose rows: header lines ('#key value') must come first",
                    path=path, line=lineno)
            parts = line[1:].split(None, 1)
            key = parts[0] if parts else ""
            if key not in _KNOWN:
                quirks.append(Quirk("unknown_header", f"ignored header line {_short(line)}",
                                    path, lineno))
                continue
            if len(parts) < 2:
                raise DataFormatError(f"header '#{key}' has no value", path=path, line=lineno,
                                      field=key)
            if key in header:
                raise DataFormatError(f"duplicate header '#{key}' (first on line "
                                      f"{header[key][1]})", path=path, line=lineno, field=key)
            value = parts[1].strip()
            header[key] = (value, lineno)
            if key == "dof":
                dof = _parse_int(value, path=path, line=lineno, field="dof", lo=1, hi=MAX_DOF)
            elif key == "num_of_poses":
                _parse_int(value, path=path, line=lineno, field="num_of_poses", lo=1,
                           hi=10**12)
            elif key == "sampling_time":
                st = _parse_number(value, path=path, line=lineno, field="sampling_time")
                if st <= 0:
                    raise DataFormatError(f"expected a positive sampling time [ms], found "
                                          f"{_short(value)}", path=path, line=lineno,
                                          field="sampling_time")
            continue
        missing = [k for k in _REQUIRED if k not in header]
        if missing:
            raise DataFormatError(
                "pose row before the header: expected " + " and ".join(
                    f"'#{k} <integer>'" for k in missing) + " header line(s) first",
                path=path, line=lineno)
        fields = line.split(",")
        if len(fields) != dof + 1:
            raise DataFormatError(
                f"expected {dof + 1} comma-separated fields (sampling time [ms] then {dof} "
                f"joint angles [rad], '#dof {dof}'), found {len(fields)}",
                path=path, line=lineno)
        values = []
        for i, field in enumerate(fields):
            name = "sampling_time" if i == 0 else f"angle[{i - 1}]"
            v = _parse_number(field.strip(), path=path, line=lineno, field=name)
            if i > 0 and abs(v) > MAX_ANGLE_RAD:
                raise DataFormatError(f"pose {len(rows)}: joint angle {v:.3g} rad is beyond "
                                      f"+-{MAX_ANGLE_RAD:g} rad (physically impossible)",
                                      path=path, line=lineno, field=name)
            values.append(v)
        if values[0] <= 0:
            raise DataFormatError(f"expected a positive sampling time [ms], found "
                                  f"{_short(fields[0].strip())}", path=path, line=lineno,
                                  field="sampling_time")
        rows.append(values)
        row_lines.append(lineno)

    last_line = max(len(lines) - (1 if lines and lines[-1] == "" else 0), 1)
    missing = [k for k in _REQUIRED if k not in header]
    if missing:
        raise DataFormatError(
            "missing header: expected " + " and ".join(f"'#{k} <integer>'" for k in missing)
            + " line(s) before the pose rows", path=path, line=last_line)
    declared_text, declared_line = header["num_of_poses"]
    declared = int(declared_text)
    if not rows:
        raise DataFormatError(f"no pose rows (header says {declared} poses); expected lines "
                              f"of {dof + 1} comma-separated numbers", path=path,
                              line=last_line)

    data = np.asarray(rows, dtype=np.float64)
    sampling = data[:, 0]
    q = data[:, 1:]
    lines_kept = list(row_lines)
    if len(rows) == declared + 1 and len(rows) >= 2:
        d = q[-1] - q[-2]
        k = np.round(d / _TWO_PI)
        if np.all(np.abs(d - _TWO_PI * k) < 1e-4):
            shifted = [f"joint {j} shifted by {k[j] * _TWO_PI:+.4f} rad"
                       for j in np.flatnonzero(k)]
            what = ("except " + ", ".join(shifted)) if shifted else "exactly"
            quirks.append(Quirk(
                "extra_pose_row",
                f"header says {declared} poses but the file holds {len(rows)}; the last row "
                f"repeats the previous pose {what}: dropped it", path, row_lines[-1]))
            q = q[:-1]
            sampling = sampling[:-1]
            lines_kept.pop()
    if q.shape[0] != declared:
        raise DataFormatError(
            f"header says {declared} poses but the file holds {len(rows)} pose rows (last "
            f"pose row on line {row_lines[-1]})", path=path, line=declared_line,
            field="num_of_poses")

    counts = Counter(sampling.tolist())
    st_rows = counts.most_common(1)[0][0]
    if len(counts) > 1:
        quirks.append(Quirk(
            "sampling_time_rows",
            f"pose rows disagree on the sampling time ({sorted(counts)} ms); using the most "
            f"common, {st_rows:g} ms", path))
    if "sampling_time" in header:
        st_text, st_line = header["sampling_time"]
        st_header = float(st_text)
        if st_header != st_rows:
            quirks.append(Quirk(
                "sampling_time_header",
                f"header says {st_header:g} ms but the pose rows say {st_rows:g} ms: using "
                f"the rows", path, st_line))

    if q.shape[0] >= 2:
        diffs = np.diff(q, axis=0)
        big = np.abs(diffs) > jump_threshold
        if np.any(big):
            k = np.round(diffs / _TWO_PI)
            wrap = big & (k != 0) & (np.abs(diffs - _TWO_PI * k) < wrap_tol)
            for t, j in zip(*np.nonzero(big), strict=True):
                a, b = lines_kept[t], lines_kept[t + 1]
                if wrap[t, j] and fix_wraps:
                    quirks.append(Quirk(
                        "wrap_fixed",
                        f"joint {j} jumps {diffs[t, j]:+.4f} rad between poses {t} and {t + 1} "
                        f"(lines {a}-{b}), a 2π wrap: shifted the rest of the joint by "
                        f"{-k[t, j] * _TWO_PI:+.4f} rad", path, b))
                else:
                    quirks.append(Quirk(
                        "jump",
                        f"joint {j} jumps {diffs[t, j]:+.4f} rad between poses {t} and {t + 1} "
                        f"(lines {a}-{b}): left as is", path, b))
            if fix_wraps and np.any(wrap):
                corr = np.where(wrap, -_TWO_PI * k, 0.0)
                q = q.copy()
                q[1:] += np.cumsum(corr, axis=0)

    label = header["label"][0] if "label" in header else None
    angle_type = header["angle_type"][0] if "angle_type" in header else None
    q = np.ascontiguousarray(q)
    q.flags.writeable = False
    return BehMotion(q=q, dt=st_rows / 1000.0, dof=dof, label=label, angle_type=angle_type,
                     path=path, pose_lines=tuple(lines_kept), quirks=tuple(quirks))


def read_beh(path: str | Path, **kwargs: object) -> BehMotion:
    """Read a ``.beh`` file (UTF-8/ASCII text); see :func:`parse_beh` for ``kwargs``.

    Raises:
        DataNotFoundError: the file does not exist.
        DataFormatError: the file is not text or is malformed (file, line, expectation).
    """
    p = Path(path)
    if not p.is_file():
        raise DataNotFoundError(f"{p}: no such .beh file")
    raw = p.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise DataFormatError(f"not UTF-8/ASCII text (byte 0x{raw[exc.start]:02x} at offset "
                              f"{exc.start})", path=p, line=line) from None
    return parse_beh(text, path=str(p), **kwargs)  # type: ignore[arg-type]
