"""Motion-capture import: every source becomes a :class:`SkeletonMotion`.

World frame everywhere: right-handed, z up, metres (see :mod:`mimetic.mocap.skeleton`).
Loaders: BVH (:mod:`~mimetic.mocap.bvh`, file format in :mod:`~mimetic.mocap.bvh_format`,
Bandai-Namco labels in :mod:`~mimetic.mocap.bandai`), SBU Kinect Interaction ``.mat`` / raw text
(:mod:`~mimetic.mocap.kinect`), PRECOG CSV (:mod:`~mimetic.mocap.precog`), two-person pair
lists (:mod:`~mimetic.mocap.pairs`), and :func:`load_motion` that picks the loader. Every loader
refuses coordinates no body produces and labels outside the dataset's label set
(:mod:`~mimetic.mocap.checks`); Kinect 15-joint files are read in SBU or OpenNI joint order
(:mod:`~mimetic.mocap.kinect_joints`), a clearly wrong order is refused.
"""

from mimetic.mocap.bandai import bandai_annotation, load_bandai_bvh
from mimetic.mocap.bvh import forward_kinematics, load_bvh
from mimetic.mocap.bvh_format import BVHData, format_bvh, parse_bvh
from mimetic.mocap.canonical import CANONICAL_JOINTS, CANONICAL_MAPS, CANONICAL_PARENTS
from mimetic.mocap.checks import (
    MAX_BODY_RADIUS_M,
    MAX_KINECT_RANGE_M,
    MAX_WORLD_M,
    check_coordinates,
    check_labels,
)
from mimetic.mocap.kinect import (
    SBU_FPS,
    SBU_LABELS,
    class_folder_label,
    folder_label,
    kinect_to_world,
    load_sbu_mat,
    load_sbu_text,
    read_sbu_text,
    sbu_path_info,
    sbu_set_persons,
    sbu_to_world,
)
from mimetic.mocap.kinect_joints import (
    JOINT_ORDERS,
    OPENNI_JOINTS,
    SBU_JOINTS,
    SBU_PARENTS,
    skeleton_fit,
)
from mimetic.mocap.pairs import (
    SBU_PAIR_CONFIG,
    InteractionPair,
    PairConfig,
    iter_pairs,
    load_pairs,
    read_pair_list,
)
from mimetic.mocap.precog import (
    KINECT_V1_JOINTS,
    KINECT_V1_PARENTS,
    PRECOG_FPS,
    PRECOG_LABELS,
    load_precog,
    parse_precog,
    precog_file_info,
)
from mimetic.mocap.registry import LOADERS, detect_format, load_motion
from mimetic.mocap.skeleton import SkeletonMotion, yup_to_zup

__all__ = [
    "BVHData",
    "CANONICAL_JOINTS",
    "CANONICAL_MAPS",
    "CANONICAL_PARENTS",
    "InteractionPair",
    "JOINT_ORDERS",
    "KINECT_V1_JOINTS",
    "KINECT_V1_PARENTS",
    "LOADERS",
    "MAX_BODY_RADIUS_M",
    "MAX_KINECT_RANGE_M",
    "MAX_WORLD_M",
    "OPENNI_JOINTS",
    "PRECOG_FPS",
    "PRECOG_LABELS",
    "PairConfig",
    "SBU_FPS",
    "SBU_JOINTS",
    "SBU_LABELS",
    "SBU_PAIR_CONFIG",
    "SBU_PARENTS",
    "SkeletonMotion",
    "bandai_annotation",
    "check_coordinates",
    "check_labels",
    "class_folder_label",
    "detect_format",
    "folder_label",
    "format_bvh",
    "forward_kinematics",
    "iter_pairs",
    "kinect_to_world",
    "load_bandai_bvh",
    "load_bvh",
    "load_motion",
    "load_pairs",
    "load_precog",
    "load_sbu_mat",
    "load_sbu_text",
    "parse_bvh",
    "parse_precog",
    "precog_file_info",
    "read_pair_list",
    "read_sbu_text",
    "sbu_path_info",
    "sbu_set_persons",
    "sbu_to_world",
    "skeleton_fit",
    "yup_to_zup",
]
