"""SkeletonMotion: validation, segments, slicing, resampling, canonical joints."""

from __future__ import annotations

import numpy as np
import pytest

from mimetic.errors import DataFormatError
from mimetic.mocap import CANONICAL_JOINTS, CANONICAL_MAPS, SkeletonMotion, yup_to_zup
from mimetic.mocap.rotations import quat_multiply, quat_slerp


def _motion(n_t: int = 10, n_j: int = 3, **kw) -> SkeletonMotion:
    rng = np.random.default_rng(0)
    args = dict(
        joint_names=tuple(f"j{i}" for i in range(n_j)),
        positions=rng.normal(size=(n_t, n_j, 3)),
        parents=tuple([-1] + list(range(n_j - 1))),
        fps=10.0,
        source="synthetic",
    )
    args.update(kw)
    return SkeletonMotion(**args)


def test_defaults_and_properties() -> None:
    m = _motion()
    assert m.valid.shape == (10, 3) and m.valid.all()
    assert m.n_frames == 10 and m.n_joints == 3
    assert m.dt == pytest.approx(0.1) and m.duration == pytest.approx(0.9)
    assert m.bone_lengths().shape == (10, 3) and np.isnan(m.bone_lengths()[:, 0]).all()


@pytest.mark.parametrize(
    "kw, field",
    [
        (dict(positions=np.zeros((5, 2, 3))), "positions"),
        (dict(positions=np.zeros((0, 3, 3))), "positions"),
        (dict(fps=0.0), "fps"),
        (dict(fps=float("nan")), "fps"),
        (dict(valid=np.ones((10, 2), bool)), "valid"),
        (dict(labels=np.zeros(9, int)), "labels"),
        (dict(labels=np.full(10, 0.5)), "labels"),
        (dict(parents=(-1, 0)), "parents"),
        (dict(parents=(1, 2, 0)), "parents"),  # cycle
        (dict(parents=(-1, 5, 0)), "parents"),
        (dict(rotations=np.zeros((10, 3, 3))), "rotations"),
        (dict(joint_names=("a", "a", "b")), "joint_names"),
    ],
)
def test_validation_errors(kw: dict, field: str) -> None:
    with pytest.raises(DataFormatError) as ei:
        _motion(**kw)
    assert ei.value.field == field


def test_nonfinite_positions_only_where_invalid() -> None:
    pos = np.zeros((4, 2, 3))
    pos[1, 0] = np.nan
    m = SkeletonMotion(joint_names=("a", "b"), positions=pos, fps=30.0)
    assert not m.valid[1, 0] and m.valid.sum() == 7
    with pytest.raises(DataFormatError):
        SkeletonMotion(joint_names=("a", "b"), positions=pos, fps=30.0,
                       valid=np.ones((4, 2), bool))


def test_joint_unknown_lists_valid_names() -> None:
    m = _motion()
    np.testing.assert_array_equal(m.joint("j1"), m.positions[:, 1])
    with pytest.raises(DataFormatError, match="valid names: j0, j1, j2"):
        m.joint("elbow")


def test_segments_and_split() -> None:
    labels = np.array([0, 0, 1, 1, 1, 0, 2, 2, 2, 2])
    m = _motion(labels=labels, label_names={1: "punch", 2: "kick"})
    assert m.segments() == [(0, 0, 2), (1, 2, 5), (0, 5, 6), (2, 6, 10)]
    assert m.segments(skip=(0,)) == [(1, 2, 5), (2, 6, 10)]
    assert m.segments(min_length=3) == [(1, 2, 5), (2, 6, 10)]
    parts = m.split(skip=(0,))
    assert [p.n_frames for p in parts] == [3, 4]
    np.testing.assert_array_equal(parts[1].positions, m.positions[6:10])
    assert m.label_name(2) == "kick" and m.label_name(7) == "7"
    with pytest.raises(DataFormatError):
        _motion().segments()


def test_slice() -> None:
    m = _motion(labels=np.arange(10))
    s = m.slice(2, 5)
    assert s.n_frames == 3 and s.labels.tolist() == [2, 3, 4]
    assert m.slice(-3, None).labels.tolist() == [7, 8, 9]
    with pytest.raises(DataFormatError):
        m.slice(5, 5)


