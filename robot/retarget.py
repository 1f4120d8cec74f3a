"""Retargeting a person's skeleton motion onto the 20-DOF robot (placo inverse kinematics).

Method (per frame, after Kalman filtering of the joint positions, :mod:`.filtering`):

1. **Trunk frame of the person.** left axis ``a`` = normalised sum of the shoulder axis
   (left - right shoulder) and the hip axis (left - right hip); up ``u`` = mid-shoulders minus
   mid-hips, made orthogonal to ``a``; forward ``f = a x u``. ``R = [f, a, u]`` (world <- trunk)
   is the robot's root orientation (the robot faces +x of its trunk like the person faces
   ``f``).
2. **Limb directions.** Upper arm (shoulder -> elbow), forearm (elbow -> wrist), thigh (hip ->
   knee) and shank (knee -> ankle) of both sides, as unit vectors in the person's trunk frame.
   Only directions are used, so skeletons of any size and unit give the same result.
3. **Targets.** The robot's trunk is held at the origin (floating base masked); elbow, hand,
   knee and ankle targets are the robot's own shoulder / hip centres plus the person's
   directions times the robot's limb lengths (measured from the MJCF by forward kinematics).
   Eight soft position tasks (weight 1); each foot gets a very weak axis-alignment task
   (sole normal = world up, expressed in the trunk frame; weight ``foot_weight``), which
   alone fixes the two ankle joints of each leg and never trades off limb directions; a
   prior holds each hip and shoulder yaw at 0 with a weight that grows as the person's knee /
   elbow straightens (``yaw_weight`` + ``yaw_straight_weight * exp(-(bend / yaw_bend)^2)``):
   a straight limb leaves its yaw free and Kinect noise would otherwise spin it to its limits;
   a bent limb (> 0.3 rad) is biased by well under 0.01 rad. Weights refer to squared errors
   in m (positions) and rad (axes, joints).
4. **Solve.** placo's :class:`KinematicsSolver` with joint limits on, warm-started from the
   previous frame's solution, ``iterations`` QP steps a frame. On the first frame, and
   whenever a limb stays far off (local minimum at a joint limit), the chain is re-seeded
   with a closed-form solution of the default robot's arm (pitch-roll-yaw-elbow) and leg
   (yaw-roll-pitch-knee-pitch-roll) layout, and the better of the two results is kept.

**Quality figure** of a frame: the mean, over the eight limbs, of ``1 - cos(angle)`` between the
person's limb direction and the robot's limb direction after IK (both in the trunk frame;
0 = identical directions, 2 = opposite). ``1 - cos`` of 5 deg is 0.0038, of 10 deg 0.015, of
30 deg 0.13. The trunk orientation itself is copied, so it does not enter the figure.

**Flags** per frame (bit field): :data:`FLAG_BRIDGED` some retargeting joint had no accepted
measurement (missing, bridged by the filter), :data:`FLAG_OUTLIER` some measurement was rejected
as an outlier, :data:`FLAG_CLAMPED` a joint sits at its limit while a limb is off by more than
``clamp_error`` in the same chain (the person's pose is outside the robot's range there).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from mimetic_robot import model as robot_model
from mimetic_robot.filtering import KalmanConfig, OnlineSkeletonFilter, body_scale, filter_positions

from mimetic.errors import DataFormatError, ModelFileError

if TYPE_CHECKING:  # pragma: no cover
    from mimetic.mocap.skeleton import SkeletonMotion

__all__ = [
    "FLAG_BRIDGED",
    "FLAG_OUTLIER",
    "FLAG_CLAMPED",
    "LIMBS",
    "REQUIRED_JOINTS",
    "ROBOT_POINTS",
    "RetargetConfig",
    "RetargetResult",
    "Retargeter",
    "OnlineRetargeter",
    "person_trunk_frames",
    "limb_directions",
    "canonical_arrays",
    "quality_stats",
    "result_from_arrays",
]

FLAG_BRIDGED: int = 1
FLAG_OUTLIER: int = 2
FLAG_CLAMPED: int = 4

#: The retargeted limbs: name, proximal and distal canonical joint.
LIMBS: tuple[tuple[str, str, str], ...] = (
    ("l_upper_arm", "l_shoulder", "l_elbow"),
    ("l_forearm", "l_elbow", "l_wrist"),
    ("r_upper_arm", "r_shoulder", "r_elbow"),
    ("r_forearm", "r_elbow", "r_wrist"),
    ("l_thigh", "l_hip", "l_knee"),
    ("l_shank", "l_knee", "l_ankle"),
    ("r_thigh", "r_hip", "r_knee"),
    ("r_shank", "r_knee", "r_ankle"),
)

#: Canonical joints (:data:`mimetic.mocap.skeleton.CANONICAL_JOINTS`) retargeting needs.
REQUIRED_JOINTS: tuple[str, ...] = (
    "l_shoulder", "l_elbow", "l_wrist", "r_shoulder", "r_elbow", "r_wrist",
    "l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle",
)  # fmt: skip

#: Parent of each required joint within :data:`REQUIRED_JOINTS` (for the bone-length test;
#: shoulders and hips are roots of this small tree).
_REQUIRED_PARENTS: tuple[int, ...] = (-1, 0, 1, -1, 3, 4, -1, 6, 7, -1, 9, 10)

#: Robot frame (placo / MJCF body) standing for each canonical joint: shoulder = centre of the
#: 3 shoulder axes, elbow = elbow axis, wrist = fist centre, hip = centre of the 3 hip axes,
#: knee = knee axis, ankle = ankle axes.
ROBOT_POINTS: dict[str, str] = {
    "l_shoulder": "l_shoulder_roll_link",
    "l_elbow": "l_forearm_link",
    "l_wrist": "left_hand",
    "r_shoulder": "r_shoulder_roll_link",
    "r_elbow": "r_forearm_link",
    "r_wrist": "right_hand",
    "l_hip": "l_thigh_link",
    "l_knee": "l_shank_link",
    "l_ankle": "l_ankle_pitch_link",
    "r_hip": "r_thigh_link",
    "r_knee": "r_shank_link",
    "r_ankle": "r_ankle_pitch_link",
}

_J = {n: i for i, n in enumerate(REQUIRED_JOINTS)}
_LIMB_IDX = np.array([[_J[p], _J[c]] for _, p, c in LIMBS])
_EPS = 1e-9
#: q slices of the chains of :data:`LIMBS` pairs: left arm, right arm, left leg, right leg.
_CHAIN_SLICES = (slice(12, 16), slice(16, 20), slice(0, 6), slice(6, 12))


@dataclass(frozen=True)
class RetargetConfig:
    """Retargeting parameters.

    Attributes:
        iterations: QP steps per frame (warm-started).
        first_iterations: QP steps on the first frame.
        reseed_iterations: QP steps after a closed-form re-seed.
        tolerance: stop iterating a frame once the largest position-task error is below this
            [m] (robot scale).
        reseed_error: a limb whose ``1 - cos`` error stays above this after the iterations
            triggers a closed-form re-seed of its chain (kept if its error sum is lower by at
            least this much, and still lower after the re-seed iterations).
        foot_weight: weight of the (soft) flat-foot axis-alignment tasks relative to the
            position tasks (1.0).
        regularization: weight of placo's ``dq`` regularisation (damping; it does not bias a
            converged solution).
        yaw_weight: constant weight of the prior pulling hip and shoulder yaw to 0 [rad].
        yaw_straight_weight: extra prior weight for a straight limb (bend 0).
        yaw_bend: bend [rad] (angle between the person's upper and lower limb) over which the
            extra weight fades (Gaussian width).
        limit_margin: a joint within this distance [rad] of a limit counts as "at the limit".
        clamp_error: limb ``1 - cos`` error above which a joint at its limit sets
            :data:`FLAG_CLAMPED`.
        filter: Kalman filter parameters, or ``None`` to retarget the raw positions.
        smooth: offline: RTS-smooth after the forward filter (False = causal filter only).
    """

    iterations: int = 6
    first_iterations: int = 40
    reseed_iterations: int = 12
    tolerance: float = 2e-5
    reseed_error: float = 0.01
    foot_weight: float = 1e-7
    regularization: float = 1e-10
    yaw_weight: float = 1e-6
    yaw_straight_weight: float = 1e-4
    yaw_bend: float = 0.15
    limit_margin: float = 1e-3
    clamp_error: float = 0.015
    filter: KalmanConfig | None = field(default_factory=KalmanConfig)
    smooth: bool = True


# -- person geometry (vectorised over frames) --------------------------------------------------
def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, _EPS)


def person_trunk_frames(p: np.ndarray) -> np.ndarray:
    """Trunk orientation of the person, world <- trunk, (T, 3, 3) (columns forward, left, up).

    Args:
        p: (T, 12, 3) positions of :data:`REQUIRED_JOINTS` [any length unit].
    """
    ls, rs, lh, rh = (p[:, _J[k]] for k in ("l_shoulder", "r_shoulder", "l_hip", "r_hip"))
    left = _unit(_unit(ls - rs) + _unit(lh - rh))
    up = 0.5 * (ls + rs) - 0.5 * (lh + rh)
    up = _unit(up - np.sum(up * left, axis=-1, keepdims=True) * left)
    fwd = np.cross(left, up)
    return np.stack([fwd, left, up], axis=-1)


def limb_directions(p: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Unit limb directions (T, 8, 3) in the trunk frame (order :data:`LIMBS`).

    Args:
        p: (T, 12, 3) positions of :data:`REQUIRED_JOINTS`.
        R: (T, 3, 3) trunk frames from :func:`person_trunk_frames`.
    """
    d = p[:, _LIMB_IDX[:, 1]] - p[:, _LIMB_IDX[:, 0]]
    return _unit(np.einsum("tji,tlj->tli", R, d))


def canonical_arrays(motion: SkeletonMotion) -> tuple[np.ndarray, np.ndarray]:
    """Positions (T, 12, 3) [m] and valid (T, 12) of :data:`REQUIRED_JOINTS` of a motion.

    Accepts a motion already in canonical names or any source format the mocap package maps
    (:meth:`SkeletonMotion.to_canonical`).

    Raises:
        DataFormatError: a required joint is missing from the motion.
    """
    names = motion.joint_names
    if not any(j in names for j in REQUIRED_JOINTS):  # source names: map them
        motion = motion.to_canonical()
        names = motion.joint_names
    missing = [j for j in REQUIRED_JOINTS if j not in names]
    if missing:
        raise DataFormatError(
            f"motion lacks joints {missing} needed for retargeting (has {', '.join(names)})",
            path=motion.source or None,
            field="joint_names",
        )
    idx = [names.index(j) for j in REQUIRED_JOINTS]
    return motion.positions[:, idx].copy(), np.asarray(motion.valid)[:, idx].copy()


def _flat_foot_targets(R: np.ndarray) -> np.ndarray:
    """Foot orientation targets in the trunk frame (T, 3, 3): sole level, trunk heading."""
    z = np.array([0.0, 0.0, 1.0])
    f = R[:, :, 0].copy()
    f[:, 2] = 0.0
    weak = np.linalg.norm(f, axis=-1) < 0.2  # trunk pointing up/down: use its up axis
    if weak.any():
        g = -R[weak, :, 2] * np.sign(R[weak, 2:3, 0])
        g[:, 2] = 0.0
        f[weak] = g
    f = _unit(f)
    left = np.cross(z, f)
    world = np.stack([f, left, np.broadcast_to(z, f.shape)], axis=-1)
    return np.einsum("tji,tjk->tik", R, world)


# -- closed-form seeds for the default layout --------------------------------------------------
def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _arm_seed(
    du: np.ndarray, df: np.ndarray, prev: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Closed-form arm angles (pitch, roll, yaw, elbow) for upper-arm / forearm directions."""
    r = math.asin(max(-1.0, min(1.0, float(du[1]))))
    p = math.atan2(-du[0], -du[2])
    cands = []
    for pp, rr in ((p, r), (_wrap(p + math.pi), _wrap(math.pi - r))):
        fl = (_ry(pp) @ _rx(rr)).T @ df
        e = -math.acos(max(-1.0, min(1.0, float(-fl[2]))))
        y = math.atan2(fl[1], fl[0]) if math.sin(-e) > 1e-3 else float(prev[2])
        q = np.array([pp, rr, y, e])
        cands.append(q)
    return _best(cands, prev, lo, hi)


def _leg_seed(
    dt: np.ndarray, ds: np.ndarray, Rf: np.ndarray, prev: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Closed-form leg angles (yaw, roll, pitch, knee, ankle pitch, ankle roll)."""
    n = np.cross(dt, ds)
    sk = float(np.linalg.norm(n))
    if sk > 1e-3:
        a = n / sk
        roll = math.asin(max(-1.0, min(1.0, float(a[2]))))
        yaw = math.atan2(-a[0], a[1])
        v = (_rz(yaw) @ _rx(roll)).T @ dt
        pitch = math.atan2(-v[0], -v[2])
    else:
        yaw = float(prev[0])
        v = _rz(yaw).T @ dt
        pitch = -math.asin(max(-1.0, min(1.0, float(v[0]))))
        roll = math.atan2(v[1], -v[2])
    M0 = _rz(yaw) @ _rx(roll) @ _ry(pitch)
    w = M0.T @ ds
    knee = _wrap(math.atan2(-w[0], -w[2]))
    M = (M0 @ _ry(knee)).T @ Rf
    ap = math.atan2(-M[2, 0], M[0, 0])
    Rx = _ry(ap).T @ M
    ar = math.atan2(Rx[2, 1], Rx[1, 1])
    return _best([np.array([yaw, roll, pitch, knee, ap, ar])], prev, lo, hi)


def _best(
    cands: Sequence[np.ndarray], prev: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    def cost(q: np.ndarray) -> tuple[float, float]:
        viol = float(np.sum(np.maximum(lo - q, 0.0) + np.maximum(q - hi, 0.0)))
        return (round(viol, 3), float(np.sum((q - prev) ** 2)))

    return np.clip(min(cands, key=cost), lo, hi)


# -- results -----------------------------------------------------------------------------------
@dataclass
class RetargetResult:
    """A retargeted motion (what ``mimetic retarget`` writes, see :mod:`.retarget_io`).

    Attributes:
        q: (T, 20) joint angles [rad], :data:`mimetic_robot.model.JOINT_NAMES` order.
        dt: frame period [s].
        root_quat: (T, 4) root (trunk) orientation in the source world, quaternion (w, x, y, z).
        root_pos: (T, 3) trunk position [m] in the source world scaled to the robot's size
            (person's mid-hips times robot/person leg length).
        quality: (T,) per-frame mean ``1 - cos`` limb direction error (module docstring).
        limb_error: (T, 8) per-limb ``1 - cos`` error (:data:`LIMBS` order).
        flags: (T,) int bit flags (:data:`FLAG_BRIDGED` | :data:`FLAG_OUTLIER` |
            :data:`FLAG_CLAMPED`).
        labels: (T,) int per-frame labels, -1 where unlabelled.
        label_names: label -> name.
        joint_names: joint order of ``q``.
        meta: ``format_version``, ``source``, ``subject``, ``person`` and run information.
        positions: (T, 12, 3) filtered positions of :data:`REQUIRED_JOINTS` [m] in the source
            world (not saved; used by the ghost video), or None.
    """

    q: np.ndarray
    dt: float
    root_quat: np.ndarray
    root_pos: np.ndarray
    quality: np.ndarray
    limb_error: np.ndarray
    flags: np.ndarray
    labels: np.ndarray
    label_names: dict[int, str]
    joint_names: tuple[str, ...]
    meta: dict[str, object]
    positions: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.q.shape[0])

    def stats(self) -> dict[str, float]:
        """Quality distribution: median, p95, max and flag fractions (:func:`quality_stats`)."""
        return quality_stats(self.quality, self.flags)


def quality_stats(quality: np.ndarray, flags: np.ndarray | None = None) -> dict[str, float]:
    """Median, 95th percentile, mean and max of a per-frame quality array, plus flag rates."""
    q = np.asarray(quality, dtype=float)
    out = {
        "frames": int(q.size),
        "median": float(np.median(q)) if q.size else float("nan"),
        "p95": float(np.percentile(q, 95)) if q.size else float("nan"),
        "mean": float(np.mean(q)) if q.size else float("nan"),
        "max": float(np.max(q)) if q.size else float("nan"),
    }
    if flags is not None and q.size:
        f = np.asarray(flags, dtype=np.int64)
        out["bridged_frac"] = float(np.mean(f & FLAG_BRIDGED > 0))
        out["outlier_frac"] = float(np.mean(f & FLAG_OUTLIER > 0))
        out["clamped_frac"] = float(np.mean(f & FLAG_CLAMPED > 0))
    return out


def _rot_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrices (T, 3, 3) -> unit quaternions (T, 4) (w, x, y, z), w >= 0."""
    T = R.shape[0]
    q = np.empty((T, 4))
    tr = np.trace(R, axis1=1, axis2=2)
    for t in range(T):
        m = R[t]
        if tr[t] > 0:
            s = 2.0 * math.sqrt(tr[t] + 1.0)
            q[t] = (
                0.25 * s,
                (m[2, 1] - m[1, 2]) / s,
                (m[0, 2] - m[2, 0]) / s,
                (m[1, 0] - m[0, 1]) / s,
            )
        else:
            i = int(np.argmax(np.diag(m)))
            j, k = (i + 1) % 3, (i + 2) % 3
            s = 2.0 * math.sqrt(max(1.0 + m[i, i] - m[j, j] - m[k, k], 1e-12))
            v = np.empty(3)
            v[i] = 0.25 * s
            v[j] = (m[j, i] + m[i, j]) / s
            v[k] = (m[k, i] + m[i, k]) / s
            q[t] = ((m[k, j] - m[j, k]) / s, *v)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.where(q[:, :1] < 0, -q, q)


# -- the solver ----------------------------------------------------------------------------------
class Retargeter:
    """placo IK retargeting of limb directions onto the robot (see the module docstring).

    Args:
        config: parameters (default :class:`RetargetConfig`).
        robot: a placo robot of the default model (default :func:`mimetic_robot.model.load_placo`
            without collision pairs); its state is used as the solver's working copy.

    Raises:
        ModelFileError: the robot lacks a frame of :data:`ROBOT_POINTS`.
    """

    def __init__(self, config: RetargetConfig | None = None, robot: object | None = None):
        import placo

        self.config = config or RetargetConfig()
        self.robot = robot if robot is not None else robot_model.load_placo(collision_pairs=False)
        r = self.robot
        frames = set(r.frame_names())
        for f in list(ROBOT_POINTS.values()) + ["left_foot", "right_foot"]:
            if f not in frames:
                raise ModelFileError(
                    f"robot has no frame {f!r} (needed by retargeting); frames: "
                    + ", ".join(sorted(frames)),
                    path=str(robot_model.MJCF_PATH),
                )
        self.joint_names = tuple(robot_model.JOINT_NAMES)
        self.qidx = np.array([r.get_joint_offset(n) for n in self.joint_names])
        self.lower, self.upper = robot_model.joint_limits()
        # zero pose, trunk at the origin: robot geometry
        q = np.array(r.state.q, dtype=float)
        q[:7] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        q[self.qidx] = 0.0
        r.state.q = q
        r.update_kinematics()
        pts = {k: r.get_T_world_frame(f)[:3, 3].copy() for k, f in ROBOT_POINTS.items()}
        self.points0 = np.array([pts[k] for k in REQUIRED_JOINTS])
        self.limb_length = np.array(
            [np.linalg.norm(pts[c] - pts[p]) for _, p, c in LIMBS], dtype=float
        )
        dirs0 = np.array([(pts[c] - pts[p]) / np.linalg.norm(pts[c] - pts[p]) for _, p, c in LIMBS])
        # closed-form seeds assume every limb hangs along -z at the zero pose (default robot)
        self.seeds_ok = bool(np.allclose(dirs0, [0.0, 0.0, -1.0], atol=1e-6))
        hips = 0.5 * (pts["l_hip"] + pts["r_hip"])
        self.trunk_from_hips = -hips  # trunk origin relative to mid-hips, trunk frame [m]
        self.leg_length = float(np.mean(self.limb_length[4:8]) * 2.0)
        # solver
        s = placo.KinematicsSolver(r)
        s.mask_fbase(True)
        s.enable_joint_limits(True)
        s.enable_velocity_limits(False)
        if self.config.regularization > 0:
            s.add_regularization_task(self.config.regularization)
        self.solver = s
        self.tasks = []
        for _, _, c in LIMBS:
            frame = ROBOT_POINTS[c]
            t = s.add_position_task(frame, pts[c].copy())
            t.configure(f"pos_{c}", "soft", 1.0)
            self.tasks.append(t)
        # one yaw prior per chain (l arm, r arm, l leg, r leg), weighted per frame by the bend
        self.yaw_tasks = []
        for name in ("l_shoulder_yaw", "r_shoulder_yaw", "l_hip_yaw", "r_hip_yaw"):
            jt = s.add_joints_task()
            jt.set_joints({name: 0.0})
            jt.configure(f"prior_{name}", "soft", self.config.yaw_weight)
            self.yaw_tasks.append(jt)
        self.foot_tasks = []
        for side, frame in (("l", "left_foot"), ("r", "right_foot")):
            t = s.add_axisalign_task(frame, np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0]))
            t.configure(f"flat_{side}", "soft", self.config.foot_weight)
            self.foot_tasks.append(t)
        self._frames = [ROBOT_POINTS[j] for j in REQUIRED_JOINTS]
        self._started = False
        self._q = np.zeros(len(self.joint_names))
        #: placo solves that raised or returned NaN (iterate dropped, last good q kept)
        self.solver_failures = 0

    # -- state --------------------------------------------------------------------------------
    def reset(self, q0: np.ndarray | None = None) -> None:
        """Forget the warm start (next frame is solved from a closed-form seed or ``q0``)."""
        self._started = False
        if q0 is not None:
            self._set_q(np.asarray(q0, dtype=float))

    def _set_q(self, q: np.ndarray) -> None:
        self.robot.state.q[self.qidx] = q
        self.robot.update_kinematics()

    def _get_q(self) -> np.ndarray:
        return np.array(self.robot.state.q[self.qidx], dtype=float)

    def robot_points(self) -> np.ndarray:
        """Current robot positions (12, 3) [m] of :data:`REQUIRED_JOINTS` in the trunk frame."""
        r = self.robot
        return np.array([r.get_T_world_frame(f)[:3, 3] for f in self._frames])

    def robot_directions(self) -> np.ndarray:
        """Current robot limb directions (8, 3) in the trunk frame."""
        p = self.robot_points()
        return _unit(p[_LIMB_IDX[:, 1]] - p[_LIMB_IDX[:, 0]])

    # -- one frame ----------------------------------------------------------------------------
    def _targets(self, dirs: np.ndarray) -> np.ndarray:
        """Target points (8, 3) [m] of the distal joints, chained from the robot's roots."""
        root = self.points0
        L = self.limb_length
        out = np.empty((8, 3))
        for k in (0, 2, 4, 6):  # proximal limb of each chain, then its distal limb
            out[k] = root[_LIMB_IDX[k, 0]] + L[k] * dirs[k]
            out[k + 1] = out[k] + L[k + 1] * dirs[k + 1]
        return out

    def _iterate(self, n: int) -> None:
        """Run up to ``n`` warm-started solver iterations.

        placo raises ``RuntimeError`` (e.g. "QPError: NaN in the QP solution") on degenerate
        problems such as a perfectly planar, noise-free pose; the iterate is then dropped and
        the last good configuration kept, so a failed solve never reaches the output.
        """
        s, tol = self.solver, self.config.tolerance
        for _ in range(n):
            q_prev = self._get_q()
            try:
                s.solve(True)
            except RuntimeError:
                self.solver_failures += 1
                self._set_q(q_prev)
                break
            self.robot.update_kinematics()
            if not np.isfinite(self._get_q()).all():
                self.solver_failures += 1
                self._set_q(q_prev)
                break
            if max(t.error_norm() for t in self.tasks) < tol:
                break

    def _seed(self, dirs: np.ndarray, Rf: np.ndarray, chains: Sequence[int]) -> None:
        """Set the chains (0 l arm, 1 r arm, 2 l leg, 3 r leg) to closed-form seeds."""
        q = self._get_q()
        lo, hi = self.lower, self.upper
        for c in chains:
            if c < 2:
                sl = slice(12 + 4 * c, 16 + 4 * c)
                q[sl] = _arm_seed(dirs[2 * c], dirs[2 * c + 1], q[sl], lo[sl], hi[sl])
            else:
                sl = slice(6 * (c - 2), 6 * (c - 1))
                q[sl] = _leg_seed(dirs[2 * c], dirs[2 * c + 1], Rf[c - 2], q[sl], lo[sl], hi[sl])
        self._set_q(q)

    def solve_frame(
        self, dirs: np.ndarray, foot_R: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """Solve one frame.

        Args:
            dirs: (8, 3) person limb directions in the trunk frame (unit, :data:`LIMBS` order).
            foot_R: (3, 3) foot orientation target in the trunk frame (both feet).

        Returns:
            (q (20,) [rad] in JOINT_NAMES order, limb error (8,) ``1 - cos``, clamped flag).
        """
        cfg = self.config
        for t, x in zip(self.tasks, self._targets(dirs), strict=True):
            t.target_world = x
        for t in self.foot_tasks:
            t.targetAxis_world = foot_R[:, 2]
        cos_bend = np.sum(dirs[0::2] * dirs[1::2], axis=1).clip(-1.0, 1.0)
        bend = np.arccos(cos_bend)
        w = cfg.yaw_weight + cfg.yaw_straight_weight * np.exp(-((bend / cfg.yaw_bend) ** 2))
        for t, wk in zip(self.yaw_tasks, w, strict=True):
            t.configure(t.name, "soft", float(wk))
        Rf = (foot_R, foot_R)
        if not self._started:
            if self.seeds_ok:
                self._seed(dirs, Rf, range(4))
            self._iterate(cfg.first_iterations)
            self._started = True
        else:
            self._iterate(cfg.iterations)
        err = 1.0 - np.sum(self.robot_directions() * dirs, axis=1)
        if self.seeds_ok and err.max() > cfg.reseed_error:
            bad = [c for c in range(4) if max(err[2 * c], err[2 * c + 1]) > cfg.reseed_error]
            q_keep, e_keep = self._get_q(), err
            self._seed(dirs, Rf, bad)
            e_seed = 1.0 - np.sum(self.robot_directions() * dirs, axis=1)
            if e_seed.sum() < e_keep.sum() - cfg.reseed_error:  # the seed is clearly better
                self._iterate(cfg.reseed_iterations)
                err = 1.0 - np.sum(self.robot_directions() * dirs, axis=1)
            if err is e_keep or err.sum() > e_keep.sum():
                self._set_q(q_keep)
                err = e_keep
        q = np.clip(self._get_q(), self.lower, self.upper)
        at_limit = (q - self.lower < cfg.limit_margin) | (self.upper - q < cfg.limit_margin)
        clamped = False
        for c, sl in enumerate(_CHAIN_SLICES):
            if at_limit[sl].any() and max(err[2 * c], err[2 * c + 1]) > cfg.clamp_error:
                clamped = True
        return q, np.maximum(err, 0.0), clamped

    # -- whole motions ------------------------------------------------------------------------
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
                parents=_REQUIRED_PARENTS,
                config=cfg.filter,
                smooth=cfg.smooth,
                trunk_pairs=((_J["l_hip"], _J["r_hip"]), (_J["l_shoulder"], _J["r_shoulder"])),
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
        feet = _flat_foot_targets(R)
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
        thigh = np.linalg.norm(p[:, _J["l_knee"]] - p[:, _J["l_hip"]], axis=-1)
        shank = np.linalg.norm(p[:, _J["l_ankle"]] - p[:, _J["l_knee"]], axis=-1)
        thigh_r = np.linalg.norm(p[:, _J["r_knee"]] - p[:, _J["r_hip"]], axis=-1)
        shank_r = np.linalg.norm(p[:, _J["r_ankle"]] - p[:, _J["r_knee"]], axis=-1)
        person_leg = float(np.median(0.5 * (thigh + shank + thigh_r + shank_r)))
        s = self.leg_length / person_leg if person_leg > _EPS else 1.0
        mid_hips = 0.5 * (p[:, _J["l_hip"]] + p[:, _J["r_hip"]])
        root_pos = s * mid_hips + np.einsum("tij,j->ti", R, self.trunk_from_hips)
        return {
            "q": q,
            "dt": out_dt,
            "root_quat": _rot_to_quat(R),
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
                12, dt, parents=_REQUIRED_PARENTS, config=cfg.filter, scale=scale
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
        return body_scale(
            pos,
            ok,
            ((_J["l_hip"], _J["r_hip"]), (_J["l_shoulder"], _J["r_shoulder"])),
            nominal_trunk,
        )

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
        foot = _flat_foot_targets(R)[0]
        q, err, clamped = self.retargeter.solve_frame(dirs, foot)
        self._last = q
        return q, float(err.mean()), flags | FLAG_CLAMPED * clamped


def result_from_arrays(
    arrays: Mapping[str, np.ndarray],
    *,
    meta: Mapping[str, object],
    label_names: Mapping[int, str] | None = None,
) -> RetargetResult:
    """Wrap the dict of :meth:`Retargeter.retarget_arrays` in a :class:`RetargetResult`."""
    n = arrays["q"].shape[0]
    labels = arrays.get("labels")
    return RetargetResult(
        q=np.asarray(arrays["q"]), dt=float(arrays["dt"]),
        root_quat=np.asarray(arrays["root_quat"]),
        root_pos=np.asarray(arrays["root_pos"]), quality=np.asarray(arrays["quality"]),
        limb_error=np.asarray(arrays["limb_error"]), flags=np.asarray(arrays["flags"]),
        labels=np.full(n, -1, np.int64) if labels is None else np.asarray(labels, np.int64),
        label_names=dict(label_names or {}), joint_names=tuple(robot_model.JOINT_NAMES),
        meta={"format_version": 1, **dict(meta)}, positions=arrays.get("positions"),
    )  # fmt: skip
