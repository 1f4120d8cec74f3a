"""Retargeting a person's skeleton motion onto the 20-DOF robot (placo inverse kinematics).

Method (per frame, after Kalman filtering of the joint positions, :mod:`.filtering`):

1. **Trunk frame of the person** ``R = [f, a, u]`` (world <- trunk) from the shoulder and hip
   axes; it is the robot's root orientation (the robot faces +x of its trunk like the person
   faces ``f``).
2. **Limb directions**: upper arms, forearms, thighs and shanks as unit vectors in the trunk
   frame (steps 1-2: :mod:`mimetic_robot.person_geometry`).
3. **Targets**: the robot's limb roots plus the person's directions times the robot's limb
   lengths, as soft placo tasks, with weak flat-foot and yaw-prior tasks.
4. **Solve**: warm-started QP steps, closed-form re-seeds of a chain that stays far off
   (steps 3-4: :mod:`mimetic_robot.retarget_ik`, seeds :mod:`mimetic_robot.retarget_seeds`).

The quality figure (mean ``1 - cos`` limb error) and the per-frame flags are defined in
:mod:`mimetic_robot.retarget_result`, the parameters in :mod:`mimetic_robot.retarget_config`.
This module retargets whole motions (:class:`Retargeter`: filter + RTS smoother, resampling,
root pose) and live streams (:class:`OnlineRetargeter`: causal filter, one frame at a time), and
re-exports the retargeting names callers import from here.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from mimetic_robot import model as robot_model
from mimetic_robot.filtering import OnlineSkeletonFilter, body_scale, filter_positions
from mimetic_robot.person_geometry import (
    EPS,
    JOINT_INDEX,
    LIMBS,
    REQUIRED_JOINTS,
    REQUIRED_PARENTS,
    TRUNK_PAIRS,
    canonical_arrays,
    flat_foot_targets,
    limb_directions,
    person_trunk_frames,
)
from mimetic_robot.retarget_config import RetargetConfig
from mimetic_robot.retarget_ik import ROBOT_POINTS, FrameRetargeter
from mimetic_robot.retarget_result import (
    FLAG_BRIDGED,
    FLAG_CLAMPED,
    FLAG_OUTLIER,
    RetargetResult,
    quality_stats,
)
from mimetic_robot.rotations import matrix_to_quat_wxyz

from mimetic.errors import DataFormatError

if TYPE_CHECKING:  # pragma: no cover
    from mimetic.mocap.skeleton import SkeletonMotion

__all__ = [
    # defined here
    "Retargeter",
    "OnlineRetargeter",
    # defined in the sibling modules named in the docstring, imported from here
    "FLAG_BRIDGED",
    "FLAG_OUTLIER",
    "FLAG_CLAMPED",
    "LIMBS",
    "REQUIRED_JOINTS",
    "ROBOT_POINTS",
    "RetargetConfig",
    "RetargetResult",
    "person_trunk_frames",
    "canonical_arrays",
    "quality_stats",
]

class Retargeter(FrameRetargeter):
    """Whole-motion retargeting: filter, resample, then the IK of :class:`FrameRetargeter`
    frame by frame (see the module docstring). Arguments (``config``, ``robot``) and errors
    are those of :class:`~mimetic_robot.retarget_ik.FrameRetargeter`.
    """

    def retarget_arrays(
        self,
        positions: np.ndarray,
        valid: np.ndarray | None,
        dt: float,
        *,
        rate: float | None = None,
        labels: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        """Filter and retarget (T, 12, 3) positions of :data:`REQUIRED_JOINTS`.

        Args:
            positions: joint positions [m] (NaN = missing), source world, z up.
            valid: (T, 12) bool or None.
            dt: source frame period [s].
            rate: output rate [Hz] (default: the source rate); the filtered skeleton is
                interpolated linearly, flags and labels come from the nearest frames.
            labels: (T,) int labels carried to the output frames (or None).

        Returns:
            dict with ``q``, ``dt``, ``root_quat``, ``root_pos``, ``quality``, ``limb_error``,
            ``flags``, ``labels`` (or None), ``positions`` (filtered, output rate).
        """
        cfg = self.config
        pos = np.asarray(positions, dtype=float)
        T = pos.shape[0]
        if cfg.filter is not None:
            fr = filter_positions(
                pos,
                valid,
                dt,
                parents=REQUIRED_PARENTS,
                config=cfg.filter,
                smooth=cfg.smooth,
                trunk_pairs=TRUNK_PAIRS,
                joint_names=REQUIRED_JOINTS,
            )
            p, bridged, outlier = fr.positions, fr.bridged, fr.outlier
        else:
            ok = np.isfinite(pos).all(axis=-1)
            if valid is not None:
                ok &= np.asarray(valid, dtype=bool)
            if not ok.all():
                raise DataFormatError(
                    "missing joints need the Kalman filter (config.filter is None)",
                    field="valid",
                )
            p, bridged, outlier = pos, np.zeros((T, 12), bool), np.zeros((T, 12), bool)
        fb = bridged.any(axis=1) * FLAG_BRIDGED | outlier.any(axis=1) * FLAG_OUTLIER
        lab = None if labels is None else np.asarray(labels, dtype=np.int64)
        out_dt = float(dt)
        if rate is not None and abs(1.0 / rate - dt) > 1e-12:
            out_dt = 1.0 / float(rate)
            n_new = int(math.floor((T - 1) * dt / out_dt + 1e-9)) + 1
            u = np.arange(n_new) * (out_dt / dt)
            i0 = np.clip(np.floor(u).astype(int), 0, T - 1)
            i1 = np.minimum(i0 + 1, T - 1)
            w = (u - i0)[:, None, None]
            p = p[i0] + w * (p[i1] - p[i0])
            near = np.clip(np.rint(u).astype(int), 0, T - 1)
            fb = fb[near]
            lab = None if lab is None else lab[near]
        R = person_trunk_frames(p)
        dirs = limb_directions(p, R)
        feet = flat_foot_targets(R)
        n = p.shape[0]
        q = np.empty((n, len(self.joint_names)))
        err = np.empty((n, 8))
        flags = fb.astype(np.int64)
        self.reset()
        for t in range(n):
            q[t], err[t], clamped = self.solve_frame(dirs[t], feet[t])
            if clamped:
                flags[t] |= FLAG_CLAMPED
        # root: trunk orientation, mid-hips scaled to the robot's size
        J = JOINT_INDEX
        thigh = np.linalg.norm(p[:, J["l_knee"]] - p[:, J["l_hip"]], axis=-1)
        shank = np.linalg.norm(p[:, J["l_ankle"]] - p[:, J["l_knee"]], axis=-1)
        thigh_r = np.linalg.norm(p[:, J["r_knee"]] - p[:, J["r_hip"]], axis=-1)
        shank_r = np.linalg.norm(p[:, J["r_ankle"]] - p[:, J["r_knee"]], axis=-1)
        person_leg = float(np.median(0.5 * (thigh + shank + thigh_r + shank_r)))
        s = self.leg_length / person_leg if person_leg > EPS else 1.0
        mid_hips = 0.5 * (p[:, J["l_hip"]] + p[:, J["r_hip"]])
        root_pos = s * mid_hips + np.einsum("tij,j->ti", R, self.trunk_from_hips)
        return {
            "q": q,
            "dt": out_dt,
            "root_quat": matrix_to_quat_wxyz(R),
            "root_pos": root_pos,
            "quality": err.mean(axis=1),
            "limb_error": err,
            "flags": flags,
            "labels": lab,
            "positions": p,
            "scale": np.float64(s),
        }

    def retarget(self, motion: SkeletonMotion, *, rate: float | None = None) -> RetargetResult:
        """Retarget a :class:`~mimetic.mocap.skeleton.SkeletonMotion` (one person).

        Args:
            motion: the person's motion (any format the mocap loaders produce).
            rate: output rate [Hz] (default: the motion's fps).

        Returns:
            :class:`RetargetResult` with labels carried over (-1 where unlabelled).
        """
        pos, valid = canonical_arrays(motion)
        if not (valid & np.isfinite(pos).all(axis=-1)).any():
            raise DataFormatError(
                f"no joint is measured in any of the {motion.n_frames} frames (the recording "
                "holds no skeleton); nothing to retarget",
                path=motion.source or None, field="valid",
            )  # fmt: skip
        try:
            out = self.retarget_arrays(pos, valid, motion.dt, rate=rate, labels=motion.labels)
        except DataFormatError as exc:
            if exc.path is not None or not motion.source:
                raise
            raise DataFormatError(exc.detail, path=motion.source, line=exc.line,
                                  field=exc.field) from None  # fmt: skip
        n = out["q"].shape[0]
        labels = out["labels"]
        labels = np.full(n, -1, dtype=np.int64) if labels is None else labels
        meta: dict[str, object] = {
            "format_version": 1,
            "source": str(motion.source),
            "subject": motion.subject,
            "person": motion.person,
            "source_fps": float(motion.fps),
            "scale": float(out["scale"]),
            "quality_median": float(np.median(out["quality"])),
            "quality_p95": float(np.percentile(out["quality"], 95)),
        }
        return RetargetResult(
            q=out["q"], dt=float(out["dt"]), root_quat=out["root_quat"], root_pos=out["root_pos"],
            quality=out["quality"], limb_error=out["limb_error"], flags=out["flags"],
            labels=labels, label_names=dict(motion.label_names or {}),
            joint_names=self.joint_names, meta=meta, positions=out["positions"],
        )  # fmt: skip

    def retarget_pair(
        self, pair: object, *, rate: float | None = None
    ) -> tuple[RetargetResult, RetargetResult]:
        """Retarget both persons of a :class:`mimetic.mocap.pairs.InteractionPair`.

        Returns:
            (actor, reactor) results; ``meta`` gains ``role`` and ``pair_id``. Both keep the
            source world, so their ``root_pos`` / ``root_quat`` give the two persons' relative
            placement (each scaled by its own robot/person leg-length ratio).
        """
        out = []
        for role in ("actor", "reactor"):
            res = self.retarget(getattr(pair, role), rate=rate)
            res.meta.update({"role": role, "pair_id": getattr(pair, "pair_id", None)})
            out.append(res)
        return out[0], out[1]


class OnlineRetargeter:
    """Causal per-frame retargeting for a live stream: forward Kalman filter + warm-started IK.

    Args:
        dt: frame period [s] of the stream.
        config: retargeting parameters (its ``filter`` is used forward-only).
        retargeter: an existing :class:`Retargeter` to share (default: a new one).
        scale: body-size factor for the filter noise levels (default 1 = nominal body; or
            estimate it from the first frames with :func:`mimetic_robot.filtering.body_scale`).
    """

    def __init__(
        self,
        dt: float,
        *,
        config: RetargetConfig | None = None,
        retargeter: Retargeter | None = None,
        scale: float = 1.0,
    ) -> None:
        self.retargeter = retargeter or Retargeter(config)
        cfg = self.retargeter.config
        self.filter = (
            None
            if cfg.filter is None
            else OnlineSkeletonFilter(
                12, dt, parents=REQUIRED_PARENTS, config=cfg.filter, scale=scale
            )
        )
        self.retargeter.reset()
        self._last: np.ndarray | None = None

    @staticmethod
    def scale_from(
        positions: np.ndarray, valid: np.ndarray | None = None, nominal_trunk: float = 0.5
    ) -> float:
        """Body-size factor from a few frames (T, 12, 3) of :data:`REQUIRED_JOINTS`."""
        pos = np.asarray(positions, dtype=float)
        ok = np.isfinite(pos).all(axis=-1) if valid is None else np.asarray(valid, bool)
        return body_scale(pos, ok, TRUNK_PAIRS, nominal_trunk)

    def step(
        self, positions: np.ndarray, valid: np.ndarray | None = None
    ) -> tuple[np.ndarray, float, int]:
        """Retarget one frame.

        Args:
            positions: (12, 3) positions [m] of :data:`REQUIRED_JOINTS` (NaN = missing).
            valid: (12,) bool or None.

        Returns:
            (q (20,) [rad], quality ``1 - cos`` mean, flags). Until every joint has been seen
            once the last (or zero) pose is returned with :data:`FLAG_BRIDGED`.
        """
        flags = 0
        if self.filter is not None:
            p, bridged, outlier = self.filter.step(positions, valid)
            flags |= FLAG_BRIDGED * bool(bridged.any()) | FLAG_OUTLIER * bool(outlier.any())
        else:
            p = np.asarray(positions, dtype=float)
        if not np.isfinite(p).all():
            q = self._last if self._last is not None else np.zeros(len(robot_model.JOINT_NAMES))
            return q.copy(), float("nan"), flags | FLAG_BRIDGED
        R = person_trunk_frames(p[None])
        dirs = limb_directions(p[None], R)[0]
        foot = flat_foot_targets(R)[0]
        q, err, clamped = self.retargeter.solve_frame(dirs, foot)
        self._last = q
        return q, float(err.mean()), flags | FLAG_CLAMPED * clamped
