"""Scripted swing-foot steps: a push-recovery step or the step back to the guard stance.

A :class:`ScriptedStep` is taken by the support schedule
(:meth:`~mimetic_control.support.SupportSchedule.begin_step`) instead of the reference's own
swing foot: the foot rises to ``clearance_m`` while it moves to the planned pose
(:func:`swing_pose`, ``swing_s``), then descends onto the floor -- and on into it by
:data:`STEP_PRESS_M`, until the contact force is felt (:func:`descent_pose`, ``land_s``). A
pushed robot tips as a whole on its toes or sole edges while the plan keeps its feet flat and
its trunk upright; every target is therefore re-expressed relative to the *measured* trunk
(:func:`tilt_compensated`) so that the real foot reaches the planned place on the real floor.
Poses are (4, 4) homogeneous transforms [m]; times [s].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import placo

#: a scripted step's descent goes this far below the floor [m] (a tilted robot's floor is not
#: where the plan has it; the contact force ends the descent). 6 cm rather than 2: a pushed
#: robot tips by 10-20 deg, and the deeper descent reaches its real floor sooner (push sweep,
#: standing: backward 2.66 -> 3.16 N s, diagonals +0.25-0.3, forward and sideways +0.1)
STEP_PRESS_M = 0.06


def smoothstep(s: float) -> float:
    """Smooth 0 -> 1 ramp of the phase fraction ``s`` (clipped to [0, 1])."""
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


@dataclass
class ScriptedStep:
    """``side``'s foot to ``target`` (4, 4), flat on the floor (planned world): swing for
    ``swing_s`` [s] at least ``clearance_m`` [m] high, descend for ``land_s`` [s]. While it is
    in the air the CoM polygon is ``polygon`` ((N, 2) [m], CCW; None: the stance sole).
    ``t0`` [s] and ``start`` (4, 4) are set when the swing begins. ``recovery``: a push-
    recovery step (the plan is re-synchronised to the measured robot at its touchdown)."""

    side: str
    target: np.ndarray
    swing_s: float
    land_s: float
    clearance_m: float
    polygon: np.ndarray | None = None
    recovery: bool = True
    t0: float = 0.0
    start: np.ndarray | None = None


def swing_pose(step: ScriptedStep, t: float) -> np.ndarray:
    """Swing-foot pose at time ``t`` [s]: from ``start`` to above ``target`` (smoothstep in
    time), lifted to ``clearance_m`` over the first 40 % of the swing."""
    s = smoothstep((t - step.t0) / max(step.swing_s, 1e-6))
    T = np.asarray(placo.interpolate_frames(step.start, step.target, s)).copy()
    T[2, 3] = max(T[2, 3], step.clearance_m * smoothstep(2.5 * s))
    return T


def descent_pose(step: ScriptedStep, t_land: float) -> np.ndarray:
    """Pose ``t_land`` [s] into the descent: at ``target`` from ``clearance_m`` high down to
    :data:`STEP_PRESS_M` below the floor over ``land_s``."""
    s = smoothstep(t_land / max(step.land_s, 1e-6))
    T = np.asarray(step.target, dtype=float).copy()
    T[2, 3] = (1.0 - s) * step.clearance_m - s * STEP_PRESS_M
    return T


def tilt_compensated(T: np.ndarray, stance_plan: np.ndarray, stance_meas: np.ndarray,
                     base_plan: np.ndarray, base_meas: np.ndarray) -> np.ndarray:
    """A swing-foot target ``T`` meant on the real floor (planned world) re-expressed so the
    real foot gets there although the robot is tilted: ``T`` is shifted horizontally by the
    stance foot's measured-minus-planned position (``stance_meas`` (3,) vs ``stance_plan``
    (4, 4)), then taken relative to the measured trunk ``base_meas`` (4, 4) and given that same
    relative pose to the planned trunk ``base_plan`` (4, 4)."""
    world = np.asarray(T, dtype=float).copy()
    world[0, 3] += float(stance_meas[0]) - float(stance_plan[0, 3])
    world[1, 3] += float(stance_meas[1]) - float(stance_plan[1, 3])
    return np.asarray(base_plan) @ np.linalg.solve(base_meas, world)
