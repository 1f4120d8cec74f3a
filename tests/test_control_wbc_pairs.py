"""The self-collision pair pre-selection of the QP (mimetic_control.wbc.NearPairs): the same QP
as with every pair, fewer distances computed, and the Lipschitz certificates it relies on."""

from __future__ import annotations

import numpy as np
import pytest
from mimetic_control.config import load_config
from mimetic_control.wbc import build_wbc, set_posture, solve_wbc
from mimetic_robot import model as robot_model
from mimetic_robot import motions


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def _frames(n: int, seed: int = 0) -> list[np.ndarray]:
    """Postures of random demonstrations (arms and legs moving: pairs come near and go)."""
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    while len(out) < n:
        name = str(rng.choice(["punch_left", "punch_right", "duck", "guard", "idle_sway"]))
        out.extend(motions.sample_demonstration(name, rng, amplitude=1.3).q)
    return out[:n]


def test_near_pairs_give_the_qp_of_every_pair(cfg) -> None:
    """Bitwise the same joint targets as placo computing every pair, tick after tick, while
    only a fraction of the pairs is left in the collision model or computed."""
    fast = build_wbc(cfg)
    full = build_wbc(cfg)
    full.near_pairs = None  # placo computes every pair, as without the pre-selection
    n_all = len(fast.near_pairs.pairs)
    assert n_all == len(robot_model.SELF_COLLISION_PAIRS) + len(robot_model.QP_EXTRA_PAIRS)
    frames = _frames(400)
    kept = []
    for q_ref in frames:
        set_posture(fast, q_ref)
        set_posture(full, q_ref)
        a, b = solve_wbc(fast), solve_wbc(full)
        assert np.array_equal(a, b)
        kept.append(len(fast.robot.collision_model.collisionPairs))
        assert len(full.robot.collision_model.collisionPairs) == n_all
    # the rows came from a changing, small subset of the pairs
    assert 0 < min(kept) and max(kept) < n_all and len(set(kept)) > 1
    assert fast.near_pairs.computed < 0.5 * n_all * len(frames)
    # at the current state: every pair closer than the trigger is in the model (the ones that
    # give a row)
    fast.near_pairs.update()
    d = fast.near_pairs.distances()
    kept_pairs = {(cp.first, cp.second) for cp in fast.robot.collision_model.collisionPairs}
    trig = fast.self_collision.self_collisions_trigger
    assert {p for p, x in zip(fast.near_pairs.pairs, d, strict=True) if x < trig} <= kept_pairs
    fast.near_pairs.restore()
    assert len(fast.robot.collision_model.collisionPairs) == n_all


def test_pair_distance_bounds_hold(cfg) -> None:
    """|d(q2) - d(q1)| <= lip @ |q2 - q1| for every pair over random joint steps (what lets a
    far pair go uncomputed), and the bound is not vacuous (within 20x of the change)."""
    prob = build_wbc(cfg)
    near = prob.near_pairs
    lip = near._lip
    rng = np.random.default_rng(3)
    lo, hi = robot_model.joint_limits()
    q = np.array(prob.robot.state.q)
    ratios = []
    for _ in range(300):
        q1 = q.copy()
        q1[prob.q_idx] = rng.uniform(lo, hi)
        q2 = q1.copy()
        q2[prob.q_idx] += rng.normal(0.0, 0.05, len(prob.q_idx))
        prob.robot.state.q = q1
        d1 = np.array(near.distances())
        prob.robot.state.q = q2
        d2 = np.array(near.distances())
        bound = lip @ np.abs(q2 - q1)
        assert (np.abs(d2 - d1) <= bound + 1e-9).all()
        moved = bound > 1e-6
        ratios.extend((bound[moved] / np.maximum(np.abs(d2 - d1)[moved], 1e-9)).tolist())
    assert np.median(ratios) < 20.0
    # the floating base moves both bodies of a pair alike: no bound on it
    assert not lip[:, :7].any()
