"""BVH: parsing, forward kinematics against an independent implementation, units, real clips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mimetic.errors import DataFormatError
from mimetic.mocap import (
    BVHData,
    bandai_annotation,
    format_bvh,
    load_bvh,
    load_motion,
    parse_bvh,
)
from mimetic.mocap.rotations import quat_multiply

SIMPLE = """HIERARCHY
ROOT hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT a
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 10 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
1 2 3 90 0 0 0 0 0
0 0 0 0 0 0 0 0 90
"""


def _write(tmp_path: Path, text: str, name: str = "m.bvh") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_simple_fk_by_hand(tmp_path: Path) -> None:
    m = load_bvh(_write(tmp_path, SIMPLE), up_axis="z", scale=1.0, include_end_sites=True)
    assert m.joint_names == ("hips", "a", "a_end")
    assert m.parents == (-1, 0, 1)
    assert m.fps == 30.0
    # frame 0: root at (1,2,3) turned 90 deg about z: +y offsets become -x
    np.testing.assert_allclose(m.positions[0], [[1, 2, 3], [-9, 2, 3], [-19, 2, 3]], atol=1e-9)
    # frame 1: joint a turned 90 deg about y, which leaves its +y bone unchanged
    np.testing.assert_allclose(m.positions[1], [[0, 0, 0], [0, 10, 0], [0, 20, 0]], atol=1e-9)
    np.testing.assert_allclose(m.rotations[0, 0], [np.sqrt(0.5), 0, 0, np.sqrt(0.5)])
    np.testing.assert_allclose(m.rotations[1, 1], [np.sqrt(0.5), 0, np.sqrt(0.5), 0])


def test_yup_conversion_and_scale(tmp_path: Path) -> None:
    p = _write(tmp_path, SIMPLE)
    zup = load_bvh(p, up_axis="z", scale=1.0)
    yup = load_bvh(p, scale=0.5)
    np.testing.assert_allclose(yup.positions, 0.5 * zup.positions[..., [2, 0, 1]])
    assert yup.n_joints == 2  # End Sites dropped by default


def _random_bvh(rng: np.random.Generator, n_joints: int, n_frames: int) -> BVHData:
    parents = [-1]
    for j in range(1, n_joints):
        parents.append(int(rng.integers(0, j)))
    # make subtrees contiguous (depth-first order) so format/parse round-trips names
    children: dict[int, list[int]] = {j: [] for j in range(n_joints)}
    for j, p in enumerate(parents[1:], start=1):
        children[p].append(j)
    order, stack = [], [0]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children[j]))
    new = {old: i for i, old in enumerate(order)}
    parents = [new[parents[old]] if parents[old] >= 0 else -1 for old in order]
    chans = []
    for j in range(n_joints):
        rot = list(rng.permutation(["Xrotation", "Yrotation", "Zrotation"]))
        if j == 0 or rng.random() < 0.3:
            pos = list(rng.permutation(["Xposition", "Yposition", "Zposition"]))
            c = pos + rot if rng.random() < 0.5 else rot + pos
        else:
            c = rot
        chans.append(tuple(c))
    n_c = sum(len(c) for c in chans)
    return BVHData(
        names=tuple(f"j{j}" for j in range(n_joints)),
        parents=tuple(parents),
        offsets=rng.normal(scale=10.0, size=(n_joints, 3)),
        channels=tuple(chans),
        end_site=(False,) * n_joints,
        frame_time=0.01,
        motion=rng.uniform(-180, 180, size=(n_frames, n_c)),
    )


def _naive_fk(d: BVHData) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame FK with scipy rotations: an independent reference."""
    n_t, n_j = d.n_frames, len(d.names)
    pos = np.zeros((n_t, n_j, 3))
    quat = np.zeros((n_t, n_j, 4))
    for t in range(n_t):
        col = 0
        g_rot: list[Rotation] = []
        for j in range(n_j):
            off = d.offsets[j].copy()
            axes, angles = "", []
            for c in d.channels[j]:
                v = d.motion[t, col]
                col += 1
                if c.endswith("position"):
                    off["XYZ".index(c[0])] = v
                else:
                    axes += c[0]
                    angles.append(v)
            r = Rotation.from_euler(axes, angles, degrees=True) if axes else Rotation.identity()
            x, y, z, w = r.as_quat()
            quat[t, j] = [w, x, y, z]
            p = d.parents[j]
            if p < 0:
                g_rot.append(r)
                pos[t, j] = off
            else:
                g_rot.append(g_rot[p] * r)
                pos[t, j] = pos[t, p] + g_rot[p].apply(off)
    return pos, quat


