"""The retargeted .npz file: round trip, validation errors, atomic writes, dataset conversion."""

from __future__ import annotations

import json
from pathlib import Path

import mimetic_robot.retarget_io as rio
import numpy as np
import pytest
from mimetic_robot import model as M
from mimetic_robot.retarget import RetargetResult
from mimetic_robot.retarget_io import load_retargeted, save_retargeted, to_sequence_dataset

from mimetic.datasets.dataset import SequenceDataset, read_retargeted_npz
from mimetic.errors import DataFormatError, ModelFileError


def _result(
    T: int = 40,
    seed: int = 0,
    labels: np.ndarray | None = None,
    source: str = "/data/set/a.bvh",
    person: int | None = 1,
) -> RetargetResult:
    rng = np.random.default_rng(seed)
    q = rng.uniform(*M.joint_limits(), size=(T, 20))
    quat = rng.normal(size=(T, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return RetargetResult(
        q=q, dt=1 / 30, root_quat=quat, root_pos=rng.normal(size=(T, 3)),
        quality=rng.uniform(0, 0.01, T), limb_error=rng.uniform(0, 0.01, (T, 8)),
        flags=rng.integers(0, 8, T), labels=np.full(T, -1) if labels is None else labels,
        label_names={1: "punch", 2: "kick"}, joint_names=M.JOINT_NAMES,
        meta={"source": source, "subject": "s07", "person": person},
    )  # fmt: skip


def test_round_trip(tmp_path: Path) -> None:
    res = _result(labels=np.repeat([-1, 1, 2, 1], 10))
    p = save_retargeted(res, tmp_path / "sub" / "a.npz")
    back = load_retargeted(p)
    for name in ("q", "root_quat", "root_pos", "quality", "limb_error", "flags", "labels"):
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
    assert back.dt == res.dt and back.joint_names == M.JOINT_NAMES
    assert back.label_names == res.label_names
    assert back.meta["format_version"] == 1 and back.meta["subject"] == "s07"
    assert back.meta["person"] == 1 and back.meta["source"] == "/data/set/a.bvh"
    # the symbol-level reader of mimetic.datasets.dataset reads the same file
    other = read_retargeted_npz(p)
    np.testing.assert_array_equal(other["q"], res.q)
    assert other["subject"] == "s07" and other["label_names"] == res.label_names
    assert list(tmp_path.joinpath("sub").iterdir()) == [p]  # no temporary left over


def _corrupt(tmp_path: Path, name: str, **change) -> Path:
    p = save_retargeted(_result(), tmp_path / "ok.npz")
    with np.load(p) as z:
        arrays = {k: z[k] for k in z.files}
    for k, v in change.items():
        if v is None:
            arrays.pop(k)
        else:
            arrays[k] = v
    out = tmp_path / name
    np.savez(out, **arrays)
    return out


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"q": None}, "q"),
        ({"q": np.zeros(5)}, "q"),
        ({"q": np.full((40, 20), np.nan)}, "q"),
        ({"dt": np.float64(-1.0)}, "dt"),
        ({"quality": np.zeros(39)}, "quality"),
        ({"flags": np.zeros(40)}, "flags"),
        ({"joint_names": np.array(["a", "b"])}, "joint_names"),
        ({"meta_json": np.array("{not json")}, "meta_json"),
        ({"meta_json": np.array(json.dumps({"format_version": 99}))}, "meta_json"),
        ({"label_names_json": np.array(json.dumps({"x": "y"}))}, "label_names_json"),
    ],
)
def test_invalid_fields_are_named(tmp_path: Path, change: dict, field: str) -> None:
    bad = _corrupt(tmp_path, "bad.npz", **change)
    with pytest.raises(ModelFileError) as info:
        load_retargeted(bad)
    assert info.value.field == field
    assert str(bad) in str(info.value)


def test_corrupt_and_foreign_files(tmp_path: Path) -> None:
    p = save_retargeted(_result(), tmp_path / "a.npz")
    data = p.read_bytes()
    trunc = tmp_path / "truncated.npz"
    trunc.write_bytes(data[: len(data) // 2])
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"this is not a zip archive at all")
    single = tmp_path / "single.npy"
    np.save(single, np.zeros(3))
    for f in (trunc, garbage, single, tmp_path / "missing.npz"):
        with pytest.raises(ModelFileError, match=str(f.name)):
            load_retargeted(f)
    assert issubclass(ModelFileError, DataFormatError)


def test_failed_write_keeps_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    p = save_retargeted(_result(seed=1), tmp_path / "a.npz")
    before = p.read_bytes()
    broken = _result(seed=2)
    broken.q = broken.q[:10]  # inconsistent shapes: refused before writing
    with pytest.raises(DataFormatError, match="q"):
        save_retargeted(broken, p)

    def failing(fh, **arrays):  # the archive write breaks half-way
        fh.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(rio.np, "savez", failing)
    with pytest.raises(OSError, match="disk full"):
        save_retargeted(_result(seed=3), p)
    monkeypatch.undo()
    assert p.read_bytes() == before
    assert [f.name for f in tmp_path.iterdir()] == ["a.npz"]


def test_to_sequence_dataset(tmp_path: Path) -> None:
    a = _result(labels=np.repeat([-1, 1, 2, 1], 10), source="/d/s1/a.bvh", person=None)
    b = _result(seed=4, labels=np.repeat([0, 2], 20), source="/d/s2/b.bvh", person=2)
    pb = save_retargeted(b, tmp_path / "b.npz")
    ds = to_sequence_dataset([a, pb], skip_labels=(0,), min_frames=5)
    assert isinstance(ds, SequenceDataset)
    assert ds.labels == ["punch", "kick", "punch", "kick"]
    assert ds.names == ["s1/a.bvh:10-20", "s1/a.bvh:20-30", "s1/a.bvh:30-40",
                        "s2/b.bvh#p2:20-40"]  # fmt: skip
    assert ds.subjects == ["s07"] * 4 and ds.dt == pytest.approx(1 / 30)
    assert ds.dim_names == M.JOINT_NAMES
    np.testing.assert_array_equal(ds.sequences[3], b.q[20:40])
    with pytest.raises(DataFormatError, match="no labelled segment"):
        to_sequence_dataset([_result()])
    c = _result(labels=np.ones(40, int))
    c.dt = 1 / 15
    with pytest.raises(DataFormatError, match="frame period"):
        to_sequence_dataset([a, c])