def test_resample_linear_positions_and_labels() -> None:
    t = np.arange(11) / 10.0
    pos = np.zeros((11, 1, 3))
    pos[:, 0, 0] = 2.0 * t  # x = 2 t
    m = SkeletonMotion(joint_names=("a",), positions=pos, fps=10.0,
                       labels=(t >= 0.5).astype(int))
    r = m.resample(25.0)
    assert r.fps == 25.0 and r.n_frames == 26
    np.testing.assert_allclose(r.positions[:, 0, 0], 2.0 * np.arange(26) / 25.0, atol=1e-12)
    assert r.labels[0] == 0 and r.labels[-1] == 1
    back = r.resample(10.0)
    np.testing.assert_allclose(back.positions, m.positions, atol=1e-12)


def test_resample_invalid_propagates() -> None:
    pos = np.zeros((5, 1, 3))
    pos[2] = np.nan
    m = SkeletonMotion(joint_names=("a",), positions=pos, fps=10.0)
    r = m.resample(20.0)
    # frames at source 1.5, 2.0, 2.5 touch the invalid frame
    assert r.valid[:, 0].tolist() == [True, True, True, False, False, False, True, True, True]
    assert np.isnan(r.positions[~r.valid]).all()


def test_resample_rotations_slerp() -> None:
    ang = np.array([0.0, np.pi / 2])
    q = np.stack([np.cos(ang / 2), np.zeros(2), np.zeros(2), np.sin(ang / 2)], -1)[:, None]
    m = SkeletonMotion(joint_names=("a",), positions=np.zeros((2, 1, 3)), fps=1.0, rotations=q)
    r = m.resample(2.0)
    np.testing.assert_allclose(r.rotations[1, 0], [np.cos(np.pi / 8), 0, 0, np.sin(np.pi / 8)])


def test_quaternion_helpers() -> None:
    rng = np.random.default_rng(1)
    a = rng.normal(size=(20, 4))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    conj = a * np.array([1, -1, -1, -1])
    ident = quat_multiply(a, conj)
    np.testing.assert_allclose(np.abs(ident[:, 0]), 1.0, atol=1e-12)
    np.testing.assert_allclose(quat_slerp(a, a, np.full(20, 0.3)), np.where(a[:, :1] < 0, -a, a))


def test_yup_to_zup_is_proper_rotation() -> None:
    m = yup_to_zup(np.eye(3))
    assert np.linalg.det(m) == pytest.approx(1.0)
    np.testing.assert_array_equal(yup_to_zup(np.array([0.0, 1.0, 0.0])), [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(yup_to_zup(np.array([0.0, 0.0, 1.0])), [1.0, 0.0, 0.0])


@pytest.mark.parametrize("fmt", sorted(CANONICAL_MAPS))
def test_canonical_joints_per_format(fmt: str) -> None:
    mapping = CANONICAL_MAPS[fmt]
    names = tuple(mapping.values()) + ("extra",)
    m = SkeletonMotion(joint_names=names, positions=np.zeros((2, len(names), 3)), fps=30.0)
    cmap = m.canonical_joints()
    assert list(cmap) == [c for c in CANONICAL_JOINTS if c in mapping]
    c = m.to_canonical()
    assert set(c.joint_names) == set(cmap)
    assert c.parents is not None and c.rotations is None
    for j, p in enumerate(c.parents):  # parents before children in the canonical order
        assert p < j


def test_canonical_missing_joints_omitted_and_bad_mapping() -> None:
    m = SkeletonMotion(joint_names=("head", "neck", "torso", "left_hip", "x"),
                       positions=np.zeros((1, 5, 3)), fps=15.0)
    assert m.canonical_joints() == {"head": "head", "neck": "neck", "torso": "torso",
                                    "l_hip": "left_hip"}
    assert m.canonical_joints({"head": "x"}) == {"head": "x"}
    with pytest.raises(DataFormatError, match="unknown canonical"):
        m.canonical_joints({"nose": "x"})
    with pytest.raises(DataFormatError):
        SkeletonMotion(joint_names=("a",), positions=np.zeros((1, 1, 3))).to_canonical()
