"""BVH (Biovision hierarchy) loader: vectorised forward kinematics into a SkeletonMotion.

The file is read by :func:`~mimetic.mocap.bvh_format.parse_bvh`
(:mod:`mimetic.mocap.bvh_format`); this module turns its channel values into world positions
and local rotations.

Conventions chosen here:

- Rotation channels are in degrees; a joint's local rotation is the product of the axis
  rotations *in the order the channels are listed* (``Zrotation Xrotation Yrotation`` ->
  ``R = Rz Rx Ry``), acting on column vectors: ``p_parent = t + R p_child``.
- Position channels **replace** the corresponding OFFSET component (``position_channels=
  "replace"``, the reading under which Bandai-Namco's per-joint position channels reproduce the
  OFFSETs of the hierarchy); ``"add"`` adds them to the OFFSET instead.
- Axes: ``up_axis="y"`` (BVH convention) rotates the result into the z-up world with
  :func:`~mimetic.mocap.skeleton.yup_to_zup` ``(x, y, z) -> (z, x, y)``; a character facing +z
  in the file faces +x. The root's local rotation is pre-multiplied by the same rotation so
  ``rotations`` stay consistent with ``positions``. ``up_axis="z"`` keeps the axes.
- Units: ``scale="auto"`` looks at the median per-frame vertical extent ``h`` of the joints in
  file units: ``h <= 3`` -> metres (scale 1), ``3 < h <= 300`` -> centimetres (0.01), else
  millimetres (0.001). Files in other units (e.g. inches) need an explicit ``scale``.
- ``fps = 1 / Frame Time``, snapped to the nearest integer when within 0.01 % (so
  ``0.0333333`` gives 30.0).
- Plausibility (:mod:`mimetic.mocap.checks`): after scaling, a joint beyond 1 km from the
  origin is an error naming the file, frame and joint. A skeleton recognised as a person's
  (its joint names match a :data:`~mimetic.mocap.canonical.CANONICAL_MAPS` entry, e.g.
  Bandai-Namco's) must also keep every joint within 2 m of the median of its joints in each
  frame (roots excepted: a root such as Bandai-Namco's ``joint_Root`` may stay at the origin
  while the body walks away); a wrong ``scale`` shows up here. Other hierarchies (toy or
  non-human skeletons) get only the 1 km bound.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mimetic.errors import DataFormatError
from mimetic.mocap._io import decode_text, read_text
from mimetic.mocap.bvh_format import BVHData, parse_bvh
from mimetic.mocap.canonical import detect_format
from mimetic.mocap.checks import MAX_BODY_RADIUS_M, MAX_WORLD_M, check_coordinates
from mimetic.mocap.rotations import as_rotation, euler_wxyz, quat_multiply
from mimetic.mocap.skeleton import SkeletonMotion, yup_to_zup

_AXIS = {"x": 0, "y": 1, "z": 2}
#: Quaternion (w, x, y, z) of the Y-up -> z-up rotation (x, y, z) -> (z, x, y).
_Q_YUP_TO_ZUP = np.array([0.5, 0.5, 0.5, 0.5])


def forward_kinematics(
    data: BVHData, *, position_channels: str = "replace"
) -> tuple[np.ndarray, np.ndarray]:
    """World positions (T, J, 3) [file units] and local quaternions (T, J, 4) (w, x, y, z).

    Vectorised over frames; one pass over the joints in file order (parents first). Local
    rotations come from :func:`~mimetic.mocap.rotations.euler_wxyz` (scipy), one call per joint.
    """
    if position_channels not in ("replace", "add"):
        raise DataFormatError(f"position_channels={position_channels!r}; expected 'replace' or "
                              "'add'", field="position_channels")
    n_t, n_j = data.n_frames, len(data.names)
    quat = np.zeros((n_t, n_j, 4))
    quat[..., 0] = 1.0
    trans = np.broadcast_to(data.offsets, (n_t, n_j, 3)).copy()
    col = 0
    for j, chans in enumerate(data.channels):
        axes, angle_cols = "", []
        for c in chans:
            if c.endswith("position"):
                axis = _AXIS[c[0].lower()]
                if position_channels == "replace":
                    trans[:, j, axis] = data.motion[:, col]
                else:
                    trans[:, j, axis] += data.motion[:, col]
            else:
                axes += c[0]
                angle_cols.append(col)
            col += 1
        if axes:
            quat[:, j] = euler_wxyz(axes, data.motion[:, angle_cols])
    rot = as_rotation(quat).as_matrix().reshape(n_t, n_j, 3, 3)  # local
    g_rot = np.empty_like(rot)
    g_pos = np.empty((n_t, n_j, 3))
    for j, p in enumerate(data.parents):
        if p < 0:
            g_rot[:, j] = rot[:, j]
            g_pos[:, j] = trans[:, j]
        else:
            g_rot[:, j] = g_rot[:, p] @ rot[:, j]
            g_pos[:, j] = g_pos[:, p] + np.einsum("tab,tb->ta", g_rot[:, p], trans[:, j])
    return g_pos, quat


def auto_scale(height: float) -> float:
    """Scale to metres for a skeleton ``height`` in file units (see module docstring)."""
    if not np.isfinite(height) or height <= 3.0:
        return 1.0
    if height <= 300.0:
        return 0.01
    return 0.001


def load_bvh(
    path: str | Path,
    *,
    scale: float | str = "auto",
    up_axis: str = "y",
    include_end_sites: bool = False,
    position_channels: str = "replace",
    label: int | None = None,
    label_names: dict[int, str] | None = None,
    subject: str | None = None,
    text: str | bytes | None = None,
) -> SkeletonMotion:
    """Load a BVH file as a :class:`SkeletonMotion` (metres, z-up world; see module docstring).

    Args:
        path: the .bvh file (used as ``source`` and in errors even when ``text`` is given).
        scale: metres per file unit, or ``"auto"``.
        up_axis: ``"y"`` (convert Y-up to z-up) or ``"z"`` (already z-up).
        include_end_sites: also return End Sites as joints (named ``<parent>_end``).
        position_channels: ``"replace"`` or ``"add"`` (how position channels use OFFSET).
        label: optional class label given to every frame (``labels`` stays None otherwise).
        label_names: optional label -> name map.
        subject: optional subject identifier.
        text: the file content, if already in memory.
    """
    if up_axis not in ("y", "z"):
        raise DataFormatError(f"up_axis={up_axis!r}; expected 'y' or 'z'", path=path,
                              field="up_axis")
    if text is None:
        text = read_text(path)
    elif isinstance(text, bytes):
        text = decode_text(text, path)
    data = parse_bvh(text, source=path)
    pos, quat = forward_kinematics(data, position_channels=position_channels)
    if up_axis == "y":
        pos = yup_to_zup(pos)
        roots = [j for j, p in enumerate(data.parents) if p < 0]
        quat[:, roots] = quat_multiply(_Q_YUP_TO_ZUP, quat[:, roots])
    if isinstance(scale, str):
        if scale != "auto":
            raise DataFormatError(f"scale={scale!r}; expected a number or 'auto'", path=path,
                                  field="scale")
        z = pos[..., 2]
        s = auto_scale(float(np.median(z.max(axis=1) - z.min(axis=1))))
    else:
        s = float(scale)
        if not np.isfinite(s) or s <= 0.0:
            raise DataFormatError(f"scale={scale!r}; expected a positive number", path=path,
                                  field="scale")
    pos = pos * s
    keep = [j for j in range(len(data.names)) if include_end_sites or not data.end_site[j]]
    remap = {old: new for new, old in enumerate(keep)}
    parents = tuple(remap[data.parents[j]] if data.parents[j] >= 0 else -1 for j in keep)
    fps = 1.0 / data.frame_time
    if abs(fps - round(fps)) <= 1e-4 * fps and round(fps) > 0:
        fps = float(round(fps))
    pos = pos[:, keep]
    if not np.all(np.isfinite(pos)):
        raise DataFormatError("forward kinematics overflowed (values too large)", path=path)
    n_t = data.n_frames
    names = tuple(data.names[j] for j in keep)
    human = detect_format(names) is not None
    check_coordinates(pos, np.ones(pos.shape[:2], dtype=bool), names, path=path,
                      max_abs=MAX_WORLD_M, max_radius=MAX_BODY_RADIUS_M if human else np.inf,
                      radius_skip=[j for j, p in enumerate(parents) if p < 0])
    return SkeletonMotion(
        joint_names=names,
        positions=pos,
        rotations=quat[:, keep],
        parents=parents,
        fps=fps,
        valid=np.ones((n_t, len(keep)), dtype=bool),
        labels=None if label is None else np.full(n_t, int(label), dtype=np.int64),
        label_names=label_names,
        subject=subject,
        source=str(path),
        person=None,
    )
