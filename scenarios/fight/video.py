"""Video of a virtual fight: the simulated robot and the person's ghost facing it.

:class:`FightVideoRecorder` is the frame callback ``(model, data)`` of
:func:`mimetic_scenarios.fight.run.run_fight`. Every frame it renders the simulated robot
offscreen from a free camera placed at the side of the fight (the fight axis is x: the robot
stands on the left of the picture facing right, the person on the right facing left) and draws
the person as a ghost from their body points (``(len(PARTS), 3)`` [m], the centres of the
robot's collision geoms of :data:`mimetic_robot.body_points.PARTS` on the person's copy of the
humanoid, in the robot's world): a sphere per part and capsules along the limbs
(:data:`GHOST_LINKS`: upper arm - forearm - fist, pelvis - thigh - shank - sole, torso - head,
torso - pelvis, torso - upper arms), semi-transparent.

The ghost is added to the renderer's scene only (``mjv_connector`` decor geoms): it is not in
any MuJoCo model, cannot collide, and the physics is never touched. A status line (the
person's recognised symbol, the interaction state, the robot's pattern -- whatever the
caller's ``status()`` returns) and the simulation time are written on the frame with Pillow
(about 2 ms a frame). The MP4 (imageio-ffmpeg) is written to a temporary name and moved into
place by :meth:`FightVideoRecorder.close`, like :class:`mimetic_control.render.VideoRecorder`
(whose writer and renderer handling this class reuses).

The caller sets ``MUJOCO_GL`` (``egl`` headless) before MuJoCo is imported (importing this
module imports it).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from mimetic_control.render import VideoRecorder
from mimetic_robot.body_points import PARTS

from mimetic.errors import DataFormatError, MimeticError

__all__ = ["FightVideoRecorder", "GHOST_LINKS", "GHOST_RADII", "draw_ghost", "overlay_text"]

_P = {n: i for i, n in enumerate(PARTS)}
#: capsules of the ghost, as pairs of :data:`PARTS` names
GHOST_LINKS: tuple[tuple[str, str], ...] = (
    ("torso", "head"), ("torso", "pelvis"),
    ("torso", "l_upper_arm"), ("l_upper_arm", "l_forearm"), ("l_forearm", "l_fist"),
    ("torso", "r_upper_arm"), ("r_upper_arm", "r_forearm"), ("r_forearm", "r_fist"),
    ("pelvis", "l_thigh"), ("l_thigh", "l_shank"), ("l_shank", "l_sole"),
    ("pelvis", "r_thigh"), ("r_thigh", "r_shank"), ("r_shank", "r_sole"),
)  # fmt: skip
#: sphere radius [m] of every part (about the robot's own geoms)
GHOST_RADII: dict[str, float] = {
    "head": 0.04, "torso": 0.045, "pelvis": 0.035, "l_fist": 0.018, "r_fist": 0.018,
    "l_forearm": 0.014, "r_forearm": 0.014, "l_upper_arm": 0.015, "r_upper_arm": 0.015,
    "l_thigh": 0.018, "r_thigh": 0.018, "l_shank": 0.016, "r_shank": 0.016,
    "l_sole": 0.02, "r_sole": 0.02,
}  # fmt: skip
_LINK_IDX = np.array([(_P[a], _P[b]) for a, b in GHOST_LINKS])
_RADII = np.array([GHOST_RADII[n] for n in PARTS])
#: geoms the ghost adds to a scene
N_GHOST_GEOMS = len(PARTS) + len(GHOST_LINKS)


def draw_ghost(scene: Any, points: np.ndarray, *, rgba: Sequence[float] = (1.0, 0.45, 0.0, 0.5),
               link_radius: float = 0.011) -> int:
    """Append the ghost to an ``mujoco.MjvScene`` (after ``update_scene``, before rendering).

    Args:
        scene: the scene (``renderer.scene``).
        points: ``(len(PARTS), 3)`` body points [m], world frame.
        rgba: colour and opacity of the ghost.
        link_radius: capsule radius [m].

    Returns:
        the number of geoms added (fewer than :data:`N_GHOST_GEOMS` if the scene is full).
    """
    p = np.asarray(points, dtype=np.float64)
    if p.shape != (len(PARTS), 3):
        raise DataFormatError(f"expected ({len(PARTS)}, 3) body points, got {p.shape}",
                              field="points")
    if not np.isfinite(p).all():
        return 0
    colour = np.asarray(rgba, dtype=np.float32)
    eye = np.eye(3).ravel()
    added = 0
    for k in range(len(PARTS) + len(_LINK_IDX)):
        if scene.ngeom >= scene.maxgeom:
            break
        g = scene.geoms[scene.ngeom]
        if k < len(PARTS):
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_SPHERE, np.full(3, _RADII[k]), p[k],
                                eye, colour)
        else:
            a, b = _LINK_IDX[k - len(PARTS)]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3),
                                eye, colour)
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, link_radius, p[a], p[b])
        g.category = mujoco.mjtCatBit.mjCAT_DECOR
        g.transparent = 1
        g.castshadow = 0
        scene.ngeom += 1
        added += 1
    return added


def _font(size: int) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError):  # Pillow < 10.1 or no FreeType: the bitmap font
        return ImageFont.load_default()


def overlay_text(image: np.ndarray, lines: Sequence[str], *, corner: str = "",
                 font_px: int = 15) -> np.ndarray:
    """Write ``lines`` at the top left of an ``(H, W, 3)`` uint8 frame (white on a dark band)
    and ``corner`` at the top right; returns the new frame. Lines wider than the frame are
    wrapped at runs of two or more spaces."""
    from PIL import Image, ImageDraw

    img = Image.fromarray(np.ascontiguousarray(image))
    draw = ImageDraw.Draw(img, "RGBA")
    font = _font(font_px)
    width = img.width - 16
    rows: list[str] = []
    for line in lines:
        parts = [s.strip() for s in line.split("  ") if s.strip()]
        cur = ""
        for s in parts:
            joined = f"{cur}   {s}" if cur else s
            if cur and draw.textlength(joined, font=font) > width:
                rows.append(cur)
                cur = s
            else:
                cur = joined
        if cur:
            rows.append(cur)
    step = font_px + 5
    if rows:
        draw.rectangle((0, 0, img.width, 6 + step * len(rows)), fill=(0, 0, 0, 140))
        for i, row in enumerate(rows):
            draw.text((8, 4 + step * i), row, font=font, fill=(255, 255, 255, 255))
    if corner:
        w = draw.textlength(corner, font=font)
        y = 4 + step * len(rows) if rows else 4
        draw.rectangle((img.width - w - 14, y - 2, img.width, y + step), fill=(0, 0, 0, 110))
        draw.text((img.width - w - 8, y), corner, font=font, fill=(255, 255, 255, 255))
    return np.asarray(img)


class FightVideoRecorder(VideoRecorder):
    """Frame callback ``(model, data)`` of :func:`~mimetic_scenarios.fight.run.run_fight`
    writing the fight's MP4 (see module doc).

    Args:
        path: output MP4 (a temporary name until :meth:`close`).
        person_points: ``() -> (len(PARTS), 3)`` [m] the person's newest body points, or None
            (no ghost in that frame); e.g. ``lambda: points[-1]`` over the list ``run_fight``
            hands to ``on_start`` (it appends before calling the recorder).
        status: ``() -> str`` text written on the frame (lines split at ``\\n``), or None.
        width, height: frame size [px]. fps: video rate [frames/s] (``run_fight``'s
            ``frame_rate``).
        distance, azimuth, elevation: free camera [m, deg, deg]; azimuth 90 looks along +y
            (the fight axis x runs left to right).
        height_m: height of the camera's look-at point above the floor [m].
        rgba: ghost colour and opacity.
        shadows, reflection: MuJoCo's shadows and the floor's reflection (both off by
            default: with the software renderer a frame costs about 60 ms without them,
            150 ms with them).
    """

    def __init__(self, path: str | Path,
                 person_points: Callable[[], np.ndarray | None] | None = None, *,
                 status: Callable[[], str] | None = None, width: int = 640, height: int = 480,
                 fps: float = 30.0, distance: float = 0.95, azimuth: float = 90.0,
                 elevation: float = -15.0, height_m: float = 0.25,
                 rgba: Sequence[float] = (1.0, 0.45, 0.0, 0.5),
                 shadows: bool = False, reflection: bool = False) -> None:
        super().__init__(path, width=int(width), height=int(height), fps=float(fps))
        self.person_points = person_points
        self.status = status
        self.rgba = tuple(float(c) for c in rgba)
        self.height_m = float(height_m)
        self.shadows, self.reflection = bool(shadows), bool(reflection)
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._cam.distance, self._cam.azimuth = float(distance), float(azimuth)
        self._cam.elevation = float(elevation)
        self._pelvis = -1
        self.render_s = 0.0  # wall time spent in this callback [s]

    def _setup(self, m: Any) -> None:
        import imageio.v2 as imageio

        try:
            self._renderer = mujoco.Renderer(m, self.height, self.width,
                                             max_geom=int(m.ngeom) + 4 * N_GHOST_GEOMS + 200)
        except Exception as exc:  # noqa: BLE001 - GL errors come in many types
            raise MimeticError(f"offscreen rendering failed ({exc}); set MUJOCO_GL=egl (or "
                               "osmesa) before starting, or run without --video") from exc
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(self.shadows)
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = int(self.reflection)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio.get_writer(str(self._tmp), fps=self.fps, codec="libx264",
                                          quality=7, macro_block_size=16)
        self._pelvis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "pelvis")

    def _points(self) -> np.ndarray | None:
        if self.person_points is None:
            return None
        p = self.person_points()
        return None if p is None else np.asarray(p, dtype=np.float64)

    def __call__(self, m: Any, d: Any) -> None:
        """Render one frame of the simulated robot ``(m, d)`` with the person's ghost."""
        t0 = time.perf_counter()
        if self._renderer is None:
            self._setup(m)
        assert self._renderer is not None and self._writer is not None
        pts = self._points()
        robot = (np.array(d.geom_xpos[self._pelvis], dtype=float) if self._pelvis >= 0
                 else np.array(d.qpos[:3], dtype=float))
        mid = robot if pts is None else 0.5 * (robot + pts[_P["pelvis"]])
        self._cam.lookat[:] = (mid[0], mid[1], self.height_m)
        self._renderer.update_scene(d, camera=self._cam)
        if pts is not None:
            draw_ghost(self._renderer.scene, pts, rgba=self.rgba)
        img = self._renderer.render()
        text = self.status() if self.status is not None else ""
        img = overlay_text(img, [s for s in text.split("\n") if s],
                           corner=f"t = {float(d.time):5.2f} s")
        self._writer.append_data(img)
        self.frames += 1
        self.render_s += time.perf_counter() - t0
