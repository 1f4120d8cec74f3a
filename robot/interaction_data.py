"""Two-person data for the interaction level: pair lists -> per party retargeted joint angles
plus relation features computed from the skeletons in metres *before* retargeting.

A pair list (``actor_file reactor_file`` per line, :mod:`mimetic.mocap.pairs`; SBU's
``Train.txt`` / ``Test.txt``) becomes a list of
:class:`~mimetic.interaction.relation.TwoPartyRecording`: for each party its retargeted robot
joint angles (:class:`~mimetic_robot.retarget.Retargeter` at the source rate, through the
on-disk cache of :mod:`mimetic_robot.retarget_cache`, with the same cache variants as the
``sbu-pairs`` dataset so both share entries) and its relation to the partner
(:func:`mimetic.interaction.relation.relation_pair`) from the two skeletons' key points
(:func:`key_points_from_skeleton`) in the recording's world frame, in metres.

**Class labels.** The class of a pair is its actor file's: the label its loader gives (SBU:
the class folder, numbered ``01``..``08`` or named ``punching/3/...``) through the loader's
label names, else the class folder's name itself (the folder two above the file). A label map
(:func:`load_label_map`) then renames classes: keys are class folder names, folder numbers
or class names of the listed data, values the class names to use (``{"01": approaching}``,
``{punch: punching}``); classes not in the map keep their names.

**Groups.** ``group`` is the SBU set (``sNNsMM``) of the actor file, else the folder three
above it (``<set>/<class>/<rep>/<file>``), or None; ``--cv sets`` leaves one group out.

:func:`key_points_from_body_points` maps the robot's forward-kinematics body points
(:data:`mimetic_robot.body_points.PARTS`) onto the same key points, so the fight and the
procedural person compute their relation with the same definition.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from mimetic_robot.body_points import PARTS
from mimetic_robot.retarget_cache import RetargetCache, retarget_motions

from mimetic.config import load_yaml
from mimetic.errors import ConfigError, DataFormatError
from mimetic.interaction.relation import (
    DEFAULT_LAG_S,
    KEY_POINTS,
    TwoPartyRecording,
    relation_pair,
)
from mimetic.mocap.canonical import CANONICAL_MAPS, detect_format
from mimetic.mocap.kinect import sbu_path_info
from mimetic.mocap.pairs import PairConfig, iter_pairs
from mimetic.mocap.skeleton import SkeletonMotion

__all__ = [
    "key_points_from_skeleton",
    "key_points_from_body_points",
    "load_label_map",
    "class_name",
    "find_pair_lists",
    "load_recordings",
]

#: key point -> canonical joint (pelvis: mid-hips when the source has none)
_CANON = {"pelvis": "pelvis", "head": "head", "l_shoulder": "l_shoulder",
          "r_shoulder": "r_shoulder", "l_hip": "l_hip", "r_hip": "r_hip", "l_hand": "l_wrist",
          "r_hand": "r_wrist", "l_foot": "l_ankle", "r_foot": "r_ankle"}
#: key point -> body part of :data:`mimetic_robot.body_points.PARTS` (shoulders and hips only
#: give the left-right axis: upper-arm and thigh centres)
_PARTS = {"pelvis": "pelvis", "head": "head", "l_shoulder": "l_upper_arm",
          "r_shoulder": "r_upper_arm", "l_hip": "l_thigh", "r_hip": "r_thigh",
          "l_hand": "l_fist", "r_hand": "r_fist", "l_foot": "l_sole", "r_foot": "r_sole"}


def _fill_gaps(x: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Linear interpolation over time of the frames where ``valid`` is False (held at ends)."""
    if valid.all():
        return x
    t = np.arange(x.shape[0])
    out = x.copy()
    for c in range(x.shape[1]):
        out[:, c] = np.interp(t, t[valid], x[valid, c])
    return out


def key_points_from_skeleton(motion: SkeletonMotion) -> np.ndarray:
    """Key points ``(T, 10, 3)`` [m] (:data:`~mimetic.interaction.relation.KEY_POINTS`) of a
    skeleton motion, in its world frame; missing frames of a joint are interpolated over time.

    Raises:
        DataFormatError: an unknown skeleton format, or a key joint never measured.
    """
    fmt = detect_format(motion.joint_names)
    if fmt is None:
        raise DataFormatError("unknown skeleton: none of the known joint sets "
                              f"({', '.join(CANONICAL_MAPS)}) matches", path=motion.source or None,
                              field="joint_names")
    cmap = CANONICAL_MAPS[fmt]
    names = set(motion.joint_names)
    out = np.empty((motion.n_frames, len(KEY_POINTS), 3))
    for k, kp in enumerate(KEY_POINTS):
        src = cmap.get(_CANON[kp])
        if src is None or src not in names:
            if kp != "pelvis":
                raise DataFormatError(f"no {_CANON[kp]!r} joint for the key point {kp!r}",
                                      path=motion.source or None, field="joint_names")
            sides = [motion.joint_index(cmap[h]) for h in ("l_hip", "r_hip")]
            valid = motion.valid[:, sides].all(axis=1)
            pos = motion.positions[:, sides].mean(axis=1)
            what = "the hips"
        else:
            j = motion.joint_index(src)
            valid, pos, what = motion.valid[:, j], motion.positions[:, j], repr(src)
        if not valid.any():
            raise DataFormatError(f"{what} never measured (needed for the key point {kp!r})",
                                  path=motion.source or None, field="valid")
        out[:, k] = _fill_gaps(pos, valid)
    return out


