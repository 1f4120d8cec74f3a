"""The robot as its MJCF describes it: joint names, frames, nominal pose, limits, servos.

Everything here comes from ``robot/assets/humanoid.xml`` or is a constant tied to it: the joint
order :data:`JOINT_NAMES` (every joint vector of the project uses it), joint groups and frame
names, the guard stance :data:`STAND_POSE`, the self-collision pairs of the XML's
``<contact><pair>`` list, and per-joint data read from the compiled MuJoCo model (position,
speed and torque limits, servo gains). Axes, signs and units are described in
:mod:`mimetic_robot.model`, which re-exports every public name of this module (callers import
them from there).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mimetic.errors import ModelFileError

if TYPE_CHECKING:  # heavy import only where used
    import mujoco

ASSETS_DIR: Path = Path(__file__).resolve().parent / "assets"
MJCF_PATH: Path = ASSETS_DIR / "humanoid.xml"
"""The robot MJCF (what placo loads, ``placo.Flags.mjcf``)."""
SCENE_PATH: Path = ASSETS_DIR / "scene.xml"
"""Robot + floor + lights + cameras ``track`` (side-front, follows the CoM), ``side``, ``front``."""

JOINT_NAMES: tuple[str, ...] = (
    "l_hip_yaw", "l_hip_roll", "l_hip_pitch", "l_knee", "l_ankle_pitch", "l_ankle_roll",
    "r_hip_yaw", "r_hip_roll", "r_hip_pitch", "r_knee", "r_ankle_pitch", "r_ankle_roll",
    "l_shoulder_pitch", "l_shoulder_roll", "l_shoulder_yaw", "l_elbow",
    "r_shoulder_pitch", "r_shoulder_roll", "r_shoulder_yaw", "r_elbow",
)  # fmt: skip
N_JOINTS: int = len(JOINT_NAMES)
LEG_JOINTS: dict[str, tuple[str, ...]] = {"left": JOINT_NAMES[0:6], "right": JOINT_NAMES[6:12]}
ARM_JOINTS: dict[str, tuple[str, ...]] = {"left": JOINT_NAMES[12:16], "right": JOINT_NAMES[16:20]}
TRUNK_FRAME: str = "trunk"
FOOT_FRAMES: dict[str, str] = {"left": "left_foot", "right": "right_foot"}
HAND_FRAMES: dict[str, str] = {"left": "left_hand", "right": "right_hand"}
ROOT_JOINT: str = "root"
FOOT_SOLE_SIZE: tuple[float, float] = (0.10, 0.06)
"""Sole length (x) and width (y) [m]; the sole is centred on the foot frame."""

_STAND: dict[str, float] = {
    # legs: slightly wide stance (hip roll) and bent knees; feet flat (pitch sum = roll sum = 0)
    "hip_yaw": 0.0, "hip_roll": 0.06, "hip_pitch": -0.45, "knee": 0.9, "ankle_pitch": -0.45,
    "ankle_roll": -0.06,
    # arms: fighting guard, fists up in front of the chin
    "shoulder_pitch": -1.2, "shoulder_roll": 0.15, "shoulder_yaw": -0.4, "elbow": -1.9,
}  # fmt: skip
_MIRRORED = ("hip_yaw", "hip_roll", "ankle_roll", "shoulder_roll", "shoulder_yaw")


def _stand_pose() -> np.ndarray:
    q = np.empty(N_JOINTS)
    for i, name in enumerate(JOINT_NAMES):
        side, key = name[0], name[2:]
        sign = -1.0 if (side == "r" and key in _MIRRORED) else 1.0
        q[i] = sign * _STAND[key]
    q.setflags(write=False)
    return q


STAND_POSE: np.ndarray = _stand_pose()
"""Nominal guard stance (20,) [rad]: knees bent 0.9 rad, feet flat and parallel, fists up.

