"""The support schedule of a joint trajectory, from the foot heights of its own kinematics.

A generated pattern (:class:`mimetic.symbols.generation.MotionGenerator`, paper Eq. 6-7) is a
joint trajectory only: the HMM carries no contact information. The whole-body controller
(:class:`mimetic_control.support.SupportSchedule`) needs to know which foot carries the robot,
and it needs the single-support label *before* the swing foot lifts (it first moves the CoM
over the stance foot, in double support). :func:`support_from_motion` reads the schedule from
the pattern itself:

1. forward kinematics of every frame (:class:`mimetic_robot.body_points.BodyPoints`), once
   with the left sole planted flat and once with the right: ``h_right`` = height of the
   right sole above the planted left one, ``h_left`` the other way round [m] (sole centres;
   each foot is measured with the *other* foot flat on the floor, as the controller will hold
   it, so the swing foot's own pitch does not tilt the comparison);
2. both heights are averaged over a centred ``smooth_s`` window (generated patterns jitter:
   the imitation space's variance floor gives ~4 mm of frame-to-frame foot-height noise); a
   frame is a *lift* of the left foot when ``h_left > lift_m`` and ``h_left > h_right`` (and
   the other way round for the right foot); runs of lift frames shorter than ``min_lift_s``
   are jitter and ignored;
3. every run of lift frames of one foot is extended by ``lead_s`` before its first frame and
   ``lag_s`` after its last, and labelled with the *other* foot (the stance side); the rest is
   ``"double"``. Extended runs of the same side that touch are merged; runs of opposite sides
   that would overlap are split half-way between them.

The lead and the lag reproduce the procedural library's timing
(:mod:`mimetic_robot.motion_patterns`: the label switches to the stance side in the middle of
the pre-lift hold and back to ``"double"`` in the middle of the post-landing hold). They were
chosen on the library's own demonstrations, which carry their true labels (the labels are the
check only; they are never read here): 50 demonstrations per pattern, random amplitude
0.8-1.2, speed 0.8-1.25 and the library's variation 1.0 (as ``mimetic demo`` trains),
``default_rng(0)``, ``lift_m`` = 12 mm, ``smooth_s`` = 0.15 s, ``min_lift_s`` = 0.1 s; on a
grid of lead and lag 0.10-0.40 s the frame agreement of the single-support patterns is
highest at lead = lag = 0.20 s (0.981; 0.20 / 0.24 s: 0.978; 0.10 / 0.10 s: 0.926;
0.30 / 0.30 s: 0.939). Frames labelled as the library labels them, per pattern, at the
defaults:

=============  =================  ===========  ===========================================
pattern        mean agreement     worst demo   switch time, ours - library: mean (max |.|)
=============  =================  ===========  ===========================================
leg_guard      0.984              0.950        on -6 ms (90), off +5 ms (90)
kick_left      0.980              0.963        on -8 ms (60), off -10 ms (90)
kick_right     0.981              0.953        on -10 ms (60), off -14 ms (120)
the other six  1.000              1.000        all ``"double"``: no sole rises
=============  =================  ===========  ===========================================

The stance side is right for every frame either schedule calls single support in a left-foot
pattern (and left in the right kick). The residual is the speed: the library's holds last
0.12 s / speed, the lead and lag are fixed. ``tests/test_support_schedule.py`` checks a
smaller draw (>= 0.93 for every demonstration, >= 0.97 on average per pattern).
"""

from __future__ import annotations

import numpy as np
from mimetic_robot.body_points import PARTS, BodyPoints
from mimetic_robot.description import N_JOINTS

from mimetic.errors import DataFormatError

__all__ = [
    "LEAD_S", "LAG_S", "SMOOTH_S", "MIN_LIFT_S", "foot_lifts", "support_from_lifts",
    "support_from_motion",
]  # fmt: skip

LEAD_S = 0.20
"""[s] the single-support label starts this long before the swing sole rises ``lift_m``."""
LAG_S = 0.20
"""[s] and ends this long after it is back below ``lift_m``."""

SMOOTH_S = 0.15
"""[s] centred moving-average window of the sole heights."""
MIN_LIFT_S = 0.1
"""[s] shortest lift taken for a step."""

_L, _R = PARTS.index("l_sole"), PARTS.index("r_sole")


def _check_q(q: np.ndarray) -> np.ndarray:
    Q = np.asarray(q, dtype=np.float64)
    if Q.ndim != 2 or Q.shape[1] != N_JOINTS or Q.shape[0] < 1:
        raise DataFormatError(f"expected a joint trajectory (T >= 1, {N_JOINTS}) [rad], got "
                              f"shape {Q.shape}", field="q")
    if not np.isfinite(Q).all():
        raise DataFormatError("contains NaN or inf", field="q")
    return Q


def _check_params(positive: dict[str, float], non_negative: dict[str, float]) -> None:
    for group, strict in ((positive, True), (non_negative, False)):
        for name, v in group.items():
            ok = isinstance(v, int | float | np.integer | np.floating) and np.isfinite(v)
            if not ok or (v <= 0 if strict else v < 0):
                raise DataFormatError(f"must be a finite number {'> 0' if strict else '>= 0'}"
                                      f", got {v!r}", field=name)


