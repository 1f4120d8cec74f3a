"""The two 15-joint Kinect orders (SBU and OpenNI) and the check that a file is in the order read.

Kinect recordings of 15 joints come in (at least) two orders with the same file layout:

- **SBU** (:data:`SBU_JOINTS`, SBU Kinect Interaction's documented order): head, neck, torso,
  left shoulder/elbow/hand, right shoulder/elbow/hand, left hip/knee/foot, right
  hip/knee/foot.
- **OpenNI** (:data:`OPENNI_JOINTS`, the OpenNI / NiTE skeleton order other recording tools
  write): head, neck, left/right shoulder, left/right elbow, left/right hand, torso, left/right
  hip, left/right knee, left/right foot.

The loaders read a file in the declared order (``joint_order="sbu"`` by default, ``"openni"``
on request) and always return the joints in SBU order. Read in the wrong order, the "bones" of
the SBU tree join joints that are not neighbours: their lengths vary over the clip and the left
and right limbs disagree. :func:`skeleton_fit` measures both; :func:`check_joint_order` refuses
a clip whose declared reading fits badly while the other order fits at least
:data:`ORDER_RATIO` times better. Measured on every real SBU skeleton in ``../shared/data``
(972: 450 ``.mat``, 2 x 261 raw text persons): the correct reading scores at most 0.12
(median 0.014); the same files permuted into the other order score at least 0.23, and the wrong
reading is at least 4.8 times worse than the right one.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from mimetic.errors import DataFormatError

__all__ = [
    "SBU_JOINTS",
    "SBU_PARENTS",
    "OPENNI_JOINTS",
    "JOINT_ORDERS",
    "ORDER_MIN_BAD",
    "ORDER_RATIO",
    "to_sbu_order",
    "skeleton_fit",
    "check_joint_order",
]

SBU_JOINTS: tuple[str, ...] = (
    "head",
    "neck",
    "torso",
    "left_shoulder",
    "left_elbow",
    "left_hand",
    "right_shoulder",
    "right_elbow",
    "right_hand",
    "left_hip",
    "left_knee",
    "left_foot",
    "right_hip",
    "right_knee",
    "right_foot",
)
#: Parent of each SBU joint (index into :data:`SBU_JOINTS`), torso as the root.
SBU_PARENTS: tuple[int, ...] = (1, 2, -1, 1, 3, 4, 1, 6, 7, 2, 9, 10, 2, 12, 13)
OPENNI_JOINTS: tuple[str, ...] = (
    "head",
    "neck",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_hand",
    "right_hand",
    "torso",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_foot",
    "right_foot",
)
#: Accepted ``joint_order`` values -> the joint names in file column order.
JOINT_ORDERS: dict[str, tuple[str, ...]] = {"sbu": SBU_JOINTS, "openni": OPENNI_JOINTS}
#: A declared reading scoring below this (:func:`skeleton_fit`) is never refused.
ORDER_MIN_BAD = 0.15
#: Refuse when the other order's score is at least this many times lower.
ORDER_RATIO = 2.0

_BONES = [(j, p) for j, p in enumerate(SBU_PARENTS) if p >= 0]
_SIDES = ("shoulder", "elbow", "hand", "hip", "knee", "foot")


def _bone(child: str) -> int:
    return next(k for k, (j, _) in enumerate(_BONES) if SBU_JOINTS[j] == child)


_PAIRS = [(_bone(f"left_{s}"), _bone(f"right_{s}")) for s in _SIDES]
_SHOW = {"sbu": "SBU", "openni": "OpenNI"}
_DESCRIBE = {
    "sbu": "SBU joint order (head, neck, torso, left arm, right arm, left leg, right leg)",
    "openni": "OpenNI joint order (head, neck, left/right shoulder, left/right elbow, "
              "left/right hand, torso, left/right hip, knee, foot)",
}


def _check_order(joint_order: str, path: str | Path | None) -> str:
    if joint_order not in JOINT_ORDERS:
        raise DataFormatError(f"joint_order={joint_order!r}; expected one of "
                              f"{', '.join(JOINT_ORDERS)}", path=path, field="joint_order")
    return joint_order


def to_sbu_order(columns: np.ndarray, joint_order: str, *,
                 path: str | Path | None = None) -> np.ndarray:
    """Reorder ``(..., 15, 3)`` joints stored in ``joint_order`` into :data:`SBU_JOINTS` order."""
    names = JOINT_ORDERS[_check_order(joint_order, path)]
    idx = [names.index(n) for n in SBU_JOINTS]
    return np.asarray(columns)[..., idx, :]


def skeleton_fit(positions: np.ndarray) -> tuple[float, float]:
    """How well ``(T, 15, 3)`` positions in SBU order [m] fit a human skeleton.

    Returns:
        ``(variation, asymmetry)``: the median over the 14 bones of the SBU tree of the
        bone length's standard deviation over the clip relative to its median length (0 for a
        single frame), and the median over the 6 left/right limb pairs of the relative
        difference of their median lengths. NaN entries (invalid joints) are ignored; NaN
        when nothing is measurable. Both near 0.01 for real skeletons.
    """
    pos = np.asarray(positions, dtype=float)
    kids = [j for j, _ in _BONES]
    pars = [p for _, p in _BONES]
    length = np.linalg.norm(pos[:, kids] - pos[:, pars], axis=-1)  # (T, 14)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.nanmedian(length, axis=0)
        var = np.nanstd(length, axis=0) / med
        variation = float(np.nanmedian(var)) if pos.shape[0] > 1 else 0.0
        asym = [abs(med[a] - med[b]) / (0.5 * (med[a] + med[b])) for a, b in _PAIRS]
        asymmetry = float(np.nanmedian(asym))
    return variation, asymmetry


def check_joint_order(columns: np.ndarray, joint_order: str, *,
                      path: str | Path | None) -> None:
    """Refuse ``(T, 15, 3)`` file columns that clearly are not in ``joint_order``.

    Args:
        columns: the joints in file column order [m] (NaN where missing; SBU's normalised
            coordinates must be converted first: their axes are scaled differently).
        joint_order: ``"sbu"`` or ``"openni"``.
        path: the file, for the message.

    Raises:
        DataFormatError: the declared reading scores above :data:`ORDER_MIN_BAD` while the
            other order scores :data:`ORDER_RATIO` times lower; the message suggests
            ``--joint-order``.
    """
    _check_order(joint_order, path)
    cols = np.asarray(columns, dtype=float)
    scores = {k: skeleton_fit(to_sbu_order(cols, k)) for k in JOINT_ORDERS}
    total = {k: v[0] + v[1] for k, v in scores.items()}
    mine = total[joint_order]
    other = next(k for k in JOINT_ORDERS if k != joint_order)
    if np.isfinite(mine) and np.isfinite(total[other]) and mine > ORDER_MIN_BAD \
            and total[other] * ORDER_RATIO <= mine:
        v, a = scores[joint_order]
        v2, a2 = scores[other]
        mine_s, other_s = _SHOW[joint_order], _SHOW[other]
        default = " (the default)" if other == "sbu" else ""
        raise DataFormatError(
            f"this skeleton looks like {_DESCRIBE[other]}, not {mine_s}: read in {mine_s} order "
            f"its bones vary {100 * v:.0f}% in length over the clip and left/right limbs differ "
            f"{100 * a:.0f}%, read in {other_s} order {100 * v2:.0f}% and {100 * a2:.0f}%; pass "
            f"--joint-order {other}{default} (loader option joint_order={other!r})",
            path=path, field="joint_order")
