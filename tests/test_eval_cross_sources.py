"""Mocap dataset loaders of ``mimetic_robot.datasets``: dispatch, segmentation, subjects, cache.

All fixtures are synthetic files written to ``tmp_path`` (PRECOG CSV, Bandai-style BVH + JSON,
SBU ``.mat`` pairs, retargeted ``.npz``); retargeting runs for real (placo), on tiny motions.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import mimetic_robot.datasets  # noqa: F401 (importing it registers the mocap loaders)
import numpy as np
import pytest

from mimetic.datasets.dataset import load_dataset, loader_for, registered_loaders
from mimetic.errors import ConfigError, DataFormatError
from mimetic.mocap.precog import KINECT_V1_JOINTS

# -- a synthetic standing person (world z up, facing +x, left = +y) ---------------------------
_BASE = {
    "HipCenter": (0.0, 0.0, 1.0), "Spine": (0.0, 0.0, 1.2), "ShoulderCenter": (0.0, 0.0, 1.45),
    "Head": (0.0, 0.0, 1.62),
    "ShoulderLeft": (0.0, 0.18, 1.42), "ElbowLeft": (0.04, 0.2, 1.15),
    "WristLeft": (0.18, 0.2, 0.97), "HandLeft": (0.22, 0.2, 0.93),
    "ShoulderRight": (0.0, -0.18, 1.42), "ElbowRight": (0.04, -0.2, 1.15),
    "WristRight": (0.18, -0.2, 0.97), "HandRight": (0.22, -0.2, 0.93),
    "HipLeft": (0.0, 0.1, 0.95), "KneeLeft": (0.05, 0.1, 0.53), "AnkleLeft": (0.0, 0.1, 0.1),
    "FootLeft": (0.08, 0.1, 0.05),
    "HipRight": (0.0, -0.1, 0.95), "KneeRight": (0.05, -0.1, 0.53),
    "AnkleRight": (0.0, -0.1, 0.1), "FootRight": (0.08, -0.1, 0.05),
}  # fmt: skip


def person_frames(labels: np.ndarray, rng: np.random.Generator, size: float = 1.0
                  ) -> np.ndarray:
    """World positions (T, 20, 3) [m]: label 1 punches right, 2 raises the left arm."""
    T = labels.size
    out = np.empty((T, len(KINECT_V1_JOINTS), 3))
    for t in range(T):
        pose = {k: np.array(v) * size for k, v in _BASE.items()}
        # phase within the current label run
        a = t
        while a > 0 and labels[a - 1] == labels[t]:
            a -= 1
        b = t
        while b + 1 < T and labels[b + 1] == labels[t]:
            b += 1
        s = np.sin(np.pi * (t - a + 0.5) / (b - a + 1))
        if labels[t] == 1:
            pose["ElbowRight"] = pose["ShoulderRight"] + size * np.array([0.12 + 0.1 * s, 0, -0.2])
            pose["WristRight"] = pose["ElbowRight"] + size * np.array([0.1 + 0.15 * s, 0, 0.05])
        elif labels[t] == 2:
            pose["ElbowLeft"] = pose["ShoulderLeft"] + size * np.array([0.05, 0.1 + 0.15 * s, -0.2])
            pose["WristLeft"] = pose["ElbowLeft"] + size * np.array([0.15, 0.1 * s, 0.1])
        pose["HandRight"] = pose["WristRight"] + 0.04
        pose["HandLeft"] = pose["WristLeft"] + 0.04
        for j, name in enumerate(KINECT_V1_JOINTS):
            out[t, j] = pose[name] + rng.normal(0.0, 0.003, 3)
    out[..., 0] -= 3.0  # 3 m in front of the sensor (which sits at the origin, looking -x)
    return out


def world_to_kinect(p: np.ndarray) -> np.ndarray:
    """Inverse of ``kinect_to_world``: world (x, y, z) -> Kinect (X, Y, Z) = (-y, z, -x)."""
    return np.stack([-p[..., 1], p[..., 2], -p[..., 0]], axis=-1)


#: 0 x10, 1 x20, 0 x10, 2 x20, 0 x3, 1 x4 (too short), 0 x5.
LABELS = np.array([0] * 10 + [1] * 20 + [0] * 10 + [2] * 20 + [0] * 3 + [1] * 4 + [0] * 5)


def write_precog(path: Path, labels: np.ndarray, seed: int, size: float = 1.0) -> Path:
    """A PRECOG-format CSV of the synthetic person."""
    xyz = world_to_kinect(person_frames(labels, np.random.default_rng(seed), size))
    lines = ["; ".join(KINECT_V1_JOINTS)]
    for t, lab in enumerate(labels):
        lines.append(";".join(f"{x:.5f} {y:.5f} {z:.5f}" for x, y, z in xyz[t]) + f";{lab}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))
    return path


def make_precog(root: Path, subjects: int = 2) -> Path:
    """``root/Dataset/CSV/Seq1_<N>.csv`` for N = 1..subjects."""
    for n in range(1, subjects + 1):
        write_precog(root / "Dataset" / "CSV" / f"Seq1_{n}.csv", LABELS, seed=n,
                     size=0.9 + 0.1 * n)
    return root


_BVH_JOINTS = [  # name, parent, offset [cm] (Y up, facing +z)
    ("Hips", None, (0, 95, 0)), ("Chest", "Hips", (0, 25, 0)), ("Neck", "Chest", (0, 25, 0)),
    ("Head", "Neck", (0, 12, 0)),
    ("UpperArm_L", "Chest", (18, 20, 0)), ("LowerArm_L", "UpperArm_L", (0, -28, 2)),
    ("Hand_L", "LowerArm_L", (0, -25, 4)),
    ("UpperArm_R", "Chest", (-18, 20, 0)), ("LowerArm_R", "UpperArm_R", (0, -28, 2)),
    ("Hand_R", "LowerArm_R", (0, -25, 4)),
    ("UpperLeg_L", "Hips", (10, -5, 0)), ("LowerLeg_L", "UpperLeg_L", (0, -42, 2)),
    ("Foot_L", "LowerLeg_L", (0, -42, -2)),
    ("UpperLeg_R", "Hips", (-10, -5, 0)), ("LowerLeg_R", "UpperLeg_R", (0, -42, 2)),
    ("Foot_R", "LowerLeg_R", (0, -42, -2)),
]  # fmt: skip


def bvh_text(n_frames: int, swing: float) -> str:
    """A small BVH clip whose right elbow swings by ``swing`` degrees."""
    children: dict[str | None, list[int]] = {}
    for i, (_, parent, _) in enumerate(_BVH_JOINTS):
        children.setdefault(parent, []).append(i)
    lines = ["HIERARCHY"]

    def emit(i: int, depth: int) -> None:
        name, parent, off = _BVH_JOINTS[i]
        ind = "  " * depth
        lines.append(f"{ind}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(f"{ind}{{")
        lines.append(f"{ind}  OFFSET {off[0]} {off[1]} {off[2]}")
        ch = ("6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if parent is None
              else "3 Zrotation Xrotation Yrotation")
        lines.append(f"{ind}  CHANNELS {ch}")
        kids = children.get(name, [])
        for k in kids:
            emit(k, depth + 1)
        if not kids:
            lines.extend([f"{ind}  End Site", f"{ind}  {{", f"{ind}    OFFSET 0 -5 0",
                          f"{ind}  }}"])
        lines.append(f"{ind}}}")

    emit(children[None][0], 0)
    lines += ["MOTION", f"Frames: {n_frames}", "Frame Time: 0.0333333"]
    i_elbow = [n for n, _, _ in _BVH_JOINTS].index("LowerArm_R")
    rng = np.random.default_rng(7)
    tilt = rng.uniform(-6.0, 6.0, (len(_BVH_JOINTS), 3))  # no exactly planar, straight pose
    tilt[0] = 0.0
    for t in range(n_frames):
        vals = [0.0, 95.0, 0.0]
        for i in range(len(_BVH_JOINTS)):
            rot = list(tilt[i] + rng.normal(0.0, 0.3, 3) * (i > 0))
            if i == i_elbow:
                rot[1] = -20.0 - swing * np.sin(np.pi * t / n_frames)
            vals += rot
        lines.append(" ".join(f"{v:.4f}" for v in vals))
    return "\n".join(lines) + "\n"


def make_bandai(root: Path) -> Path:
    """``root/data/*.bvh`` + ``.json`` and ``root/cfg/content_label.txt``."""
    (root / "data").mkdir(parents=True)
    (root / "cfg").mkdir()
    (root / "cfg" / "content_label.txt").write_text("dataset-1_walk\ndataset-1_punch\n")
    for k, (content, swing) in enumerate([(0, 10.0), (1, 60.0), (1, 50.0)]):
        stem = root / "data" / f"dataset-1_x_normal_{k:03d}"
        stem.with_suffix(".bvh").write_text(bvh_text(12, swing))
        stem.with_suffix(".json").write_text(json.dumps({"content": content, "style": 0}))
    (root / "data" / "unlabelled.bvh").write_text(bvh_text(12, 5.0))
    return root


_SBU_OF = {"head": "Head", "neck": "ShoulderCenter", "torso": "Spine",
           "left_shoulder": "ShoulderLeft", "left_elbow": "ElbowLeft", "left_hand": "WristLeft",
           "right_shoulder": "ShoulderRight", "right_elbow": "ElbowRight",
           "right_hand": "WristRight", "left_hip": "HipLeft", "left_knee": "KneeLeft",
           "left_foot": "AnkleLeft", "right_hip": "HipRight", "right_knee": "KneeRight",
           "right_foot": "AnkleRight"}  # fmt: skip


def write_sbu_mat(path: Path, labels: np.ndarray, seed: int) -> None:
    """One SBU ``.mat`` (``curve_B`` 45 x T, normalised coordinates)."""
    import scipy.io

    from mimetic.mocap.kinect import SBU_JOINTS

    w = person_frames(labels, np.random.default_rng(seed))
    idx = [KINECT_V1_JOINTS.index(_SBU_OF[j]) for j in SBU_JOINTS]
    cam = world_to_kinect(w[:, idx])
    norm = np.stack([(1.28 - cam[..., 0]) / 2.56, (0.96 - cam[..., 1]) / 1.92,
                     cam[..., 2] / 1.28], axis=-1)  # (T, 15, 3)
    path.parent.mkdir(parents=True, exist_ok=True)
    scipy.io.savemat(str(path), {"curve_B": norm.transpose(2, 1, 0).reshape(45, -1)})


def make_sbu(root: Path) -> Path:
    """Two classes x two reps in one set, ``Train.txt`` + ``Test.txt``."""
    lines = []
    for cls, lab in (("04", 1), ("08", 2)):
        for rep in ("001", "002"):
            d = root / "Skeletons_Check" / "s01s02" / cls / rep
            write_sbu_mat(d / "skeleton_A.mat", np.full(16, lab), seed=int(rep) + lab)
            write_sbu_mat(d / "skeleton_B.mat", np.full(16, 0), seed=10 + int(rep))
            rel = f"Skeletons_Check/s01s02/{cls}/{rep}"
            lines.append(f"{rel}/skeleton_A.mat {rel}/skeleton_B.mat")
    (root / "Train.txt").write_text("\n".join(lines[:3]) + "\n")
    (root / "Test.txt").write_text("\n".join(lines[2:]) + "\n")  # one pair in both lists
    return root


@pytest.fixture(autouse=True)
def _cache_in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    cache = tmp_path / "cache"
    monkeypatch.setenv("MIMETIC_CACHE", str(cache))
    return cache


# -- tests ------------------------------------------------------------------------------------
def test_registry_lists_mocap_loaders() -> None:
    names = registered_loaders()
    assert names[:2] == ("class-folders", "beh-flat")
    assert {"precog", "bvh-labelled", "sbu-pairs", "npz-flat"} <= set(names)


def test_dispatch_picks_loader_per_kind(tmp_path: Path) -> None:
    pre = make_precog(tmp_path / "precog")
    assert loader_for(pre) == "precog"
    assert loader_for(pre / "Dataset") == "precog"
    assert loader_for(pre / "Dataset" / "CSV") == "precog"
    assert loader_for(pre / "Dataset" / "CSV" / "Seq1_1.csv") == "precog"
    assert loader_for(make_bandai(tmp_path / "bandai")) == "bvh-labelled"
    assert loader_for(tmp_path / "bandai" / "data") == "bvh-labelled"
    sbu = make_sbu(tmp_path / "sbu")
    assert loader_for(sbu) == "sbu-pairs"
    assert loader_for(sbu / "Train.txt") == "sbu-pairs"
    beh = tmp_path / "beh"
    beh.mkdir()
    (beh / "a.beh").write_text("#dof 2\n#num_of_poses 2\n#sampling_time 33\n#label a\n"
                               "33,0,0\n33,1,1\n")
    assert loader_for(beh) == "beh-flat"
    empty = tmp_path / "empty"
    empty.mkdir()
    assert loader_for(empty) is None


def test_precog_segments_subjects_and_npz_folder(tmp_path: Path) -> None:
    pre = make_precog(tmp_path / "precog", subjects=2)
    ds = load_dataset(pre)
    # per file: runs 1 (20 frames) and 2 (20 frames); label-0 runs skipped, the 4-frame run
    # of label 1 dropped (min_frames 6)
    assert len(ds) == 4 and ds.dim == 20
    assert sorted(ds.labels) == ["left_punch", "left_punch", "right_punch", "right_punch"]
    assert sorted(set(ds.subjects)) == ["precog_s01", "precog_s02"]
    assert all(s.shape[0] == 20 for s in ds.sequences)
    assert {n.split(":")[1] for n in ds.names} == {"10-30", "40-60"}
    ds4 = load_dataset(pre, min_frames=4)
    assert len(ds4) == 6 and sorted(s.shape[0] for s in ds4.sequences)[:2] == [4, 4]
    # the same motions written as retargeted .npz: the npz-flat loader finds the same segments
    from mimetic_robot.retarget import Retargeter
    from mimetic_robot.retarget_io import save_retargeted

    from mimetic.mocap import load_precog

    out = tmp_path / "npz"
    rt = Retargeter()
    for f in sorted((pre / "Dataset" / "CSV").glob("*.csv")):
        save_retargeted(rt.retarget(load_precog(f)), out / f"{f.stem}.npz")
    assert loader_for(out) == "npz-flat"
    dn = load_dataset(out)
    assert sorted(dn.labels) == sorted(ds.labels) and set(dn.subjects) == set(ds.subjects)
    by_name = dict(zip(ds.names, ds.sequences, strict=True))
    for nm, seq in zip(dn.names, dn.sequences, strict=True):
        assert np.allclose(by_name[nm], seq)


def test_bvh_clips_labelled_unlabelled_skipped(tmp_path: Path) -> None:
    ds = load_dataset(make_bandai(tmp_path / "bandai"))
    assert sorted(ds.labels) == ["punch", "punch", "walk"]
    assert all(s.shape == (12, 20) for s in ds.sequences)
    assert {q.kind for q in ds.quirks} == {"unlabelled"}
    assert set(ds.subjects) == {"unknown"}


def test_sbu_roles(tmp_path: Path) -> None:
    sbu = make_sbu(tmp_path / "sbu")
    ds = load_dataset(sbu)
    assert sorted(ds.labels) == ["punching"] * 2 + ["pushing"] * 2  # pair in both lists once
    assert set(ds.subjects) == {"sbu_s01s02"}
    split = load_dataset(sbu, roles="split")
    assert sorted(set(split.labels)) == ["punching:actor", "punching:reactor",
                                         "pushing:actor", "pushing:reactor"]
    assert len(split) == 8
    both = load_dataset(sbu, roles="both")
    assert sorted(set(both.labels)) == ["punching", "pushing"] and len(both) == 8
    with pytest.raises(ConfigError, match="roles"):
        load_dataset(sbu, roles="nobody")


def test_cache_hit_identical_and_invalidated(tmp_path: Path, _cache_in_tmp: Path) -> None:
    from mimetic_robot.datasets import RetargetCache

    pre = make_precog(tmp_path / "precog", subjects=1)
    csv = pre / "Dataset" / "CSV" / "Seq1_1.csv"
    ds1 = load_dataset(pre)
    files = sorted((_cache_in_tmp / "retarget").glob("*.npz"))
    assert len(files) == 1
    mtime = files[0].stat().st_mtime_ns
    ds2 = load_dataset(pre)  # served from the cache: the cache file is not rewritten
    assert files[0].stat().st_mtime_ns == mtime
    for a, b in zip(ds1.sequences, ds2.sequences, strict=True):
        assert np.array_equal(a, b)
    cache = RetargetCache()
    key = cache.key(csv)
    # a changed file (new content, new mtime) gets a new key and is retargeted again
    write_precog(csv, LABELS, seed=99, size=1.3)
    st = csv.stat()
    os.utime(csv, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    assert cache.key(csv) != key
    ds3 = load_dataset(pre)
    assert len(sorted((_cache_in_tmp / "retarget").glob("*.npz"))) == 2
    assert not np.array_equal(ds3.sequences[0], ds1.sequences[0])
    # --no-cache computes the same thing without reading the cache
    ds4 = load_dataset(pre, cache=False)
    for a, b in zip(ds3.sequences, ds4.sequences, strict=True):
        assert np.array_equal(a, b)
    # a corrupt cache file is recomputed, not trusted
    path = cache.path_for(csv)
    assert path is not None and path.is_file()
    path.write_bytes(b"not an npz")
    ds5 = load_dataset(pre)
    assert np.array_equal(ds5.sequences[0], ds3.sequences[0])
    assert not list((_cache_in_tmp / "retarget").glob(".*.tmp"))  # atomic writes leave none


def test_cache_key_covers_config_and_never_in_repo(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    from mimetic_robot.datasets import RetargetCache, cache_dir, retarget_config_hash
    from mimetic_robot.retarget import RetargetConfig

    from mimetic.paths import PROJECT_ROOT

    f = tmp_path / "x.csv"
    f.write_text("x")
    assert retarget_config_hash(RetargetConfig()) == retarget_config_hash(None)
    other = RetargetConfig(iterations=3)
    assert retarget_config_hash(other) != retarget_config_hash(None)
    assert RetargetCache(config=other).key(f) != RetargetCache().key(f)
    assert RetargetCache().key(f, "person=1") != RetargetCache().key(f, "person=2")
    assert RetargetCache(enabled=False).path_for(f) is None
    monkeypatch.setenv("MIMETIC_CACHE", str(PROJECT_ROOT / "cache"))
    with pytest.raises(ConfigError, match="inside the project"):
        cache_dir()
    monkeypatch.delenv("MIMETIC_CACHE")
    assert cache_dir() == (Path.home() / ".cache" / "mimetic").resolve()


def test_no_segment_left_names_the_folder(tmp_path: Path) -> None:
    root = tmp_path / "precog"
    write_precog(root / "Seq1_1.csv", np.array([0] * 12 + [3] * 4 + [0] * 4), seed=1)
    assert loader_for(root) == "precog"
    with pytest.raises(DataFormatError, match="no labelled segment") as err:
        load_dataset(root)
    assert str(root) in str(err.value)
    with pytest.raises(DataFormatError, match="min_frames"):
        load_dataset(root, min_frames=1)
