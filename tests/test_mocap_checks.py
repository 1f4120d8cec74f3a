"""Mocap input checks (issue 9): impossible coordinates, labels outside the label set, the
Kinect joint order, class folders named by label. Loader level and ``mimetic retarget`` /
``mimetic eval symbols`` (exit 2, one line naming file, frame and joint, inputs untouched).

Real files are copied or permuted into ``tmp_path`` here; nothing derived from them is kept.
"""

from __future__ import annotations

import dataclasses
import json
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mimetic_robot.datasets import load_dataset
from mimetic_robot.retarget_cli import retarget_file
from mimetic_robot.retarget_io import save_retargeted

from mimetic.cli import main as cli_main
from mimetic.errors import DataFormatError
from mimetic.mocap import (
    MAX_BODY_RADIUS_M,
    OPENNI_JOINTS,
    PRECOG_LABELS,
    SBU_JOINTS,
    SBU_LABELS,
    SBU_PAIR_CONFIG,
    PairConfig,
    check_coordinates,
    class_folder_label,
    folder_label,
    load_bvh,
    load_pairs,
    load_precog,
    load_sbu_mat,
    load_sbu_text,
    read_sbu_text,
    sbu_to_world,
    skeleton_fit,
)
from mimetic.mocap.kinect_joints import check_joint_order
from mimetic.mocap.matv5 import read_mat
from mimetic.paths import data_root

SBU_SET = "s01s02"
#: file column of each OpenNI joint in an SBU-order file
TO_OPENNI = [SBU_JOINTS.index(n) for n in OPENNI_JOINTS]


@pytest.fixture(autouse=True)
def _cache_in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MIMETIC_CACHE", str(tmp_path / "cache"))


def run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, list[str]]:
    """``mimetic ARGV`` in process -> (exit code, stderr lines)."""
    rc = cli_main(argv)
    return rc, capsys.readouterr().err.strip().splitlines()


def one_line_error(rc: int, err: list[str], *parts: str) -> str:
    assert rc == 2, err
    assert len(err) == 1 and err[0].startswith("mimetic: error: "), err
    for part in parts:
        assert part in err[0], (part, err[0])
    return err[0]


# -- real-file helpers ----------------------------------------------------------------------------
def sbu_root(dataset) -> Path:
    return dataset("sbu_kinect_interaction") / "Skeletons_Check"


def curve(path: Path) -> np.ndarray:
    return read_mat(path, ["curve_B"], expect="45 x T")["curve_B"]


def write_openni_mat(src: Path, dst: Path) -> Path:
    """``src`` (SBU order) rewritten in OpenNI joint order, same layout."""
    planes = curve(src).reshape(3, 15, -1)
    dst.parent.mkdir(parents=True, exist_ok=True)
    scipy.io.savemat(dst, {"curve_B": planes[:, TO_OPENNI].reshape(45, -1)})
    return dst


def write_openni_text(src: Path, dst: Path) -> Path:
    frames, xyz = read_sbu_text(src)
    perm = xyz[:, :, TO_OPENNI]
    rows = [",".join([str(f)] + [repr(float(v)) for v in perm[t].ravel()])
            for t, f in enumerate(frames)]
    dst.parent.mkdir(parents=True, exist_ok=True)
    dst.write_text("\n".join(rows) + "\n")
    return dst


def real_precog(dataset) -> Path:
    return dataset("precog") / "Dataset" / "CSV" / "Seq1_1.csv"


def edit_precog(src: Path, dst: Path, line: int, joint: int | None, value: str) -> Path:
    """Copy ``src`` with field ``joint`` (or the label, None) of 1-based ``line`` replaced."""
    lines = src.read_text().split("\n")
    fields = lines[line - 1].split(";")
    fields[-1 if joint is None else joint] = value
    lines[line - 1] = ";".join(fields)
    dst.write_text("\n".join(lines))
    return dst


