"""Kinect skeletons: SBU Kinect Interaction (``.mat`` and raw ``skeleton_pos.txt``).

Axes (all Kinect loaders, :func:`kinect_to_world`): the Kinect camera frame (metres, X to the
sensor's left, Y up, Z from the sensor into the scene; right-handed) is turned into the z-up
world by the proper rotation ``(X, Y, Z) -> (-Z, -X, Y)``: a Y-up -> z-up change of axes plus a
half turn about the vertical, so that a person facing the sensor faces +x. The origin stays at
the sensor, which therefore looks along -x. In SBU the two people stand side by side across the
image and face each other, i.e. along +-y in the world; no per-clip rotation is applied.

SBU specifics (see ``../shared/data/SOURCES.md``):

- Coordinates are normalised per axis; metres by SBU's formula ``X = 1.28 - 2.56 x``,
  ``Y = 0.96 - 1.92 y``, ``Z = 1.28 z``, then :func:`kinect_to_world`.
- 15 joints in the order of :data:`SBU_JOINTS`; the kinematic tree :data:`SBU_PARENTS` is the
  usual Kinect one rooted at the torso. 15 fps (:data:`SBU_FPS`, per SBU's documentation).
  Files in OpenNI joint order (same layout) are read with ``joint_order="openni"``; a clip whose
  bones only fit the other order is refused (:mod:`mimetic.mocap.kinect_joints`).
- A joint is invalid where the file has NaN or exactly (0, 0, 0) (the normalised values);
  ``inf`` and coordinates no body produces are errors (:mod:`mimetic.mocap.checks`: a joint
  beyond 10 m from the sensor or 2 m from its skeleton's median joint).
- Label = class folder, numbered (``01`` .. ``08``, :data:`SBU_LABELS`) or named by the label
  (``punching/3/skeleton_A.mat``; :func:`class_folder_label`); a numbered class folder of the
  SBU layout that is not a label (``s01s02/09/001``) is an error. ``set`` = the ``sNNsMM``
  folder.
  ``subject`` is ``"sbu_sNNsMM"``: the pair of participants. Which of the two a skeleton
  belongs to cannot be read from the files (``Skeletons_Check`` swaps the raw files' person
  order in about half of the pairs so that A is the actor); :func:`sbu_set_persons` gives the two
  person ids for cross-subject splits.
- In the raw text release the departing clips (class 02) sit in the ``01`` folders; labels of
  raw files come from the folder and are therefore "approaching" for them.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from mimetic.errors import DataFormatError
from mimetic.mocap._io import read_text
from mimetic.mocap.checks import MAX_KINECT_RANGE_M, check_coordinates, check_labels, format_labels
from mimetic.mocap.kinect_joints import SBU_JOINTS, SBU_PARENTS, check_joint_order, to_sbu_order
from mimetic.mocap.matv5 import read_mat
from mimetic.mocap.skeleton import SkeletonMotion

SBU_FPS = 15.0
SBU_LABELS: dict[int, str] = {
    1: "approaching",
    2: "departing",
    3: "kicking",
    4: "pushing",
    5: "shaking_hands",
    6: "hugging",
    7: "exchanging",
    8: "punching",
}
#: Upper bound on frames per SBU file (real clips have 10-46); bounds memory on bad headers.
MAX_SBU_FRAMES = 100_000
_SET_RE = re.compile(r"^s(\d\d)s(\d\d)$")


def kinect_to_world(p: np.ndarray) -> np.ndarray:
    """Kinect camera frame (..., 3) [m] -> z-up world: ``(X, Y, Z) -> (-Z, -X, Y)``."""
    p = np.asarray(p, dtype=float)
    return np.stack([-p[..., 2], -p[..., 0], p[..., 1]], axis=-1)


def sbu_to_world(xyz: np.ndarray) -> np.ndarray:
    """SBU normalised coordinates (..., 3) -> world metres (z up) via SBU's formula."""
    xyz = np.asarray(xyz, dtype=float)
    cam = np.stack(
        [1.28 - 2.56 * xyz[..., 0], 0.96 - 1.92 * xyz[..., 1], 1.28 * xyz[..., 2]], axis=-1
    )
    return kinect_to_world(cam)


