"""The relation between two parties: the one definition of the relation features.

Joint angles alone cannot tell approaching from departing, nor a punch that lands from one that
misses: what defines most two-person interactions is how far apart the two are, whether one
closes in on the other, and where the striking limbs are relative to the partner's body. This
module computes that relation from **key points in metres** (z-up world, any horizontal
origin) of both parties, before retargeting loses it. It is pure numpy and serves every user:
training and evaluation on two-person recordings (:mod:`mimetic_robot.interaction_data` makes
key points from skeletons), the virtual fight (the same key points from the robot's and the
procedural person's forward kinematics) and the live stream (:class:`RelationTracker`, one
frame at a time, gives exactly the batch values).

**Key points** (:data:`KEY_POINTS`, an array ``(T, 10, 3)`` [m] per party): pelvis, head, both
shoulders, both hips, both hands (wrist or fist), both feet (ankle or sole). Shoulders and hips
only give the body's left-right axis (any point on each side will do, e.g. upper-arm and thigh
centres); the pelvis is the mid-hips where a source has no pelvis point.

**Feature vector** of one party ("own") relative to its partner, per frame
(:data:`RELATION_FEATURES`, in this order; :data:`RELATION_UNITS`):

====  ===================  =======  ==========================================================
 0    ``distance``          m        horizontal distance pelvis to pelvis
 1    ``closing_speed``     m/s      ``-(d(t) - d(t-k)) / (k dt)``: > 0 while the two close in
 2    ``approach_speed``    m/s      own pelvis's horizontal displacement over the same lag,
                                     along the unit direction to the partner at ``t``, per
                                     second: > 0 when *this* party moves towards the other
 3    ``facing``            1        cos of the angle between own horizontal heading and the
                                     direction to the partner (1: faces the partner, -1: turned
                                     away)
 4    ``partner_facing``    1        the same for the partner towards this party
 5    ``l_hand_to_body``    m        own left hand to the partner's body (the segment from the
                                     partner's pelvis to its head), 3-D distance
 6    ``r_hand_to_body``    m        right hand, likewise
 7    ``l_foot_to_body``    m        left foot, likewise
 8    ``r_foot_to_body``    m        right foot, likewise
 9    ``hand_to_hand``      m        nearest of own hands to the nearest of the partner's hands
====  ===================  =======  ==========================================================

Heading: the horizontal forward direction ``left x up`` with ``left`` = normalised sum of the
shoulder axis (left - right shoulder) and the hip axis (left - right hip), as the retargeting's
trunk frame. Speeds are *causal* backward differences over ``k = max(1, round(lag_s / dt))``
frames (default :data:`DEFAULT_LAG_S` = 0.2 s, which smooths Kinect jitter at 15-30 fps); in
the first ``k`` frames the lag is the available history (``t`` frames), and 0 at ``t = 0``.

**Units and scaling.** SI units; every feature is O(1) (metres, metres per second, cosines),
the same order as joint angles in radians, so they sit beside the retargeted joint angles
unscaled (:func:`observation`). The Gaussian-HMM likelihoods of the symbol level do not depend
on a per-feature scale except through the variance floor (``min_var``: 1e-4, i.e. a 1 cm or
1 cm/s standard deviation). ``length_scale`` [m] divides every length and speed (default 1:
metres); bodies of very different size (the robot is about 0.5 m tall, people about 1.7 m)
can be compared by passing each body's size relative to a reference (:func:`body_length`).

Input must be finite (fill tracker gaps before, e.g. by interpolation over time).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from mimetic.errors import DataFormatError

__all__ = [
    "KEY_POINTS",
    "KEY_INDEX",
    "RELATION_FEATURES",
    "RELATION_UNITS",
    "N_RELATION",
    "DEFAULT_LAG_S",
    "lag_frames",
    "heading",
    "body_length",
    "relation_features",
    "relation_pair",
    "observation",
    "RelationTracker",
    "TwoPartyRecording",
]

#: The key points of one party, in this order (``(T, 10, 3)`` arrays) [m].
KEY_POINTS: tuple[str, ...] = (
    "pelvis", "head", "l_shoulder", "r_shoulder", "l_hip", "r_hip", "l_hand", "r_hand",
    "l_foot", "r_foot",
)  # fmt: skip
#: Index of each key point.
KEY_INDEX: dict[str, int] = {n: i for i, n in enumerate(KEY_POINTS)}
#: The relation features, in the order of the feature vector (module docstring).
RELATION_FEATURES: tuple[str, ...] = (
    "distance", "closing_speed", "approach_speed", "facing", "partner_facing",
    "l_hand_to_body", "r_hand_to_body", "l_foot_to_body", "r_foot_to_body", "hand_to_hand",
)  # fmt: skip
#: Unit of each relation feature (before ``length_scale``).
RELATION_UNITS: dict[str, str] = {
    "distance": "m", "closing_speed": "m/s", "approach_speed": "m/s", "facing": "1",
    "partner_facing": "1", "l_hand_to_body": "m", "r_hand_to_body": "m",
    "l_foot_to_body": "m", "r_foot_to_body": "m", "hand_to_hand": "m",
}  # fmt: skip
#: Length of the feature vector.
N_RELATION = len(RELATION_FEATURES)
#: Default lag of the speed features [s].
DEFAULT_LAG_S = 0.2

_LIMBS = ("l_hand", "r_hand", "l_foot", "r_foot")
_EPS = 1e-9


def lag_frames(dt: float, lag_s: float = DEFAULT_LAG_S) -> int:
    """Frames of the speed lag: ``max(1, round(lag_s / dt))``."""
    if not (np.isfinite(dt) and dt > 0):
        raise DataFormatError(f"must be a frame period > 0 [s], got {dt!r}", field="dt")
    if not (np.isfinite(lag_s) and lag_s >= 0):
        raise DataFormatError(f"must be >= 0 [s], got {lag_s!r}", field="lag_s")
    return max(1, int(round(float(lag_s) / float(dt))))


def _check_points(p: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(p, dtype=np.float64)
    if a.ndim != 3 or a.shape[1:] != (len(KEY_POINTS), 3) or a.shape[0] < 1:
        raise DataFormatError(f"expected key points of shape (T>=1, {len(KEY_POINTS)}, 3) "
                              f"[m] in the order {', '.join(KEY_POINTS)}, got {a.shape}",
                              field=name)
    if not np.isfinite(a).all():
        t = int(np.flatnonzero(~np.isfinite(a).all(axis=(1, 2)))[0])
        raise DataFormatError(f"frame {t} is not finite (fill tracker gaps first)", field=name)
    return a


def heading(points: np.ndarray) -> np.ndarray:
    """Horizontal unit heading ``(T, 2)`` (x, y) of key points ``(T, 10, 3)`` (module doc)."""
    p = np.asarray(points, dtype=np.float64)
    sh = p[:, KEY_INDEX["l_shoulder"], :2] - p[:, KEY_INDEX["r_shoulder"], :2]
    hp = p[:, KEY_INDEX["l_hip"], :2] - p[:, KEY_INDEX["r_hip"], :2]
    left = _unit(_unit(sh) + _unit(hp))
    # forward = left x up (z): (lx, ly, 0) x (0, 0, 1) = (ly, -lx, 0)
    return np.stack([left[:, 1], -left[:, 0]], axis=-1)


def body_length(points: np.ndarray) -> float:
    """Median pelvis-to-head distance [m] of key points ``(T, 10, 3)``: a body-size figure
    for ``length_scale`` (divide two bodies' figures to compare their relations)."""
    p = _check_points(points, "points")
    return float(np.median(np.linalg.norm(p[:, KEY_INDEX["head"]] - p[:, KEY_INDEX["pelvis"]],
                                          axis=-1)))


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, _EPS)