# -- 1. impossible coordinates --------------------------------------------------------------------
@pytest.mark.parametrize("value, expect", [
    ("1e300 0.5 2.0", "coordinate 1e+300 m from the sensor; expected at most 10 m"),
    ("nan 0.5 2.0", "'nan' is not a finite number (a lost joint is written as 0 0 0)"),
    ("0.1 inf 2.0", "'inf' is not a finite number (a lost joint is written as 0 0 0)"),
    ("0.1 3.5 2.9", "m from the median of its skeleton's joints; expected at most 2 m"),
])
def test_precog_impossible_coordinates(dataset, tmp_path: Path, value: str, expect: str) -> None:
    bad = edit_precog(real_precog(dataset), tmp_path / "Seq1_1.csv", 6, 11, value)
    with pytest.raises(DataFormatError, match="physically impossible|finite") as ei:
        load_precog(bad)
    msg = str(ei.value)
    assert expect in msg and ei.value.line == 6 and ei.value.path == str(bad)
    assert "frame 4" in msg and "'HandRight'" in msg


def test_cli_retarget_precog_1e300(dataset, tmp_path: Path, capsys) -> None:
    bad = edit_precog(real_precog(dataset), tmp_path / "Seq1_1.csv", 6, 11, "1e300 0.5 2.0")
    before = bad.read_bytes()
    out = tmp_path / "out.npz"
    rc, err = run_cli(["retarget", str(bad), "--out", str(out)], capsys)
    one_line_error(rc, err, f"{bad}:6", "frame 4", "'HandRight'", "1e+300", "at most 10 m")
    assert bad.read_bytes() == before and not out.exists()


def test_cli_eval_symbols_precog_body_bound(dataset, tmp_path: Path, capsys) -> None:
    folder = tmp_path / "precog"
    folder.mkdir()
    bad = edit_precog(real_precog(dataset), folder / "Seq1_1.csv", 40, 3, "0.1 3.5 2.9")
    before = bad.read_bytes()
    rc, err = run_cli(["eval", "symbols", "--data", str(folder)], capsys)
    one_line_error(rc, err, f"{bad}:40", "frame 38", "'Head'", "from the median")
    assert bad.read_bytes() == before


def test_sbu_impossible_coordinates(dataset, tmp_path: Path) -> None:
    src = sbu_root(dataset) / SBU_SET / "08" / "001" / "skeleton_A.mat"
    planes = curve(src).reshape(3, 15, -1)
    for value, expect in ((1e300, "from the sensor"), (np.inf, "infinite coordinate"),
                          (planes[0, 5, 3] - 1.5, "from the median")):
        bad = planes.copy()
        bad[0, 5, 3] = value  # x of left_hand at frame 3
        p = tmp_path / SBU_SET / "08" / "001" / "skeleton_A.mat"
        p.parent.mkdir(parents=True, exist_ok=True)
        scipy.io.savemat(p, {"curve_B": bad.reshape(45, -1)})
        with pytest.raises(DataFormatError, match=expect) as ei:
            load_sbu_mat(p)
        assert "frame 3, joint 'left_hand'" in str(ei.value) and ei.value.path == str(p)
    bad = planes.copy()
    bad[:, 5, 3] = np.nan  # NaN is SBU's missing joint: not an error
    scipy.io.savemat(p, {"curve_B": bad.reshape(45, -1)})
    m = load_sbu_mat(p)
    assert not m.valid[3, 5] and m.valid.sum() == m.valid.size - 1


def test_sbu_text_error_names_line_and_person(dataset, tmp_path: Path) -> None:
    src = next(iter(sorted((dataset("sbu_kinect_interaction") / "sbu").rglob(
        "skeleton_pos.txt"))))
    lines = src.read_text().splitlines()
    fields = lines[2].split(",")
    fields[1 + 45 + 3 * 8 + 2] = "1e300"  # person 2, joint 8 (right_hand), z
    lines[2] = ",".join(fields)
    bad = tmp_path / "skeleton_pos.txt"
    bad.write_text("\n".join(lines))
    load_sbu_text(bad, person=1)  # the other person is fine
    with pytest.raises(DataFormatError, match="physically impossible") as ei:
        load_sbu_text(bad, person=2)
    assert ei.value.line == 3 and "frame 2, joint 'person2.right_hand'" in str(ei.value)