def sbu_set_persons(set_name: str) -> tuple[str, str]:
    """``"s01s02"`` -> ``("s01", "s02")``; :class:`DataFormatError` for other names."""
    m = _SET_RE.match(set_name)
    if m is None:
        raise DataFormatError(f"SBU set name {set_name!r}; expected 'sNNsMM'", field="set")
    return f"s{m.group(1)}", f"s{m.group(2)}"


def sbu_path_info(path: str | Path) -> dict[str, str | int | None]:
    """Read ``set``, ``label`` (class number) and ``rep`` from an SBU path, where present.

    The set is the last path component matching ``sNNsMM``; the class is the component after
    it (two digits) and the repetition the one after that.
    """
    parts = Path(path).parts
    info: dict[str, str | int | None] = {"set": None, "label": None, "rep": None}
    for i in range(len(parts) - 1, -1, -1):
        if _SET_RE.match(parts[i]):
            info["set"] = parts[i]
            if i + 1 < len(parts) - 1 and parts[i + 1].isdigit():
                info["label"] = int(parts[i + 1])
            if i + 2 < len(parts) - 1:
                info["rep"] = parts[i + 2]
            break
    return info


def folder_label(name: str, label_names: Mapping[int, str]) -> int | None:
    """The label a class folder ``name`` stands for, or None.

    ``name`` is a label number (``"08"``, ``"8"``) or a label name of ``label_names``
    (``"punching"``, ``"Shaking Hands"``, ``"shaking-hands"``: case, spaces and hyphens do
    not matter).
    """
    if name.isascii() and name.isdigit() and len(name) <= 9:
        lab = int(name)
        return lab if lab in label_names else None
    key = _norm(name)
    return next((k for k, v in sorted(label_names.items()) if _norm(v) == key), None)


def _norm(name: str) -> str:
    return re.sub(r"[\s\-]+", "_", name.strip().lower())


def class_folder_label(
    path: str | Path,
    label_names: Mapping[int, str] | None = None,
    *,
    strict: bool = True,
) -> int | None:
    """The class label of a sequence from its class folder, numbered or named by the label.

    Layout ``[.../<set>]/<class>/<rep>/<file>``: ``path`` is the file (``<class>`` is the
    folder two above it) or the sequence folder ``<class>/<rep>``. ``<class>`` is a label
    number (``08`` or ``8``) or a label name (``punching``, ``Shaking Hands``,
    ``shaking-hands``: case, spaces and hyphens do not matter).

    Args:
        path: a sequence file (``.mat`` / ``.txt`` or an existing file) or sequence folder.
        label_names: the declared labels (default :data:`SBU_LABELS`).
        strict: raise when the folder is not a label; else return None.

    Raises:
        DataFormatError: (``strict``) the folder is neither a declared number nor a declared
            name; the message lists the accepted labels.
    """
    p = Path(path)
    names = SBU_LABELS if label_names is None else label_names
    is_file = p.suffix.lower() in (".mat", ".txt") or p.is_file()
    k = 3 if is_file else 2
    comp = p.parts[-k] if len(p.parts) >= k else None
    label = None if comp is None else folder_label(comp, names)
    if label is None and strict:
        what = "no class folder" if comp is None else f"class folder {comp!r} is not a label"
        raise DataFormatError(f"{what}; expected a number or a name of the labels "
                              f"({format_labels(names)})", path=p, field="label")
    return label


