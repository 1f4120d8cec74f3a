"""Imitation loop on a synthetic person (the robot's own forward kinematics): recognise and
perform; the recognition setting must not break recognition of the robot's own stream."""

from __future__ import annotations

import numpy as np
import pytest
from mimetic_robot.model import JOINT_NAMES, STAND_POSE, joint_limits
from mimetic_robot.motions import sample_demonstration
from mimetic_scenarios.imitation import (
    FileFeed,
    ImitationConfig,
    ImitationReference,
    add_secondary_motion,
    load_person_motion,
    robot_skeleton_motion,
    train_imitation_space,
)

from mimetic.errors import ConfigError, DataNotFoundError

DT = 0.03


@pytest.fixture(scope="module")
def space():
    return train_imitation_space(ImitationConfig())


def _person(names: list[str], seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    hold = np.repeat(STAND_POSE[None], 20, axis=0)
    parts = [hold]
    for n in names:
        parts += [sample_demonstration(n, rng).q, hold]
    return np.concatenate(parts)


def _play(ref: ImitationReference, duration: float) -> list[tuple[np.ndarray, str]]:
    return [ref.reference(k * DT) for k in range(int(round(duration / DT)))]


def test_synthetic_person_punch_then_kick_is_recognised_and_performed(space) -> None:
    q = _person(["punch_left", "kick_right"])
    feed = FileFeed.from_motion(robot_skeleton_motion(q, DT), DT)
    assert np.median(np.abs(feed.result.q - q)) < 0.02  # the robot retargeted onto itself
    ref = ImitationReference(space, feed, ImitationConfig())
    out = _play(ref, feed.duration + 4.0)
    s = ref.summary()
    assert s["performed"] == ["punch_left", "kick_right"]
    assert s["recognised_symbol"] in ("punch_left", "kick_right")
    assert s["active_counts"].get("punch_left", 0) >= 7
    assert s["active_counts"].get("kick_right", 0) >= 7
    # the kick is played with its support timeline: single support on the left foot
    labels = [lab for _, lab in out]
    assert "left" in labels and "right" not in labels
    # the punch is played to its end before anything else starts
    p0, p1 = ref.performed
    assert p1.start > p0.end
    for qr, _ in out:
        assert qr.shape == (20,) and np.isfinite(qr).all()
    # back at guard at the end
    assert np.allclose(out[-1][0], STAND_POSE)


def test_still_person_starts_nothing(space) -> None:
    q = np.repeat(STAND_POSE[None], 80, axis=0)
    feed = FileFeed.from_motion(robot_skeleton_motion(q, DT), DT)
    ref = ImitationReference(space, feed, ImitationConfig())
    out = _play(ref, feed.duration)
    assert ref.performed == []
    assert ref.summary()["recognised_symbol"] is None
    assert all(lab == "double" and np.allclose(qr, STAND_POSE) for qr, lab in out)


def test_own_stream_recognition_does_not_collapse(space) -> None:
    from mimetic_scenarios.demo import DemoConfig, procedural_stream

    from mimetic.symbols.recognition import StepwiseRecogniser

    cfg = DemoConfig()
    stream, true, _ = procedural_stream(cfg, list(space.names))
    trace = StepwiseRecogniser(space, span=0.18, step=0.03).run(stream)
    ends = np.clip(np.round(trace.times / DT).astype(int), 0, len(true) - 1)
    acc = float((trace.best == true[ends]).mean())
    assert acc > 0.7  # 0.845 with the demo's settings; measured 0.78-0.84 here


def test_secondary_motion_only_in_single_support_and_only_arms() -> None:
    rng = np.random.default_rng(0)
    punch = sample_demonstration("punch_left", rng)
    assert np.array_equal(add_secondary_motion(punch.q, punch.support, rng, 0.6), punch.q)
    kick = sample_demonstration("kick_right", rng)
    q2 = add_secondary_motion(kick.q, kick.support, rng, 0.6)
    diff = np.abs(q2 - kick.q).max(axis=0)
    moved = {JOINT_NAMES[j] for j in np.flatnonzero(diff > 1e-12)}
    assert moved and moved <= {"l_shoulder_pitch", "l_elbow", "r_shoulder_pitch", "r_elbow"}
    assert np.allclose(q2[0], kick.q[0]) and np.allclose(q2[-1], kick.q[-1])
    lo, hi = joint_limits()
    assert (q2 >= lo).all() and (q2 <= hi).all()


def test_missing_person_file_names_mimetic_data(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("MIMETIC_DATA", str(tmp_path))
    with pytest.raises(DataNotFoundError, match="MIMETIC_DATA"):
        load_person_motion("nope/clip.bvh")


@pytest.mark.parametrize("kw", [{"perform": "dance"}, {"hysteresis": 0}, {"min_var": 0.0},
                                {"arm_swing": -1.0}])
def test_config_errors(kw) -> None:
    with pytest.raises(ConfigError):
        ImitationConfig(**kw)


def test_generated_performance_is_smooth_and_ends_at_guard(space) -> None:
    q = _person(["punch_right"])
    feed = FileFeed.from_motion(robot_skeleton_motion(q, DT), DT)
    ref = ImitationReference(space, feed, ImitationConfig(perform="generated"))
    out = _play(ref, feed.duration + 2.0)
    assert ref.summary()["performed"] == ["punch_right"]
    Q = np.stack([qr for qr, _ in out])
    assert np.isfinite(Q).all()
    assert np.abs(np.diff(Q, axis=0)).max() < 0.5  # rad per 30 ms tick (demo punch: 0.31)
    assert np.allclose(Q[-1], STAND_POSE)
