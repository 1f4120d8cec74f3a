"""The person side of retargeting: the joints and limbs used, trunk frames, limb directions.

Retargeting reads twelve canonical joints of the person (:data:`REQUIRED_JOINTS`: shoulders,
elbows, wrists, hips, knees, ankles) and the eight limbs between them (:data:`LIMBS`). Per
frame, vectorised over frames:

1. **Trunk frame of the person** (:func:`person_trunk_frames`). Left axis ``a`` = normalised
   sum of the shoulder axis (left - right shoulder) and the hip axis (left - right hip); up
   ``u`` = mid-shoulders minus mid-hips, made orthogonal to ``a``; forward ``f = a x u``.
   ``R = [f, a, u]`` (world <- trunk) is the robot's root orientation.
2. **Limb directions** (:func:`limb_directions`). Upper arm (shoulder -> elbow), forearm
   (elbow -> wrist), thigh (hip -> knee) and shank (knee -> ankle) of both sides, as unit
   vectors in the person's trunk frame. Only directions are used, so skeletons of any size and
   unit give the same result.
3. **Foot targets** (:func:`flat_foot_targets`): sole level, toes along the trunk heading,
   in the trunk frame.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mimetic.errors import DataFormatError

if TYPE_CHECKING:  # pragma: no cover
    from mimetic.mocap.skeleton import SkeletonMotion

__all__ = [
    "LIMBS", "REQUIRED_JOINTS", "REQUIRED_PARENTS", "JOINT_INDEX", "LIMB_INDEX", "TRUNK_PAIRS",
    "EPS", "unit", "person_trunk_frames", "limb_directions", "flat_foot_targets",
    "canonical_arrays",
]  # fmt: skip

#: The retargeted limbs: name, proximal and distal canonical joint.
LIMBS: tuple[tuple[str, str, str], ...] = (
    ("l_upper_arm", "l_shoulder", "l_elbow"),
    ("l_forearm", "l_elbow", "l_wrist"),
    ("r_upper_arm", "r_shoulder", "r_elbow"),
    ("r_forearm", "r_elbow", "r_wrist"),
    ("l_thigh", "l_hip", "l_knee"),
    ("l_shank", "l_knee", "l_ankle"),
    ("r_thigh", "r_hip", "r_knee"),
    ("r_shank", "r_knee", "r_ankle"),
)

#: Canonical joints (:data:`mimetic.mocap.skeleton.CANONICAL_JOINTS`) retargeting needs.
REQUIRED_JOINTS: tuple[str, ...] = (
    "l_shoulder", "l_elbow", "l_wrist", "r_shoulder", "r_elbow", "r_wrist",
    "l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle",
)  # fmt: skip

#: Parent of each required joint within :data:`REQUIRED_JOINTS` (for the bone-length test;
#: shoulders and hips are roots of this small tree).
REQUIRED_PARENTS: tuple[int, ...] = (-1, 0, 1, -1, 3, 4, -1, 6, 7, -1, 9, 10)

#: Index of each required joint in :data:`REQUIRED_JOINTS`.
JOINT_INDEX: dict[str, int] = {n: i for i, n in enumerate(REQUIRED_JOINTS)}
#: (8, 2) proximal and distal joint of each limb of :data:`LIMBS` (index in REQUIRED_JOINTS).
LIMB_INDEX: np.ndarray = np.array([[JOINT_INDEX[p], JOINT_INDEX[c]] for _, p, c in LIMBS])
#: (hip indices, shoulder indices) of :data:`REQUIRED_JOINTS` that measure the trunk length.
TRUNK_PAIRS: tuple[tuple[int, int], tuple[int, int]] = (
    (JOINT_INDEX["l_hip"], JOINT_INDEX["r_hip"]),
    (JOINT_INDEX["l_shoulder"], JOINT_INDEX["r_shoulder"]),
)
#: Smallest norm treated as non-zero (any length unit).
EPS = 1e-9


def unit(v: np.ndarray) -> np.ndarray:
    """``v`` (..., 3) scaled to unit length along the last axis (a zero vector stays zero)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, EPS)


def person_trunk_frames(p: np.ndarray) -> np.ndarray:
    """Trunk orientation of the person, world <- trunk, (T, 3, 3) (columns forward, left, up).

    Args:
        p: (T, 12, 3) positions of :data:`REQUIRED_JOINTS` [any length unit].
    """
    ls, rs, lh, rh = (p[:, JOINT_INDEX[k]] for k in ("l_shoulder", "r_shoulder", "l_hip", "r_hip"))
    left = unit(unit(ls - rs) + unit(lh - rh))
    up = 0.5 * (ls + rs) - 0.5 * (lh + rh)
    up = unit(up - np.sum(up * left, axis=-1, keepdims=True) * left)
    fwd = np.cross(left, up)
    return np.stack([fwd, left, up], axis=-1)


def limb_directions(p: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Unit limb directions (T, 8, 3) in the trunk frame (order :data:`LIMBS`).

    Args:
        p: (T, 12, 3) positions of :data:`REQUIRED_JOINTS`.
        R: (T, 3, 3) trunk frames from :func:`person_trunk_frames`.
    """
    d = p[:, LIMB_INDEX[:, 1]] - p[:, LIMB_INDEX[:, 0]]
    return unit(np.einsum("tji,tlj->tli", R, d))


def canonical_arrays(motion: SkeletonMotion) -> tuple[np.ndarray, np.ndarray]:
    """Positions (T, 12, 3) [m] and valid (T, 12) of :data:`REQUIRED_JOINTS` of a motion.

    Accepts a motion already in canonical names or any source format the mocap package maps
    (:meth:`SkeletonMotion.to_canonical`).

    Raises:
        DataFormatError: a required joint is missing from the motion.
    """
    names = motion.joint_names
    if not any(j in names for j in REQUIRED_JOINTS):  # source names: map them
        motion = motion.to_canonical()
        names = motion.joint_names
    missing = [j for j in REQUIRED_JOINTS if j not in names]
    if missing:
        raise DataFormatError(
            f"motion lacks joints {missing} needed for retargeting (has {', '.join(names)})",
            path=motion.source or None,
            field="joint_names",
        )
    idx = [names.index(j) for j in REQUIRED_JOINTS]
    return motion.positions[:, idx].copy(), np.asarray(motion.valid)[:, idx].copy()


def flat_foot_targets(R: np.ndarray) -> np.ndarray:
    """Foot orientation targets in the trunk frame (T, 3, 3): sole level, trunk heading.

    Args:
        R: (T, 3, 3) trunk frames from :func:`person_trunk_frames`.
    """
    z = np.array([0.0, 0.0, 1.0])
    f = R[:, :, 0].copy()
    f[:, 2] = 0.0
    weak = np.linalg.norm(f, axis=-1) < 0.2  # trunk pointing up/down: use its up axis
    if weak.any():
        g = -R[weak, :, 2] * np.sign(R[weak, 2:3, 0])
        g[:, 2] = 0.0
        f[weak] = g
    f = unit(f)
    left = np.cross(z, f)
    world = np.stack([f, left, np.broadcast_to(z, f.shape)], axis=-1)
    return np.einsum("tji,tjk->tik", R, world)