def test_bvh_bounds(dataset, tmp_path: Path) -> None:
    clip = sorted((dataset("bandai_namco_motion_1") / "data").glob("*punch*.bvh"))[0]
    with pytest.raises(DataFormatError, match="from the median of its skeleton") as ei:
        load_bvh(clip, scale=1.0)  # centimetres read as metres: a 170 m person
    assert "frame 0" in str(ei.value) and ei.value.path == str(clip)
    toy = tmp_path / "toy.bvh"
    text = ("HIERARCHY\nROOT hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition "
            "Zposition\n End Site\n {\n  OFFSET 0 10 0\n }\n}\nMOTION\nFrames: 2\n"
            "Frame Time: 0.1\n0 0 0\n0 @ 0\n")
    toy.write_text(text.replace("@", "50"))
    assert load_bvh(toy, scale=1.0).n_frames == 2  # no human names: only the 1 km bound
    toy.write_text(text.replace("@", "2e3"))
    with pytest.raises(DataFormatError, match="2e\\+03 m from the origin; expected at most "
                       "1000 m") as ei:
        load_bvh(toy, scale=1.0)
    assert "frame 1, joint 'hips'" in str(ei.value) and ei.value.path == str(toy)


def test_bounds_hold_on_every_real_dataset(dataset) -> None:
    """The bound is stated with margin: the real data stay under 1.5 m (the bound is 2 m).

    (Every real file loads with the checks on: ``test_precog_every_file``,
    ``test_sbu_every_mat``, ``test_sbu_every_raw_text``, ``test_bandai_every_clip``.)
    """
    worst = 0.0
    csv = dataset("precog") / "Dataset" / "CSV"
    files = sorted(csv.glob("*.csv"))[::6] + [csv / "Seq2_11.csv"]  # Seq2_11: the worst
    files += sorted(sbu_root(dataset).glob("*/*/*/skeleton_[AB].mat"))[::10]
    files += sorted((dataset("bandai_namco_motion_1") / "data").glob("*.bvh"))
    for f in files:
        m = load_bvh(f) if f.suffix == ".bvh" else (load_precog(f) if f.suffix == ".csv"
                                                    else load_sbu_mat(f))
        p = np.where(m.valid[..., None], m.positions, np.nan)
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # frames without a valid joint
            d = np.linalg.norm(p - np.nanmedian(p, axis=1)[:, None], axis=-1)
        roots = [j for j, q in enumerate(m.parents) if q < 0] if f.suffix == ".bvh" else []
        d[:, roots] = np.nan
        worst = max(worst, float(np.nanmax(d)) if np.isfinite(d).any() else 0.0)
    assert 1.3 < worst < 1.5 < MAX_BODY_RADIUS_M


@settings(max_examples=60, deadline=None)
@given(t=st.integers(0, 9), j=st.integers(0, 14), axis=st.integers(0, 2),
       shift=st.one_of(st.floats(4.0, 9.0), st.floats(-9.0, -4.0)))
def test_property_a_displaced_joint_is_found(t: int, j: int, axis: int, shift: float) -> None:
    """Any joint moved >= 4 m off a compact skeleton is reported at its frame and joint."""
    rng = np.random.default_rng(t * 15 + j)
    pos = np.array([0.0, 0.0, 1.0]) + 0.3 * rng.normal(size=(10, 15, 3))
    pos[t, j, axis] += shift
    names = tuple(f"j{k}" for k in range(15))
    check_coordinates(np.delete(pos, t, axis=0), np.ones((9, 15), bool), names, path="x",
                      max_abs=10.0)
    with pytest.raises(DataFormatError) as ei:
        check_coordinates(pos, np.ones((10, 15), bool), names, path="x", max_abs=10.0)
    assert f"frame {t}, joint 'j{j}'" in str(ei.value) and ei.value.field == f"j{j}"


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(line=st.integers(2, 60), joint=st.integers(0, 19), axis=st.integers(0, 2),
       value=st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                       st.floats(-12.0, 12.0)))
def test_property_precog_any_coordinate(dataset, tmp_path: Path, line: int, joint: int,
                                        axis: int, value: float) -> None:
    """Any value in any cell of a real file: it loads, or the error names that line."""
    lines = real_precog(dataset).read_text().split("\n")
    fields = lines[line - 1].split(";")
    xyz = fields[joint].split()
    xyz[axis] = repr(value)
    fields[joint] = " ".join(xyz)
    lines[line - 1] = ";".join(fields)
    p = tmp_path / "Seq1_1.csv"
    p.write_text("\n".join(lines))
    try:
        m = load_precog(p)
    except DataFormatError as exc:
        assert exc.line == line and exc.path == str(p) and f"frame {line - 2}" in str(exc)
        return
    assert np.isfinite(value) and abs(value) <= 10.0
    assert np.isfinite(m.positions[m.valid]).all()


