"""Offscreen MP4 recording and the interactive viewer (frame callbacks for the closed loop).

The caller chooses the OpenGL backend: the CLI / scenario runner sets ``MUJOCO_GL=egl`` before
MuJoCo is imported when rendering headless; library modules never touch the environment.
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco

from mimetic.errors import MimeticError


class VideoRecorder:
    """Renders frames from a tracking camera and writes an MP4 (imageio-ffmpeg).

    Args:
        path: output file (.mp4).
        width, height: frame size [px].
        fps: frame rate [Hz] (the loop calls :meth:`__call__` at this rate).
        camera: MJCF camera name (``track`` follows the robot's CoM).
    """

    def __init__(self, path: str | Path, *, width: int = 640, height: int = 480,
                 fps: float = 30.0, camera: str = "track") -> None:
        self.path = Path(path)
        self.width, self.height, self.fps, self.camera = width, height, fps, camera
        self._renderer: mujoco.Renderer | None = None
        self._writer = None
        self.frames = 0
        #: frames go to this hidden sibling, moved onto ``path`` by :meth:`close`
        self._tmp = self.path.with_name(f".{self.path.stem}.tmp{self.path.suffix or '.mp4'}")

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if self._renderer is None:
            try:
                self._renderer = mujoco.Renderer(m, self.height, self.width)
            except Exception as exc:  # noqa: BLE001 - GL errors come in many types
                raise MimeticError(
                    f"offscreen rendering failed ({exc}); set MUJOCO_GL=egl (or osmesa) "
                    "before starting, or run without --video") from exc
            import imageio.v2 as imageio

            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = imageio.get_writer(str(self._tmp), fps=self.fps, codec="libx264",
                                              macro_block_size=1)
        self._renderer.update_scene(d, camera=self.camera)
        self._writer.append_data(self._renderer.render())
        self.frames += 1

    def close(self) -> None:
        """Finish the MP4 and move it into place (atomic; nothing is left when no frame was
        written)."""
        wrote = self._writer is not None
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if wrote:
            if self.frames:
                os.replace(self._tmp, self.path)
            else:
                self._tmp.unlink(missing_ok=True)


class PassiveViewer:
    """MuJoCo's interactive viewer (``mujoco.viewer.launch_passive``), synced per frame."""

    def __init__(self) -> None:
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            raise MimeticError("--viewer needs a display (DISPLAY is not set); use --video "
                               "OUT.mp4 to render offscreen instead")
        self._handle = None

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if self._handle is None:
            import mujoco.viewer

            try:
                self._handle = mujoco.viewer.launch_passive(m, d)
            except Exception as exc:  # noqa: BLE001
                raise MimeticError(f"cannot open the MuJoCo viewer: {exc}") from exc
        if self._handle.is_running():
            self._handle.sync()

    def close(self) -> None:
        """Close the viewer window."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None
