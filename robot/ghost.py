"""A kinematic "ghost" of the person beside the robot in MuJoCo, and offscreen MP4 videos.

:func:`build_ghost_scene` compiles the robot scene (``scene.xml``: robot, floor, lights) plus
mocap bodies for the person: a sphere per retargeting joint and a capsule per bone (upper
arms, forearms, thighs, shanks, shoulder and hip bars, spine), semi-transparent and without
collisions (``contype = conaffinity = 0``). :class:`GhostPlayer` poses both for one frame of
a :class:`~mimetic_robot.retarget.RetargetResult`:

* the person's filtered joint positions are scaled to the robot's size (robot leg length /
  person leg length), turned so that the person's first heading is +x (like the robot),
  placed on the floor (the lower ankle's 5th-percentile height = the robot's ankle height)
  and moved ``offset`` [m] sideways (default 0.5 m to the robot's left);
* the robot (kinematic playback: ``qpos`` set, :func:`mujoco.mj_forward`) gets the retargeted
  joint angles, the person's trunk orientation (same heading turn) and the person's scaled
  horizontal path, with its lower sole on the floor.

Bone capsules have the bone's median length (Kinect bone lengths jitter); they are centred on
the bone and aligned with it every frame. :func:`render_video` renders offscreen (set
``MUJOCO_GL=egl`` before importing MuJoCo when there is no display; the CLI does) and writes
the MP4 with imageio-ffmpeg, atomically.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from mimetic_robot import model as robot_model
from mimetic_robot.person_geometry import REQUIRED_JOINTS
from mimetic_robot.retarget_result import RetargetResult
from mimetic_robot.rotations import rot_z

from mimetic.errors import DataFormatError

__all__ = ["GHOST_BONES", "build_ghost_scene", "GhostPlayer", "render_video"]

_J = {n: i for i, n in enumerate(REQUIRED_JOINTS)}
#: Extra points drawn: mid-shoulders (12) and mid-hips (13).
_MID_SH, _MID_HIP = 12, 13
#: Bones of the ghost as point-index pairs (0..11 = REQUIRED_JOINTS, 12/13 = mid points).
GHOST_BONES: tuple[tuple[int, int], ...] = (
    (_J["l_shoulder"], _J["l_elbow"]), (_J["l_elbow"], _J["l_wrist"]),
    (_J["r_shoulder"], _J["r_elbow"]), (_J["r_elbow"], _J["r_wrist"]),
    (_J["l_hip"], _J["l_knee"]), (_J["l_knee"], _J["l_ankle"]),
    (_J["r_hip"], _J["r_knee"]), (_J["r_knee"], _J["r_ankle"]),
    (_J["l_shoulder"], _J["r_shoulder"]), (_J["l_hip"], _J["r_hip"]), (_MID_SH, _MID_HIP),
)  # fmt: skip


def _points(p: np.ndarray) -> np.ndarray:
    """(T, 12, 3) joint positions -> (T, 14, 3) with the mid-shoulder and mid-hip points."""
    sh = 0.5 * (p[:, _J["l_shoulder"]] + p[:, _J["r_shoulder"]])
    hip = 0.5 * (p[:, _J["l_hip"]] + p[:, _J["r_hip"]])
    return np.concatenate([p, sh[:, None], hip[:, None]], axis=1)


def ghost_points(skeleton: np.ndarray) -> np.ndarray:
    """(12, 3) ``REQUIRED_JOINTS`` positions [m] -> (14, 3) with mid-shoulders and mid-hips."""
    return _points(np.asarray(skeleton, dtype=float)[None])[0]


def pose_ghost(model: Any, data: Any, points: np.ndarray) -> None:
    """Place the ghost's mocap bodies (from :func:`build_ghost_scene`) at ``points`` (14, 3)
    [m]: a sphere per point and a capsule along every bone of :data:`GHOST_BONES`.
    ``mj_forward`` is left to the caller."""
    for k in range(len(points)):
        data.mocap_pos[model.body(f"ghost_p{k}").mocapid[0]] = points[k]
    for k, (a, b) in enumerate(GHOST_BONES):
        v = points[b] - points[a]
        n = float(np.linalg.norm(v))
        mid = model.body(f"ghost_b{k}").mocapid[0]
        data.mocap_pos[mid] = 0.5 * (points[a] + points[b])
        data.mocap_quat[mid] = _quat_z_to(v / n) if n > 1e-9 else (1.0, 0.0, 0.0, 0.0)


def build_ghost_scene(bone_lengths: Sequence[float], *, radius: float = 0.012,
                      rgba: Sequence[float] = (0.9, 0.45, 0.1, 0.45)):  # fmt: skip
    """Compile the robot scene plus the ghost's mocap bodies.

    Args:
        bone_lengths: capsule length [m] of each bone of :data:`GHOST_BONES` (robot scale).
        radius: sphere / capsule radius [m].
        rgba: colour and transparency of the ghost.

    Returns:
        ``(model, data)``; the ghost's bodies are named ``ghost_p<k>`` (points) and
        ``ghost_b<k>`` (bones).
    """
    import mujoco

    if len(bone_lengths) != len(GHOST_BONES):
        raise DataFormatError(f"expected {len(GHOST_BONES)} bone lengths, got "
                              f"{len(bone_lengths)}", field="bone_lengths")  # fmt: skip
    spec = mujoco.MjSpec.from_file(str(robot_model.SCENE_PATH))
    wb = spec.worldbody
    for k in range(14):
        b = wb.add_body(name=f"ghost_p{k}", mocap=True, pos=[0.0, 0.0, -1.0])
        b.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[1.3 * radius, 0, 0], rgba=list(rgba),
                   contype=0, conaffinity=0, group=2)  # fmt: skip
    for k, length in enumerate(bone_lengths):
        b = wb.add_body(name=f"ghost_b{k}", mocap=True, pos=[0.0, 0.0, -1.0])
        half = max(0.5 * float(length) - radius, 1e-4)
        b.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[radius, half, 0], rgba=list(rgba),
                   contype=0, conaffinity=0, group=2)  # fmt: skip
    model = spec.compile()
    return model, mujoco.MjData(model)


def _quat_z_to(d: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) rotating +z onto the unit vector ``d``."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    if c < -1.0 + 1e-9:
        return np.array([0.0, 1.0, 0.0, 0.0])
    axis = np.cross(z, d)
    q = np.array([1.0 + c, *axis])
    return q / np.linalg.norm(q)


def _quat_to_rot(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def _rot_to_quat(R: np.ndarray) -> np.ndarray:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q


class GhostPlayer:
    """Poses the robot and the person's ghost for each frame of a retargeted motion.

    Args:
        result: the retargeted motion; needs ``positions`` (the filtered skeleton, kept by
            :meth:`Retargeter.retarget`, not stored in the ``.npz``).
        offset: ghost displacement [m] from the robot in the robot's initial heading frame
            (x forward, y left, z up).

    Raises:
        DataFormatError: the result has no skeleton positions.
    """

    def __init__(self, result: RetargetResult, *, offset: Sequence[float] = (0.0, 0.5, 0.0)):
        import mujoco

        if result.positions is None:
            raise DataFormatError(
                "the result has no skeleton positions (a loaded .npz has none): retarget "
                "the motion file again", field="positions",
            )  # fmt: skip
        self.result = result
        p = np.asarray(result.positions, dtype=float)
        s = float(result.meta.get("scale", 1.0))
        R0 = _quat_to_rot(result.root_quat[0])
        yaw0 = math.atan2(R0[1, 0], R0[0, 0])
        self.turn = rot_z(-yaw0)
        pts = _points(p) * s
        hips0 = pts[0, _MID_HIP].copy()
        hips0[2] = 0.0
        pts = np.einsum("ij,tkj->tki", self.turn, pts - hips0)
        ankles = np.minimum(pts[:, _J["l_ankle"], 2], pts[:, _J["r_ankle"], 2])
        self.ankle_height = 0.03
        pts[..., 2] += self.ankle_height - float(np.percentile(ankles, 5))
        self.path = pts[:, _MID_HIP].copy()  # robot follows the person's horizontal path
        self.path[:, 2] = 0.0
        self.ghost = pts + np.asarray(offset, dtype=float)
        seg = np.array([np.linalg.norm(pts[:, b] - pts[:, a], axis=-1) for a, b in GHOST_BONES])
        self.model, self.data = build_ghost_scene(np.median(seg, axis=1))
        m = self.model
        self._feet = [m.body(n).id for n in robot_model.FOOT_FRAMES.values()]
        self._qidx = robot_model.mujoco_qpos_indices(m)
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, robot_model.ROOT_JOINT)
        self._root = int(m.jnt_qposadr[jid])

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return self.result.n_frames

    def set_frame(self, t: int) -> None:
        """Pose robot and ghost for frame ``t`` (``mj_forward`` included)."""
        import mujoco

        m, d = self.model, self.data
        pose_ghost(m, d, self.ghost[t])
        R = self.turn @ _quat_to_rot(self.result.root_quat[t])
        d.qpos[self._qidx] = self.result.q[t]
        d.qpos[self._root : self._root + 3] = self.path[t]
        d.qpos[self._root + 3 : self._root + 7] = _rot_to_quat(R)
        mujoco.mj_forward(m, d)
        lowest = min(float(d.xpos[b][2]) for b in self._feet)
        d.qpos[self._root + 2] -= lowest
        mujoco.mj_forward(m, d)


def render_video(
    result: RetargetResult,
    path: str | Path,
    *,
    width: int = 640,
    height: int = 480,
    fps: float | None = None,
    max_frames: int | None = None,
    offset: Sequence[float] = (0.0, 0.5, 0.0),
) -> int:
    """Render the robot beside the person's ghost to an MP4 (offscreen).

    Args:
        result: retargeted motion with ``positions`` (see :class:`GhostPlayer`).
        path: output ``.mp4``; written to a temporary name and moved into place at the end.
        width, height: image size [pixels] (multiples of 16 encode best).
        fps: video frame rate [frames/s] (default ``1 / result.dt``: real time).
        max_frames: render at most this many frames.
        offset: ghost offset [m] (see :class:`GhostPlayer`).

    Returns:
        the number of frames written.
    """
    import imageio.v2 as imageio
    import mujoco

    player = GhostPlayer(result, offset=offset)
    n = player.n_frames if max_frames is None else min(player.n_frames, int(max_frames))
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.tmp{out.suffix or '.mp4'}")
    renderer = mujoco.Renderer(player.model, height=height, width=width)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.azimuth, cam.elevation = 1.7, 160.0, -12.0
    off = np.asarray(offset, dtype=float)
    try:
        writer = imageio.get_writer(str(tmp), fps=fps or 1.0 / result.dt, codec="libx264",
                                    quality=7, macro_block_size=16)  # fmt: skip
        try:
            for t in range(n):
                player.set_frame(t)
                cam.lookat[:] = player.path[t] + 0.5 * off + np.array([0.0, 0.0, 0.3])
                renderer.update_scene(player.data, camera=cam)
                writer.append_data(renderer.render())
        finally:
            writer.close()
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        renderer.close()
    return n
