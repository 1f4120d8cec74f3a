"""A retargeted motion (:class:`RetargetResult`), its per-frame flags and quality statistics.

**Quality figure** of a frame: the mean, over the eight limbs, of ``1 - cos(angle)`` between the
person's limb direction and the robot's limb direction after IK (both in the trunk frame;
0 = identical directions, 2 = opposite). ``1 - cos`` of 5 deg is 0.0038, of 10 deg 0.015, of
30 deg 0.13. The trunk orientation itself is copied, so it does not enter the figure.

**Flags** per frame (bit field): :data:`FLAG_BRIDGED` some retargeting joint had no accepted
measurement (missing, bridged by the filter), :data:`FLAG_OUTLIER` some measurement was rejected
as an outlier, :data:`FLAG_CLAMPED` a joint sits at its limit while a limb is off by more than
``clamp_error`` in the same chain (the person's pose is outside the robot's range there).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from mimetic_robot.description import JOINT_NAMES

__all__ = [
    "FLAG_BRIDGED", "FLAG_OUTLIER", "FLAG_CLAMPED", "RetargetResult", "quality_stats",
    "result_from_arrays",
]  # fmt: skip

FLAG_BRIDGED: int = 1
FLAG_OUTLIER: int = 2
FLAG_CLAMPED: int = 4


@dataclass
class RetargetResult:
    """A retargeted motion (what ``mimetic retarget`` writes, see :mod:`.retarget_io`).

    Attributes:
        q: (T, 20) joint angles [rad], :data:`mimetic_robot.model.JOINT_NAMES` order.
        dt: frame period [s].
        root_quat: (T, 4) root (trunk) orientation in the source world, quaternion (w, x, y, z).
        root_pos: (T, 3) trunk position [m] in the source world scaled to the robot's size
            (person's mid-hips times robot/person leg length).
        quality: (T,) per-frame mean ``1 - cos`` limb direction error (module docstring).
        limb_error: (T, 8) per-limb ``1 - cos`` error
            (:data:`~mimetic_robot.person_geometry.LIMBS` order).
        flags: (T,) int bit flags (:data:`FLAG_BRIDGED` | :data:`FLAG_OUTLIER` |
            :data:`FLAG_CLAMPED`).
        labels: (T,) int per-frame labels, -1 where unlabelled.
        label_names: label -> name.
        joint_names: joint order of ``q``.
        meta: ``format_version``, ``source``, ``subject``, ``person`` and run information.
        positions: (T, 12, 3) filtered positions of
            :data:`~mimetic_robot.person_geometry.REQUIRED_JOINTS` [m] in the source
            world (not saved; used by the ghost video), or None.
    """

    q: np.ndarray
    dt: float
    root_quat: np.ndarray
    root_pos: np.ndarray
    quality: np.ndarray
    limb_error: np.ndarray
    flags: np.ndarray
    labels: np.ndarray
    label_names: dict[int, str]
    joint_names: tuple[str, ...]
    meta: dict[str, object]
    positions: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.q.shape[0])

    def stats(self) -> dict[str, float]:
        """Quality distribution: median, p95, max and flag fractions (:func:`quality_stats`)."""
        return quality_stats(self.quality, self.flags)


def quality_stats(quality: np.ndarray, flags: np.ndarray | None = None) -> dict[str, float]:
    """Median, 95th percentile, mean and max of a per-frame quality array, plus flag rates."""
    q = np.asarray(quality, dtype=float)
    out = {
        "frames": int(q.size),
        "median": float(np.median(q)) if q.size else float("nan"),
        "p95": float(np.percentile(q, 95)) if q.size else float("nan"),
        "mean": float(np.mean(q)) if q.size else float("nan"),
        "max": float(np.max(q)) if q.size else float("nan"),
    }
    if flags is not None and q.size:
        f = np.asarray(flags, dtype=np.int64)
        out["bridged_frac"] = float(np.mean(f & FLAG_BRIDGED > 0))
        out["outlier_frac"] = float(np.mean(f & FLAG_OUTLIER > 0))
        out["clamped_frac"] = float(np.mean(f & FLAG_CLAMPED > 0))
    return out


def result_from_arrays(
    arrays: Mapping[str, np.ndarray],
    *,
    meta: Mapping[str, object],
    label_names: Mapping[int, str] | None = None,
) -> RetargetResult:
    """Wrap the dict of :meth:`mimetic_robot.retarget.Retargeter.retarget_arrays` in a
    :class:`RetargetResult`."""
    n = arrays["q"].shape[0]
    labels = arrays.get("labels")
    return RetargetResult(
        q=np.asarray(arrays["q"]), dt=float(arrays["dt"]),
        root_quat=np.asarray(arrays["root_quat"]),
        root_pos=np.asarray(arrays["root_pos"]), quality=np.asarray(arrays["quality"]),
        limb_error=np.asarray(arrays["limb_error"]), flags=np.asarray(arrays["flags"]),
        labels=np.full(n, -1, np.int64) if labels is None else np.asarray(labels, np.int64),
        label_names=dict(label_names or {}), joint_names=tuple(JOINT_NAMES),
        meta={"format_version": 1, **dict(meta)}, positions=arrays.get("positions"),
    )  # fmt: skip
