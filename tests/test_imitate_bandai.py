"""Imitation of retargeted Bandai-Namco punch and kick clips in the MuJoCo closed loop: the
robot stays up and the recognised symbol matches the clip's label."""

from __future__ import annotations

import pytest
from mimetic_control.config import load_config
from mimetic_control.loop import run_closed_loop
from mimetic_scenarios.imitation import (
    FileFeed,
    ImitationConfig,
    ImitationReference,
    load_person_motion,
    train_imitation_space,
)

CLIPS = {
    "dataset-1_punch_normal_001.bvh": ("punch_left", "punch_right"),
    "dataset-1_punch_normal_002.bvh": ("punch_left", "punch_right"),
    "dataset-1_kick_normal_001.bvh": ("kick_left", "kick_right"),
}


@pytest.fixture(scope="module")
def space():
    return train_imitation_space(ImitationConfig())


def assert_stable(m: dict) -> None:
    """The stability bar of the control issue."""
    assert m["fell"] is False
    assert m["self_contacts"] == 0
    assert m["joint_limit_violations"] == 0
    assert m["nan_count"] == 0
    assert m["qp_failures_unrecovered"] == 0
    assert m["min_com_margin_m"] >= 0.0


@pytest.mark.parametrize("clip", sorted(CLIPS))
def test_bandai_clip_imitated_in_closed_loop(dataset, space, clip) -> None:
    root = dataset("bandai_namco_motion_1")
    motion = load_person_motion(root / "data" / clip)
    feed = FileFeed.from_motion(motion, 0.03)
    ref = ImitationReference(space, feed, ImitationConfig())
    res = run_closed_loop(load_config(), ref, feed.duration + 1.5)
    assert_stable(res.metrics)
    s = ref.summary()
    allowed = CLIPS[clip]
    assert s["recognised_symbol"] in allowed
    assert s["performed"], "the robot performed nothing"
    # most of what the robot performed is of the clip's kind
    same = sum(p in allowed for p in s["performed"])
    assert same >= 0.7 * len(s["performed"])
