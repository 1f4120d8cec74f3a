"""The mimetic 20-DOF small humanoid: names, limits, nominal pose, loaders and q mappings.

The robot is described once, in ``robot/assets/humanoid.xml`` (MJCF), which MuJoCo and placo both
load. ``robot/assets/scene.xml`` includes it and adds the floor, lights and video cameras (MuJoCo
only). This module holds the MuJoCo and placo loaders and the mappings between their ``q``
vectors and the joint vector; the names, nominal pose, limits and servo data it re-exports are
defined in :mod:`mimetic_robot.description`, the leg geometry in :mod:`mimetic_robot.leg_ik`.

Conventions (see the XML header):

- world frame z up, metres, the robot faces +x; joint vectors always in :data:`JOINT_NAMES` order.
- Every hinge axis is the parent frame's +x (roll), +y (pitch) or +z (yaw) at the zero pose, the
  same on both sides: hip/ankle/shoulder pitch < 0 swings the limb forward (flexion for the hip,
  toes up for the ankle, arm raised forward for the shoulder); knee > 0 flexes; elbow < 0 flexes;
  left hip/shoulder roll > 0 abducts, right hip/shoulder roll < 0 abducts.
- MuJoCo's free joint ``root`` stores the base quaternion w-x-y-z, placo's ``q`` stores x-y-z-w:
  ``q_placo = [x, y, z, qx, qy, qz, qw, joints...]``. Joint positions inside either vector are
  always looked up by joint NAME (:func:`mujoco_qpos_indices`, :func:`placo_q_indices`).
- Frames: bodies ``trunk`` (floating base, at the pelvis), ``left_foot`` / ``right_foot`` (at
  the centre of the sole, z up, on the floor when standing), ``left_hand`` / ``right_hand`` (fist
  centres). Sites ``left_hip_yaw``, ``right_hip_yaw``, ``head_base``, ``head_pitch``, ``camera``
  exist only because placo's HumanoidRobot measures them.

Numbers: 20 hinge DOF + free base, 4.12 kg, pelvis 0.270 m and head top 0.507 m above the floor
at STAND_POSE, sole 0.10 x 0.06 m, feet 0.112 m apart (centres). Servos (MuJoCo ``position``
actuators, ctrl = target angle [rad], ctrlrange = joint range): kp [N·m/rad] / kv [N·m·s/rad] /
torque limit [N·m] -- hip yaw 60/1.0/3, hip roll and pitch 100/1.6/5, knee 120/1.8/6, ankle
pitch 100/1.6/5, ankle roll 80/1.2/4, shoulder pitch and roll 20/0.3/2.5, shoulder yaw
12/0.2/1.5, elbow 15/0.25/2; armature 0.003-0.004 (legs), 0.0015-0.002 kg·m² (arms); speed
limits 8 rad/s (legs), 12 rad/s (arms). Physics: 1 ms, implicitfast.

Self-collision (design): robot collision geoms have ``contype=2 conaffinity=1`` and the floor
``contype=1 conaffinity=1``: every robot geom collides with the floor, no two robot geoms collide
through the bit masks. Robot-robot contacts are generated only for the explicit
``<contact><pair>`` list of the XML, which is :data:`SELF_COLLISION_PAIRS` (read from the XML), so
:func:`self_contacts` counts exactly the self-collisions of listed pairs. No listed pair touches at
:data:`STAND_POSE`. placo gets the same list as its collision pairs in :func:`load_placo`; the
whole-body QP adds :data:`QP_EXTRA_PAIRS` (arms against legs, reachable only with a raised leg),
which the physics does not collide. The closed loop's self-contact metric sees every pair of
non-adjacent bodies (:mod:`mimetic_control.self_contact`). The thigh capsules start 30 mm below
the hip pitch axis and the pelvis capsule (radius 25 mm) lies at the trunk frame's origin, so that
no thigh meets the pelvis anywhere inside the hip joint limits (closest 1.2 mm; the kicks reach a
hip pitch of -1.9 rad).
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
from mimetic_robot.description import (
    FOOT_FRAMES,
    FOOT_SOLE_SIZE,
    JOINT_NAMES,
    MJCF_PATH,
    N_JOINTS,
    ROOT_JOINT,
    SCENE_PATH,
    SELF_COLLISION_PAIRS,
    STAND_POSE,
    TRUNK_FRAME,
    actuator_indices,
    joint_ids,
    joint_limits,
    mjcf_model,
    torque_limits,
    velocity_limits,
)
from mimetic_robot.leg_ik import leg_geometry

from mimetic.errors import ModelFileError

if TYPE_CHECKING:  # heavy imports only where used
    import mujoco
    import placo

__all__ = [
    # defined in mimetic_robot.description and mimetic_robot.leg_ik, imported from here
    "FOOT_FRAMES", "FOOT_SOLE_SIZE", "JOINT_NAMES", "MJCF_PATH", "N_JOINTS", "ROOT_JOINT",
    "SCENE_PATH", "SELF_COLLISION_PAIRS", "STAND_POSE", "TRUNK_FRAME", "actuator_indices",
    "joint_limits", "torque_limits", "velocity_limits", "leg_geometry",
    # MuJoCo
    "mujoco_qpos_indices", "mujoco_qvel_indices", "make_mujoco_qpos", "joints_from_mujoco_qpos",
    "base_from_mujoco_qpos", "load_mujoco", "robot_geom_ids", "self_contacts", "stand_height",
    # placo
    "placo_q_indices", "placo_v_indices", "mujoco_qpos_to_placo_q", "placo_q_to_mujoco_qpos",
    "placo_collision_pairs", "load_placo", "QP_EXTRA_PAIRS",
]  # fmt: skip



# ---------------------------------------------------------------------------- MuJoCo
def mujoco_qpos_indices(model: mujoco.MjModel) -> np.ndarray:
    """qpos address of each joint (20,), looked up by name: ``qpos[idx] = q``."""
    return model.jnt_qposadr[joint_ids(model)].copy()


def mujoco_qvel_indices(model: mujoco.MjModel) -> np.ndarray:
    """qvel (dof) address of each joint (20,), looked up by name."""
    return model.jnt_dofadr[joint_ids(model)].copy()


def _root_qpos_adr(model: mujoco.MjModel) -> int:
    import mujoco

    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, ROOT_JOINT)
    if jid < 0:
        raise ModelFileError(f"free joint {ROOT_JOINT!r} missing", path=str(MJCF_PATH))
    return int(model.jnt_qposadr[jid])


def make_mujoco_qpos(
    model: mujoco.MjModel,
    q: np.ndarray,
    base_pos: np.ndarray | None = None,
    base_quat_wxyz: np.ndarray | None = None,
) -> np.ndarray:
    """Full MuJoCo ``qpos`` from the 20 joint angles [rad] and the trunk pose.

    ``base_pos`` [m] defaults to standing on the floor (:func:`stand_height`), ``base_quat_wxyz``
    (w-x-y-z) to upright."""
    qpos = model.qpos0.copy()
    r = _root_qpos_adr(model)
    qpos[r : r + 3] = (0.0, 0.0, stand_height()) if base_pos is None else base_pos
    qpos[r + 3 : r + 7] = (1.0, 0.0, 0.0, 0.0) if base_quat_wxyz is None else base_quat_wxyz
    qpos[mujoco_qpos_indices(model)] = q
    return qpos


def joints_from_mujoco_qpos(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """The 20 joint angles [rad] (JOINT_NAMES order) from a MuJoCo ``qpos``."""
    return np.asarray(qpos)[mujoco_qpos_indices(model)].copy()


def base_from_mujoco_qpos(model: mujoco.MjModel, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Trunk position [m] and quaternion (w-x-y-z) from a MuJoCo ``qpos``."""
    r = _root_qpos_adr(model)
    return np.array(qpos[r : r + 3]), np.array(qpos[r + 3 : r + 7])


