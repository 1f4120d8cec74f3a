"""Property tests of the .beh reader: any input gives a valid motion or a DataFormatError."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mimetic.datasets.beh import BehMotion, parse_beh
from mimetic.errors import DataFormatError

_SETTINGS = settings(max_examples=150, deadline=None,
                     suppress_health_check=[HealthCheck.too_slow])


def _valid_text(q: np.ndarray) -> str:
    head = f"#dof\t{q.shape[1]}\n#num_of_poses\t{q.shape[0]}\n#sampling_time\t33\n#label\tx\n"
    return head + "".join("33," + ",".join(repr(float(v)) for v in row) + "\n" for row in q)


def _check(text: str) -> None:
    try:
        m = parse_beh(text, path="fuzz.beh")
    except DataFormatError as exc:
        assert exc.path == "fuzz.beh"
        assert exc.line is None or exc.line >= 1
        assert str(exc)
        return
    assert isinstance(m, BehMotion)
    assert m.q.ndim == 2 and m.q.shape[0] >= 1 and m.q.shape[1] == m.dof
    assert np.all(np.isfinite(m.q))
    assert m.dt > 0 and len(m.pose_lines) == m.q.shape[0]


_arrays = st.integers(1, 6).flatmap(
    lambda d: st.lists(
        st.lists(st.floats(-4.0, 4.0, allow_nan=False), min_size=d, max_size=d),
        min_size=1, max_size=8,
    )
).map(lambda rows: np.asarray(rows, dtype=float))


@_SETTINGS
@given(st.text(max_size=400))
def test_random_text(text: str) -> None:
    _check(text)


@_SETTINGS
@given(st.text(alphabet="#dofnum_pses 0123456789.,-+eE\t\n", max_size=400))
def test_random_text_from_the_format_alphabet(text: str) -> None:
    _check(text)


@_SETTINGS
@given(_arrays, st.data())
def test_truncated_valid_file(q: np.ndarray, data: st.DataObject) -> None:
    text = _valid_text(q)
    cut = data.draw(st.integers(0, len(text)))
    _check(text[:cut])


@_SETTINGS
@given(_arrays)
def test_valid_file_round_trips(q: np.ndarray) -> None:
    m = parse_beh(_valid_text(q), fix_wraps=False)
    np.testing.assert_array_equal(m.q, q)


@_SETTINGS
@given(_arrays, st.data())
def test_garbled_field(q: np.ndarray, data: st.DataObject) -> None:
    lines = _valid_text(q).split("\n")
    i = data.draw(st.integers(0, len(lines) - 1))
    fields = lines[i].split(",")
    j = data.draw(st.integers(0, len(fields) - 1))
    fields[j] = data.draw(st.one_of(
        st.text(max_size=30),
        st.sampled_from(["nan", "inf", "-inf", "1e400", "-1e400", "1e-400", "", " ", "0x10",
                         "1_0", "١٢", "\u00a0", "9" * 5000, "1" * 400 + "e5"]),
        st.floats().map(repr),
        st.integers().map(str),
    ))
    lines[i] = ",".join(fields)
    _check("\n".join(lines))


@_SETTINGS
@given(_arrays, st.data())
def test_inserted_deleted_or_duplicated_line(q: np.ndarray, data: st.DataObject) -> None:
    lines = _valid_text(q).split("\n")
    i = data.draw(st.integers(0, len(lines) - 1))
    op = data.draw(st.sampled_from(["delete", "duplicate", "insert"]))
    if op == "delete":
        del lines[i]
    elif op == "duplicate":
        lines.insert(i, lines[i])
    else:
        lines.insert(i, data.draw(st.text(max_size=60)))
    _check("\n".join(lines))


@settings(max_examples=10, deadline=None)
@given(st.integers(10_000, 200_000), st.sampled_from(["1", ",", "x", "1.", "é", "#"]))
def test_very_long_lines(n: int, ch: str) -> None:
    _check("#dof 2\n#num_of_poses 1\n33,0.1," + ch * n + "\n")
    _check("#dof " + "9" * n + "\n")
    _check("#label " + ch * n + "\n#dof 1\n#num_of_poses 1\n33,0.1\n")


def test_huge_header_counts_do_not_allocate() -> None:
    _check("#dof 4096\n#num_of_poses 1000000000000\n33," + ",".join(["0"] * 4096) + "\n")