@pytest.mark.parametrize("seed", range(5))
def test_fk_matches_independent_reference(tmp_path: Path, seed: int) -> None:
    rng = np.random.default_rng(seed)
    d = _random_bvh(rng, n_joints=int(rng.integers(1, 12)), n_frames=7)
    text = format_bvh(d, precision=12)
    d2 = parse_bvh(text)
    assert d2.names == d.names and d2.parents == d.parents and d2.channels == d.channels
    np.testing.assert_allclose(d2.motion, d.motion)
    m = load_bvh(_write(tmp_path, text), up_axis="z", scale=1.0)
    ref_pos, ref_q = _naive_fk(d)
    np.testing.assert_allclose(m.positions, ref_pos, atol=1e-8)
    dots = np.abs(np.sum(m.rotations * ref_q, axis=-1))  # same rotation up to sign
    np.testing.assert_allclose(dots, 1.0, atol=1e-9)
    assert np.all(m.rotations[..., 0] >= 0.0)


def test_quaternions_reproduce_positions_after_axis_change(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    d = _random_bvh(rng, n_joints=6, n_frames=4)
    m = load_bvh(_write(tmp_path, format_bvh(d, precision=12)), up_axis="y", scale=1.0)
    # recompose from local quaternions + translations (offsets or position channels)
    ref_pos, _ = _naive_fk(d)
    g = np.zeros_like(m.rotations)
    for j, p in enumerate(m.parents):
        g[:, j] = m.rotations[:, j] if p < 0 else quat_multiply(g[:, p], m.rotations[:, j])
    for j, p in enumerate(m.parents):
        if p < 0:
            continue
        bone_src = ref_pos[:, j] - ref_pos[:, p]  # in the Y-up file frame
        bone_world = m.positions[:, j] - m.positions[:, p]
        np.testing.assert_allclose(bone_world, bone_src[:, [2, 0, 1]], atol=1e-8)
        # the parent's global rotation maps the local translation onto the world bone
        gp = Rotation.from_quat(g[:, p][:, [1, 2, 3, 0]])
        local = gp.inv().apply(bone_world)
        gp_src = Rotation.from_quat(_naive_global(d)[:, p][:, [1, 2, 3, 0]])
        np.testing.assert_allclose(local, gp_src.inv().apply(bone_src), atol=1e-8)


def _naive_global(d: BVHData) -> np.ndarray:
    _, q = _naive_fk(d)
    g = np.zeros_like(q)
    for j, p in enumerate(d.parents):
        g[:, j] = q[:, j] if p < 0 else quat_multiply(g[:, p], q[:, j])
    return g


@pytest.mark.parametrize("height, expected", [(1.7, 1.0), (170.0, 0.01), (1700.0, 0.001)])
def test_auto_scale(tmp_path: Path, height: float, expected: float) -> None:
    text = f"""HIERARCHY
ROOT r
{{
  OFFSET 0 0 0
  CHANNELS 3 Xposition Yposition Zposition
  JOINT top
  {{
    OFFSET 0 {height} 0
    CHANNELS 3 Zrotation Xrotation Yrotation
  }}
}}
MOTION
Frames: 1
Frame Time: 0.01
0 0 0 0 0 0
"""
    m = load_bvh(_write(tmp_path, text))
    assert m.joint("top")[0, 2] == pytest.approx(height * expected)
    assert m.fps == 100.0


def test_three_channel_joint_without_position_and_add_mode(tmp_path: Path) -> None:
    text = SIMPLE.replace("OFFSET 0 0 0\n  CHANNELS 6", "OFFSET 5 0 0\n  CHANNELS 6")
    p = _write(tmp_path, text)
    rep = load_bvh(p, up_axis="z", scale=1.0)
    add = load_bvh(p, up_axis="z", scale=1.0, position_channels="add")
    np.testing.assert_allclose(add.positions - rep.positions, np.broadcast_to([5, 0, 0],
                                                                               (2, 2, 3)))


def test_deep_hierarchy_no_recursion(tmp_path: Path) -> None:
    depth = 3000
    lines = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0", "CHANNELS 3 Xposition Yposition "
             "Zposition"]
    for j in range(1, depth):
        lines += [f"JOINT j{j}", "{", "OFFSET 0 0.001 0", "CHANNELS 1 Zrotation"]
    lines += ["}"] * depth
    lines += ["MOTION", "Frames: 1", "Frame Time: 0.1", " ".join(["0"] * (3 + depth - 1))]
    m = load_bvh(_write(tmp_path, "\n".join(lines)), scale=1.0)
    assert m.n_joints == depth
    assert m.joint(f"j{depth - 1}")[0, 2] == pytest.approx((depth - 1) * 0.001)


