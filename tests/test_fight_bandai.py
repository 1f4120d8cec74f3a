"""The fight against a Bandai-Namco boxer (a crouched fighting stance nobody here recorded):
the strikes found in the unlabelled clips, the person's observation relative to their own rest
posture (one definition offline and online), and the right reply to the boxer's strikes from a
model trained on PRECOG only (``Seq1`` and ``Seq2`` of subjects 2-7, light training as in
``test_fight_real.py``) with the cross-dataset settings (``CROSS_DATASET``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import _require_dataset
from mimetic_benchmarks.fight_real import fight_spec, run_episode
from mimetic_control.config import load_config
from mimetic_robot.model import STAND_POSE
from mimetic_scenarios.fight.clips import (
    annotate_strikes,
    clip_q,
    load_clip_strikes,
)
from mimetic_scenarios.fight.person import PersonObserver
from mimetic_scenarios.fight.real import (
    REAL_REPLIES,
    RecordedAttacker,
    StrikeSegment,
    person_observation,
    strike_episode,
)
from mimetic_scenarios.fight.run import fight_reference

from mimetic.interaction.model import InteractionModel
from mimetic.interaction.strategy import make_strategy

DT = 0.03
CLIPS = {  # clip: its strikes (seen in the fist-reach and sole-height curves)
    "dataset-1_punch_normal_001.bvh": ["left_punch"] * 5,
    "dataset-1_punch_normal_002.bvh": ["right_punch"] * 5,
    "dataset-1_kick_normal_001.bvh": ["front_right_kick"] * 3,
}


# -- the observation (no data) ----------------------------------------------------------------
def _strike(n: int = 10) -> np.ndarray:
    q = np.tile(np.asarray(STAND_POSE, dtype=np.float64), (n, 1))
    q[:, 19] += 1.5 * np.sin(np.linspace(0.0, np.pi, n))  # r_elbow out and back in 0.3 s
    return q


def test_observation_is_relative_to_the_persons_own_rest() -> None:
    rng = np.random.default_rng(0)
    guard = np.repeat(np.asarray(STAND_POSE)[None], 40, axis=0)
    guard += 0.01 * rng.standard_normal(guard.shape)  # a person is never quite still
    upright = np.vstack([guard, _strike(), guard[:10]])
    crouch = upright.copy()
    crouch[:, [2, 3, 8, 9]] += [-0.6, 0.7, -0.6, 0.7]  # hips and knees bent further
    obs = PersonObserver(DT, velocity_s=0.1, rest_s=1.0)
    a, b = obs.run(upright), obs.run(crouch)
    assert a.shape == (60, 40)
    assert np.allclose(a, b)  # the same strike from another stance looks the same
    rest = np.asarray(STAND_POSE)
    assert np.abs(a[40:50, :20] - (upright[40:50] - rest)).max() < 0.02  # rest: the guard
    assert np.abs(a[:40, :20]).max() < 0.05  # the guard itself is ~0
    # the fast strike frames do not move the rest estimate; online == offline
    online = PersonObserver(DT, velocity_s=0.1, rest_s=1.0)
    assert np.allclose([online.step(x) for x in crouch], b)
    assert np.allclose(person_observation(crouch, DT, 0.1, rest_s=1.0), b)
    # rest_s 0: absolute angles (a model trained before keeps its definition)
    assert np.allclose(PersonObserver(DT, velocity_s=0.1).run(crouch)[:, :20], crouch)
    old = PersonObserver.from_info({"person_velocity_s": 0.1}, DT)
    assert old.rest_s == 0.0 and old.velocity_s == 0.1


# -- with the data ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bandai() -> Path:
    return _require_dataset("bandai_namco_motion_1") / "data"


@pytest.fixture(scope="module")
def model(cross_dataset_model: InteractionModel) -> InteractionModel:
    return cross_dataset_model


def test_the_clips_strikes_are_found(bandai: Path) -> None:
    for clip, want in CLIPS.items():
        q = clip_q(bandai / clip, DT)
        found = annotate_strikes(q, DT)
        assert [n for n, _, _ in found] == want, (clip, found)
        assert all(0.3 <= (hi - lo) * DT <= 1.0 for _, lo, hi in found), found
    strikes, idles = load_clip_strikes([bandai / "dataset-1_kick_normal_001.bvh"], dt=DT)
    assert len(strikes) == 3 and idles and {s.subject for s in strikes} == {
        "dataset-1_kick_normal_001"}


def _replies(model: InteractionModel, seg: StrikeSegment) -> list[str]:
    """The robot's patterns in the decision loop alone (no physics), every 30 ms."""
    spec = fight_spec()
    ep = strike_episode(seg, answer_s=6.0)
    att = RecordedAttacker(ep)
    ref = fight_reference(model, lambda t: att.frame(t)[:2], make_strategy(spec.strategy), spec,
                          dt=DT)
    for k in range(int(round(ep.duration / DT))):
        ref.reference(k * DT)
    return [model.robot_space.names[p.symbol] for p in ref.player.history]


def test_crouched_strikes_get_the_right_reply(bandai: Path, model: InteractionModel) -> None:
    strikes, idles = load_clip_strikes([bandai / c for c in CLIPS], dt=DT)
    assert len(strikes) == 13
    for seg in strikes:  # every strike of the three clips
        defence, counter = REAL_REPLIES[seg.name]
        got = [n for n in _replies(model, seg) if n != "guard"]
        assert got[:2] == [defence, counter], (seg.source, got)
    # the boxer's bouncing guard between punches is not attacked back (the kick clip's
    # stretches between kicks are not: the arms swing there, see the README)
    guards = [s for s in idles if "punch" in s.subject]
    assert len(guards) >= 8 and max(s.q.shape[0] for s in guards) * DT > 1.5
    for seg in guards:
        assert set(_replies(model, seg)) == {"guard"}, seg.source


def test_a_crouched_kick_in_the_closed_loop(bandai: Path, model: InteractionModel) -> None:
    strikes, _ = load_clip_strikes([bandai / "dataset-1_kick_normal_001.bvh"], dt=DT)
    ep = strike_episode(strikes[0], answer_s=6.0)
    row = run_episode(model, ep, fight_spec(), load_config())  # MuJoCo + the whole-body QP
    assert (row["reply"], row["counter"]) == REAL_REPLIES["front_right_kick"], row
    assert 0.0 < row["latency_s"] <= 0.6, row
    assert not row["fell"] and row["self_contacts"] == 0 and row["nan_count"] == 0, row
    assert row["joint_limit_violations"] == 0, row
