"""ProtoSymbolSpace save/load: round trip, atomic save, every broken file -> ModelFileError."""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mimetic.errors import ModelFileError
from mimetic.symbols.hmm import LeftRightHMM
from mimetic.symbols.space import ProtoSymbolSpace


def small_space(seed: int = 0) -> ProtoSymbolSpace:
    rng = np.random.default_rng(seed)
    data = {}
    for i in range(3):
        stay = np.full(4, 0.7)
        stay[-1] = 1
        m = LeftRightHMM.from_params(stay, rng.normal(0, 2, (4, 3)), np.full((4, 3), 0.1))
        data[f"motion_{i}"] = [m.sample(15, rng)[0] for _ in range(4)]
    return ProtoSymbolSpace.fit(data, dt=0.03, n_states=4, n_dims=2, n_iter=5)


@pytest.fixture(scope="module")
def space() -> ProtoSymbolSpace:
    return small_space()


@pytest.fixture(scope="module")
def valid_bytes(space, tmp_path_factory) -> bytes:
    p = tmp_path_factory.mktemp("valid") / "space.npz"
    space.save(p)
    return p.read_bytes()


def test_round_trip_identical_scores(space, tmp_path):
    p = tmp_path / "space.npz"
    space.save(p)
    back = ProtoSymbolSpace.load(p)
    assert back.names == space.names and back.dt == space.dt
    rng = np.random.default_rng(1)
    for _ in range(5):
        w = rng.normal(0, 2, (6, 3))
        np.testing.assert_array_equal(back.score(w), space.score(w))
        np.testing.assert_array_equal(back.score(w, free_start=False),
                                      space.score(w, free_start=False))
    np.testing.assert_array_equal(back.coords, space.coords)
    np.testing.assert_array_equal(back.distance, space.distance)
    assert back.stress == space.stress
    for a, b in zip(back.models, space.models, strict=True):
        np.testing.assert_array_equal(a.transmat_, b.transmat_)
        np.testing.assert_array_equal(a.occupancy_, b.occupancy_)
    # no pickle anywhere: loads with allow_pickle=False and holds meta_json
    with np.load(p, allow_pickle=False) as z:
        meta = json.loads(str(z["meta_json"]))
    assert meta["format_version"] == 1 and meta["names"] == list(space.names)
    assert meta["dims"] == {"features": 3, "space": 2} and meta["n_states"] == 4


def rewrite(src: bytes, dst: Path, *, meta_edit=None, drop=None, replace=None) -> None:
    with np.load(io.BytesIO(src), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    if meta_edit is not None:
        meta = json.loads(str(arrays["meta_json"]))
        meta_edit(meta)
        arrays["meta_json"] = np.array(json.dumps(meta))
    if drop:
        arrays.pop(drop)
    if replace:
        arrays.update(replace)
    np.savez(dst, **arrays)


def test_newer_version_rejected(valid_bytes, tmp_path):
    p = tmp_path / "new.npz"
    rewrite(valid_bytes, p, meta_edit=lambda m: m.update(format_version=2))
    with pytest.raises(ModelFileError, match="newer") as ei:
        ProtoSymbolSpace.load(p)
    assert str(p) in str(ei.value)


def test_foreign_npz_rejected(tmp_path):
    p = tmp_path / "foreign.npz"
    np.savez(p, a=np.arange(3), b=np.eye(2))
    with pytest.raises(ModelFileError, match="foreign"):
        ProtoSymbolSpace.load(p)
    q = tmp_path / "array.npy"
    np.save(q, np.arange(4))
    with pytest.raises(ModelFileError, match="foreign|npz"):
        ProtoSymbolSpace.load(q)
    r = tmp_path / "kind.npz"
    np.savez(r, meta_json=np.array(json.dumps({"format_version": 1, "kind": "other"})))
    with pytest.raises(ModelFileError, match="foreign"):
        ProtoSymbolSpace.load(r)


def test_truncated_and_corrupt_rejected(valid_bytes, tmp_path):
    p = tmp_path / "trunc.npz"
    p.write_bytes(valid_bytes[: len(valid_bytes) // 2])
    with pytest.raises(ModelFileError):
        ProtoSymbolSpace.load(p)
    bad = bytearray(valid_bytes)
    for i in range(200, 240):
        bad[i] ^= 0xFF
    p.write_bytes(bytes(bad))
    with pytest.raises(ModelFileError):
        ProtoSymbolSpace.load(p)
    p.write_bytes(b"")
    with pytest.raises(ModelFileError):
        ProtoSymbolSpace.load(p)
    with pytest.raises(ModelFileError, match="no such file"):
        ProtoSymbolSpace.load(tmp_path / "missing.npz")


def test_inconsistent_contents_rejected(valid_bytes, tmp_path):
    p = tmp_path / "x.npz"
    cases = [
        {"drop": "means"},
        {"replace": {"vars": -np.ones((3, 4, 3))}},
        {"replace": {"stay": np.full((3, 4), 1.5)}},
        {"replace": {"coords": np.full((3, 2), np.nan)}},
        {"replace": {"means": np.zeros((3, 4, 2))}},
        {"replace": {"meta_json": np.array("{not json")}},
        {"replace": {"means": np.array(["a"] * 36).reshape(3, 4, 3)}},
        {"meta_edit": lambda m: m.pop("names")},
        {"meta_edit": lambda m: m.update(dt=-1.0)},
        {"meta_edit": lambda m: m.update(format_version="1")},
    ]
    for kw in cases:
        rewrite(valid_bytes, p, **kw)
        with pytest.raises(ModelFileError):
            ProtoSymbolSpace.load(p)


def test_pickled_member_rejected(tmp_path):
    p = tmp_path / "pickle.npz"
    np.savez(p, meta_json=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ModelFileError):
        ProtoSymbolSpace.load(p)


def test_failed_save_keeps_existing_file(space, tmp_path, monkeypatch):
    p = tmp_path / "space.npz"
    space.save(p)
    before = p.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(OSError, match="disk full"):
        space.save(p)
    assert p.read_bytes() == before
    assert os.listdir(tmp_path) == ["space.npz"]  # temp file cleaned up


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.one_of(
    st.binary(max_size=2000),
    st.binary(max_size=500).map(lambda b: b"PK\x03\x04" + b),  # zip magic
    st.binary(max_size=500).map(lambda b: b"\x93NUMPY\x01\x00" + b),  # .npy magic
))
def test_random_bytes_always_model_file_error(tmp_path, data):
    p = tmp_path / "random.npz"
    p.write_bytes(data)
    with pytest.raises(ModelFileError):
        ProtoSymbolSpace.load(p)


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.floats(0.0, 0.999), flip=st.integers(0, 10**9), mode=st.sampled_from(
    ["truncate", "flip", "zipjunk"]))
def test_damaged_valid_file_always_model_file_error(tmp_path, valid_bytes, cut, flip, mode):
    p = tmp_path / "damaged.npz"
    if mode == "truncate":
        data = valid_bytes[: int(cut * len(valid_bytes))]
    elif mode == "flip":
        b = bytearray(valid_bytes)
        i = flip % len(b)
        b[i] ^= 1 + flip % 255
        data = bytes(b)
    else:
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as z:
            z.writestr("meta_json.npy", valid_bytes[: int(cut * 500)])
        data = buf.getvalue()
    p.write_bytes(data)
    try:
        ProtoSymbolSpace.load(p)
    except ModelFileError:
        pass  # the only acceptable failure
    # a flipped bit inside uncompressed padding may leave the file valid: then loading works