def _err(tmp_path: Path, text: str) -> DataFormatError:
    p = _write(tmp_path, text)
    with pytest.raises(DataFormatError) as ei:
        load_bvh(p)
    assert ei.value.path == str(p)
    return ei.value


def test_huge_frame_count_fails_fast(tmp_path: Path) -> None:
    e = _err(tmp_path, SIMPLE.replace("Frames: 2", "Frames: 1000000000"))
    assert "1000000000" in str(e) and e.field == "Frames" and e.line == 20


@pytest.mark.parametrize(
    "old, new, line, field",
    [
        ("Frames: 2", "Frames: -3", 17, "Frames"),
        ("Frames: 2", "Frames: 1", 20, "Frames"),
        ("Frame Time: 0.0333333", "Frame Time: 0", 18, "Frame Time"),
        ("Frame Time: 0.0333333", "Frame Tim 0.03", 18, "Frame Time"),
        ("1 2 3 90 0 0 0 0 0", "1 2 3 90 0 0 0 0", 19, None),
        ("1 2 3 90 0 0 0 0 0", "1 2 3 90 0 0 0 0 nan", 19, "a.Yrotation"),
        ("1 2 3 90 0 0 0 0 0", "1 2 x 90 0 0 0 0 0", 19, "hips.Zposition"),
        ("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 3 Zrotation Xrotation", 9,
         "CHANNELS"),
        ("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 9 Zrotation", 9, "CHANNELS"),
        ("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 2 Zrotation Zrotation", 9,
         "CHANNELS"),
        ("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 3 Zrotation Xrotation Wobble", 9,
         "CHANNELS"),
        ("    CHANNELS 3 Zrotation Xrotation Yrotation\n", "", 13, "CHANNELS"),
        ("OFFSET 0 10 0\n    CHANNELS", "OFFSET 0 ten 0\n    CHANNELS", 8, "OFFSET"),
        ("MOTION", "MOTON", 16, None),
        ("HIERARCHY", "HIERARCHX", 1, None),
    ],
)
def test_malformed_names_line_and_field(tmp_path: Path, old: str, new: str, line: int,
                                        field: str | None) -> None:
    assert old in SIMPLE
    e = _err(tmp_path, SIMPLE.replace(old, new, 1))
    assert e.line == line, str(e)
    assert e.field == field, str(e)