def _motion_from_normalised(
    cols: np.ndarray,
    *,
    path: str | Path,
    label: int | None,
    label_names: dict[int, str] | None,
    subject: str | None,
    person: int | None,
    fps: float,
    joint_order: str,
    lines: list[int] | None = None,
    prefix: str = "",
) -> SkeletonMotion:
    """(T, 15, 3) normalised columns in ``joint_order`` -> checked motion in SBU order."""
    xyz = to_sbu_order(cols, joint_order, path=path)
    names = tuple(prefix + n for n in SBU_JOINTS)
    n_t = xyz.shape[0]
    if np.isinf(xyz).any():
        t, j = (int(v) for v in np.argwhere(np.isinf(xyz).any(axis=-1))[0])
        raise DataFormatError(f"frame {t}, joint {names[j]!r}: infinite coordinate; expected "
                              "a number (NaN marks a missing joint)", path=path,
                              line=None if lines is None else lines[t], field=names[j])
    valid = np.all(np.isfinite(xyz), axis=-1) & ~np.all(xyz == 0.0, axis=-1)
    with np.errstate(all="ignore"):
        pos = sbu_to_world(xyz)
    pos[~valid] = np.nan
    check_coordinates(pos, valid, names, path=path, max_abs=MAX_KINECT_RANGE_M, lines=lines,
                      origin="the sensor")
    with np.errstate(all="ignore"):
        world_cols = sbu_to_world(cols)
    world_cols[~(np.all(np.isfinite(cols), axis=-1) & ~np.all(cols == 0.0, axis=-1))] = np.nan
    check_joint_order(world_cols, joint_order, path=path)
    labels = None if label is None else np.full(n_t, int(label), dtype=np.int64)
    if labels is not None:
        check_labels(labels, label_names, path=path)
    return SkeletonMotion(
        joint_names=SBU_JOINTS,
        positions=pos,
        rotations=None,
        parents=SBU_PARENTS,
        fps=fps,
        valid=valid,
        labels=labels,
        label_names=label_names,
        subject=subject,
        source=str(path),
        person=person,
    )


def _defaults(path: str | Path, label: int | None, subject: str | None,
              label_names: dict[int, str] | None
              ) -> tuple[int | None, str | None, dict[int, str]]:
    info = sbu_path_info(path)
    if label_names is None:
        label_names = dict(SBU_LABELS)
    if label is None:
        label = class_folder_label(path, label_names, strict=False)
        # the SBU layout <set>/<class>/<rep>/<file> with a numbered class folder: the number
        # must be a label (a folder named otherwise is another layout: unlabelled)
        parts = Path(path).parts
        if label is None and len(parts) >= 4 and _SET_RE.match(parts[-4]) is not None \
                and parts[-3].isdigit():
            class_folder_label(path, label_names)  # raises, naming the folder and the labels
    if subject is None and info["set"] is not None:
        subject = f"sbu_{info['set']}"
    return label, subject, label_names


def load_sbu_mat(
    path: str | Path,
    *,
    variable: str = "curve_B",
    label: int | None = None,
    label_names: dict[int, str] | None = None,
    subject: str | None = None,
    person: int | None = None,
    fps: float = SBU_FPS,
    joint_order: str = "sbu",
) -> SkeletonMotion:
    """Load one SBU ``skeleton_A.mat`` / ``skeleton_B.mat`` (MATLAB v5, ``curve_B`` 45 x T).

    Args:
        path: the .mat file.
        variable: the MATLAB variable holding the skeleton.
        label: class label for every frame; default from the class folder (numbered or named,
            :func:`class_folder_label`; None if absent). Must be one of ``label_names``.
        label_names: default :data:`SBU_LABELS`.
        subject: default ``"sbu_<set>"`` from the set folder (None if absent).
        person: default 1 for ``*_A.mat``, 2 for ``*_B.mat`` (the file letter), else None.
        fps: frame rate [frames/s].
        joint_order: the file's joint order, ``"sbu"`` or ``"openni"``
            (:mod:`mimetic.mocap.kinect_joints`); the motion is always in SBU order.

    Raises:
        DataFormatError: malformed file; a joint with an infinite coordinate, beyond 10 m from
            the sensor or 2 m from its skeleton's median (naming frame and joint); a class
            folder or label outside ``label_names``; bones that fit the other joint order.
    """

    p = Path(path)
    expect = "a real 45 x T array (x1..x15, y1..y15, z1..z15 per column)"
    arr = read_mat(p, [variable], expect=expect)[variable]
    if arr.ndim != 2 or arr.shape[0] != 45:
        raise DataFormatError(f"{variable} has shape {arr.shape}; expected {expect}",
                              path=p, field=variable)
    if not 1 <= arr.shape[1] <= MAX_SBU_FRAMES:
        raise DataFormatError(f"{variable} has {arr.shape[1]} frames; expected "
                              f"1..{MAX_SBU_FRAMES}", path=p, field=variable)
    xyz = arr.reshape(3, 15, -1).transpose(2, 1, 0)  # (T, 15, 3)
    label, subject, label_names = _defaults(p, label, subject, label_names)
    if person is None:
        stem = p.stem.upper()
        person = 1 if stem.endswith("_A") else 2 if stem.endswith("_B") else None
    return _motion_from_normalised(xyz, path=p, label=label, label_names=label_names,
                                   subject=subject, person=person, fps=fps,
                                   joint_order=joint_order)