# -- 2. labels outside the label set --------------------------------------------------------------
def test_precog_label_outside_set(dataset, tmp_path: Path, capsys) -> None:
    bad = edit_precog(real_precog(dataset), tmp_path / "Seq1_1.csv", 10, None, "9")
    with pytest.raises(DataFormatError, match="label 9 is not one of") as ei:
        load_precog(bad)
    assert ei.value.line == 10 and "frame 8" in str(ei.value)
    accepted = ", ".join(f"{k} {v}" for k, v in PRECOG_LABELS.items())
    assert accepted in str(ei.value)
    load_precog(bad, label_names={**PRECOG_LABELS, 9: "headbutt"})  # declared: accepted
    before = bad.read_bytes()
    rc, err = run_cli(["retarget", str(bad), "--out", str(tmp_path / "o.npz")], capsys)
    one_line_error(rc, err, f"{bad}:10", "frame 8", "label 9", "8 elbow_strike")
    folder = tmp_path / "pre"
    folder.mkdir()
    shutil.copy(bad, folder / bad.name)
    rc, err = run_cli(["eval", "symbols", "--data", str(folder)], capsys)
    one_line_error(rc, err, f"{folder / bad.name}:10", "frame 8", "label 9")
    assert bad.read_bytes() == before and not (tmp_path / "o.npz").exists()


def test_sbu_class_folder_outside_set(dataset, tmp_path: Path) -> None:
    src = sbu_root(dataset) / SBU_SET / "08" / "001" / "skeleton_A.mat"
    for folder in ("09", "hugging_twice"):
        p = tmp_path / SBU_SET / folder / "001" / "skeleton_A.mat"
        p.parent.mkdir(parents=True)
        shutil.copy(src, p)
    with pytest.raises(DataFormatError, match="class folder '09' is not a label") as ei:
        load_sbu_mat(tmp_path / SBU_SET / "09" / "001" / "skeleton_A.mat")
    assert "8 punching" in str(ei.value) and ei.value.path.endswith("09/001/skeleton_A.mat")
    # a folder named otherwise is not a numbered class: unlabelled (a pair list's PairConfig
    # or the dataset loader decides, see test_pair_list_class_outside_set)
    assert load_sbu_mat(tmp_path / SBU_SET / "hugging_twice" / "001" / "skeleton_A.mat"
                        ).labels is None
    with pytest.raises(DataFormatError, match="label 9 is not one of"):
        load_sbu_mat(src, label=9)
    unl = tmp_path / "elsewhere" / "skeleton_A.mat"  # not the SBU layout: unlabelled
    unl.parent.mkdir()
    shutil.copy(src, unl)
    assert load_sbu_mat(unl).labels is None


def test_pair_list_class_outside_set(dataset, tmp_path: Path) -> None:
    src = sbu_root(dataset) / SBU_SET / "08" / "001"
    shutil.copytree(src, tmp_path / "waving" / "1")
    lst = tmp_path / "Train.txt"
    lst.write_text("# actor reactor\nwaving/1/skeleton_A.mat waving/1/skeleton_B.mat\n")
    (unl,) = load_pairs(lst)  # not a class layout: unlabelled (mimetic retarget needs none)
    assert unl.label is None
    strict = dataclasses.replace(SBU_PAIR_CONFIG, require_label=True)
    with pytest.raises(DataFormatError, match="class folder 'waving'") as ei:
        load_pairs(lst, config=strict)  # what the dataset loaders use
    assert ei.value.line == 2 and ei.value.path == str(lst) and "5 shaking_hands" in str(
        ei.value)
    with pytest.raises(DataFormatError, match="class folder 'waving'"):
        load_dataset(tmp_path)  # the SBU dataset loader: Train.txt
    with pytest.raises(DataFormatError, match="no label names are declared"):
        load_pairs(lst, config=PairConfig(label_component=-3, require_label=True))
    (pair,) = load_pairs(lst, config=PairConfig(label_map={"waving": 3},
                                                label_names={3: "waving"}))
    assert pair.label_name == "waving"
    shutil.copytree(src, tmp_path / "s01s02" / "09" / "1")
    lst.write_text("s01s02/09/1/skeleton_A.mat s01s02/09/1/skeleton_B.mat\n")
    with pytest.raises(DataFormatError, match="class folder '09'") as ei:
        load_pairs(lst)  # a number outside the label set: always an error
    assert ei.value.line == 1