It is also the guard pose every motion pattern of :mod:`mimetic_robot.motions` starts and ends at.
Left/right symmetric (mirrored roll/yaw signs). Read-only array."""


def _read_pairs(path: Path) -> tuple[tuple[str, str], ...]:
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:  # pragma: no cover - packaging error
        raise ModelFileError(f"cannot read robot MJCF {path}: {exc}") from exc
    pairs = []
    for contact in root.iter("contact"):
        for pair in contact.iter("pair"):
            pairs.append((pair.attrib["geom1"], pair.attrib["geom2"]))
    return tuple(pairs)


SELF_COLLISION_PAIRS: tuple[tuple[str, str], ...] = _read_pairs(MJCF_PATH)
"""(geom_a, geom_b) MJCF geom names of the robot self-collision pairs (the XML's <pair> list):
arms vs torso/pelvis/head/same-side thigh, forearms/fists left vs right, thighs/shanks/soles left
vs right, soles and shanks vs pelvis/torso. Adjacent bodies are not listed."""


# ---------------------------------------------------------------------------- robot-file data
@lru_cache(maxsize=1)
def mjcf_model() -> mujoco.MjModel:
    """The robot MJCF compiled by MuJoCo (built once and shared: read it, never modify it)."""
    import mujoco

    try:
        return mujoco.MjModel.from_xml_path(str(MJCF_PATH))
    except ValueError as exc:  # pragma: no cover - packaging error
        raise ModelFileError(f"MuJoCo cannot load {MJCF_PATH}: {exc}") from exc


def joint_ids(model: mujoco.MjModel) -> np.ndarray:
    """MuJoCo joint id of each joint (20,) in JOINT_NAMES order, looked up by name."""
    import mujoco

    ids = np.empty(N_JOINTS, dtype=int)
    for i, name in enumerate(JOINT_NAMES):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ModelFileError(f"joint {name!r} missing from the model", path=str(MJCF_PATH))
        ids[i] = jid
    return ids


def joint_limits() -> tuple[np.ndarray, np.ndarray]:
    """Joint position limits ``(lower (20,), upper (20,))`` [rad], from the MJCF ``range``."""
    m = mjcf_model()
    rng = m.jnt_range[joint_ids(m)]
    return rng[:, 0].copy(), rng[:, 1].copy()


def velocity_limits() -> np.ndarray:
    """Joint speed limits (20,) [rad/s]: servo no-load speed, from the MJCF
    ``<custom><numeric name="velocity_limit.<joint>">`` entries (8.0 legs, 12.0 arms)."""
    import mujoco

    m = mjcf_model()
    out = np.empty(N_JOINTS)
    for i, name in enumerate(JOINT_NAMES):
        nid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, f"velocity_limit.{name}")
        if nid < 0:
            raise ModelFileError(
                f"velocity limit of {name!r} missing", path=str(MJCF_PATH),
                field=f"custom/numeric velocity_limit.{name}",
            )  # fmt: skip
        out[i] = m.numeric_data[m.numeric_adr[nid]]
    return out


def _actuator_ids(model: mujoco.MjModel) -> np.ndarray:
    """Actuator index per joint (20,), found by the actuator's joint (not by order)."""
    jids = joint_ids(model)
    out = np.full(N_JOINTS, -1, dtype=int)
    for a in range(model.nu):
        hits = np.flatnonzero(jids == model.actuator_trnid[a, 0])
        if hits.size:
            out[hits[0]] = a
    if (out < 0).any():
        missing = [JOINT_NAMES[i] for i in np.flatnonzero(out < 0)]
        raise ModelFileError(f"joints without actuator: {missing}", path=str(MJCF_PATH))
    return out


def actuator_indices(model: mujoco.MjModel) -> np.ndarray:
    """MuJoCo actuator index of each joint (20,) in JOINT_NAMES order: ``d.ctrl[idx] = q_cmd``."""
    return _actuator_ids(model)


def torque_limits() -> np.ndarray:
    """Servo torque limits (20,) [N·m] (symmetric), the actuators' ``forcerange``."""
    m = mjcf_model()
    fr = m.actuator_forcerange[_actuator_ids(m)]
    return np.minimum(-fr[:, 0], fr[:, 1])


def servo_gains() -> tuple[np.ndarray, np.ndarray]:
    """Position-servo gains ``(kp [N·m/rad], kv [N·m·s/rad])`` (20,) from the MJCF actuators."""
    m = mjcf_model()
    a = _actuator_ids(m)
    return m.actuator_gainprm[a, 0].copy(), -m.actuator_biasprm[a, 2].copy()
