"""SequenceDataset validation, folder loading (.beh and retargeted .npz) and the registry."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mimetic.datasets.dataset import (
    SequenceDataset,
    load_dataset,
    register_loader,
    registered_loaders,
    unregister_loader,
)
from mimetic.errors import DataFormatError, DataNotFoundError


def _ds(seqs, **kw) -> SequenceDataset:
    n = len(seqs)
    args = dict(sequences=seqs, labels=kw.pop("labels", ["a"] * n),
                subjects=kw.pop("subjects", ["s"] * n),
                names=kw.pop("names", [f"n{i}" for i in range(n)]), dt=kw.pop("dt", 0.03))
    args.update(kw)
    return SequenceDataset(**args)


def test_valid_dataset_views() -> None:
    rng = np.random.default_rng(0)
    seqs = [rng.normal(size=(5 + i, 3)) for i in range(4)]
    ds = _ds(seqs, labels=["b", "a", "b", "a10"], dim_names=("x", "y", "z"))
    assert len(ds) == 4 and ds.dim == 3 and ds.classes == ("a", "a10", "b")
    by = ds.by_label()
    assert list(by) == ["a", "a10", "b"] and len(by["b"]) == 2
    np.testing.assert_array_equal(by["b"][1], seqs[2])
    sub = ds.subset([2, 0])
    assert sub.names == ["n2", "n0"] and sub.labels == ["b", "b"]
    with pytest.raises(ValueError):
        ds.sequences[0][0, 0] = 1.0  # read-only
    with pytest.raises(IndexError):
        ds.subset([7])


@pytest.mark.parametrize(
    ("kwargs", "field", "message"),
    [
        (dict(seqs=[]), "sequences", "empty dataset"),
        (dict(seqs=[np.zeros((3, 2)), np.zeros((3, 3))]), "sequences",
         "sequence 'n1' has 3 dimensions, the first sequence ('n0') has 2"),
        (dict(seqs=[np.zeros((3, 2)), np.full((3, 2), np.nan)]), "sequences",
         "sequence 'n1' holds 6 non-finite value(s) (first at frame 0, dimension 0: nan)"),
        (dict(seqs=[np.array([[0.0, np.inf]] * 3)]), "sequences", "non-finite"),
        (dict(seqs=[np.zeros((1, 2))]), "sequences", "sequence 'n0' has 1 frames: expected at "
         "least 2"),
        (dict(seqs=[np.zeros(4)]), "sequences", "sequence 'n0' has shape (4,): expected (T, D)"),
        (dict(seqs=[np.zeros((3, 0))]), "sequences", "0 dimensions"),
        (dict(seqs=[np.zeros((3, 2))], dt=0.0), "dt", "expected a positive frame period"),
        (dict(seqs=[np.zeros((3, 2))], dt=float("nan")), "dt", "positive frame period"),
        (dict(seqs=[np.zeros((3, 2))] * 2, names=["x", "x"]), "names",
         "duplicate sequence name 'x'"),
        (dict(seqs=[np.zeros((3, 2))], labels=[""]), "labels", "empty label"),
        (dict(seqs=[np.zeros((3, 2))], labels=["a", "b"]), "labels", "2 labels for 1 sequences"),
        (dict(seqs=[np.zeros((3, 2))], dim_names=("q",)), "dim_names", "1 dim_names for 2"),
        (dict(seqs=[[[0.0, 1.0], [2.0]]]), "sequences", "is not a numeric array"),
    ],
)
def test_validation_errors(kwargs: dict, field: str, message: str) -> None:
    seqs = kwargs.pop("seqs")
    with pytest.raises(DataFormatError) as err:
        _ds(seqs, **kwargs)
    assert err.value.field == field
    assert message in str(err.value)


def _write_beh(path: Path, q: np.ndarray, label: str = "x", st_header: int = 33) -> None:
    head = (f"#dof\t{q.shape[1]}\n#num_of_poses\t{q.shape[0]}\n#sampling_time\t{st_header}\n"
            f"#angle_type\t1\n#label\t{label}\n")
    path.write_text(head + "".join("33," + ",".join(f"{v:.8g}" for v in r) + "\n" for r in q))


def _write_npz(path: Path, q: np.ndarray, subject: str, dt: float = 0.033) -> None:
    np.savez(path, q=q, dt=np.float64(dt), joint_names=np.array([f"j{i}" for i in
             range(q.shape[1])]), labels=np.full(q.shape[0], -1),
             label_names_json=json.dumps({}), quality=np.ones(q.shape[0]),
             flags=np.zeros(q.shape[0], dtype=int),
             meta_json=json.dumps({"format_version": 1, "source": "x", "subject": subject,
                                   "person": None}))


def test_from_directory_beh_npz_duplicates_and_quirks(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    (tmp_path / "wave").mkdir()
    (tmp_path / "kick").mkdir()
    (tmp_path / "empty").mkdir()
    q = np.round(rng.normal(scale=0.3, size=(8, 4)), 6)
    for i in (0, 1, 10, 2):
        _write_beh(tmp_path / "wave" / f"wave{i}.beh", q if i in (0, 10) else q + i,
                   st_header=3 if i == 1 else 33)
    _write_npz(tmp_path / "kick" / "k0.npz", rng.normal(size=(9, 4)), "alice")
    ds = load_dataset(tmp_path)
    assert ds.names == ["kick/k0", "wave/wave0", "wave/wave1", "wave/wave2", "wave/wave10"]
    assert ds.labels == ["kick", "wave", "wave", "wave", "wave"]
    assert ds.subjects == ["alice", "unknown", "unknown", "unknown", "unknown"]
    assert ds.dt == pytest.approx(0.033) and ds.dim_names == ("j0", "j1", "j2", "j3")
    kinds = {(k.kind, k.path) for k in ds.quirks}
    assert ("sampling_time_header", "wave/wave1") in kinds
    assert ("duplicate", "wave/wave10") in kinds
    assert ds.duplicates() == [["wave/wave0", "wave/wave10"]]


def test_from_directory_errors(tmp_path: Path) -> None:
    with pytest.raises(DataNotFoundError):
        load_dataset(tmp_path / "missing")
    with pytest.raises(DataFormatError, match="no dataset loader accepts this path"):
        load_dataset(tmp_path)
    with pytest.raises(DataFormatError, match="expected one sub-folder per class"):
        SequenceDataset.from_directory(tmp_path)
    (tmp_path / "a").mkdir()
    _write_beh(tmp_path / "a" / "a0.beh", np.zeros((4, 2)))
    _write_npz(tmp_path / "a" / "a1.npz", np.zeros((4, 2)), "s", dt=0.01)
    with pytest.raises(DataFormatError, match=r"a1\.npz, field 'dt': frame period 0.01 s "
                       r"differs from 0.033 s"):
        load_dataset(tmp_path)
    (tmp_path / "a" / "a1.npz").unlink()
    (tmp_path / "a" / "a2.beh").write_text("#dof 2\n#num_of_poses 1\n33,0.1\n")
    with pytest.raises(DataFormatError, match=r"a2\.beh:3: expected 3 comma-separated"):
        load_dataset(tmp_path)
    (tmp_path / "a" / "a2.beh").unlink()
    np.savez(tmp_path / "a" / "a3.npz", dt=np.float64(0.033))
    with pytest.raises(DataFormatError, match=r"a3\.npz, field 'q': missing array 'q'"):
        load_dataset(tmp_path)
    (tmp_path / "a" / "a3.npz").write_bytes(b"not a zip")
    with pytest.raises(DataFormatError, match="not a readable .npz archive"):
        load_dataset(tmp_path)


def test_flat_beh_folder_takes_labels_from_headers(tmp_path: Path) -> None:
    _write_beh(tmp_path / "m0.beh", np.zeros((4, 2)), label="jump")
    _write_beh(tmp_path / "m1.beh", np.ones((4, 2)), label="sit")
    ds = load_dataset(tmp_path)
    assert ds.labels == ["jump", "sit"] and ds.names == ["m0", "m1"]


def test_registry_adds_a_format_in_one_call(tmp_path: Path) -> None:
    p = tmp_path / "motion.fake"
    p.write_text("x")
    made = _ds([np.zeros((3, 2))])
    register_loader("fake-test", lambda path: path.suffix == ".fake", lambda path: made,
                    first=True)
    try:
        assert registered_loaders()[0] == "fake-test"
        assert load_dataset(p) is made
    finally:
        unregister_loader("fake-test")
    assert "fake-test" not in registered_loaders() and "class-folders" in registered_loaders()


def test_real_mimesis_dataset(dataset) -> None:
    ds = load_dataset(dataset("mimesis_mdb"))
    assert len(ds) == 109 and ds.dim == 20 and ds.dt == pytest.approx(0.033)
    assert {c: len(v) for c, v in ds.by_label().items()} == {
        "ashibum": 28, "banzai": 15, "dance": 7, "kick": 19, "punch": 14, "squat": 13,
        "throw": 13}
    assert ds.duplicates() == [["punch/punch9", "punch/punch10"]]
    kinds = [q.kind for q in ds.quirks]
    assert kinds.count("extra_pose_row") == 14 and kinds.count("sampling_time_header") == 2
    assert kinds.count("duplicate") == 1 and kinds.count("jump") > 10


def test_impossible_joint_angle_names_file_line_and_field(tmp_path: Path) -> None:
    q = np.zeros((4, 2))
    (tmp_path / "ok").mkdir()
    (tmp_path / "bad").mkdir()
    _write_beh(tmp_path / "ok" / "a.beh", q + 99.0, label="a")  # within the 100 rad bound
    assert load_dataset(tmp_path / "ok").dim == 2
    q[2, 1] = 1e300
    _write_beh(tmp_path / "bad" / "b.beh", q, label="b")
    with pytest.raises(DataFormatError, match=r"joint angle 1e\+300 rad is beyond \+-100 rad"
                       ) as ei:
        load_dataset(tmp_path / "bad")
    assert ei.value.path == str(tmp_path / "bad" / "b.beh") and ei.value.field == "angle[1]"
    assert ei.value.line is not None and "pose 2" in str(ei.value)