def load_mujoco(*, scene: bool = True) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """Load the robot in MuJoCo; ``scene=True`` adds floor, lights and cameras (scene.xml).

    The data is set to :data:`STAND_POSE` standing on the floor (z = 0), servo targets
    ``ctrl`` = STAND_POSE, and ``mj_forward`` has been called."""
    import mujoco

    path = SCENE_PATH if scene else MJCF_PATH
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise ModelFileError(f"MuJoCo cannot load {path}: {exc}", path=str(path)) from exc
    data = mujoco.MjData(model)
    data.qpos[:] = make_mujoco_qpos(model, STAND_POSE)
    data.ctrl[actuator_indices(model)] = STAND_POSE
    mujoco.mj_forward(model, data)
    return model, data


def robot_geom_ids(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the geoms attached to robot bodies (every body except the world)."""
    return np.flatnonzero(model.geom_bodyid != 0)


def self_contacts(model: mujoco.MjModel, data: mujoco.MjData) -> list[tuple[str, str, float]]:
    """Current robot-robot contacts as ``(geom_a, geom_b, distance [m])`` (distance <= 0 means
    penetration; MuJoCo may report pairs within the geoms' margin, distance > 0, those are
    excluded here)."""
    import mujoco

    out = []
    for c in data.contact[: data.ncon]:
        g1, g2 = int(c.geom1), int(c.geom2)
        if model.geom_bodyid[g1] != 0 and model.geom_bodyid[g2] != 0 and c.dist <= 0.0:
            n1 = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g1) or str(g1)
            n2 = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g2) or str(g2)
            out.append((n1, n2, float(c.dist)))
    return out


# ---------------------------------------------------------------------------- stance height
@lru_cache(maxsize=1)
def _stand_height() -> float:
    import mujoco

    m = mjcf_model()
    d = mujoco.MjData(m)
    d.qpos[:] = make_mujoco_qpos(m, STAND_POSE, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
    mujoco.mj_kinematics(m, d)
    feet = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f) for f in FOOT_FRAMES.values()]
    return float(-np.mean(d.xpos[feet, 2]))


def stand_height() -> float:
    """Trunk (pelvis) height [m] at which the robot, upright at STAND_POSE, has both soles on
    the floor z = 0."""
    return _stand_height()


# ---------------------------------------------------------------------------- placo
def placo_q_indices(robot: placo.RobotWrapper) -> np.ndarray:
    """Index in placo's ``robot.state.q`` of each joint (20,), looked up by name."""
    return np.array([robot.get_joint_offset(n) for n in JOINT_NAMES], dtype=int)


def placo_v_indices(robot: placo.RobotWrapper) -> np.ndarray:
    """Index in placo's ``robot.state.qd`` of each joint (20,), looked up by name."""
    return np.array([robot.get_joint_v_offset(n) for n in JOINT_NAMES], dtype=int)


def mujoco_qpos_to_placo_q(
    model: mujoco.MjModel, qpos: np.ndarray, robot: placo.RobotWrapper
) -> np.ndarray:
    """Convert a MuJoCo ``qpos`` (free joint w-x-y-z) to a placo ``q`` (x-y-z-w)."""
    pos, quat = base_from_mujoco_qpos(model, qpos)
    q = np.array(robot.state.q, dtype=float)
    q[0:3] = pos
    q[3:7] = (quat[1], quat[2], quat[3], quat[0])
    q[placo_q_indices(robot)] = joints_from_mujoco_qpos(model, qpos)
    return q


def placo_q_to_mujoco_qpos(
    robot: placo.RobotWrapper, q: np.ndarray, model: mujoco.MjModel
) -> np.ndarray:
    """Convert a placo ``q`` (x-y-z-w) to a MuJoCo ``qpos`` (free joint w-x-y-z)."""
    q = np.asarray(q, dtype=float)
    quat = np.array([q[6], q[3], q[4], q[5]])
    return make_mujoco_qpos(model, q[placo_q_indices(robot)], q[0:3], quat)


_ARM_GEOMS = ("l_fist", "l_forearm", "r_fist", "r_forearm")
_LEG_GEOMS = ("l_thigh", "l_shank", "l_sole", "r_thigh", "r_shank", "r_sole")
QP_EXTRA_PAIRS: tuple[tuple[str, str], ...] = tuple(
    (a, b) for a in _ARM_GEOMS for b in _LEG_GEOMS
    if (a, b) not in SELF_COLLISION_PAIRS and (b, a) not in SELF_COLLISION_PAIRS)
"""Self-collision pairs the whole-body QP guards beyond :data:`SELF_COLLISION_PAIRS`: every
forearm and fist against every thigh, shank and sole not already listed (a fist can reach a
shank or a sole when the leg is raised; found by sampling the joint limits). They are not MJCF
``<pair>`` s: the physics does not collide them (the self-contact metric sees them)."""


def placo_collision_pairs(robot: placo.RobotWrapper,
                          pairs: tuple[tuple[str, str], ...] = SELF_COLLISION_PAIRS,
                          ) -> list[tuple[int, int]]:
    """``pairs`` (MJCF geom names; default SELF_COLLISION_PAIRS) as indices into
    ``robot.collision_model.geometryObjects``.

    pinocchio names the collision objects ``<body>_<k>`` (k-th collision geom of the body in
    MJCF order), not by geom name; the map is rebuilt here from the MJCF."""
    index = _placo_geom_names()
    names = [g.name for g in robot.collision_model.geometryObjects]
    out = []
    for a, b in pairs:
        try:
            out.append((names.index(index[a]), names.index(index[b])))
        except (KeyError, ValueError) as exc:
            raise ModelFileError(
                f"self-collision geom of pair ({a}, {b}) not in placo's collision model "
                f"({names})", path=str(MJCF_PATH),
            ) from exc  # fmt: skip
    return out


@lru_cache(maxsize=1)
def _placo_geom_names() -> dict[str, str]:
    """MJCF geom name -> pinocchio collision object name (``<body>_<k>``)."""
    import mujoco

    m = mjcf_model()
    count: dict[int, int] = {}
    out = {}
    for g in range(m.ngeom):
        if m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0:
            continue  # visual only: pinocchio puts it in the visual model
        b = int(m.geom_bodyid[g])
        k = count.get(b, 0)
        count[b] = k + 1
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g)
        if name:
            out[name] = f"{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)}_{k}"
    return out


