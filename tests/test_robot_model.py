"""The robot description: MuJoCo and placo agree, limits, stand pose, passive standing."""

from __future__ import annotations

import subprocess
import sys

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from mimetic_robot import model as M


@pytest.fixture(scope="module")
def mj() -> tuple[mujoco.MjModel, mujoco.MjData]:
    return M.load_mujoco()


@pytest.fixture(scope="module")
def robot():
    return M.load_placo()


def _body(m: mujoco.MjModel, name: str) -> int:
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
    assert bid >= 0, name
    return bid


def _geom(m: mujoco.MjModel, name: str) -> int:
    gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
    assert gid >= 0, name
    return gid


def _random_qpos(m: mujoco.MjModel, rng: np.random.Generator) -> np.ndarray:
    lo, hi = M.joint_limits()
    q = rng.uniform(lo, hi)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    return M.make_mujoco_qpos(m, q, rng.uniform(-1.0, 1.0, 3), quat)


def test_names_and_sizes(mj, robot) -> None:
    m, _ = mj
    assert len(M.JOINT_NAMES) == 20 == len(set(M.JOINT_NAMES))
    assert m.nu == 20 and m.nq == 27 and m.nv == 26
    assert set(M.JOINT_NAMES) <= set(robot.joint_names())
    for frame in ("trunk", "left_foot", "right_foot", "left_hand", "right_hand"):
        assert _body(m, frame) >= 0
        assert frame in robot.frame_names()
    # no name shared between bodies, sites and joints (placo requirement)
    names = {}
    for obj in (mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_SITE, mujoco.mjtObj.mjOBJ_JOINT):
        n = {"body": m.nbody, "site": m.nsite, "joint": m.njnt}[obj.name[6:].lower()]
        for i in range(n):
            name = mujoco.mj_id2name(m, obj, i)
            if name:
                assert name not in names, f"{name} is a {names.get(name)} and a {obj.name}"
                names[name] = obj.name
    # actuators drive their joint, same name
    act = M.actuator_indices(m)
    for i, name in enumerate(M.JOINT_NAMES):
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, int(act[i])) == name


def test_mujoco_and_placo_agree(mj, robot) -> None:
    m, _ = mj
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    mass_mj = float(m.body_subtreemass[_body(m, "trunk")])
    assert robot.total_mass() == pytest.approx(mass_mj, rel=1e-9)
    assert 3.0 <= mass_mj <= 7.0
    for _ in range(20):
        qpos = _random_qpos(m, rng)
        d.qpos[:] = qpos
        mujoco.mj_forward(m, d)
        q = M.mujoco_qpos_to_placo_q(m, qpos, robot)
        robot.state.q = q
        robot.update_kinematics()
        np.testing.assert_allclose(robot.com_world(), d.subtree_com[_body(m, "trunk")], atol=1e-6)
        for frame in ("trunk", "left_foot", "right_foot", "left_hand", "right_hand"):
            T = robot.get_T_world_frame(frame)
            b = _body(m, frame)
            np.testing.assert_allclose(T[:3, 3], d.xpos[b], atol=1e-6, err_msg=frame)
            np.testing.assert_allclose(T[:3, :3], d.xmat[b].reshape(3, 3), atol=1e-6)
        # the conversions are inverse of each other
        np.testing.assert_allclose(M.placo_q_to_mujoco_qpos(robot, q, m), qpos, atol=1e-12)
        np.testing.assert_allclose(
            M.joints_from_mujoco_qpos(m, qpos), q[M.placo_q_indices(robot)], atol=0
        )


def test_placo_collision_objects_match_mujoco_geoms(mj, robot) -> None:
    m, _ = mj
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    pdata = robot.model.createData()
    cm = robot.collision_model
    gdata = pin.GeometryData(cm)
    index = M.placo_collision_pairs(robot)
    assert len(index) == len(M.SELF_COLLISION_PAIRS) == len(cm.collisionPairs) == m.npair
    for _ in range(5):
        qpos = _random_qpos(m, rng)
        d.qpos[:] = qpos
        mujoco.mj_forward(m, d)
        pin.updateGeometryPlacements(
            robot.model, pdata, cm, gdata, M.mujoco_qpos_to_placo_q(m, qpos, robot)
        )
        for (a, b), (ia, ib) in zip(M.SELF_COLLISION_PAIRS, index, strict=True):
            for name, k in ((a, ia), (b, ib)):
                np.testing.assert_allclose(
                    gdata.oMg[k].translation, d.geom_xpos[_geom(m, name)], atol=1e-9, err_msg=name
                )


def test_self_collision_pairs_are_the_mjcf_pairs(mj) -> None:
    m, _ = mj
    pairs = {
        tuple(sorted(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(g)) for g in p))
        for p in zip(m.pair_geom1, m.pair_geom2, strict=True)
    }
    assert pairs == {tuple(sorted(p)) for p in M.SELF_COLLISION_PAIRS}
    assert len(pairs) == len(M.SELF_COLLISION_PAIRS) >= 20
    # no robot geom pair collides through the bit masks (only the explicit pairs)
    robot_geoms = M.robot_geom_ids(m)
    for i in robot_geoms:
        for j in robot_geoms:
            assert not (m.geom_contype[i] & m.geom_conaffinity[j])