def read_sbu_text(path: str | Path, text: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Parse a raw SBU ``skeleton_pos.txt``: frame indices (T,) and normalised (T, 2, 15, 3).

    Each non-blank line: frame index, then 15 joints x (x, y, z) of person 1, then person 2,
    comma-separated (joints in file column order; no plausibility check: see
    :func:`load_sbu_text`).
    """
    frames, xyz, _ = _read_sbu_text(path, text)
    return frames, xyz


def _read_sbu_text(path: str | Path, text: str | None
                   ) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """:func:`read_sbu_text` plus the 1-based line of each frame."""
    if text is None:
        text = read_text(path)
    rows: list[list[str]] = []
    line_no: list[int] = []
    for ln, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        parts = [q.strip() for q in s.rstrip(",").split(",")]
        if len(parts) != 91:
            raise DataFormatError(f"{len(parts)} comma-separated fields; expected 91 (frame "
                                  "index + 2 persons x 15 joints x 3)", path=path, line=ln)
        rows.append(parts)
        line_no.append(ln)
        if len(rows) > MAX_SBU_FRAMES:
            raise DataFormatError(f"more than {MAX_SBU_FRAMES} frames", path=path, line=ln)
    if not rows:
        raise DataFormatError("no frame lines; expected 91 comma-separated values per line",
                              path=path, line=1)
    try:
        arr = np.array(rows, dtype=float)
        ok = bool(np.all(np.isfinite(arr[:, 0])))
    except (ValueError, OverflowError):
        ok = False
    if not ok:
        for ln, parts in zip(line_no, rows, strict=True):
            for k, tok in enumerate(parts):
                try:
                    v = float(tok)
                except (ValueError, OverflowError):
                    v = None
                if v is None or (k == 0 and not np.isfinite(v)):
                    fld = "frame" if k == 0 else _sbu_field(k)
                    raise DataFormatError(f"expected a number, got {tok[:40]!r}", path=path,
                                          line=ln, field=fld)
        raise DataFormatError("non-numeric data", path=path)  # pragma: no cover
    frames = arr[:, 0]
    bad = (frames != np.round(frames)) | (np.abs(frames) > 2.0**53)
    if np.any(bad):
        ln = line_no[int(np.flatnonzero(bad)[0])]
        raise DataFormatError("frame index is not an integer (below 2**53)", path=path,
                              line=ln, field="frame")
    return frames.astype(np.int64), arr[:, 1:].reshape(-1, 2, 15, 3), line_no


def _sbu_field(k: int) -> str:
    k -= 1
    person, rest = divmod(k, 45)
    joint, axis = divmod(rest, 3)
    return f"person{person + 1}.{SBU_JOINTS[joint]}.{'xyz'[axis]}"


def load_sbu_text(
    path: str | Path,
    *,
    person: int = 1,
    label: int | None = None,
    label_names: dict[int, str] | None = None,
    subject: str | None = None,
    fps: float = SBU_FPS,
    text: str | None = None,
    joint_order: str = "sbu",
) -> SkeletonMotion:
    """Load one person (1 or 2) of a raw SBU ``skeleton_pos.txt``.

    Label, subject, ``joint_order`` and the checks as for :func:`load_sbu_mat` (errors name
    the line of the frame; note: in the raw release, departing clips are in the ``01``
    folders).
    """
    if person not in (1, 2):
        raise DataFormatError(f"person={person!r}; expected 1 or 2", path=path, field="person")
    _, xyz, lines = _read_sbu_text(path, text)
    label, subject, label_names = _defaults(path, label, subject, label_names)
    return _motion_from_normalised(xyz[:, person - 1], path=path, label=label,
                                   label_names=label_names, subject=subject, person=person,
                                   fps=fps, joint_order=joint_order, lines=lines,
                                   prefix=f"person{person}.")
