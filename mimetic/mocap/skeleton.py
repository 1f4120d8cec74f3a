"""The common in-memory type of every motion-capture loader: :class:`SkeletonMotion`.

Conventions (shared by all loaders in :mod:`mimetic.mocap`):

- World frame: right-handed, **z up**, metres. Y-up sources are turned into z-up by the one
  proper rotation :func:`yup_to_zup`, ``(x, y, z) -> (z, x, y)``, so a source whose person faces
  +z (the usual BVH convention) faces +x afterwards, like the robot. Loaders never rotate data
  about the vertical axis per clip; what each loader does is written in its docstring.
- ``positions[t, j]`` is the world position [m] of joint ``j`` at frame ``t``. Where
  ``valid[t, j]`` is False (joint missing, reported as zero or NaN by the tracker) the position
  is NaN.
- ``rotations[t, j]`` is the *local* rotation (relative to the parent joint frame; for a root,
  relative to the world frame) as a unit quaternion ``(w, x, y, z)`` with ``w >= 0``, or
  ``rotations is None`` for point-cloud sources (Kinect); :mod:`mimetic.mocap.rotations`
  computes with them.
- ``parents[j]`` is the index of the parent joint, ``-1`` for a root (a forest, no cycles;
  BVH keeps parents before children, Kinect keeps the source's joint order). ``None`` if the
  source has no kinematic tree.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from mimetic.errors import DataFormatError
from mimetic.mocap.canonical import (
    CANONICAL_JOINTS,
    CANONICAL_MAPS,
    CANONICAL_PARENTS,
    detect_format,
)
from mimetic.mocap.rotations import quat_slerp

#: The proper rotation taking Y-up source coordinates to the z-up world: (x, y, z) -> (z, x, y).
YUP_TO_ZUP: np.ndarray = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def yup_to_zup(p: np.ndarray) -> np.ndarray:
    """Rotate Y-up points ``(..., 3)`` into the z-up world: ``(x, y, z) -> (z, x, y)``.

    A cyclic permutation (rotation by 120 deg about (1, 1, 1)), so handedness is kept and a
    person facing +z in the source faces +x in the world.
    """
    p = np.asarray(p, dtype=float)
    return p[..., [2, 0, 1]]


@dataclass(frozen=True, eq=False)
class SkeletonMotion:
    """A recorded motion of one person's skeleton.

    Attributes:
        joint_names: joint names, length J.
        positions: (T, J, 3) world positions [m], right-handed z-up; NaN where not ``valid``.
        rotations: (T, J, 4) local rotations as unit quaternions (w, x, y, z), or None.
        parents: parent index per joint (-1 for a root), or None for a point cloud.
        fps: frame rate [frames/s], > 0.
        valid: (T, J) bool, False where the joint is missing in the source.
        labels: (T,) int per-frame class labels, or None.
        label_names: label -> name, or None.
        subject: identifier of the recorded person (unique within a dataset), or None.
        source: the file the motion was read from (or a description).
        person: which person of a multi-person recording (1-based), or None.

    Compared by identity (``eq=False``): arrays have no single truth value.
    """

    joint_names: tuple[str, ...]
    positions: np.ndarray
    rotations: np.ndarray | None = None
    parents: tuple[int, ...] | None = None
    fps: float = 30.0
    valid: np.ndarray | None = field(default=None)
    labels: np.ndarray | None = None
    label_names: dict[int, str] | None = None
    subject: str | None = None
    source: str = ""
    person: int | None = None

    # -- validation ---------------------------------------------------------------------------
    def __post_init__(self) -> None:
        src = self.source or None

        def bad(msg: str, fld: str) -> DataFormatError:
            return DataFormatError(msg, path=src, field=fld)

        names = tuple(str(n) for n in self.joint_names)
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise bad(f"duplicate joint names {dup}", "joint_names")
        object.__setattr__(self, "joint_names", names)
        n_j = len(names)
        pos = np.asarray(self.positions, dtype=float)
        if pos.ndim != 3 or pos.shape[1:] != (n_j, 3):
            raise bad(f"positions must have shape (T, {n_j}, 3), got {pos.shape}", "positions")
        n_t = pos.shape[0]
        if n_t < 1:
            raise bad("motion has no frames (T = 0); expected at least one", "positions")
        if self.valid is None:
            valid = np.all(np.isfinite(pos), axis=-1)
        else:
            valid = np.asarray(self.valid)
            if valid.shape != (n_t, n_j):
                raise bad(f"valid must have shape ({n_t}, {n_j}), got {valid.shape}", "valid")
            valid = valid.astype(bool)
        if not np.all(np.isfinite(pos[valid])):
            raise bad("positions must be finite where valid is True", "positions")
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "valid", valid)
        if self.rotations is not None:
            rot = np.asarray(self.rotations, dtype=float)
            if rot.shape != (n_t, n_j, 4):
                raise bad(f"rotations must have shape ({n_t}, {n_j}, 4), got {rot.shape}",
                          "rotations")
            if not np.all(np.isfinite(rot)):
                raise bad("rotations must be finite", "rotations")
            object.__setattr__(self, "rotations", rot)
        if self.parents is not None:
            par = tuple(int(p) for p in self.parents)
            if len(par) != n_j:
                raise bad(f"parents must have {n_j} entries, got {len(par)}", "parents")
            for j, p in enumerate(par):
                if not -1 <= p < n_j or p == j:
                    raise bad(f"parent of joint {j} ({names[j]!r}) is {p}; expected -1 or "
                              f"another joint index in 0..{n_j - 1}", "parents")
            for j in range(n_j):  # every chain must reach a root: no cycles
                k, steps = j, 0
                while k >= 0 and steps <= n_j:
                    k, steps = par[k], steps + 1
                if k >= 0:
                    raise bad(f"parents contain a cycle through joint {names[j]!r}", "parents")
            object.__setattr__(self, "parents", par)
        fps = float(self.fps)
        if not np.isfinite(fps) or fps <= 0.0:
            raise bad(f"fps must be finite and > 0, got {self.fps!r}", "fps")
        object.__setattr__(self, "fps", fps)
        if self.labels is not None:
            lab = np.asarray(self.labels)
            if lab.shape != (n_t,):
                raise bad(f"labels must have shape ({n_t},), got {lab.shape}", "labels")
            if lab.size and not np.issubdtype(lab.dtype, np.integer):
                if not np.all(np.isfinite(lab)) or np.any(lab != np.round(lab)):
                    raise bad("labels must be integers", "labels")
            object.__setattr__(self, "labels", lab.astype(np.int64))
        if self.label_names is not None:
            object.__setattr__(self, "label_names",
                               {int(k): str(v) for k, v in dict(self.label_names).items()})
        if self.person is not None:
            object.__setattr__(self, "person", int(self.person))

    # -- basic properties ---------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.positions.shape[0])

    @property
    def n_joints(self) -> int:
        """Number of joints J."""
        return len(self.joint_names)

    @property
    def dt(self) -> float:
        """Frame period [s]."""
        return 1.0 / self.fps

    @property
    def duration(self) -> float:
        """Time from the first to the last frame [s]."""
        return (self.n_frames - 1) / self.fps

    def label_name(self, label: int) -> str:
        """Name of a label (``str(label)`` when there is no name for it)."""
        if self.label_names and int(label) in self.label_names:
            return self.label_names[int(label)]
        return str(int(label))

    # -- access -------------------------------------------------------------------------------
    def joint_index(self, name: str) -> int:
        """Index of joint ``name``; :class:`DataFormatError` listing the valid names if unknown."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise DataFormatError(
                f"unknown joint {name!r}; valid names: {', '.join(self.joint_names)}",
                path=self.source or None,
                field="joint_names",
            ) from None

    def joint(self, name: str) -> np.ndarray:
        """World positions ``(T, 3)`` [m] of joint ``name`` (NaN where invalid)."""
        return self.positions[:, self.joint_index(name)]

    def segments(
        self, *, min_length: int = 1, skip: Iterable[int] = ()
    ) -> list[tuple[int, int, int]]:
        """Contiguous runs of equal per-frame label, as ``(label, start, stop)`` (stop exclusive).

        Args:
            min_length: drop runs shorter than this many frames.
            skip: labels to leave out (e.g. ``(0,)`` for PRECOG's "none").
        """
        if self.labels is None:
            raise DataFormatError("motion has no per-frame labels", path=self.source or None,
                                  field="labels")
        skip_set = {int(s) for s in skip}
        lab = self.labels
        edges = np.flatnonzero(np.diff(lab)) + 1
        starts = np.concatenate([[0], edges])
        stops = np.concatenate([edges, [lab.size]])
        out = []
        for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
            label = int(lab[a])
            if b - a >= min_length and label not in skip_set:
                out.append((label, a, b))
        return out

    def split(
        self, *, min_length: int = 1, skip: Iterable[int] = ()
    ) -> list[SkeletonMotion]:
        """The labelled runs of :meth:`segments` as separate motions (same arguments)."""
        return [self.slice(a, b) for _, a, b in self.segments(min_length=min_length, skip=skip)]

    @property
    def valid_fraction(self) -> float:
        """Fraction of (frame, joint) entries that are valid."""
        return float(self.valid.mean())

    def slice(self, start: int | None, stop: int | None) -> SkeletonMotion:
        """Frames ``start:stop`` (Python slice semantics) as a new motion; must be non-empty."""
        idx = range(self.n_frames)[slice(start, stop)]
        if len(idx) == 0:
            raise DataFormatError(
                f"slice {start}:{stop} of a {self.n_frames}-frame motion is empty",
                path=self.source or None,
            )
        s = slice(idx.start, idx.stop)
        return replace(
            self,
            positions=self.positions[s],
            rotations=None if self.rotations is None else self.rotations[s],
            valid=self.valid[s],
            labels=None if self.labels is None else self.labels[s],
        )

    def resample(self, fps: float) -> SkeletonMotion:
        """Resample to ``fps`` [frames/s] over the same time span.

        New frame k is at time ``k / fps`` for ``k * (1/fps) <= duration``. Positions are
        interpolated linearly, rotations by slerp, labels take the nearest source frame, and a
        joint is valid only if both neighbouring source frames are valid.
        """
        fps = float(fps)
        if not np.isfinite(fps) or fps <= 0.0:
            raise DataFormatError(f"fps must be finite and > 0, got {fps!r}",
                                  path=self.source or None, field="fps")
        n_new = int(np.floor(self.duration * fps + 1e-9)) + 1
        u = np.arange(n_new) * (self.fps / fps)  # fractional source frame index
        i0 = np.clip(np.floor(u).astype(int), 0, self.n_frames - 1)
        i1 = np.minimum(i0 + 1, self.n_frames - 1)
        w = (u - i0).clip(0.0, 1.0)
        p0, p1 = self.positions[i0], self.positions[i1]
        pos = p0 + w[:, None, None] * (p1 - p0)
        exact = w < 1e-12
        valid = self.valid[i0] & (self.valid[i1] | exact[:, None])
        pos = np.where(exact[:, None, None], p0, pos)
        pos[~valid] = np.nan
        rot = None
        if self.rotations is not None:
            wr = np.broadcast_to(w[:, None], (n_new, self.n_joints))
            rot = quat_slerp(self.rotations[i0], self.rotations[i1], wr)
        labels = None
        if self.labels is not None:
            labels = self.labels[np.clip(np.rint(u).astype(int), 0, self.n_frames - 1)]
        return replace(self, positions=pos, rotations=rot, valid=valid, labels=labels, fps=fps)

    # -- canonical joints ---------------------------------------------------------------------
    def canonical_joints(self, mapping: Mapping[str, str] | None = None) -> dict[str, str]:
        """Map canonical joint names (:data:`CANONICAL_JOINTS` order) to this motion's joints.

        Args:
            mapping: canonical -> source name; default: the :data:`CANONICAL_MAPS` entry that
                best covers this motion's joint names. Joints the source lacks are omitted.
        """
        if mapping is None:
            key = detect_format(self.joint_names)
            mapping = CANONICAL_MAPS[key] if key is not None else {}
        unknown = [c for c in mapping if c not in CANONICAL_JOINTS]
        if unknown:
            raise DataFormatError(
                f"unknown canonical joints {unknown}; valid: {', '.join(CANONICAL_JOINTS)}",
                field="mapping",
            )
        names = set(self.joint_names)
        return {c: mapping[c] for c in CANONICAL_JOINTS if c in mapping and mapping[c] in names}

    def to_canonical(self, mapping: Mapping[str, str] | None = None) -> SkeletonMotion:
        """A point-cloud motion holding only the canonical joints (renamed), in canonical order.

        Rotations are dropped (they are relative to the source tree); parents follow
        :data:`CANONICAL_PARENTS` where the parent exists, else the nearest present ancestor.
        """
        cmap = self.canonical_joints(mapping)
        if not cmap:
            raise DataFormatError(
                "no canonical joint found among " + ", ".join(self.joint_names),
                path=self.source or None, field="joint_names",
            )
        canon = [c for c in CANONICAL_JOINTS if c in cmap]
        # parents must precede children: order by depth in the canonical tree
        def depth(c: str) -> int:
            d, p = 0, CANONICAL_PARENTS[c]
            while p is not None:
                d, p = d + 1, CANONICAL_PARENTS[p]
            return d

        canon.sort(key=lambda c: (depth(c), CANONICAL_JOINTS.index(c)))
        idx = [self.joint_index(cmap[c]) for c in canon]
        parents = []
        for c in canon:
            p = CANONICAL_PARENTS[c]
            while p is not None and p not in cmap:
                p = CANONICAL_PARENTS[p]
            parents.append(-1 if p is None else canon.index(p))
        return replace(
            self,
            joint_names=tuple(canon),
            positions=self.positions[:, idx],
            rotations=None,
            parents=tuple(parents),
            valid=self.valid[:, idx],
        )

    # -- derived quantities -------------------------------------------------------------------
    def bone_lengths(self) -> np.ndarray:
        """(T, J) distance [m] of each joint to its parent (NaN for roots or invalid joints)."""
        if self.parents is None:
            raise DataFormatError("motion has no kinematic tree (parents is None)",
                                  path=self.source or None, field="parents")
        par = np.asarray(self.parents)
        out = np.full((self.n_frames, self.n_joints), np.nan)
        has = par >= 0
        d = self.positions[:, has] - self.positions[:, par[has]]
        out[:, has] = np.linalg.norm(d, axis=-1)
        return out

    def heights(self) -> np.ndarray:
        """(T,) vertical extent [m] of the valid joints per frame (NaN if none valid)."""
        z = np.where(self.valid, self.positions[..., 2], np.nan)
        with np.errstate(all="ignore"):
            ok = self.valid.any(axis=1)
            out = np.full(self.n_frames, np.nan)
            out[ok] = np.nanmax(z[ok], axis=1) - np.nanmin(z[ok], axis=1)
        return out
