"""Exact cases of the .beh reader: the layout, every documented quirk, every error message."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mimetic.datasets.beh import parse_beh, read_beh
from mimetic.errors import DataFormatError, DataNotFoundError


def _beh(poses: np.ndarray, *, dof: int | None = None, n: int | None = None,
         st_header: str = "33", st_row: str = "33", label: str = "walk") -> str:
    dof = poses.shape[1] if dof is None else dof
    n = poses.shape[0] if n is None else n
    head = (f"#dof\t{dof}\n#num_of_poses\t{n}\n#sampling_time\t{st_header}\n"
            f"#angle_type    1\n#label         {label}\n")
    rows = "".join(st_row + "," + ",".join(f"{v:.10g}" for v in row) + "\n" for row in poses)
    return head + rows


def _poses(t: int = 5, d: int = 3) -> np.ndarray:
    return np.round(0.1 * np.arange(t * d).reshape(t, d) / (t * d), 6)


def test_valid_file_layout() -> None:
    q = _poses()
    m = parse_beh(_beh(q), path="x.beh")
    np.testing.assert_allclose(m.q, q)
    assert m.dt == pytest.approx(0.033)
    assert m.dof == 3 and m.label == "walk" and m.angle_type == "1"
    assert m.pose_lines == (6, 7, 8, 9, 10)
    assert m.quirks == ()


def test_crlf_blank_lines_and_spaces_are_accepted() -> None:
    q = _poses()
    text = _beh(q).replace("\n", "\r\n").replace("33,", "  33 , ", 1) + "\r\n\r\n"
    m = parse_beh(text)
    np.testing.assert_allclose(m.q, q)


def test_extra_repeat_row_is_dropped_and_reported() -> None:
    q = _poses()
    extra = q[-1].copy()
    extra[1] -= 2 * math.pi
    text = _beh(np.vstack([q, extra]), n=5)
    m = parse_beh(text, path="a.beh")
    np.testing.assert_allclose(m.q, q)
    (quirk,) = m.quirks
    assert quirk.kind == "extra_pose_row" and quirk.line == 11
    assert "except joint 1 shifted by -6.2832 rad" in quirk.message


def test_extra_row_that_is_not_a_repeat_is_an_error() -> None:
    q = _poses(6)
    with pytest.raises(DataFormatError) as err:
        parse_beh(_beh(q, n=5), path="a.beh")
    assert err.value.line == 2 and err.value.field == "num_of_poses"
    assert "header says 5 poses but the file holds 6 pose rows" in str(err.value)


def test_truncated_file_is_an_error_naming_the_header_line() -> None:
    with pytest.raises(DataFormatError, match=r"a\.beh:2, field 'num_of_poses': header says "
                       r"9 poses but the file holds 5 pose rows \(last pose row on line 10\)"):
        parse_beh(_beh(_poses(), n=9), path="a.beh")


def test_sampling_time_header_disagreeing_with_rows_trusts_rows() -> None:
    m = parse_beh(_beh(_poses(), st_header="3"), path="a.beh")
    assert m.dt == pytest.approx(0.033)
    (quirk,) = m.quirks
    assert quirk.kind == "sampling_time_header" and quirk.line == 3
    assert "header says 3 ms but the pose rows say 33 ms" in quirk.message


def test_two_pi_wrap_is_unwrapped_and_reported() -> None:
    q = _poses(6)
    bad = q.copy()
    bad[3:, 2] -= 2 * math.pi
    m = parse_beh(_beh(bad), path="a.beh")
    np.testing.assert_allclose(m.q, q, atol=1e-5)
    (quirk,) = m.quirks
    assert quirk.kind == "wrap_fixed" and quirk.line == 9 and "joint 2" in quirk.message
    # Without repair the data stays as written, and the jump is still reported.
    m2 = parse_beh(_beh(bad), fix_wraps=False)
    np.testing.assert_allclose(m2.q, bad, atol=1e-6)
    assert [k.kind for k in m2.quirks] == ["jump"]


def test_other_large_jump_is_kept_and_reported() -> None:
    q = _poses(6)
    q[4, 0] += 1.5
    m = parse_beh(_beh(q), path="a.beh")
    np.testing.assert_allclose(m.q, q, atol=1e-6)
    assert [k.kind for k in m.quirks] == ["jump", "jump"]
    assert [k.line for k in m.quirks] == [10, 11]
    assert "left as is" in m.quirks[0].message


@pytest.mark.parametrize(
    ("text", "line", "field", "message"),
    [
        ("", 1, None, "missing header: expected '#dof <integer>' and '#num_of_poses <integer>'"),
        ("33,0.1,0.2\n", 1, None, "pose row before the header: expected '#dof <integer>'"),
        ("#dof 2\n33,0.1,0.2\n", 2, None, "expected '#num_of_poses <integer>' header line"),
        ("#dof two\n", 1, "dof", "expected an integer in [1, 4096], found 'two'"),
        ("#dof 0\n", 1, "dof", "expected an integer in [1, 4096], found '0'"),
        ("#dof 99999999999999999999999\n", 1, "dof", "expected an integer in [1, 4096]"),
        ("#dof\n", 1, "dof", "header '#dof' has no value"),
        ("#dof 2\n#dof 2\n", 2, "dof", "duplicate header '#dof' (first on line 1)"),
        ("#dof 2\n#num_of_poses 0\n", 2, "num_of_poses", "expected an integer in [1, "),
        ("#dof 2\n#num_of_poses 1\n", 2, None, "no pose rows (header says 1 poses)"),
        ("#dof 2\n#num_of_poses 1\n\n33,0.1\n", 4, None,
         "expected 3 comma-separated fields (sampling time [ms] then 2 joint angles [rad], "
         "'#dof 2'), found 2"),
        ("#dof 2\n#num_of_poses 1\n33,0.1,abc\n", 3, "angle[1]",
         "expected a decimal number, found 'abc'"),
        ("#dof 2\n#num_of_poses 1\n33,nan,0.2\n", 3, "angle[0]",
         "expected a decimal number, found 'nan'"),
        ("#dof 2\n#num_of_poses 1\n33,1e999,0.2\n", 3, "angle[0]",
         "number '1e999' is out of the float range"),
        ("#dof 2\n#num_of_poses 1\n0,0.1,0.2\n", 3, "sampling_time",
         "expected a positive sampling time [ms], found '0'"),
        ("#dof 2\n#num_of_poses 1\n#sampling_time -3\n", 3, "sampling_time",
         "expected a positive sampling time [ms], found '-3'"),
        ("#dof 2\n#num_of_poses 1\n33,0.1,0.2\n#label x\n", 4, None,
         "header line after pose rows"),
        ("#dof 2\n#num_of_poses 1\n33,0.1,\uff11\n", 3, "angle[1]",
         "expected a decimal number, found '\uff11'"),
    ],
)
def test_error_messages_name_line_field_and_expectation(
    text: str, line: int, field: str | None, message: str
) -> None:
    with pytest.raises(DataFormatError) as err:
        parse_beh(text, path="bad.beh")
    exc = err.value
    assert exc.path == "bad.beh"
    assert exc.line == line
    assert exc.field == field
    assert message in str(exc)
    assert str(exc).startswith(f"bad.beh:{line}" + (": " if field is None else ", field "))


def test_unknown_header_is_ignored_and_reported() -> None:
    m = parse_beh("#dof 1\n#num_of_poses 1\n#comment hello\n33,0.5\n")
    assert [k.kind for k in m.quirks] == ["unknown_header"] and m.quirks[0].line == 3


def test_read_beh_missing_file_and_binary_file(tmp_path: Path) -> None:
    with pytest.raises(DataNotFoundError):
        read_beh(tmp_path / "none.beh")
    p = tmp_path / "bin.beh"
    p.write_bytes(b"#dof 2\n#num_of_poses 1\n33,\xff\xfe\n")
    with pytest.raises(DataFormatError, match=r"bin\.beh:3: not UTF-8/ASCII text \(byte 0xff"):
        read_beh(p)


def test_real_mimesis_files_quirks(dataset) -> None:
    root = dataset("mimesis_mdb")
    m = read_beh(root / "ashibum" / "ashibum0.beh")
    assert m.q.shape == (70, 20) and m.dt == pytest.approx(0.033) and m.label == "ashibum"
    assert [k.kind for k in m.quirks] == ["extra_pose_row"]
    assert "except joint 8 shifted by -6.2832 rad" in m.quirks[0].message
    m2 = read_beh(root / "ashibum" / "ashibum2.beh")
    assert sorted(k.kind for k in m2.quirks) == ["extra_pose_row", "sampling_time_header"]
    m3 = read_beh(root / "banzai" / "banzai14.beh")
    assert [k.kind for k in m3.quirks] == ["jump", "jump"]
    assert np.abs(np.diff(m.q, axis=0)).max() < 1.0