def test_joint_limits_match_placo(robot, mj) -> None:
    m, _ = mj
    lo, hi = M.joint_limits()
    assert np.all(lo < hi)
    idx = M.placo_q_indices(robot)
    np.testing.assert_allclose(robot.model.lowerPositionLimit[idx], lo, atol=1e-12)
    np.testing.assert_allclose(robot.model.upperPositionLimit[idx], hi, atol=1e-12)
    # servo ctrl range = joint range
    np.testing.assert_allclose(m.actuator_ctrlrange[M.actuator_indices(m)], np.c_[lo, hi])
    v, tau = M.velocity_limits(), M.torque_limits()
    assert v.shape == tau.shape == (20,)
    assert np.all((v > 3.0) & (v <= 15.0)) and np.all((tau >= 1.0) & (tau <= 6.0))
    vidx = M.placo_v_indices(robot)
    np.testing.assert_allclose(robot.model.velocityLimit[vidx], v)
    np.testing.assert_allclose(robot.model.effortLimit[vidx], tau)
    assert np.all((M.STAND_POSE > lo) & (M.STAND_POSE < hi))


def test_stand_pose_feet_flat_no_contacts(mj) -> None:
    m, d = mj
    robot = M.load_placo()  # fresh: its state must be the stance
    mujoco.mj_forward(m, d)
    assert 0.45 <= M.stand_height() + 0.25 <= 0.6  # head top is 0.237 m above the pelvis
    for foot in M.FOOT_FRAMES.values():
        b = _body(m, foot)
        assert abs(d.xpos[b, 2]) < 1e-9
        np.testing.assert_allclose(d.xmat[b].reshape(3, 3), np.eye(3), atol=1e-9)
    assert M.self_contacts(m, d) == []
    # floor contacts only from the soles (all four corners each), sinking the robot by 0.2 mm
    floor = _geom(m, "floor")
    soles = {_geom(m, "l_sole"), _geom(m, "r_sole")}
    d2 = mujoco.MjData(m)
    d2.qpos[:] = M.make_mujoco_qpos(m, M.STAND_POSE, np.array([0.0, 0.0, M.stand_height() - 2e-4]))
    mujoco.mj_forward(m, d2)
    touching = [c for c in d2.contact[: d2.ncon] if c.dist < 1e-6]
    for c in touching:
        assert floor in (c.geom1, c.geom2) and ({c.geom1, c.geom2} - {floor}) <= soles
    assert len(touching) == 8
    # clearance of every listed pair at the stand pose, MuJoCo and placo
    for a, b in M.SELF_COLLISION_PAIRS:
        assert mujoco.mj_geomDistance(m, d, _geom(m, a), _geom(m, b), 1.0, None) > 0.01, (a, b)
    assert min(x.min_distance for x in robot.distances()) > 0.01
    # placo's loaded state is the same stance
    left = robot.get_T_world_frame("left_foot")[:3, 3]
    np.testing.assert_allclose(left, d.xpos[_body(m, "left_foot")], atol=1e-9)


def test_scene_keyframe_is_stand_pose(mj) -> None:
    m, _ = mj
    k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand")
    np.testing.assert_allclose(m.key_qpos[k], M.make_mujoco_qpos(m, M.STAND_POSE), atol=1e-5)
    np.testing.assert_allclose(m.key_ctrl[k][M.actuator_indices(m)], M.STAND_POSE, atol=1e-5)


def test_self_contacts_are_detected(mj) -> None:
    m, _ = mj
    d = mujoco.MjData(m)
    q = np.array(M.STAND_POSE)
    i = M.JOINT_NAMES.index
    # swing the left forearm across the chest into the torso / right arm
    q[i("l_shoulder_pitch")], q[i("l_shoulder_roll")] = -0.6, -0.4
    q[i("l_shoulder_yaw")], q[i("l_elbow")] = -1.5, -2.0
    d.qpos[:] = M.make_mujoco_qpos(m, q)
    mujoco.mj_forward(m, d)
    hits = M.self_contacts(m, d)
    assert hits, "arm through the torso must be reported"
    assert all(
        tuple(sorted(h[:2])) in {tuple(sorted(p)) for p in M.SELF_COLLISION_PAIRS} for h in hits
    )


def test_stands_passively_on_servos(mj) -> None:
    m, _ = mj
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand"))
    d.ctrl[M.actuator_indices(m)] = M.STAND_POSE
    trunk = _body(m, "trunk")
    z0 = M.stand_height()
    max_tilt = 0.0
    for _ in range(int(3.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
        max_tilt = max(max_tilt, float(np.arccos(np.clip(d.xmat[trunk, 8], -1, 1))))
    assert abs(d.xpos[trunk, 2] - z0) < 0.01
    assert max_tilt < np.radians(3.0)
    assert np.abs(d.qvel).max() < 1e-2
    tau = np.abs(d.actuator_force[M.actuator_indices(m)])
    assert np.all(tau < 0.5 * M.torque_limits())
    assert M.self_contacts(m, d) == []


def test_placo_load_chatter_stays_out_of_stdout() -> None:
    """placo prints 'Loading model: ...' from C++ on every load; commands must not."""
    code = ("from mimetic_robot.model import load_placo\n"
            "load_placo(); load_placo(collision_pairs=False); print('done')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "done", out.stdout
    assert "Loading model" not in out.stderr
