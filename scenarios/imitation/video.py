"""Video of the closed-loop robot with the person's ghost beside it (imitation runs).

The physics model of the closed loop is never touched: :class:`GhostVideoRecorder` keeps a
second MuJoCo model for rendering only -- the same scene (robot, floor, lights) plus the
ghost's mocap bodies from :func:`mimetic_robot.ghost.build_ghost_scene` (spheres and capsules
with ``contype = conaffinity = 0``: they cannot collide, and they are not in the simulated
model at all). Every video frame copies the simulated robot's ``qpos`` into the render model,
poses the ghost from the person's newest skeleton (``ImitationReference.latest``) and renders
offscreen with a free camera looking between the two.

Ghost placement (like :class:`mimetic_robot.ghost.GhostPlayer`): the person's skeleton is
scaled to the robot's size (robot leg length / person leg length, from the first frame), turned
so that the person's first heading is +x, its first mid-hips point put at the robot's start
position, its lowest ankle of the first frame at the robot's ankle height (0.03 m), and moved
``offset`` [m] sideways (default 0.5 m to the robot's left).

Writing and closing the MP4 is :class:`mimetic_control.render.VideoRecorder`'s (this recorder
adds the temporary file moved into place). The caller sets ``MUJOCO_GL`` (``egl`` headless)
before MuJoCo is imported (importing this module imports it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from mimetic_control.render import VideoRecorder
from mimetic_robot.ghost import GHOST_BONES, build_ghost_scene, ghost_points, pose_ghost
from mimetic_robot.model import leg_geometry
from mimetic_robot.retarget import REQUIRED_JOINTS, person_trunk_frames

from mimetic.errors import MimeticError

__all__ = ["GhostVideoRecorder"]


class GhostVideoRecorder(VideoRecorder):
    """Frame callback ``(model, data)`` for :func:`mimetic_control.loop.run_closed_loop`.

    A :class:`~mimetic_control.render.VideoRecorder` that renders its own model (the robot
    and the ghost) from a free camera instead of the simulated model's tracking camera.

    Args:
        path: output MP4 (written to a temporary name, moved into place by :meth:`close`).
        person: an object with a ``latest`` attribute holding the person's newest frame
            (``.skeleton (12, 3)`` [m]) or None (e.g. an ``ImitationReference``).
        width, height: frame size [px]. fps: video rate [frames/s] (the loop's frame rate).
        offset: ghost displacement [m] (x forward, y left, z up).
    """

    def __init__(self, path: str | Path, person: Any, *, width: int = 640, height: int = 480,
                 fps: float = 30.0, offset: Sequence[float] = (0.0, 0.5, 0.0)) -> None:
        super().__init__(path, width=int(width), height=int(height), fps=float(fps))
        self.person = person
        self.offset = np.asarray(offset, dtype=float)
        self._model: Any = None
        self._data: Any = None
        self._place: tuple[float, np.ndarray, np.ndarray, float] | None = None
        self._start_xy: np.ndarray | None = None

    def _setup(self, sim_model: Any, skeleton: np.ndarray | None) -> None:
        import imageio.v2 as imageio
        import mujoco

        if skeleton is not None:
            self._place = self._placement(skeleton)
            s, turn, origin, lift = self._place
            pts = self._transform(ghost_points(skeleton))
            lengths = [float(np.linalg.norm(pts[b] - pts[a])) for a, b in GHOST_BONES]
        else:
            lengths = [0.1] * len(GHOST_BONES)
        self._model, self._data = build_ghost_scene(lengths)
        if self._model.nq != sim_model.nq:
            raise MimeticError(f"render model has nq={self._model.nq}, the simulated model "
                               f"{sim_model.nq}: the ghost scene must hold the same robot")
        try:
            self._renderer = mujoco.Renderer(self._model, self.height, self.width)
        except Exception as exc:  # noqa: BLE001 - GL errors come in many types
            raise MimeticError(f"offscreen rendering failed ({exc}); set MUJOCO_GL=egl (or "
                               "osmesa) before starting, or run without --video") from exc
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio.get_writer(str(self._tmp), fps=self.fps, codec="libx264",
                                          quality=7, macro_block_size=16)
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._cam.distance, self._cam.azimuth, self._cam.elevation = 1.7, 160.0, -12.0

    def _placement(self, skeleton: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, float]:
        J = {n: i for i, n in enumerate(REQUIRED_JOINTS)}
        p = np.asarray(skeleton, dtype=float)
        geo = leg_geometry()
        leg = 0.5 * sum(np.linalg.norm(p[J[f"{s}_knee"]] - p[J[f"{s}_hip"]])
                        + np.linalg.norm(p[J[f"{s}_ankle"]] - p[J[f"{s}_knee"]])
                        for s in ("l", "r"))
        s = (geo.thigh + geo.shank) / leg if leg > 1e-9 else 1.0
        R = person_trunk_frames(p[None])[0]
        yaw = math.atan2(R[1, 0], R[0, 0])
        c, si = math.cos(-yaw), math.sin(-yaw)
        turn = np.array([[c, -si, 0.0], [si, c, 0.0], [0.0, 0.0, 1.0]])
        hips = 0.5 * (p[J["l_hip"]] + p[J["r_hip"]]) * s
        origin = np.array([hips[0], hips[1], 0.0])
        ankles = min(p[J["l_ankle"], 2], p[J["r_ankle"], 2]) * s
        lift = 0.03 - float(ankles)
        return s, turn, origin, lift

    def _transform(self, pts: np.ndarray) -> np.ndarray:
        assert self._place is not None
        s, turn, origin, lift = self._place
        out = (turn @ (pts * s - origin).T).T
        out[:, 2] += lift
        start = self._start_xy if self._start_xy is not None else np.zeros(2)
        out[:, :2] += start
        return out + self.offset

    def __call__(self, m: Any, d: Any) -> None:
        """Render one frame of the simulated robot ``(m, d)`` with the ghost."""
        import mujoco

        frame = getattr(self.person, "latest", None)
        skel = None if frame is None else np.asarray(frame.skeleton, dtype=float)
        if self._renderer is None:
            if self._start_xy is None:
                self._start_xy = np.array(d.qpos[:2], dtype=float)
            if skel is None or not np.isfinite(skel).all():
                skel = None
            self._setup(m, skel)
        md, dd = self._model, self._data
        dd.qpos[:] = d.qpos
        if skel is not None and np.isfinite(skel).all():
            if self._place is None:
                self._place = self._placement(skel)
            pose_ghost(md, dd, self._transform(ghost_points(skel)))
        mujoco.mj_forward(md, dd)
        root = np.array(d.qpos[:3], dtype=float)
        root[2] = 0.0
        self._cam.lookat[:] = root + 0.5 * self.offset + np.array([0.0, 0.0, 0.3])
        self._renderer.update_scene(dd, camera=self._cam)
        self._writer.append_data(self._renderer.render())
        self.frames += 1
