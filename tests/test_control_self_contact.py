"""The self-contact metric sees every pair of non-adjacent robot bodies, and the probe scenario
drives limbs into each other: no contact with the QP's avoidance, contacts without it."""

from __future__ import annotations

import dataclasses
import itertools

import mujoco
import numpy as np
import pytest
from mimetic_control.config import load_config
from mimetic_control.probe import probe_keyframes
from mimetic_control.self_contact import SelfContactMonitor
from mimetic_robot import model as robot_model
from mimetic_scenarios.runner import run_scenario
from mimetic_scenarios.schema import load_scenario, resolve_scenario_path

#: a pair the physics does not collide and the QP guards only through QP_EXTRA_PAIRS
UNLISTED = "l_fist|l_sole"


@pytest.fixture(scope="module")
def physics() -> mujoco.MjModel:
    return robot_model.load_mujoco()[0]


def _truth(m: mujoco.MjModel, qpos: np.ndarray, tol: float) -> set[str]:
    """Pairs of collision geoms on two different, non-adjacent bodies closer than ``tol``, by
    mj_geomDistance on the physics model (one call per pair)."""
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0
             and (m.geom_contype[g] or m.geom_conaffinity[g])]
    out = set()
    for a, b in itertools.combinations(geoms, 2):
        ba, bb = m.geom_bodyid[a], m.geom_bodyid[b]
        if ba == bb or m.body_parentid[ba] == bb or m.body_parentid[bb] == ba:
            continue
        if mujoco.mj_geomDistance(m, d, a, b, 1.0, None) < tol:
            names = sorted(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in (a, b))
            out.add("|".join(names))
    return out


def test_monitor_sees_exactly_the_non_adjacent_pairs_in_contact(physics) -> None:
    """Random joint configurations and the probe's poses: the monitor reports the pairs
    mj_geomDistance finds, among them pairs MuJoCo's own contact list never shows (not in the
    <pair> list)."""
    tol = 0.001
    mon = SelfContactMonitor(physics, tol)
    lo, hi = robot_model.joint_limits()
    rng = np.random.default_rng(3)
    listed = {"|".join(sorted(p)) for p in robot_model.SELF_COLLISION_PAIRS}
    seen_unlisted = set()
    n_contact = 0
    poses = [rng.uniform(lo, hi) for _ in range(300)] + [q for _, _, q in probe_keyframes()]
    for q in poses:
        qpos = robot_model.make_mujoco_qpos(physics, q)
        mon.reset()
        n = mon.check(qpos)
        truth = _truth(physics, qpos, tol)
        assert set(mon.pairs) == truth
        assert n == len(truth)
        n_contact += bool(truth)
        seen_unlisted |= truth - listed
    assert n_contact > 30  # random poses often make limbs meet
    assert UNLISTED in seen_unlisted  # a pair the physics does not collide (probe pose)
    # parent and child never count: the knee flexed to its limit buries the thigh's capsule
    # end in the shank's
    q = robot_model.STAND_POSE.copy()
    q[robot_model.JOINT_NAMES.index("l_knee")] = hi[robot_model.JOINT_NAMES.index("l_knee")]
    qpos = robot_model.make_mujoco_qpos(physics, q)
    assert mon.pair_distance(qpos, "l_thigh", "l_shank") < 0
    mon.reset()
    mon.check(qpos)
    assert "l_shank|l_thigh" not in mon.pairs


def test_guard_pose_and_hip_range_are_contact_free(physics) -> None:
    """No pair touches at the guard pose, and no thigh meets the pelvis over the hip's pitch
    range (the kicks reach a hip pitch of -1.9 rad; the thigh capsule used to enter the pelvis
    from -1.4 rad on)."""
    mon = SelfContactMonitor(physics, 0.001)
    assert mon.check(robot_model.make_mujoco_qpos(physics, robot_model.STAND_POSE)) == 0
    lo, hi = robot_model.joint_limits()
    J = robot_model.JOINT_NAMES
    for side in "lr":
        i_p, i_r = J.index(f"{side}_hip_pitch"), J.index(f"{side}_hip_roll")
        for hp in np.linspace(lo[i_p], hi[i_p], 12):
            for hr in np.linspace(lo[i_r], hi[i_r], 5):
                q = robot_model.STAND_POSE.copy()
                q[i_p], q[i_r] = hp, hr
                qpos = robot_model.make_mujoco_qpos(physics, q)
                assert mon.pair_distance(qpos, f"{side}_thigh", "pelvis") > 0.0, (side, hp, hr)


def _probe(enabled: bool) -> dict:
    path = resolve_scenario_path("self_contact_probe")
    cfg = load_config()
    cfg = dataclasses.replace(cfg, self_collision=dataclasses.replace(cfg.self_collision,
                                                                     enabled=enabled))
    return run_scenario(load_scenario(path), 0, cfg=cfg, scenario_path=path).metrics


def test_probe_without_avoidance_touches_and_the_metric_sees_unlisted_pairs() -> None:
    m = _probe(False)
    assert m["self_contacts"] > 0 and m["self_contact_steps"] > 0
    pairs = m["self_contact_pairs"]
    assert sum(pairs.values()) == m["self_contacts"]
    # the fist reaching back to the sole: a pair MuJoCo's contact list cannot show
    assert UNLISTED not in {"|".join(sorted(p)) for p in robot_model.SELF_COLLISION_PAIRS}
    assert pairs.get(UNLISTED, 0) > 10, pairs
    # ... and pairs the physics collides (arms crossed, knees together)
    assert pairs.get("l_fist|r_fist", 0) > 10 and pairs.get("l_shank|r_shank", 0) > 10, pairs
    assert m["self_contact_sample_hz"] == pytest.approx(load_config().rates.wbc_hz)


def test_probe_with_avoidance_keeps_every_pair_apart() -> None:
    m = _probe(True)
    assert m["self_contacts"] == 0, m["self_contact_pairs"]
    assert m["self_contact_pairs"] == {}
    assert not m["fell"]
    # the probe really ran: arms crossed, then more than 4 s on one foot
    assert m["single_support_s"] > 4.0
    assert m["qp_failures_unrecovered"] == 0 and m["aborted_lifts"] == 0