def test_bandai_content_outside_label_list(tmp_path: Path) -> None:
    (tmp_path / "cfg").mkdir()
    (tmp_path / "cfg" / "content_label.txt").write_text("dataset-1_walk\ndataset-1_punch\n")
    (tmp_path / "data").mkdir()
    clip = tmp_path / "data" / "c.bvh"
    clip.write_text("HIERARCHY\nROOT hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition "
                    "Zposition\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n")
    clip.with_suffix(".json").write_text('{"content": 2}')
    with pytest.raises(DataFormatError, match=r'"content" is 2, not one of the 2 labels') as ei:
        load_dataset(tmp_path / "data")
    assert "0 walk, 1 punch" in str(ei.value) and ei.value.path.endswith("c.json")


def test_npz_label_outside_label_names(dataset, tmp_path: Path) -> None:
    (res,) = retarget_file(sbu_root(dataset) / SBU_SET / "08" / "001" / "skeleton_A.mat")
    folder = tmp_path / "npz"
    folder.mkdir()
    labels = res.labels.copy()
    labels[5:] = 42
    save_retargeted(dataclasses.replace(res, labels=labels), folder / "a.npz")
    with pytest.raises(DataFormatError, match="label 42 is not one of") as ei:
        load_dataset(folder)
    assert "frame 5" in str(ei.value) and ei.value.path == str(folder / "a.npz")
    assert "8 punching" in str(ei.value)


# -- 3. Kinect joint order ------------------------------------------------------------------------
def test_openni_order_refused_and_read(dataset, tmp_path: Path) -> None:
    src = sbu_root(dataset) / SBU_SET / "08" / "001" / "skeleton_A.mat"
    perm = write_openni_mat(src, tmp_path / SBU_SET / "08" / "001" / "skeleton_A.mat")
    with pytest.raises(DataFormatError, match="looks like OpenNI joint order") as ei:
        load_sbu_mat(perm)
    assert "pass --joint-order openni" in str(ei.value) and ei.value.path == str(perm)
    good = load_sbu_mat(perm, joint_order="openni")
    ref = load_sbu_mat(src)
    np.testing.assert_array_equal(good.positions, ref.positions)
    assert good.joint_names == SBU_JOINTS and good.labels.tolist() == ref.labels.tolist()
    with pytest.raises(DataFormatError, match="looks like SBU joint order.*--joint-order sbu"):
        load_sbu_mat(src, joint_order="openni")
    with pytest.raises(DataFormatError, match="joint_order='kinect2'; expected one of"):
        load_sbu_mat(src, joint_order="kinect2")


def test_openni_order_every_real_mat(dataset) -> None:
    """All 450 real skeletons: right order accepted, the permuted copy refused, both ways."""
    files = sorted(sbu_root(dataset).glob("*/*/*/skeleton_[AB].mat"))
    assert len(files) == 450
    refused = 0
    for f in files:
        world = sbu_to_world(curve(f).reshape(3, 15, -1).transpose(2, 1, 0))  # SBU order
        for cols, wrong, right in ((world[:, TO_OPENNI], "sbu", "openni"),
                                   (world, "openni", "sbu")):
            try:
                check_joint_order(cols, wrong, path=f)
            except DataFormatError as exc:
                refused += f"--joint-order {right}" in str(exc)
            check_joint_order(cols, right, path=f)
    assert refused == 2 * len(files)


def test_openni_order_raw_text(dataset, tmp_path: Path) -> None:
    src = sorted((dataset("sbu_kinect_interaction") / "sbu").rglob("skeleton_pos.txt"))[5]
    perm = write_openni_text(src, tmp_path / "skeleton_pos.txt")
    for person in (1, 2):
        with pytest.raises(DataFormatError, match="pass --joint-order openni"):
            load_sbu_text(perm, person=person)
        got = load_sbu_text(perm, person=person, joint_order="openni")
        np.testing.assert_allclose(got.positions, load_sbu_text(src, person=person).positions,
                                   atol=1e-12)


