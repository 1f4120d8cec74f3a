"""Motion patterns: limits, chaining, variation, support timeline, swing-foot clearance (FK)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from mimetic_robot import model as M
from mimetic_robot import motions as MO

from mimetic.errors import ConfigError

SINGLE = {"kick_left": "right", "kick_right": "left", "leg_guard": "right"}
_CORNERS = np.array([[sx * 0.05, sy * 0.03, 0.0] for sx in (-1, 1) for sy in (-1, 1)])


class _FK:
    """MuJoCo kinematics of the robot expressed in a foot frame."""

    def __init__(self) -> None:
        self.m = mujoco.MjModel.from_xml_path(str(M.MJCF_PATH))
        self.d = mujoco.MjData(self.m)
        self.body = {n: mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_BODY, n) for n in
                     ("trunk", "left_foot", "right_foot", "left_hand", "right_hand")}  # fmt: skip
        self.geom = lambda n: mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_GEOM, n)

    def set(self, q: np.ndarray) -> None:
        self.d.qpos[:] = M.make_mujoco_qpos(self.m, q, np.zeros(3))
        mujoco.mj_kinematics(self.m, self.d)
        mujoco.mj_comPos(self.m, self.d)

    def in_foot(self, foot: str, body: str) -> tuple[np.ndarray, np.ndarray]:
        """Position and rotation of ``body`` in the frame of foot ``foot`` ("left"/"right")."""
        f = self.body[M.FOOT_FRAMES[foot]]
        rf, pf = self.d.xmat[f].reshape(3, 3), self.d.xpos[f]
        b = self.body[body]
        return rf.T @ (self.d.xpos[b] - pf), rf.T @ self.d.xmat[b].reshape(3, 3)

    def com_in_foot(self, foot: str) -> np.ndarray:
        f = self.body[M.FOOT_FRAMES[foot]]
        rf, pf = self.d.xmat[f].reshape(3, 3), self.d.xpos[f]
        return rf.T @ (self.d.subtree_com[self.body["trunk"]] - pf)

    def sole_low(self, stance: str) -> float:
        """Lowest sole corner of the other foot above the stance sole plane [m]."""
        other = "left" if stance == "right" else "right"
        p, r = self.in_foot(stance, M.FOOT_FRAMES[other])
        return float(min((p + r @ c)[2] for c in _CORNERS))

    def min_pair_distance(self) -> float:
        return min(
            mujoco.mj_geomDistance(self.m, self.d, self.geom(a), self.geom(b), 0.1, None)
            for a, b in M.SELF_COLLISION_PAIRS
        )


@pytest.fixture(scope="module")
def fk() -> _FK:
    return _FK()


def _demo(name: str, seed: int, **kw) -> MO.Demonstration:
    return MO.sample_demonstration(name, np.random.default_rng(seed), **kw)


def test_names_and_errors() -> None:
    assert MO.PATTERN_NAMES == ("guard", "punch_left", "punch_right", "duck", "leg_guard",
                                "kick_left", "kick_right", "step_back", "idle_sway")  # fmt: skip
    np.testing.assert_array_equal(MO.GUARD_POSE, M.STAND_POSE)
    with pytest.raises(ConfigError, match="valid names"):
        _demo("uppercut", 0)
    with pytest.raises(ConfigError):
        _demo("duck", 0, speed=0.0)


@pytest.mark.parametrize("name", MO.PATTERN_NAMES)
def test_limits_chaining_support_values(name: str) -> None:
    lo, hi = M.joint_limits()
    rng = np.random.default_rng(123)
    for seed in range(25):
        amp = float(rng.uniform(0.5, 1.5))
        speed = float(rng.uniform(0.7, 1.5))
        d = _demo(name, seed, amplitude=amp, speed=speed, variation=float(rng.uniform(0, 1.5)))
        assert d.name == name and d.q.ndim == 2 and d.q.shape[1] == 20
        assert d.support.shape == (d.q.shape[0],)
        assert np.all(np.isfinite(d.q))
        assert np.all(d.q >= lo) and np.all(d.q <= hi), (seed, amp)
        np.testing.assert_allclose(d.q[0], MO.GUARD_POSE, atol=1e-12)
        np.testing.assert_allclose(d.q[-1], MO.GUARD_POSE, atol=1e-12)
        assert set(d.support) <= set(MO.SUPPORT_VALUES)
        assert d.support[0] == d.support[-1] == "double"
        # smooth: joint speeds within the servo limits scaled by speed and timing jitter
        v = np.abs(np.diff(d.q, axis=0)).max(axis=0) / d.dt
        assert np.all(v <= M.velocity_limits() * speed * max(amp, 1.0) / 0.7), seed


@pytest.mark.parametrize("name", MO.PATTERN_NAMES)
def test_nominal_speed_within_velocity_limits(name: str) -> None:
    d = _demo(name, 0, variation=0.0)
    v = np.abs(np.diff(d.q, axis=0)).max(axis=0) / d.dt
    assert np.all(v <= M.velocity_limits()), dict(zip(M.JOINT_NAMES, v.round(1), strict=True))


def test_support_timeline() -> None:
    for name in MO.PATTERN_NAMES:
        for seed in range(5):
            d = _demo(name, seed)
            single = np.flatnonzero(d.support != "double")
            if name not in SINGLE:
                assert single.size == 0, name
                continue
            assert set(d.support[single]) == {SINGLE[name]}
            # one contiguous single-support phase, at least 0.8 s long
            assert np.all(np.diff(single) == 1)
            assert single.size * d.dt > 0.8
        phases = MO.support_phases(name)
        assert [p[2] for p in phases] == ([SINGLE[name]] if name in SINGLE else [])


@pytest.mark.parametrize("name", sorted(SINGLE))
def test_swing_foot_clearance_and_margins(name: str, fk: _FK) -> None:
    stance = SINGLE[name]
    for seed, amp in ((0, 1.0), (1, 0.5), (2, 1.5), (3, 1.0), (4, 0.7)):
        d = _demo(name, seed, amplitude=amp)
        low = np.empty(d.q.shape[0])
        for i, q in enumerate(d.q):
            fk.set(q)
            low[i] = fk.sole_low(stance)
            if d.support[i] == stance:
                # reference CoM over the stance sole (sole half sizes 0.05 x 0.03 m)
                com = fk.com_in_foot(stance)
                assert abs(com[0]) < 0.04 and abs(com[1]) < 0.02, (i, com)
        ss = d.support == stance
        assert low[ss].max() >= 0.03, f"swing foot rises only {low[ss].max():.3f} m"
        assert low.min() > -1e-6  # never through the floor
        # the foot is down (planted) whenever both feet support, and at both ends of the phase
        assert np.abs(low[~ss]).max() < 1e-6
        idx = np.flatnonzero(ss)
        assert abs(low[idx[0]]) < 1e-6 and abs(low[idx[-1]]) < 1e-6
        # lifted (> 2 mm) only well inside single support
        lifted = np.flatnonzero(low > 0.002)
        assert lifted.min() > idx[0] and lifted.max() < idx[-1]


@pytest.mark.parametrize("name", MO.PATTERN_NAMES)
def test_double_support_feet_planted_and_no_self_collision(name: str, fk: _FK) -> None:
    fk.set(MO.GUARD_POSE)
    p0, r0 = fk.in_foot("left", "right_foot")
    for seed in range(3):
        d = _demo(name, seed, amplitude=(0.7, 1.0, 1.4)[seed])
        for q, s in zip(d.q[::2], d.support[::2], strict=True):
            fk.set(q)
            if s == "double":
                p, r = fk.in_foot("left", "right_foot")
                np.testing.assert_allclose(p, p0, atol=1e-6)
                np.testing.assert_allclose(r, r0, atol=1e-6)
            assert fk.min_pair_distance() > 0.002


def test_variation_changes_but_keeps_the_shape() -> None:
    for name in MO.PATTERN_NAMES:
        a, b = _demo(name, 1), _demo(name, 2)
        n = 100
        ra = np.array([np.interp(np.linspace(0, 1, n), np.linspace(0, 1, len(a.q)), c)
                       for c in (a.q - MO.GUARD_POSE).T])  # fmt: skip
        rb = np.array([np.interp(np.linspace(0, 1, n), np.linspace(0, 1, len(b.q)), c)
                       for c in (b.q - MO.GUARD_POSE).T])  # fmt: skip
        assert np.abs(ra - rb).max() > 1e-3, name
        corr = np.corrcoef(ra.ravel(), rb.ravel())[0, 1]
        assert corr > 0.8, (name, corr)
        # variation=0 is the nominal pattern, whatever the rng
        np.testing.assert_array_equal(_demo(name, 1, variation=0).q, _demo(name, 9, variation=0).q)


def test_speed_scales_duration() -> None:
    for name in MO.PATTERN_NAMES:
        base = MO.pattern_duration(name)
        for speed in (0.5, 1.0, 2.0):
            d = _demo(name, 0, speed=speed, variation=0.0)
            assert d.duration == pytest.approx(base / speed, abs=d.dt / 2 + 1e-9)
            assert MO.pattern_duration(name, speed) == pytest.approx(base / speed)
        # with timing jitter the duration stays within +-30 %
        d = _demo(name, 5, variation=1.0)
        assert 0.7 * base - 0.03 <= d.duration <= 1.3 * base + 0.03


def test_amplitude_effects(fk: _FK) -> None:
    def peak(name: str, amp: float, f) -> float:
        d = _demo(name, 0, amplitude=amp, variation=0.0)
        vals = []
        for q in d.q:
            fk.set(q)
            vals.append(f())
        return float(np.max(vals))

    # punch: the left fist goes forward (trunk frame x)
    def fist_x() -> float:
        return float(fk.in_foot("left", "left_hand")[0][0] - fk.in_foot("left", "trunk")[0][0])

    reach = [peak("punch_left", a, fist_x) for a in (0.5, 1.0, 1.3)]
    assert reach[0] < reach[1] < reach[2]
    fk.set(MO.GUARD_POSE)
    assert reach[1] - fist_x() > 0.04

    # duck: trunk lowered by 5-8 cm at amplitude 1, proportionally to the amplitude
    def drop() -> float:
        return M.stand_height() - float(fk.in_foot("left", "trunk")[0][2])

    drops = [peak("duck", a, drop) for a in (0.5, 1.0)]
    assert 0.05 <= drops[1] <= 0.08
    assert drops[0] == pytest.approx(drops[1] / 2, rel=0.05)

    # kick: the foot goes forward and up
    def foot_x() -> float:
        return float(fk.in_foot("right", "left_foot")[0][0])

    kicks = [peak("kick_left", a, foot_x) for a in (0.5, 1.0, 1.5)]
    assert kicks[0] < kicks[1] < kicks[2] and kicks[1] > 0.1


@pytest.mark.parametrize("name", MO.PATTERN_NAMES)
def test_patterns_open_loop_on_servos_stay_up(name: str) -> None:
    """Replaying a demonstration open loop on the MuJoCo position servos (no balance control)
    keeps the robot up: the references are dynamically plausible (slow weight shifts, CoM over
    the stance foot) for the servo gains of the MJCF."""
    m, d = M.load_mujoco()
    act = M.actuator_indices(m)
    trunk = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "trunk")
    demo = _demo(name, 7, variation=1.0)
    t_ref = demo.times
    n = int((demo.duration + 0.5) / m.opt.timestep)
    min_cos, min_z, n_self = 1.0, 1.0, 0
    for k in range(n):
        t = k * m.opt.timestep
        d.ctrl[act] = [np.interp(t, t_ref, demo.q[:, j]) for j in range(20)]
        mujoco.mj_step(m, d)
        min_cos = min(min_cos, float(d.xmat[trunk, 8]))
        min_z = min(min_z, float(d.xpos[trunk, 2]))
        n_self += bool(M.self_contacts(m, d)) if k % 10 == 0 else 0
    assert min_cos > np.cos(np.radians(25.0)), "trunk tilted more than 25 deg"
    assert min_z > M.stand_height() - 0.12
    assert n_self == 0
    np.testing.assert_allclose(d.xpos[trunk, 2], M.stand_height(), atol=0.01)


def test_batched_legs_equal_the_per_frame_ik_bitwise() -> None:
    """sample_demonstration solves all frames' legs at once; the result must be bitwise that of
    legs_from_stance frame by frame (a closed loop turns 1e-15 rad into different runs)."""
    rng = np.random.default_rng(7)
    n = 60
    stance = rng.normal(0.0, 0.02, (n, 4))
    swing = rng.normal(0.0, 0.03, (n, 2, 4))
    swing[:20] = 0.0  # both feet planted
    swing[20:40, 0] = 0.0  # left planted, right swinging
    batch = MO._legs_batch(stance, swing)
    single = np.stack([MO.legs_from_stance(stance[i], {"left": swing[i, 0], "right": swing[i, 1]})
                       for i in range(n)])
    assert np.array_equal(batch, single)
