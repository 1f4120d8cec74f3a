"""The whole-body QP: built from the config, inspectable without solving, solves at rest."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from mimetic_control.config import load_config
from mimetic_control.geometry import convex_hull, foot_corners, signed_margin
from mimetic_control.wbc import SIDES, build_wbc, set_posture, solve_wbc
from mimetic_robot import model as robot_model


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def test_build_has_every_task_and_constraint(cfg) -> None:
    prob = build_wbc(cfg)
    assert set(prob.feet) == set(SIDES)
    assert prob.foot_priority == {"left": "hard", "right": "hard"}
    assert prob.self_collision is not None
    assert prob.self_collision.self_collisions_margin == pytest.approx(cfg.self_collision.margin_m)
    assert prob.self_collision.self_collisions_trigger == pytest.approx(
        cfg.self_collision.trigger_m)
    assert prob.com_polygon.margin == pytest.approx(cfg.support.com_margin_m)
    assert len(prob.posture) >= 1
    # placo's collision pairs: the model's explicit list + the arm-leg pairs only the QP guards
    n_pairs = len(robot_model.SELF_COLLISION_PAIRS) + len(robot_model.QP_EXTRA_PAIRS)
    assert len(prob.robot.collision_model.collisionPairs) == n_pairs
    assert ("l_fist", "l_sole") in robot_model.QP_EXTRA_PAIRS
    # the polygon spans both soles; placo wants it clockwise
    poly = np.array(list(prob.com_polygon.polygon))
    area = 0.5 * np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    assert area < 0  # clockwise
    assert abs(area) > 0.01  # two soles 0.10 x 0.06 apart: > 100 cm^2


def test_build_without_self_collision(cfg) -> None:
    prob = build_wbc(cfg, self_collision=False)
    assert prob.self_collision is None
    assert len(prob.robot.collision_model.collisionPairs) == 0


def test_solve_at_rest_stays_at_stand_pose(cfg) -> None:
    prob = build_wbc(cfg)
    set_posture(prob, robot_model.STAND_POSE)
    for _ in range(5):
        q = solve_wbc(prob)
    np.testing.assert_allclose(q, robot_model.STAND_POSE, atol=1e-6)


def test_posture_reference_is_tracked_and_feet_stay(cfg) -> None:
    prob = build_wbc(cfg)
    T_left = np.array(prob.feet["left"].T_world_frame)
    q_ref = robot_model.STAND_POSE.copy()
    i = robot_model.JOINT_NAMES.index("l_shoulder_pitch")
    q_ref[i] -= 0.5
    set_posture(prob, q_ref)
    for _ in range(60):
        q = solve_wbc(prob)
    assert abs(q[i] - q_ref[i]) < 0.05
    T_now = np.array(prob.robot.get_T_world_frame("left_foot"))
    np.testing.assert_allclose(T_now[:3, 3], T_left[:3, 3], atol=1e-4)


def test_velocity_limit_in_qp(cfg) -> None:
    prob = build_wbc(cfg)
    q_ref = robot_model.STAND_POSE.copy()
    i = robot_model.JOINT_NAMES.index("r_elbow")
    q_ref[i] = -0.3  # a large jump
    set_posture(prob, q_ref)
    q0 = prob.joints()
    q1 = solve_wbc(prob)
    vmax = robot_model.velocity_limits()[i] * cfg.limits.velocity_scale
    assert abs(q1[i] - q0[i]) <= vmax * cfg.wbc_dt + 1e-6


def test_joint_limits_in_qp(cfg) -> None:
    prob = build_wbc(cfg)
    lo, hi = robot_model.joint_limits()
    q_ref = robot_model.STAND_POSE.copy()
    i = robot_model.JOINT_NAMES.index("l_shoulder_yaw")
    q_ref[i] = hi[i] + 1.0
    set_posture(prob, q_ref)
    for _ in range(200):
        q = solve_wbc(prob)
    assert q[i] <= hi[i] - cfg.limits.joint_margin_rad + 1e-6


def test_self_collision_constraint_keeps_arms_off_the_torso(cfg) -> None:
    """Ask for an arm pose through the torso: with the constraint, no listed pair touches."""
    prob = build_wbc(cfg)
    q_ref = robot_model.STAND_POSE.copy()
    n = robot_model.JOINT_NAMES
    q_ref[n.index("l_shoulder_roll")] = -0.4
    q_ref[n.index("l_shoulder_yaw")] = 1.5
    q_ref[n.index("l_elbow")] = -2.4
    q_ref[n.index("l_shoulder_pitch")] = -1.2
    set_posture(prob, q_ref)
    for _ in range(150):
        solve_wbc(prob)
    dmin = min(d.min_distance for d in prob.robot.distances())
    assert dmin > 0.0
    # without the constraint the same request does collide (the test can fail)
    free = build_wbc(dataclasses.replace(cfg), self_collision=False)
    free.robot.load_collision_pairs  # noqa: B018 - API presence
    set_posture(free, q_ref)
    for _ in range(150):
        solve_wbc(free)
    qf = free.joints()
    prob2 = build_wbc(cfg)
    qq = np.array(prob2.robot.state.q)
    qq[prob2.q_idx] = qf
    prob2.robot.state.q = qq
    prob2.robot.update_kinematics()
    assert min(d.min_distance for d in prob2.robot.distances()) < 0.0


def test_geometry_signed_margin() -> None:
    sole = foot_corners(np.zeros(2), 0.0, 0.05, 0.03)
    assert signed_margin(np.zeros(2), sole) == pytest.approx(0.03)
    assert signed_margin(np.array([0.07, 0.0]), sole) == pytest.approx(-0.02)
    both = convex_hull(np.vstack([sole, sole + [0.0, 0.1]]))
    assert signed_margin(np.array([0.0, 0.05]), both) == pytest.approx(0.05)