def test_cli_retarget_joint_order(dataset, tmp_path: Path, capsys) -> None:
    src = sbu_root(dataset) / SBU_SET / "08" / "001" / "skeleton_A.mat"
    perm = write_openni_mat(src, tmp_path / "skeleton_A.mat")
    before = perm.read_bytes()
    out = tmp_path / "o.npz"
    rc, err = run_cli(["retarget", str(perm), "--out", str(out)], capsys)
    one_line_error(rc, err, str(perm), "looks like OpenNI joint order",
                   "pass --joint-order openni")
    assert perm.read_bytes() == before and not out.exists()
    assert cli_main(["retarget", str(perm), "--out", str(out), "--joint-order", "openni"]) == 0
    assert cli_main(["retarget", str(src), "--out", str(tmp_path / "ref.npz")]) == 0
    q = np.load(out)["q"]
    np.testing.assert_allclose(q, np.load(tmp_path / "ref.npz")["q"], atol=1e-9)
    capsys.readouterr()
    csv = real_precog(dataset)
    rc, err = run_cli(["retarget", str(csv), "--out", str(tmp_path / "p.npz"),
                       "--joint-order", "openni"], capsys)
    one_line_error(rc, err, "--joint-order applies to Kinect .mat / text files only")


def test_cli_retarget_pair_list_joint_order(dataset, tmp_path: Path, capsys) -> None:
    rep = sbu_root(dataset) / SBU_SET / "08" / "001"
    for who in ("A", "B"):
        write_openni_mat(rep / f"skeleton_{who}.mat", tmp_path / "p" / f"skeleton_{who}.mat")
    lst = tmp_path / "pairs.txt"
    lst.write_text("p/skeleton_A.mat p/skeleton_B.mat\n")
    rc, err = run_cli(["retarget", str(lst), "--out", str(tmp_path / "out")], capsys)
    one_line_error(rc, err, f"{lst}:1", "skeleton_A.mat", "pass --joint-order openni")
    assert not list((tmp_path / "out").glob("*.npz"))
    assert cli_main(["retarget", str(lst), "--out", str(tmp_path / "out"),
                     "--joint-order", "openni"]) == 0
    assert sorted(f.name for f in (tmp_path / "out").glob("*.npz")) == [
        "p_actor.npz", "p_reactor.npz"]


def named_sbu(dataset, root: Path, *, openni: bool) -> Path:
    """``root/<class name>/<k>/skeleton_[AB].mat`` + Train.txt: punching and kicking, 2 reps."""
    lines = []
    for number, name in (("08", "punching"), ("03", "kicking")):
        reps = sorted((sbu_root(dataset) / SBU_SET / number).iterdir())[:2]
        for k, rep in enumerate(reps, start=1):
            for who in ("A", "B"):
                dst = root / name / str(k) / f"skeleton_{who}.mat"
                if openni:
                    write_openni_mat(rep / dst.name, dst)
                else:
                    dst.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copy(rep / dst.name, dst)
            lines.append(f"{name}/{k}/skeleton_A.mat {name}/{k}/skeleton_B.mat")
    (root / "Train.txt").write_text("\n".join(lines) + "\n")
    return root


def test_cli_eval_symbols_joint_order_and_named_classes(dataset, tmp_path: Path,
                                                        capsys) -> None:
    data = named_sbu(dataset, tmp_path / "named", openni=True)
    lst = data / "Train.txt"
    before = lst.read_bytes()
    rc, err = run_cli(["eval", "symbols", "--data", str(data)], capsys)
    one_line_error(rc, err, f"{lst}:1", "punching/1/skeleton_A.mat",
                   "looks like OpenNI joint order", "pass --joint-order openni")
    assert lst.read_bytes() == before
    out = tmp_path / "r.json"
    rc = cli_main(["eval", "symbols", "--data", str(data), "--joint-order", "openni",
                   "--json", str(out)])
    assert rc == 0
    result = json.loads(out.read_text())
    assert result["confusion"]["labels"] == ["kicking", "punching"]
    assert result["n_sequences"] == 4
    capsys.readouterr()
    pre = tmp_path / "pre"
    pre.mkdir()
    shutil.copy(real_precog(dataset), pre / "Seq1_1.csv")
    rc, err = run_cli(["eval", "symbols", "--data", str(pre), "--joint-order", "openni"],
                      capsys)
    one_line_error(rc, err, "--joint-order applies to Kinect", "not to precog data")


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(angle=st.floats(-np.pi, np.pi), shift=st.tuples(*[st.floats(-2.0, 2.0)] * 3),
       start=st.integers(0, 10), length=st.integers(1, 14))