def _to_segment(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points ``q (T, K, 3)`` to the segments ``a (T, 3)``-``b (T, 3)``."""
    ab = (b - a)[:, None, :]
    aq = q - a[:, None, :]
    den = np.maximum((ab * ab).sum(axis=-1), _EPS)
    s = np.clip((aq * ab).sum(axis=-1) / den, 0.0, 1.0)
    return np.linalg.norm(aq - s[..., None] * ab, axis=-1)


def _static(own: np.ndarray, partner: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-frame ``(features without the speeds (T, N), direction to partner (T, 2),
    horizontal pelvis (T, 2))``."""
    T = own.shape[0]
    pel, head = KEY_INDEX["pelvis"], KEY_INDEX["head"]
    delta = partner[:, pel, :2] - own[:, pel, :2]
    dist = np.linalg.norm(delta, axis=-1)
    u = delta / np.maximum(dist, _EPS)[:, None]
    out = np.zeros((T, N_RELATION))
    out[:, 0] = dist
    out[:, 3] = (heading(own) * u).sum(axis=-1)
    out[:, 4] = -(heading(partner) * u).sum(axis=-1)
    limbs = own[:, [KEY_INDEX[k] for k in _LIMBS]]
    out[:, 5:9] = _to_segment(limbs, partner[:, pel], partner[:, head])
    hands = [KEY_INDEX["l_hand"], KEY_INDEX["r_hand"]]
    hh = own[:, hands, None, :] - partner[:, None, hands, :]
    out[:, 9] = np.linalg.norm(hh, axis=-1).reshape(T, 4).min(axis=1)
    return out, u, own[:, pel, :2]


def relation_features(
    own: np.ndarray,
    partner: np.ndarray,
    dt: float,
    *,
    lag_s: float = DEFAULT_LAG_S,
    length_scale: float = 1.0,
) -> np.ndarray:
    """The relation features ``(T, 10)`` of ``own`` relative to ``partner`` (module doc).

    Args:
        own, partner: key points ``(T, 10, 3)`` [m] (:data:`KEY_POINTS` order), same world
            frame, z up, same ``T``.
        dt: frame period [s].
        lag_s: lag of the speed features [s].
        length_scale: lengths and speeds are divided by this [m] (default 1: metres).

    Raises:
        DataFormatError: bad shapes, non-finite points (naming the frame), bad ``dt``.
    """
    a = _check_points(own, "own")
    b = _check_points(partner, "partner")
    if a.shape != b.shape:
        raise DataFormatError(f"own has {a.shape[0]} frames, partner {b.shape[0]}; expected "
                              "the same", field="partner")
    if not (np.isfinite(length_scale) and length_scale > 0):
        raise DataFormatError(f"must be > 0 [m], got {length_scale!r}", field="length_scale")
    k = lag_frames(dt, lag_s)
    out, u, pel = _static(a, b)
    T = a.shape[0]
    t = np.arange(T)
    back = np.maximum(t - k, 0)
    span = np.maximum(t - back, 1) * float(dt)
    out[:, 1] = -(out[:, 0] - out[back, 0]) / span
    out[:, 2] = ((pel - pel[back]) * u).sum(axis=-1) / span
    out[0, 1:3] = 0.0
    out[:, [0, 1, 2, 5, 6, 7, 8, 9]] /= float(length_scale)
    return out


def relation_pair(
    actor: np.ndarray, reactor: np.ndarray, dt: float, *, lag_s: float = DEFAULT_LAG_S,
    length_scale: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Both parties' relation features: ``(actor's (T, 10), reactor's (T, 10))``."""
    return (relation_features(actor, reactor, dt, lag_s=lag_s, length_scale=length_scale),
            relation_features(reactor, actor, dt, lag_s=lag_s, length_scale=length_scale))


def observation(q: np.ndarray, relation: np.ndarray, *, relation_weight: float = 1.0
                ) -> np.ndarray:
    """One party's observation ``[q (T, n_q) [rad]; relation_weight * relation (T, 10)]``,
    the feature vector of the proto-symbol spaces of two-person data."""
    qa = np.asarray(q, dtype=np.float64)
    ra = np.asarray(relation, dtype=np.float64)
    if qa.ndim != 2 or ra.ndim != 2 or ra.shape[1] != N_RELATION or qa.shape[0] != ra.shape[0]:
        raise DataFormatError(f"expected q (T, n_q) and relation (T, {N_RELATION}) with the "
                              f"same T, got {qa.shape} and {ra.shape}", field="relation")
    return np.hstack([qa, float(relation_weight) * ra])


class RelationTracker:
    """Online relation features, one frame at a time (the live stream and the fight).

    ``push(own, partner)`` with key points ``(10, 3)`` [m] returns the feature vector
    ``(10,)`` of that frame, equal to row ``t`` of :func:`relation_features` over the frames
    pushed since the last :meth:`reset` (causal speeds over the same lag).

    Args:
        dt: frame period [s]. lag_s, length_scale: see :func:`relation_features`.
    """

    def __init__(self, dt: float, *, lag_s: float = DEFAULT_LAG_S,
                 length_scale: float = 1.0) -> None:
        self.k = lag_frames(dt, lag_s)
        self.dt = float(dt)
        if not (np.isfinite(length_scale) and length_scale > 0):
            raise DataFormatError(f"must be > 0 [m], got {length_scale!r}",
                                  field="length_scale")
        self.length_scale = float(length_scale)
        self._hist: deque[tuple[float, np.ndarray]] = deque(maxlen=self.k)

    def reset(self) -> None:
        """Forget the history (the next frame is frame 0)."""
        self._hist.clear()

    def push(self, own: np.ndarray, partner: np.ndarray) -> np.ndarray:
        """Features ``(10,)`` of one frame (see the class doc)."""
        a = _check_points(np.asarray(own, dtype=np.float64)[None], "own")
        b = _check_points(np.asarray(partner, dtype=np.float64)[None], "partner")
        out, u, pel = _static(a, b)
        f = out[0]
        if self._hist:
            d0, p0 = self._hist[0]
            span = len(self._hist) * self.dt
            f[1] = -(f[0] - d0) / span
            f[2] = float((pel[0] - p0) @ u[0]) / span
        self._hist.append((float(f[0]), pel[0].copy()))
        f[[0, 1, 2, 5, 6, 7, 8, 9]] /= self.length_scale
        return f


@dataclass(frozen=True, eq=False)
class TwoPartyRecording:
    """One recorded two-person interaction as the interaction level sees it.

    The actor (who initiates or attacks) plays the person, the reactor the robot's role.

    Attributes:
        name: identifier (the pair's folder). label: interaction class name.
        group: the recording group left out together in cross-validation (SBU: the set), or
            None. dt: frame period [s]. source: the actor's file.
        q_actor, q_reactor: ``(T, n_q)`` retargeted robot joint angles [rad].
        rel_actor, rel_reactor: ``(T, 10)`` each party's relation to the other
            (:func:`relation_features`, from the skeletons in metres).
    """

    name: str
    label: str
    group: str | None
    dt: float
    q_actor: np.ndarray
    q_reactor: np.ndarray
    rel_actor: np.ndarray
    rel_reactor: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        T = self.q_actor.shape[0]
        for f in ("q_reactor", "rel_actor", "rel_reactor"):
            a = getattr(self, f)
            if a.ndim != 2 or a.shape[0] != T or not np.isfinite(a).all():
                raise DataFormatError(f"expected a finite (T={T}, n) array, got {a.shape}",
                                      path=self.source or None, field=f)
        if self.rel_actor.shape[1] != N_RELATION or self.rel_reactor.shape[1] != N_RELATION:
            raise DataFormatError(f"expected {N_RELATION} relation features",
                                  path=self.source or None, field="rel_actor")

    @property
    def n_frames(self) -> int:
        """Frames ``T``."""
        return int(self.q_actor.shape[0])

    def actor_obs(self, relation_weight: float = 1.0) -> np.ndarray:
        """The person's observation ``[q_actor; w * rel_actor]`` (:func:`observation`)."""
        return observation(self.q_actor, self.rel_actor, relation_weight=relation_weight)

    def reactor_obs(self, relation_weight: float = 1.0) -> np.ndarray:
        """The robot role's observation ``[q_reactor; w * rel_reactor]``."""
        return observation(self.q_reactor, self.rel_reactor, relation_weight=relation_weight)
