"""Unit quaternions in the ``(w, x, y, z)`` order of ``SkeletonMotion.rotations``.

Every computation is done by :class:`scipy.spatial.transform.Rotation` over whole arrays at once
(no per-frame loop); these functions only convert between the project's scalar-first order with
the sign convention ``w >= 0`` and scipy's scalar-last ``(x, y, z, w)`` order. Arrays of any
leading shape ``(..., 4)`` are flattened to one stack for scipy and reshaped back.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

#: (w, x, y, z) <-> (x, y, z, w) column orders
_TO_XYZW = [1, 2, 3, 0]
_TO_WXYZ = [3, 0, 1, 2]


def as_rotation(q: np.ndarray) -> Rotation:
    """A stack of scipy rotations from quaternions ``(..., 4)`` (w, x, y, z), flattened to 1-D.

    scipy normalises the quaternions (a zero quaternion raises ``ValueError``).
    """
    q = np.asarray(q, dtype=float)
    return Rotation.from_quat(q.reshape(-1, 4)[:, _TO_XYZW])


def as_wxyz(r: Rotation, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """Quaternions ``shape + (4,)`` (w, x, y, z) with ``w >= 0`` of a scipy rotation stack.

    Args:
        r: the rotations (a single one or a 1-D stack).
        shape: leading shape to give the result (default: the stack's own, ``(N,)`` or ``()``).
    """
    q = r.as_quat()[..., _TO_WXYZ]
    q = np.where(q[..., :1] < 0.0, -q, q)
    return q if shape is None else q.reshape(*shape, 4)


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Product ``a * b`` (apply ``b``, then ``a``) of unit quaternions ``(..., 4)`` (w, x, y, z).

    ``a`` and ``b`` broadcast against each other; the result has ``w >= 0``.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    shape = np.broadcast_shapes(a.shape, b.shape)
    ra = as_rotation(np.broadcast_to(a, shape))
    rb = as_rotation(np.broadcast_to(b, shape))
    return as_wxyz(ra * rb, shape[:-1])


def quat_slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation from unit quaternions ``a`` to ``b`` (..., 4) at ``t`` (...).

    ``t = 0`` gives ``a``, ``t = 1`` gives ``b``, along the shorter arc (``a`` and ``-a`` are
    the same rotation); ``a``, ``b`` and ``t`` broadcast, the result has ``w >= 0``. This is
    the per-pair form of :class:`scipy.spatial.transform.Slerp`: ``a * exp(t * log(a^-1 b))``.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    t = np.asarray(t, dtype=float)
    lead = np.broadcast_shapes(a.shape[:-1], b.shape[:-1], t.shape)
    ra = as_rotation(np.broadcast_to(a, (*lead, 4)))
    rb = as_rotation(np.broadcast_to(b, (*lead, 4)))
    step = (ra.inv() * rb).as_rotvec() * np.broadcast_to(t, lead).reshape(-1, 1)
    return as_wxyz(ra * Rotation.from_rotvec(step), lead)


def euler_wxyz(axes: str, degrees: np.ndarray) -> np.ndarray:
    """Quaternions (T, 4) (w, x, y, z) of intrinsic axis rotations, ``R = R_1 R_2 ... R_k``.

    Args:
        axes: the rotation axes in order, e.g. ``"ZXY"`` for ``R = Rz Rx Ry`` (1 to 3 axes,
            no axis twice in a row).
        degrees: (T, k) angles [deg], column ``i`` about ``axes[i]``.
    """
    return as_wxyz(Rotation.from_euler(axes.upper(), degrees, degrees=True))
