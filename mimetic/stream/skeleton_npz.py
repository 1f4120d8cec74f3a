"""A minimal skeleton file format for replay (tests, tools): positions, validity, names, fps.

A ``.npz`` without pickles, tagged ``{"format": "mimetic.stream.skeleton", "format_version": 1}``
in its ``meta_json`` array, so :func:`is_skeleton_npz` can tell it from other ``.npz`` files.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mimetic.errors import DataFormatError
from mimetic.mocap.skeleton import SkeletonMotion

if TYPE_CHECKING:
    from mimetic.stream.sender import MotionLike

SKELETON_NPZ_FORMAT = "mimetic.stream.skeleton"
SKELETON_NPZ_VERSION = 1


def save_skeleton_npz(path: str | Path, motion: MotionLike) -> None:
    """Write ``motion`` as a skeleton ``.npz`` (no pickle).

    Arrays: ``positions`` (T,J,3) float64 [m] (NaN where invalid), ``valid`` (T,J) bool,
    ``joint_names`` (J,) unicode, ``fps`` () float [Hz], ``meta_json`` with
    ``{"format": "mimetic.stream.skeleton", "format_version": 1}``.
    """
    meta = {"format": SKELETON_NPZ_FORMAT, "format_version": SKELETON_NPZ_VERSION,
            "source": str(getattr(motion, "source", "") or "")}
    np.savez(
        Path(path),
        positions=np.asarray(motion.positions, dtype=np.float64),
        valid=np.asarray(motion.valid, dtype=bool),
        joint_names=np.asarray([str(n) for n in motion.joint_names], dtype=np.str_),
        fps=np.float64(motion.fps),
        meta_json=np.asarray(json.dumps(meta)),
    )


def is_skeleton_npz(path: str | Path) -> bool:
    """True if ``path`` is a ``.npz`` written by :func:`save_skeleton_npz`."""
    p = Path(path)
    if p.suffix.lower() != ".npz" or not p.is_file():
        return False
    try:
        with np.load(p, allow_pickle=False) as z:
            if "meta_json" not in z.files:
                return False
            return json.loads(str(z["meta_json"])).get("format") == SKELETON_NPZ_FORMAT
    except (OSError, ValueError, json.JSONDecodeError, zipfile.BadZipFile):
        return False


def load_skeleton_npz(path: str | Path) -> SkeletonMotion:
    """Read a skeleton ``.npz`` written by :func:`save_skeleton_npz` as a SkeletonMotion.

    Raises:
        DataFormatError: not such a file, wrong format version or inconsistent arrays.
    """
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            missing = {"positions", "valid", "joint_names", "fps", "meta_json"} - set(z.files)
            if missing:
                raise DataFormatError(f"missing arrays {sorted(missing)}", path=p,
                                      field=sorted(missing)[0])
            meta = json.loads(str(z["meta_json"]))
            if meta.get("format") != SKELETON_NPZ_FORMAT:
                raise DataFormatError(f"format {meta.get('format')!r}, expected "
                                      f"{SKELETON_NPZ_FORMAT!r}", path=p, field="meta_json")
            if meta.get("format_version") != SKELETON_NPZ_VERSION:
                raise DataFormatError(
                    f"format_version {meta.get('format_version')!r} not supported "
                    f"(expected {SKELETON_NPZ_VERSION})", path=p, field="meta_json")
            positions = np.array(z["positions"], dtype=np.float64)
            valid = np.array(z["valid"], dtype=bool)
            names = tuple(str(n) for n in z["joint_names"].tolist())
            fps = float(z["fps"])
    except (OSError, ValueError, json.JSONDecodeError, zipfile.BadZipFile) as exc:
        raise DataFormatError(f"cannot read skeleton npz: {exc}", path=p) from None
    positions = np.where(valid[..., None], positions, np.nan) if valid.shape == \
        positions.shape[:2] else positions
    return SkeletonMotion(joint_names=names, positions=positions, valid=valid, fps=fps,
                          source=str(p))