class _Captured:
    """What a C++ library wrote to file descriptor 1 inside :func:`_captured_stdout`."""

    def __init__(self, fh: Any) -> None:
        self._fh = fh

    def text(self) -> str:
        """The captured output so far (stripped)."""
        self._fh.flush()
        self._fh.seek(0)
        return self._fh.read().decode("utf-8", "replace").strip()


@contextlib.contextmanager
def _captured_stdout() -> Iterator[_Captured]:
    """Redirect the process's file descriptor 1 (C and C++ code included) into a temporary
    file for the duration, so library chatter stays out of the command's output; the text is
    kept for error messages."""
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile() as fh:
        os.dup2(fh.fileno(), 1)
        try:
            yield _Captured(fh)
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)


def load_placo(*, collision_pairs: bool = True) -> placo.HumanoidRobot:
    """Load the robot in placo (``placo.Flags.mjcf``).

    Velocity and torque limits are set from :func:`velocity_limits` / :func:`torque_limits`,
    the collision pairs to :data:`SELF_COLLISION_PAIRS` (``collision_pairs=False``: none), and
    the state to STAND_POSE standing upright with both soles on the floor (z = 0)."""
    import pinocchio as pin
    import placo

    with _captured_stdout() as chatter:  # placo prints "Loading model: ..." from C++
        try:
            robot = placo.HumanoidRobot(str(MJCF_PATH), placo.Flags.mjcf)
        except RuntimeError as exc:
            raise ModelFileError(f"placo cannot load {MJCF_PATH}: {exc} {chatter.text()}",
                                 path=str(MJCF_PATH)) from exc
    for name, v, tau in zip(JOINT_NAMES, velocity_limits(), torque_limits(), strict=True):
        robot.set_velocity_limit(name, float(v))
        robot.set_torque_limit(name, float(tau))
    cm = robot.collision_model
    cm.removeAllCollisionPairs()
    if collision_pairs:
        for i, j in placo_collision_pairs(robot):
            cm.addCollisionPair(pin.CollisionPair(i, j))
    q = np.array(robot.state.q, dtype=float)
    q[0:7] = (0.0, 0.0, stand_height(), 0.0, 0.0, 0.0, 1.0)
    q[placo_q_indices(robot)] = STAND_POSE
    robot.state.q = q
    robot.update_kinematics()
    return robot