def test_property_order_check_is_rigid_and_clip_invariant(angle: float, shift: tuple,
                                                          start: int, length: int) -> None:
    """Any rigid motion and any sub-clip of a real skeleton: same verdict both ways."""
    if not len(_REAL_CLIP):
        pytest.skip("SBU data not found (set MIMETIC_DATA)")
    pos = _REAL_CLIP[start:start + length]
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    moved = pos @ rot.T + np.array(shift)
    assert skeleton_fit(moved) == pytest.approx(skeleton_fit(pos), abs=1e-9)
    check_joint_order(moved, "sbu", path="x")
    with pytest.raises(DataFormatError, match="--joint-order openni"):
        check_joint_order(moved[:, TO_OPENNI], "sbu", path="x")


def _real_clip() -> np.ndarray:
    f = data_root() / "sbu_kinect_interaction/Skeletons_Check/s01s02/08/001/skeleton_A.mat"
    if not f.is_file():
        return np.zeros((0, 15, 3))
    return load_sbu_mat(f).positions


_REAL_CLIP = _real_clip()


# -- 4. class folders named by label --------------------------------------------------------------
def test_class_folder_label_both_layouts(tmp_path: Path) -> None:
    assert class_folder_label("x/s01s02/08/003/skeleton_A.mat") == 8
    assert class_folder_label("x/s01s02/8/003") == 8  # a sequence folder
    assert class_folder_label("punching/3/skeleton_A.mat") == 8
    assert class_folder_label("data/Shaking Hands/12/skeleton_pos.txt") == 5
    assert class_folder_label("data/shaking-hands/12") == 5
    with pytest.raises(DataFormatError, match="class folder 'waving' is not a label") as ei:
        class_folder_label("waving/3/skeleton_A.mat")
    assert "1 approaching" in str(ei.value) and "8 punching" in str(ei.value)
    assert class_folder_label("waving/3/skeleton_A.mat", strict=False) is None
    assert class_folder_label("wave/3/a.mat", {0: "wave", 1: "clap"}) == 0
    with pytest.raises(DataFormatError, match="no class folder"):
        class_folder_label("a.mat")


def test_named_class_folders_label_loaders(dataset, tmp_path: Path) -> None:
    data = named_sbu(dataset, tmp_path / "named", openni=False)
    m = load_sbu_mat(data / "punching" / "1" / "skeleton_A.mat")
    assert m.labels is not None and set(m.labels.tolist()) == {8}
    pairs = load_pairs(data / "Train.txt")
    assert [p.label_name for p in pairs] == ["punching"] * 2 + ["kicking"] * 2
    ds = load_dataset(data)
    assert ds.classes == ("kicking", "punching") and len(ds) == 4


@settings(max_examples=200, deadline=None)
@given(label=st.sampled_from(sorted(SBU_LABELS)), upper=st.lists(st.booleans(), max_size=20),
       sep=st.sampled_from(["_", " ", "-", "  ", " - "]), pad=st.sampled_from(["", " "]))
def test_property_folder_names_any_spelling(label: int, upper: list[bool], sep: str,
                                            pad: str) -> None:
    name = SBU_LABELS[label]
    spelled = "".join(ch.upper() if (upper[i] if i < len(upper) else False) else ch
                      for i, ch in enumerate(name)).replace("_", sep)
    assert folder_label(pad + spelled + pad, SBU_LABELS) == label
    assert folder_label(f"{label:02d}", SBU_LABELS) == label
    assert folder_label(str(label), SBU_LABELS) == label


@settings(max_examples=300, deadline=None)
@given(name=st.text(max_size=30))
def test_property_folder_label_total(name: str) -> None:
    """Any folder name gives a declared label or None, never an exception."""
    got = folder_label(name, SBU_LABELS)
    assert got is None or got in SBU_LABELS
