"""Self-contact metric over every pair of robot bodies, apart from what physics and QP see.

The simulated robot's geoms collide with the floor but with each other only through the
explicit ``<contact><pair>`` list of ``humanoid.xml`` (the same pairs the QP guards), so MuJoCo's
own contact list cannot show a fist going through a shank. :class:`SelfContactMonitor` therefore
keeps a second, metric-only MuJoCo model of the robot alone (no floor), compiled from the same
MJCF with the explicit pairs removed and every collision geom set to ``contype=conaffinity=1``:
MuJoCo then tests every geom pair of two *different* bodies except a body and its parent
(MuJoCo's parent filter, on by default), with its broadphase. The physics model is untouched.

Why this way (speed): one check is ``mj_kinematics`` + ``mj_collision`` of 15 primitive geoms on
the monitor's own data, about 5-10 us, called once per WBC tick (100 Hz by default, i.e. every
10th physics step): a few percent of the loop. Per-pair ``mj_geomDistance`` calls (about 90 pairs)
would cost Python overhead per pair; checking every physics step would multiply the cost by the
substep count. Between two samples a contact of less than one WBC period can be missed; the
``tolerance`` (a pair closer than it counts as touching) makes a grazing pass that starts or
ends between samples more likely to be seen. Unlisted pairs have no physical contact, so their
penetration lasts as long as the limbs overlap (tens of ms at the robot's joint speeds).

A contact is a geom pair whose signed distance is below ``tolerance`` [m] (negative:
penetration). Per sample, :meth:`check` returns the number of such pairs and accumulates, per
pair name ``"geomA|geomB"`` (sorted), the number of samples it was seen in.
"""

from __future__ import annotations

import mujoco
import numpy as np
from mimetic_robot import model as robot_model

from mimetic.errors import ModelFileError


def all_pairs_model(tolerance: float) -> mujoco.MjModel:
    """The metric-only model: the robot alone, every collision geom against every other
    (parent-child and same-body pairs excluded by MuJoCo), contact margin ``tolerance`` [m]."""
    spec = mujoco.MjSpec.from_file(str(robot_model.MJCF_PATH))
    for p in list(spec.pairs):
        spec.delete(p)
    for g in spec.geoms:
        if g.contype or g.conaffinity:
            g.contype = 1
            g.conaffinity = 1
            g.margin = float(tolerance)
            g.gap = 0.0
    try:
        return spec.compile()
    except ValueError as exc:  # pragma: no cover - the MJCF compiles for physics already
        raise ModelFileError(f"cannot compile the self-contact model: {exc}",
                             path=str(robot_model.MJCF_PATH)) from exc


class SelfContactMonitor:
    """Counts robot-robot contacts of any two non-adjacent bodies from the physics ``qpos``.

    Args:
        physics: the simulation model (its joints are mapped to the monitor's by name).
        tolerance: a geom pair closer than this [m] counts as a contact (0: penetration only).
    """

    def __init__(self, physics: mujoco.MjModel, tolerance: float) -> None:
        self.tolerance = float(tolerance)
        self.m = all_pairs_model(self.tolerance)
        self.d = mujoco.MjData(self.m)
        obj = mujoco.mjtObj
        src, dst = [], []
        for j in range(self.m.njnt):
            name = mujoco.mj_id2name(self.m, obj.mjOBJ_JOINT, j)
            jp = mujoco.mj_name2id(physics, obj.mjOBJ_JOINT, name)
            if jp < 0:
                raise ModelFileError(f"joint {name!r} of the robot is not in the physics model",
                                     path=str(robot_model.MJCF_PATH))
            width = 7 if self.m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE else 1
            a, b = int(self.m.jnt_qposadr[j]), int(physics.jnt_qposadr[jp])
            dst.extend(range(a, a + width))
            src.extend(range(b, b + width))
        # identity layout (scene.xml only adds world geoms): a slice copy instead of fancy
        # indexing
        self._same = src == dst == list(range(self.m.nq))
        self._src = np.array(src)
        self._dst = np.array(dst)
        names = [mujoco.mj_id2name(self.m, obj.mjOBJ_GEOM, g) or f"geom{g}"
                 for g in range(self.m.ngeom)]
        self._names = names
        self._keys: dict[tuple[int, int], str] = {}
        self.pairs: dict[str, int] = {}
        self.contacts = 0  # sum over samples of the pairs in contact
        self.samples_with_contact = 0
        self.samples = 0

    def reset(self) -> None:
        """Forget the counts."""
        self.pairs = {}
        self.contacts = self.samples_with_contact = self.samples = 0

    def _key(self, g1: int, g2: int) -> str:
        k = self._keys.get((g1, g2))
        if k is None:
            a, b = sorted((self._names[g1], self._names[g2]))
            k = self._keys[(g1, g2)] = f"{a}|{b}"
        return k

    def _pose(self, qpos: np.ndarray) -> mujoco.MjData:
        """The metric model placed at the physics configuration ``qpos`` (kinematics only)."""
        d = self.d
        if self._same:
            d.qpos[:] = qpos[:self.m.nq]
        else:
            d.qpos[self._dst] = qpos[self._src]
        mujoco.mj_kinematics(self.m, d)
        return d

    def check(self, qpos: np.ndarray) -> int:
        """Pairs in contact at the physics configuration ``qpos``; counts accumulated."""
        d = self._pose(qpos)
        mujoco.mj_collision(self.m, d)
        self.samples += 1
        n = d.ncon
        if n == 0:
            return 0
        con = d.contact
        geom = con.geom[:n].tolist()
        dist = con.dist[:n].tolist()
        seen = set()
        for (g1, g2), dd in zip(geom, dist, strict=True):
            if dd < self.tolerance or (self.tolerance == 0.0 and dd <= 0.0):
                seen.add(self._key(g1, g2))
        for k in seen:
            self.pairs[k] = self.pairs.get(k, 0) + 1
        if seen:
            self.contacts += len(seen)
            self.samples_with_contact += 1
        return len(seen)

    def pair_distance(self, qpos: np.ndarray, geom_a: str, geom_b: str) -> float:
        """Signed distance [m] between two named geoms at ``qpos`` (diagnostics, tests)."""
        d = self._pose(qpos)
        obj = mujoco.mjtObj.mjOBJ_GEOM
        ga = mujoco.mj_name2id(self.m, obj, geom_a)
        gb = mujoco.mj_name2id(self.m, obj, geom_b)
        if ga < 0 or gb < 0:
            raise ValueError(f"unknown geom {geom_a!r} or {geom_b!r}")
        return float(mujoco.mj_geomDistance(self.m, d, ga, gb, 1.0, None))
