"""PRECOG 2016 CSV (Kinect for Windows SDK v1 skeletons with per-frame strike labels).

File layout (checked on all 72 files): a header line of joint names separated by ``;`` (with
optional spaces; the 20 Kinect v1 joints of :data:`KINECT_V1_JOINTS`), then one line per frame
of ``x y z`` per joint separated by ``;``, then an integer label; the last line has no newline.
Coordinates are the Kinect skeleton space in metres (X to the sensor's left, Y up, Z away from
the sensor), converted by :func:`~mimetic.mocap.kinect.kinect_to_world` so that the person, who
faces the sensor, faces +x in the z-up world. Frames where the tracker lost the person are all
zeros: their joints get ``valid = False`` (two files, Seq2_10 and Seq4_10, are zeros
throughout); that is the format's only missing-value convention, so NaN / inf are errors, and so
are coordinates no body produces (beyond 10 m from the sensor or 2 m from the median of the
skeleton's joints, :mod:`mimetic.mocap.checks`) and labels outside the dataset's label set
(:data:`PRECOG_LABELS`), each naming the line, the frame and the joint. 30 fps (the Kinect v1
skeleton rate; PRECOG does not state it).

File names ``Seq<K>_<N>.csv``: scripted sequence K (1-6) performed by subject N (1-12; the
stature per N is the same across sequences), so ``subject = "precog_s<NN>"``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from mimetic.errors import DataFormatError
from mimetic.mocap._io import parse_int, read_text
from mimetic.mocap.checks import MAX_KINECT_RANGE_M, check_coordinates, check_labels
from mimetic.mocap.kinect import kinect_to_world
from mimetic.mocap.skeleton import SkeletonMotion

KINECT_V1_JOINTS: tuple[str, ...] = (
    "HipCenter",
    "Spine",
    "ShoulderCenter",
    "Head",
    "ShoulderLeft",
    "ElbowLeft",
    "WristLeft",
    "HandLeft",
    "ShoulderRight",
    "ElbowRight",
    "WristRight",
    "HandRight",
    "HipLeft",
    "KneeLeft",
    "AnkleLeft",
    "FootLeft",
    "HipRight",
    "KneeRight",
    "AnkleRight",
    "FootRight",
)
#: Kinect SDK v1 skeleton tree (parent index into :data:`KINECT_V1_JOINTS`), HipCenter root.
KINECT_V1_PARENTS: tuple[int, ...] = (-1, 0, 1, 2, 2, 4, 5, 6, 2, 8, 9, 10, 0, 12, 13, 14,
                                      0, 16, 17, 18)
PRECOG_FPS = 30.0
#: Label meanings inferred from the dataset's slides (set membership of every sequence agrees).
PRECOG_LABELS: dict[int, str] = {
    0: "none",
    1: "right_punch",
    2: "left_punch",
    3: "front_right_kick",
    4: "front_left_kick",
    5: "side_right_kick",
    6: "side_left_kick",
    7: "back_fist",
    8: "elbow_strike",
}
MAX_JOINTS = 200
_NAME_RE = re.compile(r"^Seq(\d+)_(\d+)$", re.IGNORECASE)


def precog_file_info(path: str | Path) -> dict[str, int | None]:
    """``Seq3_7.csv`` -> ``{"sequence": 3, "subject": 7}`` (None where the name differs)."""
    m = _NAME_RE.match(Path(path).stem)
    if m is None:
        return {"sequence": None, "subject": None}
    return {"sequence": int(m.group(1)), "subject": int(m.group(2))}


def parse_precog(
    text: str,
    *,
    source: str | Path | None = None,
    label_names: Mapping[int, str] | None = PRECOG_LABELS,
) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Parse PRECOG CSV text -> ``(joint_names, xyz (T, J, 3) Kinect frame [m], labels (T,))``.

    Args:
        text: the file content.
        source: the file, for messages.
        label_names: the accepted labels (None: any 32-bit integer).

    Raises:
        DataFormatError: malformed line, NaN / inf, a coordinate no body produces or a label
            outside ``label_names`` (naming line, frame and joint; see the module docstring).
    """
    src = None if source is None else str(source)
    lines = text.splitlines()
    first = next((i for i, s in enumerate(lines) if s.strip()), None)
    if first is None:
        raise DataFormatError("empty file; expected a header of joint names separated by ';'",
                              path=src, line=1)
    names = [n.strip() for n in lines[first].strip().rstrip(";").split(";")]
    if any(not n for n in names):
        raise DataFormatError("empty joint name in the header; expected names separated by ';'",
                              path=src, line=first + 1, field="header")
    if len(names) > MAX_JOINTS:
        raise DataFormatError(f"{len(names)} joint names; expected at most {MAX_JOINTS}",
                              path=src, line=first + 1, field="header")
    bad = [n for n in names if len(n.split()) != 1 or _is_number(n)]
    if bad:
        raise DataFormatError(f"header field {bad[0][:40]!r} is not a joint name; expected a "
                              "header line of joint names", path=src, line=first + 1,
                              field="header")
    if len(set(names)) != len(names):
        raise DataFormatError("duplicate joint names in the header", path=src, line=first + 1,
                              field="header")
    n_j = len(names)
    rows: list[float] = []
    labels: list[int] = []
    lines_of: list[int] = []
    for ln in range(first + 2, len(lines) + 1):
        s = lines[ln - 1].strip()
        if not s:
            continue
        fields = s.split(";")
        if len(fields) != n_j + 1:
            raise DataFormatError(f"{len(fields)} ';'-separated fields; expected {n_j + 1} "
                                  f"({n_j} joints 'x y z' and a label)", path=src, line=ln)
        for j in range(n_j):
            xyz = fields[j].split()
            if len(xyz) != 3:
                raise DataFormatError(f"{len(xyz)} numbers; expected 'x y z'", path=src,
                                      line=ln, field=names[j])
            for a, tok in zip("xyz", xyz, strict=True):
                try:
                    v = float(tok)
                except ValueError:
                    raise DataFormatError(f"expected a number, got {tok[:40]!r}", path=src,
                                          line=ln, field=f"{names[j]}.{a}") from None
                if not math.isfinite(v):
                    raise DataFormatError(f"frame {len(labels)}, joint {names[j]!r}: {tok[:40]!r}"
                                          " is not a finite number (a lost joint is written as "
                                          "0 0 0)", path=src, line=ln, field=f"{names[j]}.{a}")
                rows.append(v)
        lab = parse_int(fields[n_j], path=src, line=ln, field="label")
        if not -(2**31) <= lab < 2**31:
            raise DataFormatError(f"label {lab} out of range; expected a 32-bit integer",
                                  path=src, line=ln, field="label")
        labels.append(lab)
        lines_of.append(ln)
    if not labels:
        raise DataFormatError("no frame lines after the header", path=src,
                              line=min(first + 2, len(lines)))
    xyz = np.array(rows, dtype=float).reshape(len(labels), n_j, 3)
    lab_arr = np.array(labels, dtype=np.int64)
    check_coordinates(xyz, ~np.all(xyz == 0.0, axis=-1), names, path=src,
                      max_abs=MAX_KINECT_RANGE_M, lines=lines_of, origin="the sensor")
    check_labels(lab_arr, label_names, path=src, lines=lines_of)
    return tuple(names), xyz, lab_arr


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def load_precog(
    path: str | Path,
    *,
    fps: float = PRECOG_FPS,
    label_names: dict[int, str] | None = None,
    subject: str | None = None,
    text: str | None = None,
) -> SkeletonMotion:
    """Load one PRECOG CSV as a labelled :class:`SkeletonMotion` (see module docstring).

    Args:
        path: the .csv file.
        fps: frame rate [frames/s].
        label_names: the dataset's labels (default :data:`PRECOG_LABELS`); a frame labelled
            otherwise is an error.
        subject: default ``"precog_s<NN>"`` from the file name (None if it does not match).
        text: the file content, if already in memory.
    """
    if text is None:
        text = read_text(path)
    names_of = dict(PRECOG_LABELS) if label_names is None else dict(label_names)
    names, xyz, labels = parse_precog(text, source=path, label_names=names_of)
    valid = np.all(np.isfinite(xyz), axis=-1) & ~np.all(xyz == 0.0, axis=-1)
    with np.errstate(all="ignore"):
        pos = kinect_to_world(xyz)
    pos[~valid] = np.nan
    if subject is None:
        info = precog_file_info(path)
        if info["subject"] is not None:
            subject = f"precog_s{info['subject']:02d}"
    return SkeletonMotion(
        joint_names=names,
        positions=pos,
        rotations=None,
        parents=KINECT_V1_PARENTS if names == KINECT_V1_JOINTS else None,
        fps=fps,
        valid=valid,
        labels=labels,
        label_names=names_of,
        subject=subject,
        source=str(path),
        person=None,
    )