def foot_lifts(q: np.ndarray, body: BodyPoints | None = None) -> np.ndarray:
    """Heights ``(T, 2)`` [m] of the left and the right sole above the other, planted, sole.

    Column 0: the left sole's centre above the floor with the right sole planted flat at its
    guard-stance place; column 1 the other way round (module doc, step 1). Both are ~0 in
    double support.

    Args:
        q: ``(T, 20)`` joint angles [rad] in ``JOINT_NAMES`` order.
        body: a :class:`BodyPoints` to reuse (default: a new one).
    """
    Q = _check_q(q)
    bp = BodyPoints() if body is None else body
    out = np.empty((Q.shape[0], 2))
    for i, qi in enumerate(Q):
        on_right = bp.points(qi, "right")
        on_left = bp.points(qi, "left")
        out[i, 0] = on_right[_L, 2] - on_right[_R, 2]
        out[i, 1] = on_left[_R, 2] - on_left[_L, 2]
    return out


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[(first, last + 1), ...]`` of the runs of True in ``mask``."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(),
                    strict=True))


def support_from_motion(
    q: np.ndarray,
    dt: float,
    *,
    lift_m: float = 0.012,
    lead_s: float = LEAD_S,
    lag_s: float = LAG_S,
    smooth_s: float = SMOOTH_S,
    min_lift_s: float = MIN_LIFT_S,
    body: BodyPoints | None = None,
) -> np.ndarray:
    """Support labels of a joint trajectory from the FK foot heights of the pattern itself.

    The schedule comes from forward-kinematics foot heights of the (generated) pattern, never
    from a library's labels (module doc): the foot that rises more than ``lift_m`` above the
    other is the swing foot, the other one carries the robot, from ``lead_s`` before the lift
    to ``lag_s`` after the landing.

    Args:
        q: ``(T, 20)`` joint angles [rad] in ``JOINT_NAMES`` order, frames ``dt`` apart.
        dt: frame period [s].
        lift_m: sole height [m] above the other sole that makes a foot the swing foot.
        lead_s: the stance label starts this long [s] before the first lifted frame.
        lag_s: and ends this long [s] after the last lifted frame.
        smooth_s: the sole heights are averaged over this centred window [s] first
            (jitter of generated patterns; 0 or one frame: none).
        min_lift_s: shorter lifts [s] (after smoothing) are jitter, not steps: ignored.
        body: a :class:`BodyPoints` to reuse (default: a new one).

    Returns:
        ``(T,)`` array of ``"double"``, ``"left"`` or ``"right"`` (the supporting foot/feet).

    Raises:
        DataFormatError: ``q`` not a finite ``(T >= 1, 20)`` array; ``dt`` or ``lift_m`` not
            > 0; ``lead_s``, ``lag_s``, ``smooth_s`` or ``min_lift_s`` negative (or any of
            them not finite).
    """
    Q = _check_q(q)
    _check_params({"dt": dt, "lift_m": lift_m}, {"lead_s": lead_s, "lag_s": lag_s,
                                                 "smooth_s": smooth_s, "min_lift_s": min_lift_s})
    return support_from_lifts(foot_lifts(Q, body), dt, lift_m=lift_m, lead_s=lead_s,
                              lag_s=lag_s, smooth_s=smooth_s, min_lift_s=min_lift_s)


def _smooth(h: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average of ``h (T, 2)`` over ``n`` frames (edges: repeated end rows)."""
    if n <= 1 or h.shape[0] < 2:
        return h
    a, b = (n - 1) // 2, n // 2
    pad = np.concatenate([np.repeat(h[:1], a, 0), h, np.repeat(h[-1:], b, 0)])
    c = np.cumsum(np.concatenate([np.zeros((1, 2)), pad]), axis=0)
    return (c[n:] - c[:-n]) / n


def support_from_lifts(
    h: np.ndarray, dt: float, *, lift_m: float = 0.012, lead_s: float = LEAD_S,
    lag_s: float = LAG_S, smooth_s: float = SMOOTH_S, min_lift_s: float = MIN_LIFT_S,
) -> np.ndarray:
    """Steps 2-3 of the module doc: support labels ``(T,)`` from sole heights ``h (T, 2)`` [m]
    (:func:`foot_lifts`); the other arguments as in :func:`support_from_motion`."""
    H = np.asarray(h, dtype=np.float64)
    if H.ndim != 2 or H.shape[1] != 2 or H.shape[0] < 1 or not np.isfinite(H).all():
        raise DataFormatError(f"expected finite sole heights (T >= 1, 2) [m], got shape "
                              f"{H.shape}", field="h")
    _check_params({"dt": dt, "lift_m": lift_m}, {"lead_s": lead_s, "lag_s": lag_s,
                                                 "smooth_s": smooth_s, "min_lift_s": min_lift_s})
    T = H.shape[0]
    H = _smooth(H, int(round(smooth_s / dt)))
    up_left = (H[:, 0] > lift_m) & (H[:, 0] > H[:, 1])
    up_right = (H[:, 1] > lift_m) & (H[:, 1] > H[:, 0])
    lead, lag = int(round(lead_s / dt)), int(round(lag_s / dt))
    shortest = int(round(min_lift_s / dt))
    # (raw first, raw stop, stance side), in time order; too short a lift is jitter
    runs = sorted([(a, b, "right") for a, b in _runs(up_left) if b - a >= shortest]
                  + [(a, b, "left") for a, b in _runs(up_right) if b - a >= shortest])
    spans: list[list] = []  # [start, stop, stance, raw stop]
    for a, b, stance in runs:
        start, stop = max(a - lead, 0), min(b + lag, T)
        if spans and spans[-1][2] == stance and start <= spans[-1][1]:
            spans[-1][1] = max(spans[-1][1], stop)
            spans[-1][3] = b
            continue
        if spans and start < spans[-1][1]:  # the other foot: split half-way between the lifts
            cut = (spans[-1][3] + a + 1) // 2
            spans[-1][1] = min(spans[-1][1], cut)
            start = max(start, cut)
        spans.append([start, stop, stance, b])
    out = np.full(T, "double", dtype="<U6")
    for start, stop, stance, _ in spans:
        out[start:stop] = stance
    return out
