"""Property tests: every parser returns a valid SkeletonMotion or raises DataFormatError.

Inputs: valid synthetic files cut at a random byte, with garbled tokens, adversarial headers,
random bytes, empty files. Nothing else may escape (no IndexError, ValueError, struct.error,
UnicodeDecodeError, RecursionError, MemoryError) and nothing may hang.
"""

from __future__ import annotations

import io
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from mimetic.errors import DataFormatError
from mimetic.mocap import (
    KINECT_V1_JOINTS,
    SkeletonMotion,
    load_bvh,
    load_motion,
    load_pairs,
    load_precog,
    load_sbu_mat,
    load_sbu_text,
)

#: examples per property; raise it (e.g. MOCAP_FUZZ_EXAMPLES=2000) for a longer hunt
_N_EXAMPLES = int(os.environ.get("MOCAP_FUZZ_EXAMPLES", "120"))
FUZZ = settings(max_examples=_N_EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 90 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Head
    {
      OFFSET 0 50 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 15 0
      }
    }
  }
  JOINT LeftLeg
  {
    OFFSET 10 -5 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 -80 0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0 0 0 0 0 0 0
1 91 0 10 0 0 0 5 0 0 0 3 0 0 0
2 92 0 20 0 0 0 10 0 0 0 6 0 0 0
"""


def _precog_text() -> str:
    rng = np.random.default_rng(0)
    rows = ["; ".join(KINECT_V1_JOINTS)]
    for t in range(4):
        xyz = 0.3 * rng.normal(size=(20, 3)) + [0.0, 0.0, 2.5]  # a cloud of body size
        rows.append(";".join(" ".join(f"{v:.5f}" for v in p) for p in xyz) + f";{t % 3}")
    return "\n".join(rows)


def _sbu_text() -> str:
    rng = np.random.default_rng(1)
    return "\n".join(
        ",".join([str(10 + t)] + [f"{v:.5f}" for v in rng.uniform(0.2, 0.8, 90)])
        for t in range(3)
    )


def _mat_bytes() -> bytes:
    buf = io.BytesIO()
    rng = np.random.default_rng(2)
    scipy.io.savemat(buf, {"curve_B": rng.uniform(0.2, 0.8, (45, 4))})
    return buf.getvalue()


VALID = {
    "bvh": BVH.encode(),
    "precog": _precog_text().encode(),
    "sbu_text": _sbu_text().encode(),
    "mat": _mat_bytes(),
}
LOADERS = {
    "bvh": lambda p: load_bvh(p),
    "precog": lambda p: load_precog(p),
    "sbu_text": lambda p: load_sbu_text(p, person=2),
    "mat": lambda p: load_sbu_mat(p),
}
SUFFIX = {"bvh": ".bvh", "precog": ".csv", "sbu_text": ".txt", "mat": ".mat"}


def _check(kind: str, data: bytes, tmp: Path) -> None:
    p = tmp / f"fuzz{SUFFIX[kind]}"
    p.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            m = LOADERS[kind](p)
        except DataFormatError as exc:
            assert exc.path is not None
            return
    assert isinstance(m, SkeletonMotion)
    assert np.isfinite(m.positions[m.valid]).all()
    assert m.fps > 0


def test_valid_fixtures_load(tmp_path: Path) -> None:
    for kind, data in VALID.items():
        p = tmp_path / f"ok{SUFFIX[kind]}"
        p.write_bytes(data)
        assert isinstance(LOADERS[kind](p), SkeletonMotion)


@pytest.mark.parametrize("kind", sorted(VALID))
@FUZZ
@given(cut=st.floats(0.0, 1.0))
def test_truncated(tmp_path: Path, kind: str, cut: float) -> None:
    data = VALID[kind]
    _check(kind, data[: int(cut * len(data))], tmp_path)


@pytest.mark.parametrize("kind", sorted(VALID))
@FUZZ
@given(pos=st.floats(0.0, 1.0), junk=st.binary(min_size=1, max_size=12))
def test_byte_garbling(tmp_path: Path, kind: str, pos: float, junk: bytes) -> None:
    data = VALID[kind]
    i = int(pos * (len(data) - 1))
    _check(kind, data[:i] + junk + data[i + len(junk):], tmp_path)


_TOKENS = st.sampled_from(["-1", "0", "1e309", "nan", "inf", "999999999999", "-7", "abc", "{",
                           "99999999999999999999999", "1e300", "-1e300",
                           "}", "", "1.5", "JOINT", "End", "CHANNELS", ":", ";", ",", "\n",
                           "Frames:", "MOTION", "ROOT x", "\x00", "\u00e9"])


@pytest.mark.parametrize("kind", ["bvh", "precog", "sbu_text"])
@FUZZ
@given(data=st.data())
def test_token_garbling(tmp_path: Path, kind: str, data: st.DataObject) -> None:
    toks = VALID[kind].decode().replace("\n", " \n ").split(" ")
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(toks) - 1))
        toks[i] = data.draw(_TOKENS)
    _check(kind, " ".join(toks).replace(" \n ", "\n").encode(), tmp_path)


@pytest.mark.parametrize("kind", sorted(VALID))
@FUZZ
@given(blob=st.binary(max_size=400))
def test_random_bytes(tmp_path: Path, kind: str, blob: bytes) -> None:
    _check(kind, blob, tmp_path)


@pytest.mark.parametrize("kind", sorted(VALID))
def test_empty(tmp_path: Path, kind: str) -> None:
    p = tmp_path / f"empty{SUFFIX[kind]}"
    p.write_bytes(b"")
    with pytest.raises(DataFormatError):
        LOADERS[kind](p)


@FUZZ
@given(
    frames=st.sampled_from(["-1", "0", "1", "3", "4", "10**9", "1000000000", "99999999999999999",
                            "3.0", "", "0x10"]),
    ft=st.sampled_from(["0.0333", "0", "-1", "nan", "inf", "1e-300", "x", ""]),
    nchan=st.sampled_from(["-1", "0", "2", "3", "6", "7", "1000000", "x"]),
)
def test_adversarial_bvh_headers(tmp_path: Path, frames: str, ft: str, nchan: str) -> None:
    text = (BVH.replace("Frames: 3", f"Frames: {frames}")
            .replace("Frame Time: 0.0333333", f"Frame Time: {ft}")
            .replace("CHANNELS 3 Zrotation Xrotation Yrotation",
                     f"CHANNELS {nchan} Zrotation Xrotation Yrotation", 1))
    _check("bvh", text.encode(), tmp_path)


@settings(max_examples=15, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(depth=st.integers(1, 20000), close=st.booleans())
def test_deep_or_unclosed_hierarchy(tmp_path: Path, depth: int, close: bool) -> None:
    parts = ["HIERARCHY\n"] + [f"JOINT j{k} {{ OFFSET 0 1 0 CHANNELS 1 Zrotation\n"
                               for k in range(depth)]
    parts[1] = "ROOT j0 { OFFSET 0 0 0 CHANNELS 1 Zrotation\n"
    if close:
        parts.append("}\n" * depth)
    parts.append(f"MOTION\nFrames: 1\nFrame Time: 0.1\n{' '.join(['0'] * depth)}\n")
    _check("bvh", "".join(parts).encode(), tmp_path)


@FUZZ
@given(lines=st.lists(st.text(alphabet=st.sampled_from("ab/._ \t'\"#\u00e9x\x00"), max_size=30),
                      max_size=5))
def test_pair_lists(tmp_path: Path, lines: list[str]) -> None:
    (tmp_path / "a").mkdir(exist_ok=True)
    lst = tmp_path / "list.txt"
    lst.write_text("\n".join(lines))
    try:
        pairs = load_pairs(lst)
    except DataFormatError:
        return
    assert pairs == [] or all(p.actor is not None for p in pairs)


@FUZZ
@given(blob=st.binary(max_size=300), suffix=st.sampled_from([".bvh", ".csv", ".txt", ".mat",
                                                              ".dat", ""]))
def test_registry_random(tmp_path: Path, blob: bytes, suffix: str) -> None:
    p = tmp_path / f"x{suffix}"
    p.write_bytes(blob)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            out = load_motion(p)
        except DataFormatError:
            return
    assume(out is not None)
    for m in out if isinstance(out, list) else [out]:
        assert isinstance(m, SkeletonMotion)
