"""Rotation helpers of the robot package: elementary rotation matrices and matrix -> quaternion.

:func:`rot_x`, :func:`rot_y`, :func:`rot_z` are written out by hand on purpose. They sit on
per-frame paths (the closed-form retargeting seeds of :mod:`mimetic_robot.retarget_seeds`, the
analytic leg IK :func:`mimetic_robot.leg_ik.leg_ik` that :mod:`mimetic_robot.motions` calls twice
a frame), and ``scipy.spatial.transform.Rotation.from_euler(axis, a).as_matrix()`` is no
replacement there: measured 18.7 us against 1.0 us a matrix (``timeit``, one call), and it goes
through a quaternion, so 79 % of its matrices differ from ``cos`` / ``sin`` by one unit in the
last place (max 2.2e-16), which the iterative IK would carry into the joint angles.

:func:`matrix_to_quat_wxyz` is scipy's (vectorised over frames).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["rot_x", "rot_y", "rot_z", "matrix_to_quat_wxyz"]


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix (3, 3) about +x by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation matrix (3, 3) about +y by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation matrix (3, 3) about +z by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def matrix_to_quat_wxyz(R: np.ndarray) -> np.ndarray:
    """Rotation matrices (T, 3, 3) -> unit quaternions (T, 4) in the project's order
    (w, x, y, z), w >= 0.

    scipy returns scalar-last (x, y, z, w); the columns are reordered here. ``canonical=True``
    picks the sign with w >= 0 (at w = 0 the first non-zero of x, y, z is positive).
    """
    return Rotation.from_matrix(R).as_quat(canonical=True)[:, [3, 0, 1, 2]]
