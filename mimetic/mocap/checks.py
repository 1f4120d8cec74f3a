"""Plausibility checks every mocap loader runs: coordinates a body can have, declared labels.

A motion file can be well formed and still hold numbers no person produces: ``1e300`` in a
PRECOG cell, a joint 40 m away from the rest of the skeleton, a label that is not one of the
dataset's classes. Such values used to be retargeted into garbage (or a new class); the loaders
now refuse them with :class:`~mimetic.errors.DataFormatError` naming the file, the frame (and
line, for text formats), the joint and what was expected.

Bounds (checked against every file in ``../shared/data``, see ``docs`` in the functions):

- :data:`MAX_BODY_RADIUS_M` = 2.0 m: no valid joint may be farther than this from the
  per-axis median of the valid joints of its own skeleton in the same frame (that median sits
  near the pelvis / lower spine). The real data reach at most 1.40 m (PRECOG Seq2_11, the
  right ankle in a side kick, jumping for two frames), SBU 1.33 m, Bandai-Namco 1.25 m (toes in
  a dance; roots excepted, see :mod:`mimetic.mocap.bvh`); a person 2.2 m tall with a hand
  raised overhead reaches about 1.6 m.
- :data:`MAX_KINECT_RANGE_M` = 10 m: a Kinect coordinate beyond this from the sensor is not a
  measurement (Kinect v1 tracks skeletons to about 4 m, v2 to 8 m; the data reach 3.9 m).
- :data:`MAX_WORLD_M` = 1000 m: any other source (BVH) beyond a kilometre from its origin
  (no capture volume is that large; the data reach 4.3 m).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from mimetic.errors import DataFormatError

__all__ = [
    "MAX_BODY_RADIUS_M",
    "MAX_KINECT_RANGE_M",
    "MAX_WORLD_M",
    "check_coordinates",
    "check_labels",
    "format_labels",
]

#: Farthest a valid joint may be from the median of its own skeleton's joints [m].
MAX_BODY_RADIUS_M = 2.0
#: Largest absolute Kinect camera / world coordinate accepted [m].
MAX_KINECT_RANGE_M = 10.0
#: Largest absolute world coordinate accepted for other sources (BVH) [m].
MAX_WORLD_M = 1000.0


def _where(frame: int, lines: Sequence[int] | None) -> tuple[str, int | None]:
    line = None if lines is None else int(lines[frame])
    return f"frame {frame}", line


def check_coordinates(
    positions: np.ndarray,
    valid: np.ndarray,
    joint_names: Sequence[str],
    *,
    path: str | Path | None,
    max_abs: float,
    max_radius: float = MAX_BODY_RADIUS_M,
    radius_skip: Iterable[int] = (),
    lines: Sequence[int] | None = None,
    origin: str = "the origin",
) -> None:
    """Refuse coordinates no body produces (see the module docstring for the bounds).

    Args:
        positions: (T, J, 3) positions [m]; entries where ``valid`` is False are ignored.
        valid: (T, J) bool.
        joint_names: the J joint names (used in the message).
        path: the file, for the message.
        max_abs: largest accepted ``|coordinate|`` [m] (any axis).
        max_radius: largest accepted distance [m] of a joint from the per-axis median of the
            valid joints of the same frame.
        radius_skip: joint indices exempt from the radius test (e.g. a BVH root that stays at
            the origin while the body walks away).
        lines: 1-based file line of each frame (text formats), or None.
        origin: what ``max_abs`` is measured from (for the message).

    Raises:
        DataFormatError: naming file (and line), frame, joint, the value and the bound. Also
            for NaN / inf at a valid entry.
    """
    pos = np.asarray(positions, dtype=float)
    ok = np.asarray(valid, dtype=bool)
    if pos.size == 0:
        return
    p = np.where(ok[..., None], pos, 0.0)
    finite = np.isfinite(p).all(axis=-1)
    if not finite.all():
        t, j = (int(i) for i in np.argwhere(~finite)[0])
        where, line = _where(t, lines)
        raise DataFormatError(f"{where}, joint {joint_names[j]!r}: coordinate {pos[t, j]} is "
                              "not a finite number", path=path, line=line,
                              field=joint_names[j])
    big = np.abs(p).max(axis=-1) > max_abs
    if big.any():
        t, j = (int(i) for i in np.argwhere(big)[0])
        where, line = _where(t, lines)
        raise DataFormatError(
            f"{where}, joint {joint_names[j]!r}: coordinate {np.abs(pos[t, j]).max():.3g} m "
            f"from {origin}; expected at most {max_abs:g} m (physically impossible)",
            path=path, line=line, field=joint_names[j])
    masked = np.where(ok[..., None], pos, np.nan)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN frames: centre NaN
        centre = np.nanmedian(masked, axis=1)  # (T, 3)
        dist = np.linalg.norm(masked - centre[:, None], axis=-1)  # (T, J), NaN where invalid
    skip = [int(j) for j in radius_skip]
    if skip:
        dist[:, skip] = np.nan
    far = np.nan_to_num(dist, nan=0.0) > max_radius
    if far.any():
        t = int(np.flatnonzero(far.any(axis=1))[0])
        j = int(np.nanargmax(np.nan_to_num(dist[t], nan=-1.0)))
        where, line = _where(t, lines)
        raise DataFormatError(
            f"{where}, joint {joint_names[j]!r} is {dist[t, j]:.3g} m from the median of its "
            f"skeleton's joints; expected at most {max_radius:g} m (physically impossible)",
            path=path, line=line, field=joint_names[j])


def format_labels(label_names: Mapping[int, str]) -> str:
    """``"0 none, 1 right_punch, ..."``: the accepted labels, for messages."""
    return ", ".join(f"{k} {v}" for k, v in sorted(label_names.items()))


def check_labels(
    labels: np.ndarray,
    label_names: Mapping[int, str] | None,
    *,
    path: str | Path | None,
    lines: Sequence[int] | None = None,
    allow: Iterable[int] = (),
) -> None:
    """Refuse a per-frame label that is not among the declared classes ``label_names``.

    Args:
        labels: (T,) int labels.
        label_names: the declared classes (label -> name); None or empty: nothing to check.
        path: the file, for the message.
        lines: 1-based file line of each frame, or None.
        allow: extra accepted values (e.g. ``-1`` for "unlabelled").

    Raises:
        DataFormatError: naming file, frame (and line) and the accepted labels.
    """
    if not label_names:
        return
    lab = np.asarray(labels, dtype=np.int64)
    accepted = np.array(sorted(set(label_names) | {int(a) for a in allow}), dtype=np.int64)
    bad = ~np.isin(lab, accepted)
    if bad.any():
        t = int(np.flatnonzero(bad)[0])
        where, line = _where(t, lines)
        raise DataFormatError(f"{where}: label {int(lab[t])} is not one of the dataset's "
                              f"labels ({format_labels(label_names)})", path=path, line=line,
                              field="label")
