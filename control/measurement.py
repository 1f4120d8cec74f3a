"""Reading the measured robot state from MuJoCo (what a real robot's sensors would give).

:class:`MujocoSensors` precomputes every index once (joint qpos addresses, actuator ids, body
and geom ids) and fills a :class:`Measurement` each control tick: trunk pose (the IMU + base
estimate), joint encoders, whole-body CoM and its velocity, foot contact forces and the centre
of pressure (robot-floor contact forces, vectorised over the contact list). Nothing here
allocates beyond a few small arrays per tick. Robot self-contacts are not measured here (see
:mod:`mimetic_control.self_contact`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np
from mimetic_robot import model as robot_model


@dataclass
class Measurement:
    """Measured state at one control tick (world frame, SI units)."""

    t: float = 0.0                                                   # s
    base_pos: np.ndarray = field(default_factory=lambda: np.zeros(3))  # m
    base_quat: np.ndarray = field(default_factory=lambda: np.array([1.0, 0, 0, 0]))  # wxyz
    base_rot: np.ndarray = field(default_factory=lambda: np.eye(3))
    q: np.ndarray = field(default_factory=lambda: np.zeros(robot_model.N_JOINTS))  # rad
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))      # m
    com_vel: np.ndarray = field(default_factory=lambda: np.zeros(3))  # m/s
    cop: np.ndarray = field(default_factory=lambda: np.zeros(2))      # m (nan: no contact)
    foot_force: dict[str, float] = field(default_factory=dict)       # N (normal, per side)
    foot_pos: dict[str, np.ndarray] = field(default_factory=dict)     # m (foot frame origin)
    foot_rot: dict[str, np.ndarray] = field(default_factory=dict)
    tilt: float = 0.0  # rad, angle between trunk z axis and world z
    #: set by :meth:`MujocoSensors.read` (its sources were checked); None: check the fields
    checked_finite: bool | None = None

    def finite(self) -> bool:
        """True if every numeric field is finite (cop may be NaN when airborne). After
        :meth:`MujocoSensors.read` the answer is the one it computed; whoever modifies the
        fields afterwards sets :attr:`checked_finite` to None."""
        if self.checked_finite is not None:
            return self.checked_finite
        # a sum is finite only if every term is (NaN and inf propagate; no overflow at robot
        # scale)
        return math.isfinite(float(self.base_pos.sum()) + float(self.base_quat.sum())
                             + float(self.q.sum()) + float(self.com.sum())
                             + float(self.com_vel.sum()))


class MujocoSensors:
    """Index cache + readers for one MuJoCo model."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.m = model
        self.qpos_idx = robot_model.mujoco_qpos_indices(model)
        self.qvel_idx = robot_model.mujoco_qvel_indices(model)
        self.act_idx = robot_model.actuator_indices(model)
        obj = mujoco.mjtObj
        self.root_body = mujoco.mj_name2id(model, obj.mjOBJ_BODY, robot_model.TRUNK_FRAME)
        self.root_qpos = int(model.jnt_qposadr[mujoco.mj_name2id(model, obj.mjOBJ_JOINT,
                                                                   robot_model.ROOT_JOINT)])
        self.foot_body = {s: mujoco.mj_name2id(model, obj.mjOBJ_BODY, f)
                          for s, f in robot_model.FOOT_FRAMES.items()}
        self._feet = (self.foot_body["left"], self.foot_body["right"])
        self._feet_idx = np.array(self._feet)
        self._rot_bodies = np.array([self.root_body, *self._feet])
        qi = self.qpos_idx
        contiguous = bool(np.array_equal(qi, np.arange(qi[0], qi[0] + len(qi))))
        self._q_slice = slice(int(qi[0]), int(qi[0]) + len(qi)) if contiguous else None
        self.robot_geom = model.geom_bodyid != 0
        # geoms of each foot (the sole) for contact forces
        self.foot_geoms = {s: set(np.flatnonzero(model.geom_bodyid == b).tolist())
                           for s, b in self.foot_body.items()}
        # per geom: 0 = left foot, 1 = right foot, -1 = other; on the world body
        self.geom_side = np.full(model.ngeom, -1, dtype=np.int8)
        for i, sd in enumerate(("left", "right")):
            self.geom_side[sorted(self.foot_geoms[sd])] = i
        self.world_geom = model.geom_bodyid == 0
        self.elliptic = model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
        self._side1 = (self.geom_side + 1).astype(np.intp)  # 0 other, 1 left, 2 right
        # fast path of the contact forces: pyramidal cones, condim 3 everywhere, the world's
        # only geom is geom 0 (the floor)
        self._fast = (not self.elliptic and bool((model.geom_condim == 3).all())
                      and bool((model.pair_dim == 3).all())
                      and np.flatnonzero(self.world_geom).tolist() == [0])
        self.lower, self.upper = robot_model.joint_limits()
        self.torque_limit = robot_model.torque_limits()
        self._prev_com: tuple[float, float, float] | None = None
        self._vel_alpha = 1.0

    def set_velocity_filter(self, cutoff_hz: float, dt: float) -> None:
        """First-order low-pass on the finite-difference CoM velocity (cutoff [Hz], dt [s])."""
        tau = 1.0 / (2 * np.pi * cutoff_hz)
        self._vel_alpha = dt / (tau + dt)
        self._dt = dt

    def reset_filters(self) -> None:
        """Forget the CoM history (after a reset of the simulation)."""
        self._prev_com = None

    def read(self, d: mujoco.MjData, out: Measurement) -> Measurement:
        """Fill ``out`` from ``d`` (after mj_step / mj_forward) and return it.

        Every field gets a fresh array (a caller may keep or modify the previous ones; the
        trunk and feet rotations are views of one fresh array, as are the feet positions).
        Few numpy calls (each costs about a microsecond, more right after a physics step):
        the three rotations and the two foot positions are gathered in one indexing each, the
        CoM velocity filter runs on plain floats (the same IEEE operations, the same values)."""
        out.t = float(d.time)
        qpos = d.qpos
        r = self.root_qpos
        out.base_pos = qpos[r:r + 3].copy()
        out.base_quat = qpos[r + 3:r + 7].copy()
        rots = d.xmat[self._rot_bodies].reshape(3, 3, 3)  # trunk, left foot, right foot
        rot = rots[0]
        out.base_rot = rot
        out.tilt = math.acos(min(max(float(rot[2, 2]), -1.0), 1.0))
        q_sl = self._q_slice
        out.q = qpos[q_sl].copy() if q_sl is not None else qpos[self.qpos_idx]
        com = d.subtree_com[self.root_body].copy()
        cx, cy, cz = com.tolist()
        prev = self._prev_com
        vx, vy, vz = out.com_vel.tolist()  # the last estimate (the filter's state)
        if prev is None or not math.isfinite(vx + vy + vz):
            vx = vy = vz = 0.0
        else:
            # v + alpha * ((c - p) / dt - v), per axis: the IEEE operations numpy does
            al, dt = self._vel_alpha, self._dt
            vx = vx + al * ((cx - prev[0]) / dt - vx)
            vy = vy + al * ((cy - prev[1]) / dt - vy)
            vz = vz + al * ((cz - prev[2]) / dt - vz)
        out.com_vel = np.array((vx, vy, vz))
        self._prev_com = (cx, cy, cz)
        out.com = com
        out.checked_finite = math.isfinite(float(qpos.sum()) + (cx + cy + cz) + (vx + vy + vz))
        self._contact_forces(d, out)
        fp = d.xpos[self._feet_idx]
        out.foot_pos = {"left": fp[0], "right": fp[1]}
        out.foot_rot = {"left": rots[1], "right": rots[2]}
        return out

    def _contact_forces(self, d: mujoco.MjData, out: Measurement) -> None:
        """Foot normal forces and the CoP from the robot-floor contacts.

        The normal force of a contact is what mj_contactForce computes: the sum of its pyramid
        edges' forces (pyramidal cone), or the first component (elliptic cone, condim 1)."""
        n = d.ncon
        if n == 0:
            out.foot_force = {"left": 0.0, "right": 0.0}
            out.cop = np.full(2, np.nan)
            return
        con = d.contact
        g = con.geom[:n]
        adr = con.efc_address[:n]
        a0 = int(adr[0])
        if self._fast and a0 >= 0 and int(adr[-1]) == a0 + 4 * (n - 1) and not g[:, 0].any():
            # the usual case: every contact foot/robot geom vs the floor (geom 0), pyramidal
            # condim 3 (4 edges each), all in the constraint set, consecutive rows
            fn = d.efc_force[a0:a0 + 4 * n].reshape(n, 4).sum(axis=1)
            side = self._side1[g[:, 1]]
        else:
            fn, side = self._general_forces(d, n)
        by_side = np.bincount(side, weights=fn, minlength=3)  # other, left, right
        out.foot_force = {"left": float(by_side[1]), "right": float(by_side[2])}
        fz = float(by_side.sum())
        if fz > 1e-6:
            out.cop = fn @ con.pos[:n, :2] / fz
        else:
            out.cop = np.full(2, np.nan)

    def _general_forces(self, d: mujoco.MjData, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Normal force (n,) [N] of each robot-floor contact (0 for any other contact) and
        its foot (n,) (0 other, 1 left, 2 right), for any cone and condim."""
        con = d.contact
        g = con.geom[:n]
        adr = con.efc_address[:n].tolist()
        dim = con.dim[:n].tolist()
        efc = d.efc_force
        fn = np.zeros(n)
        for i, (a, k) in enumerate(zip(adr, dim, strict=True)):
            if a >= 0:
                fn[i] = efc[a] if (self.elliptic or k == 1) else efc[a:a + 2 * (k - 1)].sum()
        ground = self.world_geom[g]
        fn = np.where((ground[:, 0] != ground[:, 1]) & (fn > 0.0), fn, 0.0)
        side = np.where(ground[:, 0], self._side1[g[:, 1]], self._side1[g[:, 0]])
        return fn, side
