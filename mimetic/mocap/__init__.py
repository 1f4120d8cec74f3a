"""Motion-capture import: every source becomes a :class:`SkeletonMotion`.

World frame everywhere: right-handed, z up, metres (see :mod:`mimetic.mocap.skeleton`).
Loaders: BVH (:mod:`~mimetic.mocap.bvh`, file format in :mod:`~mimetic.mocap.bvh_format`,
Bandai-Namco labels in :mod:`~mimetic.mocap.bandai`), SBU Kinect Interaction ``.mat`` / raw text
(:mod:`~mimetic.mocap.kinect`), PRECOG CSV (:mod:`~mimetic.mocap.precog`), two-person pair
lists (:mod:`~mimetic.mocap.pairs`), and :func:`load_motion` that picks the loader.
"""

from mimetic.mocap.bandai import bandai_annotation, load_bandai_bvh
from mimetic.mocap.bvh import forward_kinematics, load_bvh
from mimetic.mocap.bvh_format import BVHData, format_bvh, parse_bvh
from mimetic.mocap.canonical import CANONICAL_JOINTS, CANONICAL_MAPS, CANONICAL_PARENTS
from mimetic.mocap.kinect import (
    SBU_FPS,
    SBU_JOINTS,
    SBU_LABELS,
    SBU_PARENTS,
    kinect_to_world,
    load_sbu_mat,
    load_sbu_text,
    read_sbu_text,
    sbu_path_info,
    sbu_set_persons,
    sbu_to_world,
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
    "KINECT_V1_JOINTS",
    "KINECT_V1_PARENTS",
    "LOADERS",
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
    "detect_format",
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
    "yup_to_zup",
]
