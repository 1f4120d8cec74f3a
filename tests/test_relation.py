"""Relation features (mimetic.interaction.relation): values on constructed skeletons, the
online tracker, key points from skeletons and from the robot's body points, and real SBU
pairs (approaching closes in, departing opens up)."""

from __future__ import annotations

import numpy as np
import pytest
from mimetic_robot.body_points import PARTS, BodyPoints
from mimetic_robot.interaction_data import key_points_from_body_points, key_points_from_skeleton
from mimetic_robot.model import STAND_POSE

from mimetic.errors import DataFormatError
from mimetic.interaction.relation import (
    KEY_INDEX,
    KEY_POINTS,
    N_RELATION,
    RELATION_FEATURES,
    RelationTracker,
    heading,
    lag_frames,
    relation_features,
    relation_pair,
)
from mimetic.mocap.registry import load_motion

F = {n: i for i, n in enumerate(RELATION_FEATURES)}


def body(x: float, y: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """Key points (10, 3) of an upright 1.7 m person standing at (x, y), facing yaw [rad]
    (0: +x), arms down."""
    local = {"pelvis": (0, 0, 0.95), "head": (0, 0, 1.65), "l_shoulder": (0, 0.2, 1.45),
             "r_shoulder": (0, -0.2, 1.45), "l_hip": (0, 0.1, 0.95), "r_hip": (0, -0.1, 0.95),
             "l_hand": (0, 0.25, 0.8), "r_hand": (0, -0.25, 0.8), "l_foot": (0, 0.1, 0.05),
             "r_foot": (0, -0.1, 0.05)}
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return np.array([R @ np.array(local[k], dtype=float) for k in KEY_POINTS]) + [x, y, 0]


def walk(x0: float, v: float, T: int, dt: float, yaw: float = 0.0) -> np.ndarray:
    return np.stack([body(x0 + v * t * dt, yaw=yaw) for t in range(T)])


def test_distance_heading_and_limbs_of_two_people_facing_each_other():
    a = body(0.0)[None]
    b = body(2.0, yaw=np.pi)[None]  # 2 m ahead, facing back
    fa, fb = relation_pair(a, b, dt=1 / 15)
    for f in (fa, fb):
        assert f.shape == (1, N_RELATION)
        assert f[0, F["distance"]] == pytest.approx(2.0)
        assert f[0, F["facing"]] == pytest.approx(1.0)
        assert f[0, F["partner_facing"]] == pytest.approx(1.0)
        assert f[0, F["closing_speed"]] == 0.0 and f[0, F["approach_speed"]] == 0.0
        # a hand hangs 0.25 m to the side and 0.15 m below the pelvis, the end of the
        # partner's pelvis-head segment, 2 m ahead
        assert f[0, F["l_hand_to_body"]] == pytest.approx(np.sqrt(2**2 + 0.25**2 + 0.15**2))
        assert f[0, F["hand_to_hand"]] == pytest.approx(2.0)
    # turned away: facing -1 for the one who turned, partner_facing -1 for the other
    fa, fb = relation_pair(body(0.0, yaw=np.pi)[None], b, dt=1 / 15)
    assert fa[0, F["facing"]] == pytest.approx(-1.0)
    assert fb[0, F["partner_facing"]] == pytest.approx(-1.0)
    assert fb[0, F["facing"]] == pytest.approx(1.0)
    # side-on (90 deg): facing 0
    f = relation_features(body(0.0, yaw=np.pi / 2)[None], b, dt=1 / 15)
    assert f[0, F["facing"]] == pytest.approx(0.0, abs=1e-12)
    # a punch: the right fist at the partner's chest
    a = body(0.0)
    a[KEY_INDEX["r_hand"]] = (1.9, 0.0, 1.3)
    f = relation_features(a[None], b, dt=1 / 15)
    assert f[0, F["r_hand_to_body"]] == pytest.approx(0.1)
    assert f[0, F["l_hand_to_body"]] > 1.5


@pytest.mark.parametrize("v", [0.8, -0.6])
def test_approach_speed_sign_and_value(v):
    dt, T = 1 / 15, 20
    a = walk(0.0, v, T, dt)  # a walks along +x (towards b) when v > 0
    b = np.repeat(body(3.0, yaw=np.pi)[None], T, axis=0)
    fa, fb = relation_pair(a, b, dt)
    k = lag_frames(dt)
    assert k == 3
    # distance shrinks (v > 0) or grows (v < 0) by v per second
    np.testing.assert_allclose(fa[:, F["distance"]], 3.0 - v * np.arange(T) * dt)
    np.testing.assert_allclose(fa[1:, F["closing_speed"]], v, rtol=1e-9)
    np.testing.assert_allclose(fa[1:, F["approach_speed"]], v, rtol=1e-9)  # a moves
    np.testing.assert_allclose(fb[:, F["approach_speed"]], 0.0, atol=1e-12)  # b stands
    np.testing.assert_allclose(fb[1:, F["closing_speed"]], v, rtol=1e-9)  # shared
    assert fa[0, F["closing_speed"]] == 0.0  # no history at frame 0
    # walking backwards still faces the partner: facing stays 1 while departing
    np.testing.assert_allclose(fa[:, F["facing"]], 1.0)


def test_length_scale_scales_lengths_and_speeds_not_cosines():
    dt = 0.1
    a, b = walk(0.0, 0.5, 8, dt), walk(2.0, 0.0, 8, dt, yaw=np.pi)
    f1 = relation_features(a, b, dt)
    f2 = relation_features(a, b, dt, length_scale=2.0)
    cos = [F["facing"], F["partner_facing"]]
    rest = [i for i in range(N_RELATION) if i not in cos]
    np.testing.assert_allclose(f2[:, rest], f1[:, rest] / 2.0)
    np.testing.assert_allclose(f2[:, cos], f1[:, cos])


def test_tracker_equals_batch():
    rng = np.random.default_rng(3)
    dt, T = 1 / 30, 25
    a = walk(0.0, 0.7, T, dt) + rng.normal(0, 0.02, (T, len(KEY_POINTS), 3))
    b = walk(2.5, -0.2, T, dt, yaw=np.pi) + rng.normal(0, 0.02, (T, len(KEY_POINTS), 3))
    batch = relation_features(a, b, dt, lag_s=0.15)
    tr = RelationTracker(dt, lag_s=0.15)
    online = np.stack([tr.push(a[t], b[t]) for t in range(T)])
    np.testing.assert_allclose(online, batch, rtol=1e-12, atol=1e-12)
    tr.reset()
    np.testing.assert_allclose(tr.push(a[5], b[5]), relation_features(a[5:6], b[5:6], dt)[0])


def test_heading_of_a_person_facing_plus_y():
    np.testing.assert_allclose(heading(body(0, yaw=np.pi / 2)[None])[0], [0.0, 1.0], atol=1e-12)


def test_bad_input_is_named():
    good = body(0.0)[None]
    with pytest.raises(DataFormatError, match="key points of shape"):
        relation_features(good[:, :5], good, dt=0.1)
    bad = np.repeat(good, 3, axis=0)
    bad[2, 4, 1] = np.nan
    with pytest.raises(DataFormatError, match="frame 2 is not finite") as exc:
        relation_features(np.repeat(good, 3, axis=0), bad, dt=0.1)
    assert exc.value.field == "partner"
    with pytest.raises(DataFormatError, match="frame period"):
        relation_features(good, good, dt=0.0)
    with pytest.raises(DataFormatError, match="same"):
        relation_features(np.repeat(good, 2, axis=0), good, dt=0.1)


def test_robot_body_points_give_the_same_key_points():
    bp = BodyPoints()
    robot = bp.points(np.asarray(STAND_POSE))
    person = BodyPoints.place(robot, 0.5)  # a copy of the body 0.5 m ahead, facing the robot
    fr = relation_features(key_points_from_body_points(robot)[None],
                           key_points_from_body_points(person)[None], dt=0.03)[0]
    pelvis = robot[PARTS.index("pelvis")]
    assert fr[F["distance"]] == pytest.approx(np.hypot(0.5 - 2 * pelvis[0], 2 * pelvis[1]))
    assert 0.3 < fr[F["distance"]] < 0.7
    assert fr[F["facing"]] == pytest.approx(1.0, abs=1e-6)
    assert fr[F["partner_facing"]] == pytest.approx(1.0, abs=1e-6)


def test_sbu_pairs_approach_and_depart(dataset):

    root = dataset("sbu_kinect_interaction") / "Skeletons_Check" / "s01s02"
    speeds = {}
    for cls in ("01", "02"):  # approaching, departing
        a, b = (load_motion(root / cls / "001" / f"skeleton_{k}.mat") for k in "AB")
        ka, kb = key_points_from_skeleton(a), key_points_from_skeleton(b)
        hips = [a.joint_index(n) for n in ("left_hip", "right_hip")]
        np.testing.assert_allclose(ka[:, KEY_INDEX["pelvis"]], a.positions[:, hips].mean(axis=1))
        fa, fb = relation_pair(ka, kb, a.dt)
        speeds[cls] = (fa[:, F["approach_speed"]].mean(), fb[:, F["approach_speed"]].mean(),
                       fa[-1, F["distance"]] - fa[0, F["distance"]])
    # approaching: the actor walks in (> 0.2 m/s on average), the reactor stays, the gap shrinks
    assert speeds["01"][0] > 0.2 and abs(speeds["01"][1]) < 0.1 and speeds["01"][2] < -0.4
    # departing: the actor walks off, the gap grows
    assert speeds["02"][0] < -0.2 and abs(speeds["02"][1]) < 0.1 and speeds["02"][2] > 0.4