def test_truncations_and_empty(tmp_path: Path) -> None:
    assert "empty" in str(_err(tmp_path, ""))
    assert "expected MOTION" in str(_err(tmp_path, SIMPLE.split("MOTION")[0]))
    assert "Frames" in str(_err(tmp_path, SIMPLE.split("Frames")[0]))
    _err(tmp_path, SIMPLE.replace("}\nMOTION", "MOTION"))
    (tmp_path / "bin.bvh").write_bytes(b"HIERARCHY\n\xff\xfe")
    with pytest.raises(DataFormatError) as ei:
        load_bvh(tmp_path / "bin.bvh")
    assert ei.value.line == 2


def test_bandai_annotation_synthetic(tmp_path: Path) -> None:
    data = tmp_path / "data"
    data.mkdir()
    (tmp_path / "cfg").mkdir()
    (tmp_path / "cfg" / "content_label.txt").write_text("dataset-1_walk\ndataset-1_punch\n")
    clip = _write(data, SIMPLE, "dataset-1_punch_normal_001.bvh")
    assert bandai_annotation(clip) is None
    clip.with_suffix(".json").write_text('{"content": 1, "style": 0}')
    assert bandai_annotation(clip) == (1, {0: "walk", 1: "punch"})
    m = load_motion(clip)
    assert m.labels.tolist() == [1, 1] and m.label_name(1) == "punch"
    clip.with_suffix(".json").write_text('{"style": 0}')
    with pytest.raises(DataFormatError, match="content"):
        load_motion(clip)
    clip.with_suffix(".json").write_text('{"content": -2}')
    with pytest.raises(DataFormatError, match="content"):
        load_motion(clip)


# -- real data -----------------------------------------------------------------------------------

def _bandai_clips(root: Path) -> list[Path]:
    clips = sorted((root / "data").glob("*.bvh"))
    assert clips, f"no .bvh under {root}"
    return clips


def test_bandai_every_clip(dataset) -> None:
    root = dataset("bandai_namco_motion_1")
    facing = []
    for path in _bandai_clips(root):
        m = load_motion(path)  # with the clip's content label
        assert m.label_name(m.labels[0]) == path.stem.split("_")[1], path.name
        assert m.n_joints == 22 and m.fps == 30.0, path.name
        assert np.isfinite(m.positions).all() and m.valid.all()
        assert np.allclose(np.linalg.norm(m.rotations, axis=-1), 1.0)
        # Head joint (no head-top End Site in these files) over the lowest toe, standing frames
        head = m.joint("Head")[:, 2] - np.minimum(m.joint("Toes_L")[:, 2],
                                                   m.joint("Toes_R")[:, 2])
        assert 1.0 < np.median(head) < 1.8, path.name
        # stature from the leg: hip joint height over the ankle-to-floor, standing ~ 0.53 H
        leg = (np.linalg.norm(m.joint("LowerLeg_L") - m.joint("UpperLeg_L"), axis=1)
               + np.linalg.norm(m.joint("Foot_L") - m.joint("LowerLeg_L"), axis=1))
        assert 1.4 < np.median(leg) / 0.49 < 2.0, path.name
        # bones are rigid, except joint_Root -> Hips which carries the root motion
        bl = m.bone_lengths()
        root_child = [j for j, p in enumerate(m.parents) if p == 0]
        for j, p in enumerate(m.parents):
            if p < 0 or j in root_child:
                continue
            assert np.ptp(bl[:, j]) < 1e-3 + 1e-3 * bl[:, j].mean(), (path.name, m.joint_names[j])
        # facing at the first frame: (left - right) x up
        lr = m.joint("UpperArm_L")[0] - m.joint("UpperArm_R")[0]
        f = np.cross(lr, [0.0, 0.0, 1.0])
        facing.append(f / np.linalg.norm(f))
        assert set(m.canonical_joints()) == {
            "head", "neck", "torso", "pelvis", "l_shoulder", "l_elbow", "l_wrist", "r_shoulder",
            "r_elbow", "r_wrist", "l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle"}
    # left arm on the person's left; most clips start facing +x
    assert np.median(np.array(facing)[:, 0]) > 0.9
