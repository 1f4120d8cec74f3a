"""The canonical joint set shared by every motion-capture source, and each source's names for it.

Retargeting works on :data:`CANONICAL_JOINTS` only; :data:`CANONICAL_MAPS` says, per source
format, which source joint is which canonical joint, and :data:`CANONICAL_PARENTS` gives the
canonical kinematic tree (used by :meth:`~mimetic.mocap.skeleton.SkeletonMotion.to_canonical`).
"""

from __future__ import annotations

from collections.abc import Iterable

#: The common joint set used by retargeting. Every source maps a subset of its joints onto it
#: (:data:`CANONICAL_MAPS`); joints a source lacks are omitted, never invented.
CANONICAL_JOINTS: tuple[str, ...] = (
    "head",
    "neck",
    "torso",
    "pelvis",
    "l_shoulder",
    "l_elbow",
    "l_wrist",
    "r_shoulder",
    "r_elbow",
    "r_wrist",
    "l_hip",
    "l_knee",
    "l_ankle",
    "r_hip",
    "r_knee",
    "r_ankle",
)

#: Per source format: canonical joint -> source joint name. ``l_wrist`` is the wrist or, where
#: the source only has a hand point, the hand; ``l_ankle`` likewise the ankle or foot point.
CANONICAL_MAPS: dict[str, dict[str, str]] = {
    # Bandai-Namco-Research-Motiondataset BVH (22 joints).
    "bandai": {
        "head": "Head",
        "neck": "Neck",
        "torso": "Chest",
        "pelvis": "Hips",
        "l_shoulder": "UpperArm_L",
        "l_elbow": "LowerArm_L",
        "l_wrist": "Hand_L",
        "r_shoulder": "UpperArm_R",
        "r_elbow": "LowerArm_R",
        "r_wrist": "Hand_R",
        "l_hip": "UpperLeg_L",
        "l_knee": "LowerLeg_L",
        "l_ankle": "Foot_L",
        "r_hip": "UpperLeg_R",
        "r_knee": "LowerLeg_R",
        "r_ankle": "Foot_R",
    },
    # SBU Kinect Interaction, 15 joints (no pelvis point).
    "sbu": {
        "head": "head",
        "neck": "neck",
        "torso": "torso",
        "l_shoulder": "left_shoulder",
        "l_elbow": "left_elbow",
        "l_wrist": "left_hand",
        "r_shoulder": "right_shoulder",
        "r_elbow": "right_elbow",
        "r_wrist": "right_hand",
        "l_hip": "left_hip",
        "l_knee": "left_knee",
        "l_ankle": "left_foot",
        "r_hip": "right_hip",
        "r_knee": "right_knee",
        "r_ankle": "right_foot",
    },
    # Kinect for Windows SDK v1 (20 joints), e.g. PRECOG.
    "kinect_v1": {
        "head": "Head",
        "neck": "ShoulderCenter",
        "torso": "Spine",
        "pelvis": "HipCenter",
        "l_shoulder": "ShoulderLeft",
        "l_elbow": "ElbowLeft",
        "l_wrist": "WristLeft",
        "r_shoulder": "ShoulderRight",
        "r_elbow": "ElbowRight",
        "r_wrist": "WristRight",
        "l_hip": "HipLeft",
        "l_knee": "KneeLeft",
        "l_ankle": "AnkleLeft",
        "r_hip": "HipRight",
        "r_knee": "KneeRight",
        "r_ankle": "AnkleRight",
    },
}

#: Parent of each canonical joint in the canonical tree (``None`` for the root).
CANONICAL_PARENTS: dict[str, str | None] = {
    "pelvis": None,
    "torso": "pelvis",
    "neck": "torso",
    "head": "neck",
    "l_shoulder": "neck",
    "l_elbow": "l_shoulder",
    "l_wrist": "l_elbow",
    "r_shoulder": "neck",
    "r_elbow": "r_shoulder",
    "r_wrist": "r_elbow",
    "l_hip": "pelvis",
    "l_knee": "l_hip",
    "l_ankle": "l_knee",
    "r_hip": "pelvis",
    "r_knee": "r_hip",
    "r_ankle": "r_knee",
}


def detect_format(joint_names: Iterable[str]) -> str | None:
    """Return the key of :data:`CANONICAL_MAPS` that best covers ``joint_names`` (or None)."""
    names = set(joint_names)
    best, best_n = None, 0
    for key, mapping in CANONICAL_MAPS.items():
        n = sum(1 for src in mapping.values() if src in names)
        if n > best_n:
            best, best_n = key, n
    return best if best_n >= 4 else None