def key_points_from_body_points(points: np.ndarray) -> np.ndarray:
    """Key points ``(..., 10, 3)`` from :class:`~mimetic_robot.body_points.BodyPoints`
    positions ``(..., len(PARTS), 3)`` [m] (the robot, or the fight's person placed facing
    it)."""
    p = np.asarray(points, dtype=np.float64)
    if p.shape[-2:] != (len(PARTS), 3):
        raise DataFormatError(f"expected body points (..., {len(PARTS)}, 3), got {p.shape}",
                              field="points")
    return p[..., [PARTS.index(_PARTS[k]) for k in KEY_POINTS], :]


# -- labels ------------------------------------------------------------------------------------
def load_label_map(path: str | Path) -> dict[str, str]:
    """Read a label-map YAML file: a mapping ``{source class: target class}`` (module doc).

    Keys may be folder numbers (``01`` or ``1``), folder names or class names; values are
    class names.

    Raises:
        ConfigError: not a mapping, an empty or non-scalar key or value (naming the file).
    """
    p = Path(path)
    data = load_yaml(p)
    if not isinstance(data, Mapping) or not data:
        raise ConfigError("expected a non-empty mapping {source class: target class}", path=p,
                          field="<root>")
    out: dict[str, str] = {}
    for k, v in data.items():
        if isinstance(k, bool) or not isinstance(k, (str, int)) or str(k).strip() == "":
            raise ConfigError(f"key {k!r}: expected a class folder number or name", path=p,
                              field=str(k))
        if isinstance(v, bool) or not isinstance(v, (str, int)) or str(v).strip() == "":
            raise ConfigError(f"value {v!r}: expected a class name", path=p, field=str(k))
        out[str(k).strip()] = str(v).strip()
    return out


def _same_key(key: str, name: str) -> bool:
    if key.isdigit() and name.isdigit():
        return int(key) == int(name)
    return key == name


def class_name(motion: SkeletonMotion, label_map: Mapping[str, str] | None = None) -> str:
    """The class of a recorded motion (see "Class labels" in the module doc).

    Raises:
        DataFormatError: the motion has no label and its path no class folder.
    """
    parts = Path(motion.source).parts
    folder = parts[-3] if len(parts) >= 3 else None
    name: str | None = None
    if motion.labels is not None and motion.labels.size:
        lab = int(motion.labels[0])
        name = (motion.label_names or {}).get(lab, str(lab))
    elif folder is not None:
        name = folder
    if name is None:
        raise DataFormatError("no class: the file has no label and no class folder "
                              "(<class>/<rep>/<file>)", path=motion.source or None, field="label")
    if label_map:
        for key in (folder, name):
            if key is None:
                continue
            hit = next((v for k, v in label_map.items() if _same_key(k, key)), None)
            if hit is not None:
                return hit
    return name


def _group(path: str) -> str | None:
    info = sbu_path_info(path)
    if info["set"] is not None:
        return str(info["set"])
    parts = Path(path).parts
    return parts[-4] if len(parts) >= 4 else None


# -- recordings --------------------------------------------------------------------------------
def find_pair_lists(folder: str | Path) -> list[Path]:
    """``Train.txt`` and ``Test.txt`` of a two-person dataset folder (those present).

    Raises:
        DataFormatError: neither exists.
    """
    d = Path(folder)
    lists = [d / n for n in ("Train.txt", "Test.txt") if (d / n).is_file()]
    if not lists:
        raise DataFormatError("no pair list (Train.txt / Test.txt with lines 'actor_file "
                              "reactor_file')", path=d)
    return lists


def load_recordings(
    lists: Sequence[str | Path],
    *,
    label_map: Mapping[str, str] | None = None,
    cache: bool = True,
    cache_root: str | Path | None = None,
    lag_s: float = DEFAULT_LAG_S,
) -> list[TwoPartyRecording]:
    """The pairs of one or more pair lists as two-party recordings (module doc).

    A pair listed twice (same actor and reactor files) is kept once. Actor and reactor must
    have the same number of frames and rate.

    Raises:
        DataFormatError: a list or file that cannot be read (naming it and the line), or a
            pair whose two parties differ in length.
    """
    pairs = []
    seen: set[tuple[str, str]] = set()
    for lp in lists:
        for pair in iter_pairs(lp, config=PairConfig(label_component=None)):
            key = (pair.actor.source, pair.reactor.source)
            if key in seen:
                continue
            seen.add(key)
            a, b = pair.actor, pair.reactor
            if a.n_frames != b.n_frames or a.fps != b.fps:
                raise DataFormatError(f"actor has {a.n_frames} frames at {a.fps} fps, reactor "
                                      f"{b.n_frames} at {b.fps}; expected the same", path=lp,
                                      field=pair.pair_id)
            pairs.append(pair)
    rc = RetargetCache(cache_root, enabled=cache)
    motions = [(getattr(p, role), getattr(p, role).source, f"sbu:{role}")
               for p in pairs for role in ("actor", "reactor")]
    results, quirks = retarget_motions(motions, cache=rc)
    if quirks:
        raise DataFormatError(quirks[0].message, path=quirks[0].path, field="valid")
    out = []
    for i, p in enumerate(pairs):
        ra, rb = results[2 * i], results[2 * i + 1]
        ka, kb = key_points_from_skeleton(p.actor), key_points_from_skeleton(p.reactor)
        rel_a, rel_b = relation_pair(ka, kb, p.actor.dt, lag_s=lag_s)
        out.append(TwoPartyRecording(
            name=p.pair_id, label=class_name(p.actor, label_map), group=_group(p.actor.source),
            dt=float(p.actor.dt), q_actor=ra.q, q_reactor=rb.q, rel_actor=rel_a,
            rel_reactor=rel_b, source=p.actor.source))
    return out
